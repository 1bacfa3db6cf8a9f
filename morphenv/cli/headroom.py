"""``morphenv headroom``: per-scenario tuned gains against fixed gains (:mod:`morphenv.tuning.headroom`)."""

from __future__ import annotations

import argparse

from morphenv.cli._common import json_arg, missing_tuning_dependency, open_backend, print_json, recorded_command
from morphenv.cli._errors import Guard


def guard(args: argparse.Namespace) -> Guard:
    return Guard(out=args.out, interrupted="the finished scenarios are kept: the same command goes on with the rest", missing=missing_tuning_dependency)


def run(args: argparse.Namespace) -> int:
    """``morphenv headroom``: per-scenario tuned gains against fixed gains."""
    from morphenv.tuning.headroom import format_headroom, headroom

    overrides = json_arg("--overrides", args.overrides)
    backend = open_backend(args.backend, args.address)
    try:
        result = headroom(
            args.controller,
            args.gains,
            args.suite,
            out=args.out,
            scenarios=args.scenarios,
            budget=args.budget,
            population=args.population,
            sigma=args.sigma,
            seed=args.seed,
            objective=args.objective,
            reference=args.reference,
            params=args.params,
            threads=args.threads,
            overrides=overrides,
            backend=backend,
            progress=not args.no_progress and not args.json,
            command=recorded_command(args),
        )
    finally:
        if backend is not None:
            backend.close()
    if args.json:
        print_json(result)
        return 0
    print(format_headroom(result))
    print(f"wrote {args.out}/headroom.json (and one scenario-NNNNN.json per scenario)")
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.gains import CONTROLLERS
    from morphenv.tuning.headroom import DEFAULTS, REFERENCES
    from morphenv.tuning.optimizers import SIGMA0

    d = DEFAULTS
    p = subparsers.add_parser(
        "headroom",
        help="how much per-scenario tuned gains beat fixed gains (a lower bound on what adaptation can win)",
        description=(
            "For each scenario of a suite (or its first N), tunes constant gains for that scenario alone with CMA-ES, "
            "starting at the fixed gains G, with the tuner's objective and constraints, and reports per scenario G's "
            "indices and the best's, and the mean ratio best/G (ATAE, ASE, TEC) with a 95%% bootstrap CI. The gains "
            "are tuned on the scenarios they are scored on (clairvoyant): the ratio is a lower bound on what "
            "adaptation can win over G, not a claim about held-out scenarios, which is why a test suite is allowed "
            "here. Resumable: each finished scenario is written to DIR as it finishes; the same command skips them."
        ),
    )
    p.add_argument("--controller", default=d["controller"], choices=tuple(CONTROLLERS), help=f"controller (default {d['controller']})")
    p.add_argument("--gains", required=True, metavar="G", help="the fixed gains: a preset (tuned-mmfac-v0, paper) or a gains file")
    p.add_argument("--suite", default=d["suite"], metavar="NAME", help=f"scenario suite, a test suite allowed (default {d['suite']})")
    p.add_argument("--scenarios", type=int, metavar="N", help="the suite's first N scenarios (default all)")
    p.add_argument("--budget", type=int, default=d["budget"], metavar="E", help=f"episodes per scenario, at least the population (default {d['budget']})")
    p.add_argument("--population", type=int, metavar="P", help="CMA-ES's population (default 4 + floor(3 ln d))")
    p.add_argument(
        "--sigma",
        type=float,
        metavar="S0",
        help=f"CMA-ES's initial step on the unit cube of the space, (0, 1] (default tune's {SIGMA0:g}); smaller searches closer to G",
    )
    p.add_argument("--seed", type=int, default=d["seed"], metavar="S", help=f"seed of the searches (default {d['seed']})")
    p.add_argument(
        "--objective",
        default=d["objective"],
        metavar="OBJ",
        help=f"as tune's (default '{d['objective']}'); 'atae;tec<=1x' keeps TEC at or below the reference's",
    )
    p.add_argument(
        "--reference",
        default=d["reference"],
        choices=REFERENCES,
        help=(
            "what a relative limit (tec<=1.05x) multiplies: G's (gains) or the paper gains' (paper) mean on the scenario's "
            "nominal twin, or G's on the scenario as flown, conditions included (flown) (default gains)"
        ),
    )
    p.add_argument("--params", metavar="GLOBS", help="tune only these gains (as tune's --params); the others keep G's values")
    p.add_argument(
        "--overrides",
        metavar="JSON",
        help="simulate overrides on top of the suite's options, e.g. '{\"input_delay_steps\": 10}' (conditions: the nominal twin drops them)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (the same one resumes)")
    p.add_argument("--threads", type=int, default=d["threads"], metavar="T", help="threads of the episode batches (default 0: all cores)")
    p.add_argument("--backend", default="local", choices=("local", "ray"), help="where the episodes run (as tune's)")
    p.add_argument("--address", metavar="ADDR", help="with --backend ray: the head's HOST:PORT or auto")
    p.add_argument("--no-progress", action="store_true", help="no line per finished scenario on stderr")
    p.add_argument("--json", action="store_true", help="print the summary (headroom.json) as JSON on stdout, nothing else")
    return p
