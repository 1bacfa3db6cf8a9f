"""``morphenv benchmark``: K seeds trained, scored on a held-out suite and aggregated
(:mod:`morphenv.benchmark`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from morphenv.algorithms import TRAINED_BY_SB3
from morphenv.cli._common import json_arg, recorded_command
from morphenv.cli._errors import Guard


def guard(args: argparse.Namespace) -> Guard:
    return Guard(out=args.out, interrupted=f"finished seeds are kept in {args.out}; rerun the same command to resume the cut-off one")


def run(args: argparse.Namespace) -> int:
    """``morphenv benchmark``: K seeds trained, scored on a held-out suite and aggregated."""
    env_kwargs = json_arg("--env-kwargs", args.env_kwargs)
    algo_kwargs = json_arg("--algo-kwargs", args.algo_kwargs)
    from morphenv.benchmark import benchmark, format_benchmark

    results = benchmark(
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
        command=recorded_command(args),
    )
    print(format_benchmark(results))
    out = Path(args.out)
    print(f"wrote {out / 'results.json'}, {out / 'curves.csv'} and {out / 'curves.png'}")
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.benchmark import CONSTANT
    from morphenv.envs import ALL_ENV_IDS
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
    ids = tuple(ALL_ENV_IDS)
    p.add_argument("--env", default=DEFAULT_ENV_ID, choices=ids, metavar="ID", help=f"env id: {', '.join(ids)} (default {DEFAULT_ENV_ID})")
    p.add_argument(
        "--algo",
        default="ppo",
        choices=(*TRAINED_BY_SB3, CONSTANT),
        help=f"algorithm (default ppo); {CONSTANT}: the best constant action by CMA-ES, the floor of a learned policy",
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
    return p
