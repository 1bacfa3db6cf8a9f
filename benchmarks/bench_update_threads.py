"""PPO's two phases on Torque-v2, timed apart: collection (256 envs stepped in Rust, one torch
thread) and the update (``--threads`` torch threads, set at each rollout's end and back to one at
the next rollout's start), for a minibatch size and epoch count: whether a second torch thread
pays in the update phase, where the env's threads are idle.

    python benchmarks/bench_update_threads.py THREADS EPOCHS MINIBATCH
    python benchmarks/bench_update_threads.py 2 10 1024
"""

from __future__ import annotations

import sys
import time

import stable_baselines3 as sb3
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from morphenv.sb3 import MorphVecEnv

ROLLOUT_STEPS = 128
N_ENVS = 256


class Phases(BaseCallback):
    def __init__(self, update_threads: int) -> None:
        super().__init__()
        self.update_threads = update_threads
        self.seconds = {"collect": 0.0, "update": 0.0}
        self.mark: float | None = None

    def _on_rollout_start(self) -> None:
        if self.mark is not None:
            self.seconds["update"] += time.perf_counter() - self.mark
        torch.set_num_threads(1)
        self.mark = time.perf_counter()

    def _on_rollout_end(self) -> None:
        self.seconds["collect"] += time.perf_counter() - self.mark
        torch.set_num_threads(self.update_threads)
        self.mark = time.perf_counter()

    def _on_step(self) -> bool:
        return True


def main() -> None:
    threads, epochs, minibatch = (int(a) for a in sys.argv[1:4])
    torch.set_num_threads(1)
    env = VecNormalize(MorphVecEnv("morphenv/Torque-v2", n_envs=N_ENVS, seed=0), norm_obs=True, norm_reward=False)
    shape = {"n_steps": ROLLOUT_STEPS, "batch_size": minibatch, "n_epochs": epochs}
    model = sb3.PPO("MlpPolicy", env, **shape, learning_rate=1e-3, policy_kwargs={"net_arch": [64, 64]}, seed=0, device="cpu")
    phases = Phases(threads)
    steps = 4 * N_ENVS * ROLLOUT_STEPS
    t0 = time.perf_counter()
    model.learn(steps, callback=phases)
    wall = time.perf_counter() - t0
    print(
        f"threads {threads} epochs {epochs} batch {minibatch}: {steps / wall:.0f} steps/s; "
        f"collect {phases.seconds['collect']:.2f} s, update {phases.seconds['update']:.2f} s (3 of 4 updates)"
    )


if __name__ == "__main__":
    main()
