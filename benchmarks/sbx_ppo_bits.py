"""Whether ``morphenv.sbx_ppo.PPO`` trains sbx's PPO to the last bit on a layout of our own
(docs/rl.md, "The row, met"): the same seed trained by both on Torque-v2 for a first rollout and
then ``--rollouts`` more, every parameter compared bit for bit, the update key too, and the
wall clock of the rollouts after the first (the first pays the JIT compilation).

    taskset -c 0 python benchmarks/sbx_ppo_bits.py                     # X1o: 64 x 128, minibatches of 512
    taskset -c 0 python benchmarks/sbx_ppo_bits.py --batch-size 256    # the shipped entry's layout

``tests/test_sbx.py`` holds the class to sbx's rollouts bit for bit and its parameters to 1e-5
on a tiny layout, where XLA sums one gradient in another order.
"""

from __future__ import annotations

import argparse
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rollouts", type=int, default=3, help="rollouts after the first")
    parser.add_argument("--batch-size", type=int, default=512)
    parser.add_argument("--learning-rate", type=float, default=1e-3)
    args = parser.parse_args()

    import jax
    import numpy as np
    import sbx
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from morphenv.sb3 import MorphVecEnv
    from morphenv.sbx_ppo import PPO as CompiledPPO

    torch.set_num_threads(1)  # SB3's rollout buffer is torch

    def trained(cls):
        venv = VecNormalize(MorphVecEnv("morphenv/Torque-v2", n_envs=64, seed=0), norm_obs=True, norm_reward=False)
        model = cls(
            "MlpPolicy",
            venv,
            n_steps=128,
            batch_size=args.batch_size,
            n_epochs=10,
            learning_rate=args.learning_rate,
            policy_kwargs={"net_arch": [64, 64], "ortho_init": True},
            seed=0,
            device="cpu",
        )
        model.learn(64 * 128)
        t0 = time.perf_counter()
        model.learn(args.rollouts * 64 * 128, reset_num_timesteps=False)
        leaves = jax.tree_util.tree_leaves((model.policy.actor_state.params, model.policy.vf_state.params))
        return time.perf_counter() - t0, [np.asarray(leaf) for leaf in leaves], np.asarray(model.policy.key)

    (t_sbx, ours_sbx, key_sbx), (t_ours, ours, key) = trained(sbx.PPO), trained(CompiledPPO)
    same = all(np.array_equal(a, b) for a, b in zip(ours_sbx, ours, strict=True))
    worst = max(float(np.max(np.abs(a - b))) for a, b in zip(ours_sbx, ours, strict=True))
    print(f"{args.rollouts} rollouts of 8 192 steps after the first: sbx.PPO {t_sbx:.2f} s, morphenv.sbx_ppo.PPO {t_ours:.2f} s ({t_sbx / t_ours:.2f}x)")
    print(f"parameters bit for bit: {same} (largest difference {worst:.3g}); update key the same: {bool(np.array_equal(key_sbx, key))}")


if __name__ == "__main__":
    main()
