"""The ``morphenv`` command line.

``morphenv eval`` reproduces the paper's Table 6 (Cases 1 and 2, MMFAC and PD-MFAC) on the
calibrated ``paper-surrogate`` vehicle and prints ours | paper | ratio for ASE, ATAE and TEC.
``morphenv score --policy P`` scores a policy (an SB3 model, a gains file, ``mmfac`` or ``pd-mfac``,
or a kind a registered loader adds: :mod:`morphenv.policies`) on scenario suites with confidence
intervals and a verdict beside MMFAC and PD-MFAC (:mod:`morphenv.scoring`), or with
``--episodes`` on the paper's cases and a held-out randomised set (:mod:`morphenv.rollout`);
``morphenv eval --policy P`` is its deprecated alias, kept for one release. ``morphenv train`` trains a policy with stable-baselines3
(:mod:`morphenv.train`; needs ``pip install 'morphenv[sb3]'``, imported only by that subcommand
and by ``score`` of a model). ``morphenv tune`` tunes a controller's gains (:mod:`morphenv.tuning`).
``morphenv robustness`` runs a Monte Carlo dispersion study (:mod:`morphenv.robustness`).
``morphenv benchmark`` trains K seeds and aggregates their held-out scores (:mod:`morphenv.benchmark`).

Each subcommand is one ``add_<name>_parser(subparsers)`` that registers its options and sets
``func`` to one ``cmd_<name>(args) -> int``; :func:`main` dispatches. To add a subcommand, write
that pair and call the adder in :func:`build_parser`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

from morphenv import _core
from morphenv.baselines import BASELINES
from morphenv.confidence import MissingScipy
from morphenv.errors import ParameterError
from morphenv.paper import (
    CHANNELS,
    CONTROLLER_LABELS,
    INDICES,
    PHASES,
    REPORTED_PHASES,
    SURROGATE_NOTE,
    VEHICLE,
    evaluate_paper,
    tec_steps,
)
from morphenv.plots import DPI, DPI_RANGE, FORMATS, check_dpi, plot_paper
from morphenv.policies import policy_kinds
from morphenv.report import fmt, to_json
from morphenv.schema import fields
from morphenv.scoring import ACTION_KWARGS, DEFAULT_SUITES, HELD_OUT_EPISODES, HELD_OUT_SUITE, format_suite_report, held_out_suites, score_suites
from morphenv.simulation import CASES
from morphenv.suites import SEED_RANGES

SUBSTEPS = fields("run option")["substeps"]

PROG = "morphenv"


# --------------------------------------------------------------------------------------------
# helpers


def _signed(value: float | None) -> str:
    """``+0.1234`` style, with no ``-0.0000``."""
    return fmt(value, "+.4f").replace("-0.0000", "+0.0000")


def _error(command: str, message: str) -> None:
    print(f"{PROG} {command}: error: {message}", file=sys.stderr)


def _guarded(command: str, out: str, interrupted: str, call: Callable[[], Any], missing: tuple[type[BaseException], ...] = ()) -> tuple[Any, int]:
    """Runs a long command's ``call`` and maps what stops it to one line on stderr and an exit
    code: a missing dependency 1, a refused parameter 2, an unwritable output 1, Ctrl-C 130
    (``interrupted`` says what was kept). Returns ``(result, 0)`` or ``(None, code)``."""
    try:
        return call(), 0
    except missing as exc:
        _error(command, str(exc))
        return None, 1
    except ParameterError as exc:
        _error(command, str(exc))
        return None, 2
    except OSError as exc:
        _error(command, f"cannot write to {exc.filename or out}: {exc.strerror or exc}")
        return None, 1
    except KeyboardInterrupt:
        _error(command, f"interrupted: {interrupted}")
        return None, 130


def _json_arg(command: str, flag: str, text: str | None) -> dict[str, Any] | None:
    """Parses a ``--x-kwargs`` JSON object; prints the error and returns None when it is not one."""
    if text is None:
        return {}
    try:
        value = json.loads(text)
    except ValueError as exc:
        _error(command, f"{flag} is not valid JSON: {exc}")
        return None
    if not isinstance(value, dict):
        _error(command, f"{flag} must be a JSON object, got {text!r}")
        return None
    return value


# --------------------------------------------------------------------------------------------
# eval

#: Table 6 columns: index -> (heading, format of ours, format of paper)
_TABLE_FORMATS = {
    "ase": ("ASE (rad^2)", ".6f", ".4f"),
    "atae": ("ATAE (rad)", ".3f", ".4f"),
    "tec": ("TEC (rad)", ".4f", ".4f"),
}


def format_table(results, substeps: int | None = None) -> str:
    """The text report of ``morphenv eval``: a Table 6-shaped block, then the TEC step and the
    end-of-phase attitude errors."""
    lines: list[str] = []
    sub = f"{substeps}" if substeps is not None else f"{_core.DEFAULT_SUBSTEPS} (default)"
    lines.append(
        f"morphenv eval: the paper scenario (Che et al., Drones 2023, Sec. 4): {PHASES[-1].end:g} s, "
        f"phases {PHASES[0].name}-{PHASES[-1].name}, RK4 substeps {sub}"
    )
    lines.append(f"Vehicle: {VEHICLE}, a CALIBRATED SURROGATE (docs/vehicle.md), NOT the paper's data.")
    lines += textwrap.wrap(SURROGATE_NOTE, width=100, initial_indent="  ", subsequent_indent="  ")
    lines.append("")

    # Table 6
    cell = (10, 9, 7)  # ours, paper, ratio widths
    group_w = sum(cell) + 2
    head1 = f"{'case':>4}  {'controller':<10} |" + "|".join(f" {_TABLE_FORMATS[k][0]:^{group_w}}" for k in INDICES) + "| run"
    head2 = f"{'':>4}  {'':<10} |" + "|".join(f" {'ours':>{cell[0]}}{'paper':>{cell[1]}}{'ratio':>{cell[2]}}  " for _ in INDICES) + "|"
    lines += [head1, head2, "-" * (len(head2) + 10)]
    for r in results:
        row = f"{r['case']:>4}  {CONTROLLER_LABELS[r['controller']]:<10} |"
        for k in INDICES:
            _, f_ours, f_paper = _TABLE_FORMATS[k]
            row += f" {fmt(r['ours'][k], f_ours):>{cell[0]}}{fmt(r['paper'][k], f_paper):>{cell[1]}}{fmt(r['ratio'][k], '.2f'):>{cell[2]}}  |"
        row += " complete" if r["termination"] == "none" else f" DIVERGED: {r['termination']}"
        lines.append(row)
    lines.append("ratio = ours / paper.  ASE, ATAE, TEC are the paper's eqs. 44-46, SI radians.")

    steps = tec_steps(results)
    if steps:
        lines.append("")
        lines.append("TEC step, TEC(case 2) - TEC(case 1), rad (the rudder loop cancelling the eq. 43 disturbance):")
        for controller, s in steps.items():
            ratio = s["ours"] / s["paper"] if s["paper"] else math.nan
            lines.append(f"  {CONTROLLER_LABELS[controller]:<10} ours {fmt(s['ours'], '.4f')}   paper {fmt(s['paper'], '.4f')}   ratio {fmt(ratio, '.2f')}")

    lines.append("")
    lines.append(
        f"Attitude error, desired - actual, deg, at the end of phases {', '.join(REPORTED_PHASES)} (the last control "
        "step before t = " + ", ".join(f"{_phase_end(p):g}" for p in REPORTED_PHASES) + " s):"
    )
    ch_head = " ".join(f"{c:>8}" for c in CHANNELS)
    w = len(ch_head)
    lines.append(f"{'case':>4}  {'controller':<10} |" + "|".join(f" {'end of ' + p:^{w}} " for p in REPORTED_PHASES) + "|")
    lines.append(f"{'':>4}  {'':<10} |" + "|".join(f" {ch_head} " for _ in REPORTED_PHASES) + "|")
    for r in results:
        row = f"{r['case']:>4}  {CONTROLLER_LABELS[r['controller']]:<10} |"
        for p in REPORTED_PHASES:
            e = r["end_of_phase_error_deg"].get(p)
            cells = " ".join(f"{_signed(e[c]) if e else 'n/a':>8}" for c in CHANNELS)
            row += f" {cells} |"
        lines.append(row)
    return "\n".join(lines)


def _phase_end(name: str) -> float:
    return next(p.end for p in PHASES if p.name == name)


def cmd_eval(args: argparse.Namespace) -> int:
    """``morphenv eval``: runs the paper scenario and reports it against Table 6 (or, with
    ``--policy``, the deprecated alias of ``morphenv score``: :func:`cmd_eval_policy`)."""
    figure_only = [f"--{name}" for name in ("format", "dpi") if getattr(args, name) is not None]
    if figure_only and args.plot is None:
        _error("eval", f"{', '.join(figure_only)} {'applies' if len(figure_only) == 1 else 'apply'} only with --plot")
        return 2
    if args.policy is not None:
        return cmd_eval_policy(args)
    policy_only = [f"--{name.replace('_', '-')}" for name in _SCORE_OPTIONS if getattr(args, name) is not None]
    if policy_only:
        _error(
            "eval",
            f"{', '.join(policy_only)} {'applies' if len(policy_only) == 1 else 'apply'} only with --policy (to score a policy: {PROG} score --policy P)",
        )
        return 2
    overrides: dict[str, Any] = {}
    if args.substeps is not None:
        overrides["substeps"] = args.substeps
    cases = args.case or list(CASES)
    controllers = args.controller or list(CONTROLLER_LABELS)
    try:
        results = evaluate_paper(cases=cases, controllers=controllers, **overrides)
    except ParameterError as exc:
        _error("eval", str(exc))
        return 2

    files: dict[str, list[str]] = {}
    try:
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
    except OSError as exc:
        _error("eval", f"cannot write to {exc.filename or 'the output directory'}: {exc.strerror or exc}")
        return 1

    if args.json:
        payload = {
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
        print(to_json(payload))
    else:
        print(format_table(results, substeps=args.substeps))
        for kind, paths in files.items():
            where = Path(paths[0]).parent if paths else ""
            what = "figures" if kind == "plots" else "trajectory files (npz + csv)"
            print(f"\nwrote {len(paths)} {what} to {where}/")
    for r in results:
        if r["termination"] != "none":
            print(
                f"{PROG} eval: warning: case {r['case']} {r['controller']} diverged: {r['termination']}",
                file=sys.stderr,
            )
    return 0


def cmd_eval_policy(args: argparse.Namespace) -> int:
    """``morphenv eval --policy P``: the deprecated alias of :func:`cmd_score`."""
    print(
        f"{PROG} eval: warning: `{PROG} eval --policy` is deprecated and will be removed in the next release; "
        f"use `{PROG} score --policy {args.policy}` (same options)",
        file=sys.stderr,
    )
    clash = [f"--{name}" for name in ("case", "controller", "plot", "export", "substeps") if getattr(args, name) is not None]
    if clash:
        _error("eval", f"{', '.join(clash)} {'applies' if len(clash) == 1 else 'apply'} to the paper reproduction, not to --policy")
        return 2
    return cmd_score(args)


def _dpi(text: str) -> int:
    """``--dpi``'s type: argparse names the flag when this refuses."""
    try:
        return check_dpi(int(text))
    except ValueError as exc:  # int()'s and ParameterError
        lo, hi = DPI_RANGE
        raise argparse.ArgumentTypeError(f"{text!r} is not an int in [{lo}, {hi}]") from exc


