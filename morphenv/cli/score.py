"""``morphenv score --policy P``: a policy beside MMFAC and PD-MFAC, on suites with confidence
(:mod:`morphenv.scoring`): ``--suite``, or with ``--episodes``/``--seed`` the paper cases and the
first N held-out scenarios (:func:`morphenv.scoring.held_out_suites`)."""

from __future__ import annotations

import argparse

from morphenv.baselines import BASELINES
from morphenv.cli._common import json_arg, print_json
from morphenv.cli._errors import Guard
from morphenv.errors import ParameterError
from morphenv.policies import policy_kinds
from morphenv.scoring import ACTION_KWARGS, DEFAULT_SUITES, HELD_OUT_EPISODES, HELD_OUT_SUITE, format_suite_report, held_out_suites, score_suites
from morphenv.suites import SEED_RANGES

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


def guard(args: argparse.Namespace) -> Guard:
    return Guard()


def run(args: argparse.Namespace) -> int:
    """``morphenv score --policy P`` (and ``morphenv eval --policy P``, its deprecated alias)."""
    env_kwargs = json_arg("--env-kwargs", args.env_kwargs)
    baselines = _baselines_arg(args.baselines)
    held_out = args.episodes is not None or args.seed is not None
    if held_out and args.suite:
        raise ParameterError("--suite and --episodes/--seed choose the episodes two ways: give one (a suite fixes its own scenarios)")
    suites = held_out_suites(HELD_OUT_EPISODES if args.episodes is None else args.episodes, args.seed) if held_out else args.suite or list(DEFAULT_SUITES)
    result = score_suites(
        args.policy,
        suites,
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
            "states (morphenv.scoring, morphenv.confidence). With --episodes N (or --seed) instead: the paper's two cases and "
            f"the first N scenarios of the held-out {HELD_OUT_SUITE} (default {HELD_OUT_EPISODES}). Kinds of policy "
            "come from a registry of loaders (morphenv.policies.register_loader)."
        ),
    )
    add_options(p, policy_required=True)
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout, nothing else")
    return p
