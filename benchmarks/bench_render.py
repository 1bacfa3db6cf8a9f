"""``render_mode="rgb_array"`` speed over a whole episode, as ``RecordVideo`` uses it:

    python benchmarks/bench_render.py [--env-id ID] [--every K] [--seed S]

A ``morphenv/Torque`` episode (3600 control steps by default) is stepped with the zero action
(which survives the whole episode) and rendered after every ``K``-th step (``K = 1``: every frame,
as a video of the whole episode needs). Frames late in the episode draw the longest history, so
the table gives frames/s over the whole episode and over its first and last tenth of the frames
separately: a renderer whose cost grows with the history shows it there. Stepping is not timed.
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import numpy as np

import morphenv  # noqa: F401 (registers the ids)
from morphenv.envs import ENV_IDS

TORQUE_ID = next(env_id for env_id, kind in ENV_IDS.items() if kind == "torque")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", default=TORQUE_ID)
    parser.add_argument("--every", type=int, default=1, help="render after every K-th step (default 1: every frame)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.every < 1:
        parser.error("--every must be >= 1")

    env = gym.make(args.env_id, render_mode="rgb_array")
    env.reset(seed=args.seed)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    seconds: list[float] = []
    steps = 0
    shape = None
    while True:
        _, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if steps % args.every == 0 or terminated or truncated:
            start = time.perf_counter()
            frame = env.render()
            seconds.append(time.perf_counter() - start)
            shape = frame.shape
        if terminated or truncated:
            break
    env.close()

    tenth = max(1, len(seconds) // 10)
    print(f"{args.env_id}: {steps} steps, {len(seconds)} frames of shape {shape} (python {platform.python_version()}, numpy {np.__version__})")
    print(f"{'frames':<22}{'frames/s':>10}{'ms/frame':>10}")
    for label, part in (("whole episode", seconds), (f"first {tenth}", seconds[:tenth]), (f"last {tenth}", seconds[-tenth:])):
        print(f"{label:<22}{len(part) / sum(part):>10.1f}{1e3 * sum(part) / len(part):>10.2f}")


if __name__ == "__main__":
    main()
