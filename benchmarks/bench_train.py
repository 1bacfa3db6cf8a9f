"""Training throughput: env steps per second of each SB3 algorithm with the shipped
hyperparameters (``morphenv train``'s defaults), and of PPO with 1 and 2 torch threads, side by
side in one run (ratios: the machine is noisy).

    python benchmarks/bench_train.py [--env morphenv/GainTuning-v2] [--steps 20000]
    python benchmarks/bench_train.py --n-envs 4,8,16 --steps 100000
"""

from __future__ import annotations

import argparse
import tempfile
import time

from morphenv.envs import ENV_IDS
from morphenv.train import train


def steps_per_s(env_id: str, algo: str, steps: int, torch_threads: int, n_envs: int | None = None) -> float:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.time()
        quiet = {"eval_freq": 0, "eval_episodes": 0, "checkpoint_freq": 0, "progress": False}
        config = train(env_id, algo, timesteps=steps, n_envs=n_envs, seed=0, out=out, torch_threads=torch_threads, **quiet)
        wall = time.time() - t0
    return config["num_timesteps"] / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="morphenv/GainTuning-v2", choices=tuple(ENV_IDS))
    parser.add_argument("--steps", type=int, default=20_000, help="env steps per run (PPO; SAC and TD3 run a tenth)")
    parser.add_argument("--algos", default="ppo,sac,td3")
    parser.add_argument("--n-envs", default="", help="comma-separated n_envs to compare for PPO instead (e.g. 4,8,16)")
    args = parser.parse_args()
    if args.n_envs:
        print(f"{args.env}, PPO with the shipped hyperparameters, {args.steps} steps, one torch thread, by n_envs")
        for n in (int(v) for v in args.n_envs.split(",")):
            print(f"  n_envs {n:>3}: {steps_per_s(args.env, 'ppo', args.steps, 1, n):8.0f} steps/s", flush=True)
        return
    print(f"{args.env}, shipped hyperparameters, the final evaluation included (paper cases only)")
    for algo in args.algos.split(","):
        steps = args.steps if algo == "ppo" else max(args.steps // 10, 1000)
        rates = {t: steps_per_s(args.env, algo, steps, t) for t in (1, 2)} if algo == "ppo" else {1: steps_per_s(args.env, algo, steps, 1)}
        line = f"  {algo:<4} {steps:>7d} steps: {rates[1]:8.0f} steps/s with 1 torch thread"
        if 2 in rates:
            line += f", {rates[2]:8.0f} with 2 ({rates[1] / rates[2]:.1f}x)"
        print(line, flush=True)


if __name__ == "__main__":
    main()
