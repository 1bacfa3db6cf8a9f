"""``morphenv score --policy P``: a policy beside MMFAC and PD-MFAC, on suites with confidence
(:mod:`morphenv.scoring`) or, with ``--episodes``/``--seed``, on the paper cases and a held-out
randomised set (:func:`morphenv.rollout.evaluate`)."""

from __future__ import annotations

import argparse

from morphenv.baselines import BASELINES
from morphenv.cli._common import json_arg, print_json
from morphenv.cli._errors import Guard
from morphenv.confidence import MissingScipy
from morphenv.errors import ParameterError
from morphenv.policies import policy_kinds
from morphenv.report import format_report
from morphenv.rollout import HELD_OUT_EPISODES, HELD_OUT_SEED, evaluate
from morphenv.scoring import ACTION_KWARGS, DEFAULT_SUITES, format_suite_report, score_suites

#: Options of ``morphenv score`` besides ``--policy`` and ``--json`` (argparse dests).
OPTIONS = ("suite", "baselines", "env", "env_kwargs", "episodes", "seed", "device")


def add_options(group, *, policy_required: bool) -> None:
    """``--policy`` and the options of :data:`OPTIONS`, all defaulting to None (so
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
        help=f"score on the paper cases and a held-out randomised set of N episodes instead of suites (default {HELD_OUT_EPISODES}; 0 skips the set)",
    )
    group.add_argument("--seed", type=int, metavar="S", help=f"first seed of that held-out set (default {HELD_OUT_SEED})")
    group.add_argument("--device", metavar="DEV", help="torch device to load an SB3 model on (default cpu)")


def _baselines_arg(text: str | None) -> list[str] | None:
    """``--baselines``: comma-separated names, presets or gains files (None when not given); the
    scorer refuses an unknown one."""
    if text is None:
        return None
    names = [name.strip() for name in text.split(",") if name.strip()]
    return [name.lower() if name.lower() in BASELINES else name for name in names]


def _missing(exc: ImportError) -> str:
    if isinstance(exc, MissingScipy):
        return f"{exc} (or score the held-out set without confidence statistics: --episodes N)"
    return str(exc)


def guard(args: argparse.Namespace) -> Guard:
    return Guard(missing=_missing)


def run(args: argparse.Namespace) -> int:
    """``morphenv score --policy P`` (and ``morphenv eval --policy P``, its deprecated alias)."""
    env_kwargs = json_arg("--env-kwargs", args.env_kwargs)
    baselines = _baselines_arg(args.baselines)
    held_out = args.episodes is not None or args.seed is not None
    if held_out and args.suite:
        raise ParameterError("--suite and --episodes/--seed choose the episodes two ways: give one (a suite fixes its own scenarios)")
    if held_out:
        result = evaluate(
            args.policy,
            env_id=args.env,
            env_kwargs=env_kwargs,
            episodes=HELD_OUT_EPISODES if args.episodes is None else args.episodes,
            seed=HELD_OUT_SEED if args.seed is None else args.seed,
            **({} if baselines is None else {"baselines": baselines}),
            device=args.device or "cpu",
        )
        if args.json:
            print_json(result)
        else:
            print(format_report(result))
        return 0
    result = score_suites(
        args.policy,
        args.suite or list(DEFAULT_SUITES),
        baselines=list(BASELINES) if baselines is None else baselines,
        env_id=args.env,
        env_kwargs=env_kwargs,
        device=args.device or "cpu",
    )
    if args.json:
        print_json(result)
    else:
        print(format_suite_report(result))
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "score",
        help="score a policy (an SB3 model, mmfac, pd-mfac, ...) beside MMFAC and PD-MFAC",
        description=(
            f"Flies a policy on scenario suites (--suite; default {' and '.join(DEFAULT_SUITES)}), the baselines on the same "
            "scenarios, and prints per suite and controller the mean ASE, ATAE and TEC over the episodes that did not "
            "diverge with 95 %% bootstrap CIs, the failures with a Clopper-Pearson bound, per baseline the paired "
            "difference and relative change with CIs, and a verdict line whose rule (Holm over the comparisons) it "
            "states (morphenv.scoring, morphenv.confidence). With --episodes or --seed instead: the paper's two cases and a "
            f"held-out set of randomised scenarios ({HELD_OUT_EPISODES} episodes, episode i reset with seed {HELD_OUT_SEED} + i), "
            "with the mean indices, the diverged episodes and the worst-decile ASE (morphenv.rollout). Kinds of policy "
            "come from a registry of loaders (morphenv.policies.register_loader)."
        ),
    )
    add_options(p, policy_required=True)
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout, nothing else")
    return p
