"""``morphenv tune``: an optimiser over a controller's gains (:mod:`morphenv.tuning`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from morphenv.cli._common import PROG, missing_tuning_dependency, open_backend, print_json, recorded_command
from morphenv.cli._errors import Guard
from morphenv.report import fmt


def guard(args: argparse.Namespace) -> Guard:
    hint = "--resume" if args.optimizer == "cmaes" else "the same command (the study keeps every finished trial)"
    return Guard(out=args.out, interrupted=f"continue with {hint}", missing=missing_tuning_dependency)


def run(args: argparse.Namespace) -> int:
    """``morphenv tune``: an optimiser over a controller's gains (:mod:`morphenv.tuning`)."""
    from morphenv.tuning.run import format_test, tune

    backend = open_backend(args.backend, args.address)
    try:
        config = tune(
            args.controller,
            args.optimizer,
            args.objective,
            args.suite,
            args.scenarios,
            args.budget,
            args.seed,
            args.out,
            resample=args.resample,
            storage=args.storage,
            study=args.study,
            resume=args.resume,
            threads=args.threads,
            params=args.params,
            include_rudder=args.include_rudder,
            population=args.population,
            val_suite=args.val_suite,
            test_suite=None if args.test_suite == "none" else args.test_suite,
            allow_test_suite=args.allow_test_suite,
            progress=not args.no_progress and not args.json,
            command=recorded_command(args),
            dispersions=args.dispersions,
            backend=backend,
        )
    finally:
        if backend is not None:
            backend.close()
    if args.json:
        print_json(config)
        return 0
    out = Path(args.out)
    val = config["val"]
    print(
        f"{PROG} tune: {config['optimizer']} on {config['controller']}, {config['episodes']} episodes on {config['suite']} "
        f"({config['scenarios']} scenarios per candidate) in {config['wall_clock_s']:.1f} s"
    )
    print(
        f"  winner on {config['val_suite']}: ATAE {fmt(val['atae'], '.4f')}  ASE {fmt(val['ase'], '.6g')}  TEC {fmt(val['tec'], '.5f')}  "
        f"(paper ATAE {fmt(config['val_paper']['atae'], '.4f')}, TEC {fmt(config['val_paper']['tec'], '.5f')})"
    )
    if config.get("test") is not None:
        print(format_test(config["test"]))
    print(f"wrote {out / 'gains.json'} (use it as gains=), history.csv, config.json, convergence.png")
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.gains import CONTROLLERS
    from morphenv.tuning.objective import DEFAULT_OBJECTIVE
    from morphenv.tuning.optimizers import OPTIMIZERS
    from morphenv.tuning.run import DEFAULTS

    d = DEFAULTS
    p = subparsers.add_parser(
        "tune",
        help="tune a controller's gains with CMA-ES or an Optuna sampler",
        description=(
            "Searches a controller's gains (morphenv.tuning.space) to minimise an objective over training "
            "scenarios, every candidate of a generation on the same scenarios in one batch, chooses the winner "
            "among the best candidates on a validation suite, scores it beside the paper's gains on a test "
            "suite, and writes DIR/gains.json (a gains file with its provenance), history.csv, config.json "
            "and convergence.png (pareto.csv and pareto.png for nsga2). Needs cmaes and optuna."
        ),
    )
    p.add_argument("--controller", default=d["controller"], choices=tuple(CONTROLLERS), help=f"controller (default {d['controller']})")
    p.add_argument("--optimizer", default=d["optimizer"], choices=OPTIMIZERS, help=f"optimiser (default {d['optimizer']})")
    p.add_argument(
        "--objective",
        default=d["objective"],
        metavar="OBJ",
        help=f"an index (ase, atae, tec), a weighted sum ('atae+100*ase'), optionally ';INDEX<=LIMIT' or "
        f"';INDEX<=FACTORx' (times the paper gains' mean) constraints (default '{DEFAULT_OBJECTIVE}')",
    )
    p.add_argument("--suite", default=d["suite"], metavar="NAME", help=f"training suite (default {d['suite']})")
    p.add_argument("--scenarios", type=int, default=d["scenarios"], metavar="K", help=f"training scenarios per candidate (default {d['scenarios']})")
    p.add_argument("--budget", type=int, default=d["budget"], metavar="N", help=f"episodes (candidate x scenario) to spend (default {d['budget']})")
    p.add_argument("--seed", type=int, default=d["seed"], metavar="S", help=f"seed of the optimiser (default {d['seed']})")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--resample", action="store_true", help="draw new training scenarios every generation (CMA-ES then adapts its learning rate)")
    p.add_argument("--storage", metavar="URL", help="Optuna storage: journal:PATH, sqlite:///PATH or an RDB URL (default journal:DIR/study.journal)")
    p.add_argument("--study", metavar="NAME", help=f"Optuna study name (default {d['study']})")
    p.add_argument("--resume", action="store_true", help="continue the cmaes run checkpointed in DIR")
    p.add_argument("--threads", type=int, default=d["threads"], metavar="T", help="threads of the episode batches (default 0: all cores)")
    p.add_argument(
        "--backend",
        default="local",
        choices=("local", "ray"),
        help="where the episodes run: this machine's threads, or Ray tasks (needs morphenv[distributed]; same numbers bit for bit)",
    )
    p.add_argument("--address", metavar="ADDR", help="with --backend ray: the head's HOST:PORT or auto (default: start a local Ray instance)")
    p.add_argument("--params", metavar="GLOBS", help="tune only these gains: comma-separated globs of loop.channel.gain, e.g. 'mmfac.*.rho*' or 'roll'")
    p.add_argument("--include-rudder", action="store_true", help="also tune the rudder loop's eta, rho, lam, phi_init")
    p.add_argument(
        "--dispersions",
        metavar="default|FILE",
        help=(
            "tune on dispersed scenarios: each scenario flies the draw (seed, the scenario) of this dispersion spec, "
            "so validation and test conditions are held out (docs/robustness.md)"
        ),
    )
    p.add_argument("--population", type=int, metavar="P", help="CMA-ES's first population and the Optuna batch (default 4 + floor(3 ln d))")
    p.add_argument("--allow-test-suite", action="store_true", help="allow tuning (and validating) on a test suite")
    p.add_argument("--val-suite", default=d["val_suite"], metavar="NAME", help=f"suite choosing among the best candidates (default {d['val_suite']})")
    p.add_argument(
        "--test-suite", default=d["test_suite"], metavar="NAME", help=f"suite scoring the winner at the end; none skips it (default {d['test_suite']})"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress line")
    p.add_argument("--json", action="store_true", help="print the run's summary (config.json) as JSON on stdout, nothing else")
    return p
