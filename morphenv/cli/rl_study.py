"""``morphenv rl-study``: trials of the Optuna study behind the shipped hyperparameters
(:mod:`morphenv.rl_study`); prints its summary as JSON."""

from __future__ import annotations

import argparse

from morphenv.cli._common import print_json
from morphenv.cli._errors import Guard


def guard(args: argparse.Namespace) -> Guard:
    return Guard(out=args.out, interrupted=f"finished trials are kept in {args.storage or 'the study journal'}; rerun the same command to add more")


def run(args: argparse.Namespace) -> int:
    """``morphenv rl-study``: trials of the Optuna study behind the shipped hyperparameters."""
    from morphenv.rl_study import run_study

    summary = run_study(
        args.env,
        args.algo,
        trials=args.trials,
        timesteps=args.timesteps,
        val_scenarios=args.val_scenarios,
        storage=args.storage,
        study_name=args.study,
        out=args.out,
        seed=args.seed,
    )
    print_json(summary)
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.envs import ALL_ENV_IDS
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
    p.add_argument("--env", default="morphenv/GainTuning-v2", choices=tuple(ALL_ENV_IDS), metavar="ID", help="env id (default morphenv/GainTuning-v2)")
    p.add_argument("--algo", default="ppo", choices=tuple(SPACES), help="algorithm (default ppo)")
    p.add_argument("--trials", type=int, default=16, metavar="N", help="trials to add (default 16)")
    p.add_argument("--timesteps", type=int, default=100_000, metavar="N", help="proxy budget per trial (default 100000)")
    p.add_argument("--val-scenarios", type=int, default=30, metavar="S", help="val-v0 scenarios per trial (default 30)")
    p.add_argument("--storage", metavar="PATH", help="the study's journal file (default studies/ALGO-ENV.journal)")
    p.add_argument("--study", metavar="NAME", help="study name (default ALGO-ENV)")
    p.add_argument("--out", default="runs/rl-study", metavar="DIR", help="where the trials' runs go (default runs/rl-study)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    return p