def add_eval_parser(subparsers) -> argparse.ArgumentParser:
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
    _add_score_options(g, policy_required=False)
    p.set_defaults(func=cmd_eval)
    return p


# --------------------------------------------------------------------------------------------
# score

#: Options of ``morphenv score`` besides ``--policy`` and ``--json`` (argparse dests).
_SCORE_OPTIONS = ("suite", "baselines", "env", "env_kwargs", "episodes", "seed", "device")


def _add_score_options(group, *, policy_required: bool) -> None:
    """``--policy`` and the options of :data:`_SCORE_OPTIONS`, all defaulting to None (so
    ``morphenv eval`` can tell whether one was given)."""
    group.add_argument("--policy", metavar="P", required=policy_required, help="the policy: " + policy_kinds().replace("%", "%%"))
    group.add_argument(
        "--suite",
        action="append",
        metavar="S",
        help=(
            f"a scenario suite (morphenv.suites) to score on with confidence; repeatable (default: {' and '.join(DEFAULT_SUITES)}, "
            "unless --episodes or --seed asks for the held-out set)"
        ),
    )
    group.add_argument(
        "--baselines",
        metavar="LIST",
        help=f"comma-separated baselines to score beside the policy and compare it with: {', '.join(BASELINES)} (the paper's gains), "
        "or gains presets or files, e.g. tuned-pd-mfac-v0 (default " + ",".join(BASELINES) + ")",
    )
    group.add_argument("--env", metavar="ID", help="the env the policy flies (default: from DIR/config.json or the model's action space)")
    group.add_argument(
        "--env-kwargs",
        metavar="JSON",
        help="env keyword overrides for every set, e.g. '{\"sensor_noise\": 0.001}' (with suites: only "
        + ", ".join(ACTION_KWARGS)
        + "; the suite defines the scenarios)",
    )
    group.add_argument(
        "--episodes",
        type=int,
        metavar="N",
        help=f"score on the paper cases and the first N scenarios of {HELD_OUT_SUITE} (held out) instead of --suite "
        f"(default {HELD_OUT_EPISODES}; 0: the paper cases only)",
    )
    group.add_argument(
        "--seed",
        type=int,
        metavar="S",
        help=f"with --episodes: reset seeds S + i instead, S in the held-out test range [{SEED_RANGES['test'].start}, {SEED_RANGES['test'].stop}) "
        f"(default {SEED_RANGES['test'].start}: {HELD_OUT_SUITE}'s first)",
    )
    group.add_argument("--device", metavar="DEV", help="torch device to load an SB3 model on (default cpu)")


