"""Instruction counts of the native vector env's step, for callgrind: exact where wall-clock
timings on a shared 2-core machine swing by tens of percent.

Builds ``gym.make_vec(<the checkout's Torque id>, num_envs=256,
vectorization_mode="vector_entry_point", threads=THREADS)``, resets it with seed 0, steps it
WARM times, then (``full``) STEPS more times, with zero actions or a cycle of 64 batches uniform
on ``[-1, 1)`` (``numpy.random.default_rng(0)``, as ``bench_vec_checkouts.py``). The difference
between a ``full`` and a ``none`` run (the warm-up only) is the cost of STEPS steady-state steps:

    PYTHONPATH=<checkout> valgrind --tool=callgrind python benchmarks/vec_step_profile.py full random 2000 1000 1
    PYTHONPATH=<checkout> valgrind --tool=callgrind python benchmarks/vec_step_profile.py none random 2000 1000 1

(``raw`` steps ``env.unwrapped._batch`` instead, the Rust batch without the Python layer.) An
optional sixth argument names another env id and a seventh its keyword arguments as JSON, e.g.
``... full zero 200 400 1 morphenv/Torque-v3 '{"observation": "blind"}'``.
"""

from __future__ import annotations

import json
import sys

import gymnasium as gym
import numpy as np

import morphenv  # noqa: F401  (registers the ids)
from morphenv.envs import ENV_IDS


def main() -> None:
    mode, actions, warm, steps, threads = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
    torque = next(i for i, k in ENV_IDS.items() if (k if isinstance(k, str) else k[0]) == "torque")
    env_id = sys.argv[6] if len(sys.argv) > 6 else torque
    kwargs = json.loads(sys.argv[7]) if len(sys.argv) > 7 else {}
    env = gym.make_vec(env_id, num_envs=256, vectorization_mode="vector_entry_point", threads=threads, **kwargs)
    env.reset(seed=0)
    space = env.action_space
    if actions == "zero":
        cycle = [np.zeros(space.shape, dtype=space.dtype)]
    else:
        rng = np.random.default_rng(0)
        cycle = [rng.uniform(-1.0, 1.0, space.shape).astype(space.dtype) for _ in range(64)]
    n = len(cycle)
    for k in range(warm):
        env.step(cycle[k % n])
    step = {"full": env.step, "raw": env.unwrapped._batch.step, "none": None}[mode]
    if step is not None:
        for k in range(warm, warm + steps):
            step(cycle[k % n])


if __name__ == "__main__":
    main()
