"""``morphenv eval``: the paper scenario against Table 6 (:mod:`morphenv.paper`), its figures and
trajectory files; with ``--policy``, the deprecated alias of ``morphenv score``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from morphenv import _core
from morphenv.cli import score
from morphenv.cli._common import PROG, print_json, warn
from morphenv.cli._errors import Guard
from morphenv.errors import ParameterError
from morphenv.paper import CONTROLLER_LABELS, SURROGATE_NOTE, VEHICLE, evaluate_paper, tec_steps
from morphenv.plots import DPI, DPI_RANGE, FORMATS, check_dpi, plot_paper
from morphenv.report import format_table
from morphenv.schema import fields
from morphenv.simulation import CASES

SUBSTEPS = fields("run option")["substeps"]


def _applies(flags: list[str]) -> str:
    return f"{', '.join(flags)} {'applies' if len(flags) == 1 else 'apply'}"


def guard(args: argparse.Namespace) -> Guard:
    return score.guard(args) if args.policy is not None else Guard()


def run(args: argparse.Namespace) -> int:
    """``morphenv eval``: runs the paper scenario and reports it against Table 6 (or, with
    ``--policy``, the deprecated alias of ``morphenv score``: :func:`run_policy`)."""
    figure_only = [f"--{name}" for name in ("format", "dpi") if getattr(args, name) is not None]
    if figure_only and args.plot is None:
        raise ParameterError(f"{_applies(figure_only)} only with --plot")
    if args.policy is not None:
        return run_policy(args)
    policy_only = [f"--{name.replace('_', '-')}" for name in score.OPTIONS if getattr(args, name) is not None]
    if policy_only:
        raise ParameterError(f"{_applies(policy_only)} only with --policy (to score a policy: {PROG} score --policy P)")
    overrides: dict[str, Any] = {}
    if args.substeps is not None:
        overrides["substeps"] = args.substeps
    cases = args.case or list(CASES)
    controllers = args.controller or list(CONTROLLER_LABELS)
    results = evaluate_paper(cases=cases, controllers=controllers, **overrides)

    files: dict[str, list[str]] = {}
    if args.export is not None:
        out = Path(args.export)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for (case, controller), traj in results.trajectories.items():
            for ext, write in (("npz", traj.to_npz), ("csv", traj.to_csv)):
                path = out / f"case{case}_{controller}.{ext}"
                write(path)
                written.append(str(path))
        files["export"] = written
    if args.plot is not None:
        figures = plot_paper(results.trajectories, args.plot, fmt=args.format or "png", dpi=args.dpi or DPI)
        files["plots"] = [str(p) for p in figures]

    if args.json:
        print_json(
            {
                "command": "eval",
                "scenario": "paper",
                "vehicle": VEHICLE,
                "note": SURROGATE_NOTE,
                "version": _core.__version__,
                "overrides": overrides,
                "results": list(results),
                "tec_step": tec_steps(results),
                "files": files,
            }
        )
    else:
        print(format_table(results, substeps=args.substeps))
        for kind, paths in files.items():
            where = Path(paths[0]).parent if paths else ""
            what = "figures" if kind == "plots" else "trajectory files (npz + csv)"
            print(f"\nwrote {len(paths)} {what} to {where}/")
    for r in results:
        if r["termination"] != "none":
            warn("eval", f"case {r['case']} {r['controller']} diverged: {r['termination']}")
    return 0


def run_policy(args: argparse.Namespace) -> int:
    """``morphenv eval --policy P``: the deprecated alias of :func:`morphenv.cli.score.run`."""
    warn(
        "eval",
        f"`{PROG} eval --policy` is deprecated and will be removed in the next release; use `{PROG} score --policy {args.policy}` (same options)",
    )
    clash = [f"--{name}" for name in ("case", "controller", "plot", "export", "substeps") if getattr(args, name) is not None]
    if clash:
        raise ParameterError(f"{_applies(clash)} to the paper reproduction, not to --policy")
    return score.run(args)


def _dpi(text: str) -> int:
    """``--dpi``'s type: argparse names the flag when this refuses."""
    try:
        return check_dpi(int(text))
    except ValueError as exc:  # int()'s and ParameterError
        lo, hi = DPI_RANGE
        raise argparse.ArgumentTypeError(f"{text!r} is not an int in [{lo}, {hi}]") from exc


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "eval",
        help="reproduce the paper's Table 6 (ASE, ATAE, TEC) on the paper-surrogate vehicle",
        description=(
            "Runs the paper scenario (phases A-E, 36 s) for the chosen cases and controllers and prints "
            "ASE, ATAE and TEC beside the paper's Table 6 (ours | paper | ratio), the Case 2 - Case 1 TEC "
            "step and the attitude errors at the end of phases A, C and E. " + SURROGATE_NOTE
        ),
    )
    p.add_argument(
        "--case",
        type=int,
        choices=CASES,
        action="extend",
        nargs="+",
        metavar="{1,2}",
        help="case(s): 1 no disturbance, 2 the eq. 43 disturbance; repeatable (default: both)",
    )
    p.add_argument(
        "--controller",
        choices=tuple(CONTROLLER_LABELS)[::-1],
        action="extend",
        nargs="+",
        help="controller(s); repeatable (default: both)",
    )
    p.add_argument("--json", action="store_true", help="print the results as JSON on stdout, nothing else")
    p.add_argument(
        "--plot",
        metavar="DIR",
        help="write figures like the paper's Figs. 3-10, plus attitude errors on a log scale, into DIR (docs/figures.md)",
    )
    p.add_argument("--format", choices=FORMATS, help="figure file format with --plot (default png)")
    p.add_argument(
        "--dpi",
        type=_dpi,
        metavar="N",
        help=f"figure resolution with --plot, dots per inch, int in [{DPI_RANGE[0]}, {DPI_RANGE[1]}] (default {DPI})",
    )
    p.add_argument("--export", metavar="DIR", help="write each trajectory as DIR/case<N>_<controller>.npz and .csv")
    p.add_argument(
        "--substeps",
        type=int,
        metavar="N",
        help=f"RK4 substeps per 0.01 s control step, {SUBSTEPS['valid']} (default {SUBSTEPS['default']})",
    )
    g = p.add_argument_group(
        "scoring a policy (deprecated)",
        f"`{PROG} eval --policy P ...` is a deprecated alias of `{PROG} score --policy P ...`, kept for one release; the options are those of `{PROG} score`.",
    )
    score.add_options(g, policy_required=False)
    return p