def _baselines_arg(text: str | None) -> list[str] | None:
    """``--baselines``: comma-separated names, presets or gains files (None when not given); the
    scorer refuses an unknown one."""
    if text is None:
        return None
    names = [name.strip() for name in text.split(",") if name.strip()]
    return [name.lower() if name.lower() in BASELINES else name for name in names]


def cmd_score(args: argparse.Namespace) -> int:
    """``morphenv score --policy P``: scores a policy beside MMFAC and PD-MFAC, on suites with
    confidence (:mod:`morphenv.scoring`): ``--suite``, or with ``--episodes``/``--seed`` the paper
    cases and the first N held-out scenarios (:func:`morphenv.scoring.held_out_suites`)."""
    command = args.command  # "score", or "eval" for the deprecated alias
    env_kwargs = _json_arg(command, "--env-kwargs", args.env_kwargs)
    baselines = _baselines_arg(args.baselines)
    if env_kwargs is None:
        return 2
    held_out = args.episodes is not None or args.seed is not None
    if held_out and args.suite:
        _error(command, "--suite and --episodes/--seed choose the episodes two ways: give one (a suite fixes its own scenarios)")
        return 2
    try:
        suites = held_out_suites(HELD_OUT_EPISODES if args.episodes is None else args.episodes, args.seed) if held_out else args.suite or list(DEFAULT_SUITES)
        result = score_suites(
            args.policy,
            suites,
            baselines=list(BASELINES) if baselines is None else baselines,
            env_id=args.env,
            env_kwargs=env_kwargs,
            device=args.device or "cpu",
        )
    except ParameterError as exc:
        _error(command, str(exc))
        return 2
    except MissingScipy as exc:
        _error(command, str(exc))
        return 1
    print(to_json(result) if args.json else format_suite_report(result))
    return 0


