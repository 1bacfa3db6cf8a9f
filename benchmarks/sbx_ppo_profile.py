"""Where sbx's PPO spends a Torque-v2 run in the update-heavy layout (docs/rl.md, "The same row,
two more ways"): cProfile over ``learn`` after a first rollout (which pays the JIT compilation),
the layout of candidate X1o (64 envs x 128 steps, minibatches of 512, 10 epochs, lr 1e-3,
``ortho_init``), observations normalised as the Torque entry does.

    taskset -c 0 python benchmarks/sbx_ppo_profile.py            # 65 536 steps, top 35 by cumulative time
    python benchmarks/sbx_ppo_profile.py --steps 16384 --top 20
    taskset -c 0 python benchmarks/sbx_ppo_profile.py --compiled --top 12   # morphenv.sbx_ppo.PPO instead

``--compiled`` profiles the same layout trained by :class:`morphenv.sbx_ppo.PPO` (each rollout's
epochs one compiled scan), what ``library: sbx`` PPO trains as since.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=65536, help="env steps profiled (after the first rollout)")
    parser.add_argument("--top", type=int, default=35, help="rows of the profile printed")
    parser.add_argument("--compiled", action="store_true", help="profile morphenv.sbx_ppo.PPO, not sbx.PPO")
    parser.add_argument("--batch-size", type=int, default=512, help="minibatch (X1o: 512; the shipped entry: 256)")
    args = parser.parse_args()

    import sbx
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from morphenv.sb3 import MorphVecEnv
    from morphenv.sbx_ppo import PPO as CompiledPPO

    torch.set_num_threads(1)  # SB3's rollout buffer is torch
    venv = VecNormalize(MorphVecEnv("morphenv/Torque-v2", n_envs=64, seed=0), norm_obs=True, norm_reward=False)
    model = (CompiledPPO if args.compiled else sbx.PPO)(
        "MlpPolicy",
        venv,
        n_steps=128,
        batch_size=args.batch_size,
        n_epochs=10,
        learning_rate=1e-3,
        policy_kwargs={"net_arch": [64, 64], "ortho_init": True},
        seed=0,
        device="cpu",
    )
    model.learn(64 * 128)  # compiles
    profile = cProfile.Profile()
    t0 = time.perf_counter()
    profile.runcall(model.learn, args.steps, reset_num_timesteps=False)
    print(f"{type(model).__module__}.PPO: {args.steps} steps in {time.perf_counter() - t0:.2f} s (profiled)")
    pstats.Stats(profile).sort_stats("cumulative").print_stats(args.top)


if __name__ == "__main__":
    main()
