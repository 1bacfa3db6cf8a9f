"""Where a run of the shipped Torque-v2 entry's layout trained by ``morphenv.sbx_ppo.PPO`` spends
its time, unprofiled (docs/rl.md, "The row, met" and the throughput figures): per model, the
fixed cost (building it, and the first rollout, which traces and compiles or loads the compiled
programs), then the steady rollouts split into updates (``train``) and collection. Two models in
one process, with JAX's persistent cache as ``morphenv train`` sets it, so the second shows what
every later model of a benchmark pays.

    taskset -c 0 python benchmarks/sbx_ppo_phases.py
    taskset -c 0 python benchmarks/sbx_ppo_phases.py --rollouts 16 --batch-size 512
"""

from __future__ import annotations

import argparse
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rollouts", type=int, default=8, help="steady rollouts after the first")
    parser.add_argument("--batch-size", type=int, default=256, help="minibatch (the shipped entry: 256)")
    args = parser.parse_args()

    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from morphenv.sb3 import MorphVecEnv
    from morphenv.sbx_ppo import PPO
    from morphenv.train import _persist_jax_compilations

    torch.set_num_threads(1)  # SB3's rollout buffer is torch
    _persist_jax_compilations()
    rollout = 64 * 128
    for k in (1, 2):
        venv = VecNormalize(MorphVecEnv("morphenv/Torque-v2", n_envs=64, seed=0), norm_obs=True, norm_reward=False)
        t0 = time.perf_counter()
        model = PPO(
            "MlpPolicy",
            venv,
            n_steps=128,
            batch_size=args.batch_size,
            n_epochs=10,
            learning_rate=5e-4,
            policy_kwargs={"net_arch": [64, 64], "ortho_init": True},
            seed=0,
            device="cpu",
        )
        t1 = time.perf_counter()
        model.learn(rollout)
        t2 = time.perf_counter()
        spent = {"train": 0.0, "collect_rollouts": 0.0}
        for name in spent:
            real = getattr(model, name)

            def timed(*a, _real=real, _name=name, _spent=spent, **kw):
                start = time.perf_counter()
                out = _real(*a, **kw)
                _spent[_name] += time.perf_counter() - start
                return out

            setattr(model, name, timed)
        t3 = time.perf_counter()
        model.learn(args.rollouts * rollout, reset_num_timesteps=False)
        steady = time.perf_counter() - t3
        print(
            f"model {k}: build {t1 - t0:.2f} s, first rollout {t2 - t1:.2f} s; then {args.rollouts} rollouts in {steady:.2f} s "
            f"(updates {spent['train']:.2f} s, collection {spent['collect_rollouts']:.2f} s): {args.rollouts * rollout / steady:,.0f} steps/s"
        )


if __name__ == "__main__":
    main()