def add_score_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "score",
        help="score a policy (an SB3 model, mmfac, pd-mfac, ...) beside MMFAC and PD-MFAC",
        description=(
            f"Flies a policy on scenario suites (--suite; default {' and '.join(DEFAULT_SUITES)}), the baselines on the same "
            "scenarios, and prints per suite and controller the mean ASE, ATAE and TEC over the episodes that did not "
            "diverge with 95 %% bootstrap CIs, the failures with a Clopper-Pearson bound, per baseline the paired "
            "difference and relative change with CIs, and a verdict line whose rule (Holm over the comparisons) it "
            "states (morphenv.scoring, morphenv.confidence). With --episodes N (or --seed) instead: the paper's two cases and "
            f"the first N scenarios of the held-out {HELD_OUT_SUITE} (default {HELD_OUT_EPISODES}). Kinds of policy "
            "come from a registry of loaders (morphenv.policies.register_loader)."
        ),
    )
    _add_score_options(p, policy_required=True)
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout, nothing else")
    p.set_defaults(func=cmd_score)
    return p


# --------------------------------------------------------------------------------------------
# train


#: ``morphenv train`` flags that only one framework takes (argparse dests and their flags).
_SB3_ONLY = {
    "eval_freq": "--eval-freq",
    "eval_episodes": "--eval-episodes",
    "device": "--device",
    "verbose": "--verbose",
    "hyperparams": "--hyperparams",
    "checkpoint_freq": "--checkpoint-freq",
    "resume": "--resume",
}
_RLLIB_ONLY = {"iterations": "--iterations", "num_env_runners": "--num-env-runners", "address": "--address"}


def _foreign_flags(args: argparse.Namespace) -> str | None:
    """The first flag given that the chosen ``--framework`` does not take, with why, or None."""
    other = _SB3_ONLY if args.framework == "rllib" else _RLLIB_ONLY
    for dest, flag in other.items():
        if getattr(args, dest) not in (None, False):
            return f"{flag} is for --framework {'sb3' if args.framework == 'rllib' else 'rllib'}, not {args.framework}"
    return None


def cmd_train(args: argparse.Namespace) -> int:
    """``morphenv train``: SB3 on MorphVecEnv (or, with ``--framework rllib``, RLlib PPO on Ray
    env runners), writing DIR/config.json and the model."""
    env_kwargs = _json_arg("train", "--env-kwargs", args.env_kwargs)
    algo_kwargs = _json_arg("train", "--algo-kwargs", args.algo_kwargs)
    if env_kwargs is None or algo_kwargs is None:
        return 2
    foreign = _foreign_flags(args)
    if foreign:
        _error("train", foreign)
        return 2
    if args.framework == "rllib":
        return _train_rllib(args, env_kwargs, algo_kwargs)
    from morphenv.train import MissingDependency, train

    config, code = _guarded(
        "train",
        args.out,
        f"the model so far is {Path(args.out) / 'interrupted_model.zip'}; --resume continues from the last checkpoint",
        lambda: train(
            args.env,
            algo=args.algo,
            timesteps=args.timesteps,
            n_envs=args.n_envs,
            seed=args.seed,
            out=args.out,
            env_kwargs=env_kwargs,
            algo_kwargs=algo_kwargs,
            hyperparams=args.hyperparams,
            eval_freq=args.eval_freq,
            eval_episodes=5 if args.eval_episodes is None else args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            resume=args.resume,
            device=args.device or "cpu",
            torch_threads=args.torch_threads,
            progress=not args.no_progress,
            verbose=1 if args.verbose else 0,
            overwrite=args.overwrite,
            command=[PROG, *args.argv] if getattr(args, "argv", None) is not None else None,
        ),
        missing=(MissingDependency,),
    )
    if code:
        return code
    out = Path(args.out)
    final = config["final_eval"]
    print(
        f"{PROG} train: {config['algo'].upper()} on {config['env_id']}, {config['num_timesteps']} steps in "
        f"{config['wall_s']:.1f} s ({config['steps_per_s']:.0f} steps/s, evaluations excluded)"
    )
    for key, label in (("paper_case1", "paper case 1"), ("paper_case2", "paper case 2"), ("random", f"validation ({config['eval_episodes']} random)")):
        if key in final:
            sc = final[key]
            print(
                f"  {label:<22} ASE {fmt(sc['ase'], '.6f')}  ATAE {fmt(sc['atae'], '.3f')}  TEC {fmt(sc['tec'], '.4f')}"
                f"  failed {sc['failures']}/{sc['episodes']}"
            )
    print(f"wrote {out / 'model.zip'} and {out / 'config.json'}; score it with: {PROG} score --policy {out / 'model.zip'}")
    return 0


