"""Does the reward's scale let standard machinery work? PPO (SB3 defaults, as a new user runs it)
on Torque-v2 for 100,000 steps, seed 0: its value function's explained variance at the end,
with and without VecNormalize, and VecNormalize's running return variance. v1's reward gave
explained variance 0 under RLlib and a running variance of 3.7e13 after one divergence.

    python benchmarks/bench_reward_scale.py [--timesteps 100000] [--env morphenv/Torque-v2]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecNormalize

from morphenv.envs import ENV_IDS
from morphenv.sb3 import MorphVecEnv


def run(env_id: str, timesteps: int, normalize: bool, n_envs: int) -> dict[str, float]:
    venv = MorphVecEnv(env_id, n_envs=n_envs, seed=0)
    env = VecNormalize(venv, norm_obs=True, norm_reward=True) if normalize else venv
    model = PPO("MlpPolicy", env, seed=0, device="cpu")
    with tempfile.TemporaryDirectory() as log:
        model.set_logger(configure(log, ["csv"]))
        t0 = time.time()
        model.learn(timesteps)
        seconds = time.time() - t0
        rows = list(csv.DictReader((Path(log) / "progress.csv").open()))
    last = rows[-1]
    out = {
        "explained_variance": float(last["train/explained_variance"]),
        "value_loss": float(last["train/value_loss"]),
        "ep_rew_mean": float(last["rollout/ep_rew_mean"]) if last.get("rollout/ep_rew_mean") else float("nan"),
        "steps_per_s": model.num_timesteps / seconds,
    }
    if normalize:
        out["return_variance"] = float(env.ret_rms.var)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default=next(iter(ENV_IDS)))
    parser.add_argument("--timesteps", type=int, default=100_000)
    parser.add_argument("--n-envs", type=int, default=8)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"PPO (SB3 defaults), {args.env}, {args.timesteps} steps, {args.n_envs} envs, seed 0")
    for normalize in (False, True):
        r = run(args.env, args.timesteps, normalize, args.n_envs)
        extra = f", VecNormalize return variance {r['return_variance']:.3g}" if normalize else ""
        print(
            f"  {'VecNormalize(obs, reward)' if normalize else 'no normalisation':<26} explained variance {r['explained_variance']:+.3f}, "
            f"value loss {r['value_loss']:.3g}, ep_rew_mean {r['ep_rew_mean']:.1f}, {r['steps_per_s']:.0f} steps/s{extra}"
        )


if __name__ == "__main__":
    main()
