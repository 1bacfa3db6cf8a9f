"""``morphenv train``: SB3 on MorphVecEnv (:mod:`morphenv.train`) or, with ``--framework rllib``,
RLlib PPO on Ray env runners (:mod:`morphenv.rllib`), writing DIR/config.json and the model."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from morphenv.algorithms import TRAINED_BY_RLLIB, TRAINED_BY_SB3
from morphenv.cli._common import PROG, json_arg, recorded_command
from morphenv.cli._errors import Guard
from morphenv.errors import ParameterError
from morphenv.report import fmt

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


def guard(args: argparse.Namespace) -> Guard:
    if args.framework == "rllib":
        return Guard(out=args.out, interrupted=f"the policy so far is {Path(args.out) / 'interrupted_checkpoint'}")
    return Guard(
        out=args.out,
        interrupted=f"the model so far is {Path(args.out) / 'interrupted_model.zip'}; --resume continues from the last checkpoint",
    )


def run(args: argparse.Namespace) -> int:
    """``morphenv train``: SB3 on MorphVecEnv (or, with ``--framework rllib``, RLlib PPO on Ray
    env runners), writing DIR/config.json and the model."""
    env_kwargs = json_arg("--env-kwargs", args.env_kwargs)
    algo_kwargs = json_arg("--algo-kwargs", args.algo_kwargs)
    foreign = _foreign_flags(args)
    if foreign:
        raise ParameterError(foreign)
    if args.framework == "rllib":
        return _run_rllib(args, env_kwargs, algo_kwargs)
    from morphenv.train import train

    config = train(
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
        command=recorded_command(args),
    )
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


def _run_rllib(args: argparse.Namespace, env_kwargs: dict[str, Any], algo_kwargs: dict[str, Any]) -> int:
    """``morphenv train --framework rllib``: :func:`morphenv.rllib.train_rllib`."""
    from morphenv.rllib import train_rllib

    if args.timesteps is not None and args.iterations is not None:
        raise ParameterError("--timesteps and --iterations both set the budget: give one")
    config = train_rllib(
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
        command=recorded_command(args),
    )
    out = Path(args.out)
    ret = config["final"]["episode_return_mean"]
    print(
        f"{PROG} train: RLlib {config['algo'].upper()} on {config['env_id']}, {config['num_timesteps']} steps in {config['num_iterations']} iterations, "
        f"{config['wall_s']:.1f} s ({config['steps_per_s']:.0f} steps/s; {config['num_env_runners']} env runners x {config['num_envs_per_runner']} envs)"
        + ("" if ret is None else f", episode_return_mean {ret:.4g}")
    )
    print(f"wrote {out / config['files']['checkpoint']} and {out / 'config.json'}; score it with: {PROG} score --policy {out}")
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    from morphenv.envs import ALL_ENV_IDS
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
    ids = tuple(ALL_ENV_IDS)
    p.add_argument("--env", default=DEFAULT_ENV_ID, choices=ids, metavar="ID", help=f"env id: {', '.join(ids)} (default {DEFAULT_ENV_ID})")
    p.add_argument("--algo", default="ppo", choices=tuple(TRAINED_BY_SB3), help=f"algorithm (default ppo; rllib: {', '.join(TRAINED_BY_RLLIB)} only)")
    p.add_argument("--timesteps", type=int, metavar="N", help="total env steps over all envs (default: the hyperparameters' n_timesteps, else 100000)")
    p.add_argument(
        "--n-envs", type=int, metavar="K", help="parallel envs, one Rust batch (default: the hyperparameters' n_envs, else 8; rllib: per env runner, 8)"
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the learner and the envs (sb3: sub-env i gets S + i; default 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--eval-freq", type=int, metavar="F", help="sb3: evaluate every F env steps (default timesteps/10; 0: only at the end)")
    p.add_argument("--eval-episodes", type=int, metavar="E", help="sb3: validation episodes per evaluation, the first E of val-v0 (at most 100; default 5)")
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
    return p