def _train_rllib(args: argparse.Namespace, env_kwargs: dict[str, Any], algo_kwargs: dict[str, Any]) -> int:
    """``morphenv train --framework rllib``: :func:`morphenv.rllib.train_rllib`."""
    from morphenv.rllib import MissingRLlib, train_rllib

    if args.timesteps is not None and args.iterations is not None:
        _error("train", "--timesteps and --iterations both set the budget: give one")
        return 2
    config, code = _guarded(
        "train",
        args.out,
        f"the policy so far is {Path(args.out) / 'interrupted_checkpoint'}",
        lambda: train_rllib(
            args.env,
            timesteps=args.timesteps,
            iterations=args.iterations,
            seed=args.seed,
            out=args.out,
            num_env_runners=1 if args.num_env_runners is None else args.num_env_runners,
            num_envs_per_runner=8 if args.n_envs is None else args.n_envs,
            env_kwargs=env_kwargs,
            algo_kwargs=algo_kwargs,
            address=args.address,
            torch_threads=args.torch_threads,
            algo=args.algo,
            progress=not args.no_progress,
            overwrite=args.overwrite,
            command=[PROG, *args.argv] if getattr(args, "argv", None) is not None else None,
        ),
        missing=(MissingRLlib,),
    )
    if code:
        return code
    out = Path(args.out)
    ret = config["final"]["episode_return_mean"]
    print(
        f"{PROG} train: RLlib {config['algo'].upper()} on {config['env_id']}, {config['num_timesteps']} steps in {config['num_iterations']} iterations, "
        f"{config['wall_s']:.1f} s ({config['steps_per_s']:.0f} steps/s; {config['num_env_runners']} env runners x {config['num_envs_per_runner']} envs)"
        + ("" if ret is None else f", episode_return_mean {ret:.4g}")
    )
    print(f"wrote {out / config['files']['checkpoint']} and {out / 'config.json'}; score it with: {PROG} score --policy {out}")
    return 0


