"""``morphenv robustness``: a Monte Carlo dispersion study (:mod:`morphenv.robustness`)."""

from __future__ import annotations

import argparse

from morphenv.cli._common import print_json, recorded_command
from morphenv.cli._errors import Guard
from morphenv.errors import ParameterError
from morphenv.policies import policy_kinds
from morphenv.simulation import CASES


def guard(args: argparse.Namespace) -> Guard:
    return Guard(out=args.out, interrupted="every finished chunk is in the results file; continue with --resume")


def run(args: argparse.Namespace) -> int:
    """``morphenv robustness``: a Monte Carlo dispersion study (:mod:`morphenv.robustness`)."""
    from morphenv.robustness import robustness
    from morphenv.robustness.report import format_summary

    if args.suite is not None and args.case is not None:
        raise ParameterError("--case applies to --scenario paper, not with --suite")
    summary = robustness(
        args.policy,
        scenario=args.scenario,
        case=args.case,
        suite=args.suite,
        dispersions=args.dispersions,
        runs=args.runs,
        seed=args.seed,
        out=args.out,
        backend=args.backend,
        address=args.address,
        resume=args.resume,
        grid=args.grid,
        threads=args.threads,
        progress=not args.no_progress and not args.json,
        overrides={"steps": args.steps} if args.steps is not None else None,
        command=recorded_command(args),
    )
    if args.json:
        print_json(summary)
        return 0
    print(format_summary(summary, args.out))
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.robustness.study import DEFAULT_GRID_RUNS, DEFAULT_RUNS

    p = subparsers.add_parser(
        "robustness",
        help="Monte Carlo dispersion analysis: success rates with confidence, envelopes, sensitivity, noise x delay grids",
        description=(
            "Flies N dispersed runs per policy (every policy on the same draws) on a paper case or a suite, and "
            "writes DIR/runs.csv (per run: sampled values, indices, termination, peak errors), summary.json (success "
            "rate and its one-sided 95 %% Clopper-Pearson lower bound, index percentiles, McNemar and paired bootstrap "
            "comparisons), provenance.json, envelope.png, histograms.png, sensitivity.png/.csv; with --grid a grid of "
            "two quantities (grid.csv, grid_atae.png, grid_success.png, delay margins). See docs/robustness.md."
        ),
    )
    p.add_argument("--policy", action="append", required=True, metavar="P", help="the policy: " + policy_kinds().replace("%", "%%") + "; repeat to compare")
    p.add_argument("--scenario", default="paper", choices=("paper",), help="the paper scenario (default)")
    p.add_argument("--case", type=int, choices=CASES, help="the paper case (default 2: with the eq. 43 disturbance)")
    p.add_argument("--suite", metavar="NAME", help="fly a scenario suite instead (run i: its scenario i mod size)")
    p.add_argument("--dispersions", default="default", metavar="default|FILE", help="dispersion spec: default, or a JSON/TOML file (docs/robustness.md)")
    p.add_argument("--runs", type=int, metavar="N", help=f"runs per policy (default {DEFAULT_RUNS}; per policy and cell with --grid: {DEFAULT_GRID_RUNS})")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the draws: run i draws from default_rng([S, i]) (default 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--grid", nargs="+", metavar="Q=V1,V2,...", help="one or two quantities and their values, e.g. sensor_noise=0,1e-4,3e-4 input_delay_steps=0,1,2,3"
    )
    p.add_argument("--steps", type=int, metavar="N", help="control steps per run (default the scenario's: 3600, the paper's 36 s)")
    p.add_argument("--threads", type=int, default=0, metavar="T", help="threads of the local backend (default 0: all cores)")
    p.add_argument("--backend", default="local", choices=("local", "ray"), help="where the runs fly (default local)")
    p.add_argument("--address", metavar="ADDR", help="the Ray cluster's address (--backend ray; default: a local cluster)")
    p.add_argument("--resume", action="store_true", help="continue the study in DIR from its results file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print summary.json on stdout, nothing else")
    return p