def add_train_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.envs import ENV_IDS
    from morphenv.train import DEFAULT_ENV_ID

    p = subparsers.add_parser(
        "train",
        help="train an agent on a morphenv env: stable-baselines3 (PPO, SAC, TD3) or RLlib PPO on Ray env runners",
        description=(
            "Trains a stable-baselines3 agent on MorphVecEnv (all envs stepped together in Rust), evaluating "
            "ASE, ATAE and TEC periodically, and writes DIR/model.zip and DIR/config.json (the exact command, "
            "config and versions to reproduce the run), progress.csv, evaluations.jsonl, best_model.zip and, "
            "when tensorboard is installed, TensorBoard logs. The hyperparameters are the shipped ones for the algorithm "
            "and env (morphenv/hyperparams/ALGO.yml) unless --hyperparams names another file; --algo-kwargs overrides "
            "their keys. Checkpoints every --checkpoint-freq steps let --resume continue a cut-off run. "
            "Needs: pip install 'morphenv[sb3]'. "
            "With --framework rllib: RLlib PPO, each of --num-env-runners Ray processes stepping a native vector env of "
            "--n-envs sub-envs, on a local Ray instance or the cluster at --address; writes DIR/checkpoint, DIR/config.json "
            "and DIR/progress.jsonl (docs/rllib.md). Needs: pip install 'morphenv[rllib]' (its own virtualenv: make setup-rllib)."
        ),
    )
    p.add_argument("--framework", default="sb3", choices=("sb3", "rllib"), help="sb3 (stable-baselines3, default) or rllib (Ray RLlib, PPO)")
    p.add_argument("--env", default=DEFAULT_ENV_ID, choices=tuple(ENV_IDS), metavar="ID", help=f"env id: {', '.join(ENV_IDS)} (default {DEFAULT_ENV_ID})")
    p.add_argument("--algo", default="ppo", choices=("ppo", "sac", "td3"), help="algorithm (default ppo; rllib: ppo only)")
    p.add_argument("--timesteps", type=int, metavar="N", help="total env steps over all envs (default: the hyperparameters' n_timesteps, else 100000)")
    p.add_argument(
        "--n-envs", type=int, metavar="K", help="parallel envs, one Rust batch (default: the hyperparameters' n_envs, else 8; rllib: per env runner, 8)"
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the learner and the envs (sb3: sub-env i gets S + i; default 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--eval-freq", type=int, metavar="F", help="sb3: evaluate every F env steps (default timesteps/10; 0: only at the end)")
    p.add_argument("--eval-episodes", type=int, metavar="E", help="sb3: random validation episodes per evaluation (seeds 20000+i; default 5)")
    p.add_argument("--env-kwargs", metavar="JSON", help="env keyword arguments, e.g. '{\"max_episode_steps\": 200}'")
    p.add_argument(
        "--algo-kwargs",
        metavar="JSON",
        help='overrides of the hyperparameters\' keys, e.g. \'{"n_steps": 256, "policy_kwargs": {"net_arch": [64, 64]}, "normalize": false}\'; '
        'rllib: PPOConfig attributes, e.g. \'{"lr": 3e-4, "model_config": {"fcnet_hiddens": [64, 64]}}\'',
    )
    p.add_argument("--hyperparams", metavar="FILE", help="sb3: a hyperparameter YAML keyed by env id (default: the shipped morphenv/hyperparams/ALGO.yml)")
    p.add_argument("--checkpoint-freq", type=int, metavar="C", help="sb3: checkpoint every C env steps (default timesteps/10; 0: none)")
    p.add_argument("--resume", action="store_true", help="sb3: continue the cut-off run in DIR from its last checkpoint (a finished run is left as it is)")
    p.add_argument("--device", help="sb3: torch device (default cpu; auto picks CUDA)")
    p.add_argument(
        "--torch-threads", type=int, metavar="N", help="torch.set_num_threads of the learner (default 1: more fight the env's threads, 10x slower under load)"
    )
    p.add_argument("--iterations", type=int, metavar="N", help="rllib: training iterations (algo.train() calls) instead of --timesteps")
    p.add_argument("--num-env-runners", type=int, metavar="R", help="rllib: env-runner processes (0: sample in this process; default 1)")
    p.add_argument("--address", metavar="ADDR", help="rllib: the Ray cluster to train on ('auto' or HOST:PORT of a `ray start --head`; default local)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress line")
    p.add_argument("--verbose", action="store_true", help="sb3: print SB3's log tables")
    p.add_argument("--overwrite", action="store_true", help="replace an existing DIR/model.zip (rllib: DIR/checkpoint)")
    p.set_defaults(func=cmd_train)
    return p


# --------------------------------------------------------------------------------------------
# benchmark


def cmd_benchmark(args: argparse.Namespace) -> int:
    """``morphenv benchmark``: K seeds trained, scored on a held-out suite and aggregated."""
    env_kwargs = _json_arg("benchmark", "--env-kwargs", args.env_kwargs)
    algo_kwargs = _json_arg("benchmark", "--algo-kwargs", args.algo_kwargs)
    if env_kwargs is None or algo_kwargs is None:
        return 2
    from morphenv.benchmark import benchmark, format_benchmark
    from morphenv.train import MissingDependency

    results, code = _guarded(
        "benchmark",
        args.out,
        f"finished seeds are kept in {args.out}; rerun the same command to resume the cut-off one",
        lambda: benchmark(
            args.env,
            args.algo,
            seeds=args.seeds,
            timesteps=args.timesteps,
            out=args.out,
            suite=args.suite,
            scenarios=args.scenarios,
            n_envs=args.n_envs,
            env_kwargs=env_kwargs,
            algo_kwargs=algo_kwargs,
            hyperparams=args.hyperparams,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            device=args.device,
            torch_threads=args.torch_threads,
            threads=args.threads,
            n_resamples=args.n_resamples,
            progress=not args.no_progress,
            command=[PROG, *args.argv] if getattr(args, "argv", None) is not None else None,
        ),
        missing=(MissingDependency, MissingScipy),
    )
    if code:
        return code
    print(format_benchmark(results))
    out = Path(args.out)
    print(f"wrote {out / 'results.json'}, {out / 'curves.csv'} and {out / 'curves.png'}")
    return 0


def add_benchmark_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.envs import ENV_IDS
    from morphenv.train import DEFAULT_ENV_ID

    p = subparsers.add_parser(
        "benchmark",
        help="train K seeds, score each on a held-out suite beside MMFAC, tuned MMFAC and PD-MFAC, aggregate",
        description=(
            "Trains seeds 0..K-1 one at a time (DIR/seed-k, resumable: a finished seed is skipped, a cut-off one "
            "resumed), scores each on the suite with morphenv score's code beside MMFAC (paper gains), MMFAC "
            "(tuned-mmfac-v0) and PD-MFAC, and aggregates the policy/baseline ratios of ASE, ATAE and TEC over seeds: "
            "IQM with a percentile bootstrap 95 % CI, probability of improvement, failures, a verdict per baseline. "
            "Writes DIR/results.json, DIR/curves.csv and DIR/curves.png. Needs: pip install 'morphenv[sb3,tune]'."
        ),
    )
    p.add_argument("--env", default=DEFAULT_ENV_ID, choices=tuple(ENV_IDS), metavar="ID", help=f"env id: {', '.join(ENV_IDS)} (default {DEFAULT_ENV_ID})")
    p.add_argument(
        "--algo",
        default="ppo",
        choices=("ppo", "sac", "td3", "constant"),
        help="algorithm (default ppo); constant: the best constant action by CMA-ES, the floor of a learned policy",
    )
    p.add_argument("--seeds", type=int, default=5, metavar="K", help="seeds 0..K-1 (default 5)")
    p.add_argument("--timesteps", type=int, metavar="N", help="env steps per seed (default: the hyperparameters' n_timesteps, else 100000)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (rerun with the same DIR to resume)")
    p.add_argument("--suite", default="test-v0", metavar="NAME", help="suite each seed is scored on (default test-v0)")
    p.add_argument("--scenarios", type=int, metavar="S", help="score on the suite's first S scenarios only (quick looks and tests)")
    p.add_argument("--n-envs", type=int, metavar="E", help="parallel envs per seed (default: the hyperparameters' n_envs, else 8)")
    p.add_argument("--eval-freq", type=int, metavar="F", help="validation evaluation every F env steps: the learning curves (default timesteps/10)")
    p.add_argument("--eval-episodes", type=int, default=5, metavar="E", help="random validation episodes per evaluation (default 5)")
    p.add_argument("--checkpoint-freq", type=int, metavar="C", help="checkpoint every C env steps (default timesteps/10; 0: none)")
    p.add_argument("--hyperparams", metavar="FILE", help="a hyperparameter YAML keyed by env id (default: the shipped one)")
    p.add_argument("--algo-kwargs", metavar="JSON", help="overrides of the hyperparameters' keys")
    p.add_argument("--env-kwargs", metavar="JSON", help="training env keyword arguments")
    p.add_argument("--device", default="cpu", help="torch device (default cpu)")
    p.add_argument("--torch-threads", type=int, metavar="N", help="torch.set_num_threads (default 1: more fight the env's threads, 10x slower under load)")
    p.add_argument("--threads", type=int, default=0, metavar="T", help="threads of the scoring (default 0: all cores)")
    p.add_argument("--n-resamples", type=int, default=50_000, metavar="B", help="bootstrap resamples of the across-seed CIs (default 50000)")
    p.add_argument("--no-progress", action="store_true", help="no training progress display")
    p.set_defaults(func=cmd_benchmark)
    return p


# --------------------------------------------------------------------------------------------
# rl-study


def cmd_rl_study(args: argparse.Namespace) -> int:
    """``morphenv rl-study``: trials of the Optuna study behind the shipped hyperparameters."""
    from morphenv.rl_study import run_study
    from morphenv.train import MissingDependency

    summary, code = _guarded(
        "rl-study",
        args.out,
        f"finished trials are kept in {args.storage or 'the study journal'}; rerun the same command to add more",
        lambda: run_study(
            args.env,
            args.algo,
            trials=args.trials,
            timesteps=args.timesteps,
            val_scenarios=args.val_scenarios,
            storage=args.storage,
            study_name=args.study,
            out=args.out,
            seed=args.seed,
        ),
        missing=(MissingDependency,),
    )
    if code:
        return code
    print(json.dumps(summary, indent=2))
    return 0


def add_rl_study_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.envs import ENV_IDS
    from morphenv.rl_study import SPACES

    p = subparsers.add_parser(
        "rl-study",
        help="add trials to the Optuna study behind the shipped RL hyperparameters (train-v0 / val-v0 only)",
        description=(
            "Each trial trains from the shipped entry with some keys sampled (morphenv.rl_study.SPACES) for a short "
            "proxy budget and is scored on val-v0's first scenarios: ATAE / MMFAC's, plus penalties for TEC above "
            "+5 % and failures. Trials go to an Optuna journal (default studies/ALGO-ENV.journal), so the study goes "
            "on across sessions and processes. Needs: pip install 'morphenv[sb3,tune]'."
        ),
    )
    p.add_argument("--env", default="morphenv/GainTuning-v2", choices=tuple(ENV_IDS), metavar="ID", help="env id (default morphenv/GainTuning-v2)")
    p.add_argument("--algo", default="ppo", choices=tuple(SPACES), help="algorithm (default ppo)")
    p.add_argument("--trials", type=int, default=16, metavar="N", help="trials to add (default 16)")
    p.add_argument("--timesteps", type=int, default=100_000, metavar="N", help="proxy budget per trial (default 100000)")
    p.add_argument("--val-scenarios", type=int, default=30, metavar="S", help="val-v0 scenarios per trial (default 30)")
    p.add_argument("--storage", metavar="PATH", help="the study's journal file (default studies/ALGO-ENV.journal)")
    p.add_argument("--study", metavar="NAME", help="study name (default ALGO-ENV)")
    p.add_argument("--out", default="runs/rl-study", metavar="DIR", help="where the trials' runs go (default runs/rl-study)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    p.set_defaults(func=cmd_rl_study)
    return p


# --------------------------------------------------------------------------------------------
# tune


def _open_backend(command: str, backend: str, address: str | None) -> tuple[Any, int]:
    """The backend ``--backend``/``--address`` name, connected, or None and the exit code (2: a
    bad address, 1: Ray missing) after printing why."""
    if backend == "local":
        if address is not None:
            _error(command, "--address is for --backend ray")
            return None, 2
        return None, 0
    try:
        from morphenv.backends.ray import RayBackend

        return RayBackend(address=address).connect(), 0
    except ImportError as exc:
        _error(command, str(exc))
        return None, 1
    except ParameterError as exc:
        _error(command, str(exc))
        return None, 2


def cmd_tune(args: argparse.Namespace) -> int:
    """``morphenv tune``: an optimiser over a controller's gains (:mod:`morphenv.tuning`)."""
    try:
        from morphenv.tuning.run import format_test, tune
    except ImportError as exc:  # cmaes / optuna missing
        _error("tune", f"{exc}: pip install cmaes optuna scipy")
        return 1
    backend, code = _open_backend("tune", args.backend, args.address)
    if code:
        return code
    hint = "--resume" if args.optimizer == "cmaes" else "the same command (the study keeps every finished trial)"
    try:
        config, code = _guarded(
            "tune",
            args.out,
            f"continue with {hint}",
            lambda: tune(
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
                command=[PROG, *args.argv] if getattr(args, "argv", None) is not None else None,
                dispersions=args.dispersions,
                backend=backend,
            ),
        )
    finally:
        if backend is not None:
            backend.close()
    if code:
        return code
    if args.json:
        print(json.dumps(config, indent=2, default=str))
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


def add_tune_parser(subparsers) -> argparse.ArgumentParser:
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
    p.add_argument("--controller", default=d["controller"], choices=("mmfac", "pd-mfac"), help=f"controller (default {d['controller']})")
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
        help="tune on dispersed scenarios: scenario s of every set flies the draw (seed, s) of this dispersion spec (docs/robustness.md)",
    )
    p.add_argument("--population", type=int, metavar="P", help="CMA-ES's first population and the Optuna batch (default 4 + floor(3 ln d))")
    p.add_argument("--allow-test-suite", action="store_true", help="allow tuning (and validating) on a test suite")
    p.add_argument("--val-suite", default=d["val_suite"], metavar="NAME", help=f"suite choosing among the best candidates (default {d['val_suite']})")
    p.add_argument(
        "--test-suite", default=d["test_suite"], metavar="NAME", help=f"suite scoring the winner at the end; none skips it (default {d['test_suite']})"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress line")
    p.add_argument("--json", action="store_true", help="print the run's summary (config.json) as JSON on stdout, nothing else")
    p.set_defaults(func=cmd_tune)
    return p


# --------------------------------------------------------------------------------------------
# robustness


def cmd_robustness(args: argparse.Namespace) -> int:
    """``morphenv robustness``: a Monte Carlo dispersion study (:mod:`morphenv.robustness`)."""
    from morphenv.robustness import robustness
    from morphenv.robustness.report import format_summary

    if args.suite is not None and args.case is not None:
        _error("robustness", "--case applies to --scenario paper, not with --suite")
        return 2
    summary, code = _guarded(
        "robustness",
        args.out,
        "every finished chunk is in the results file; continue with --resume",
        lambda: robustness(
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
            command=[PROG, *args.argv] if getattr(args, "argv", None) is not None else None,
        ),
        missing=(MissingScipy,),
    )
    if code:
        return code
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return 0
    print(format_summary(summary, args.out))
    return 0


def add_robustness_parser(subparsers) -> argparse.ArgumentParser:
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
    p.set_defaults(func=cmd_robustness)
    return p


# --------------------------------------------------------------------------------------------
# entry point


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="morphenv: attitude control of large-scale morphing unmanned vehicles (Rust core).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_core.__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    add_eval_parser(subparsers)
    add_score_parser(subparsers)
    add_train_parser(subparsers)
    add_benchmark_parser(subparsers)
    add_rl_study_parser(subparsers)
    add_tune_parser(subparsers)
    add_robustness_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs the command line with ``argv`` (default ``sys.argv[1:]``) and returns the exit code:
    0 on success, 2 for bad input (argparse's convention), 1 when an output cannot be written or
    an optional dependency (stable-baselines3 for ``train``) is missing."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(argv)
        args.argv = argv
    except SystemExit as exc:  # --help, --version or a usage error: argparse already printed
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.func(args)
    except BrokenPipeError:  # e.g. `morphenv eval | head`: stop quietly, like other CLI tools
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141


if __name__ == "__main__":
    raise SystemExit(main())
