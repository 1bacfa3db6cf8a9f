"""The native vector env of two checkouts side by side, zero and uniform random actions: for "no
slower than that build, under early terminations too", measured in alternation.

Each checkout needs its built extension (``morphenv/_core*.so``). Each runs in its own worker
process (the checkout first on ``sys.path``, as ``compare_checkouts.py`` runs them), which builds
``gym.make_vec(<its Torque id>, num_envs=N, vectorization_mode="vector_entry_point",
threads=T)`` (the id is the checkout's own, ``morphenv/Torque-v0`` in an old one), resets it with
seed 0 and steps it on request; the parent times samples of every (checkout, actions) pair in a
rotating order, round after round, so that noise from a shared machine hits all of them alike.

    python benchmarks/bench_vec_checkouts.py --old /work/wt-149099d --new . [--num-envs 256]
        [--threads 1 0] [--repeats 9] [--sample-seconds 0.5]

Actions: a zero ``float32`` array, or a fixed cycle of 64 batches drawn uniform on ``[-1, 1)``
(``numpy.random.default_rng(0)``, the same in both checkouts); random actions end most episodes
early by a divergence, so autoresets and the info of ended episodes cost their share. ``threads``
0 is the automatic count. Prints each contender's median env steps/s (``num_envs * steps /
time``, autoresets included), the episodes that ended per batch step, and the medians (with their
range) of the per-round ratios new / old and random / zero.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ACTIONS = ("zero", "random")

# The worker: reads `THREADS ACTIONS STEPS` lines, answers each with one JSON line; one env per
# (THREADS, ACTIONS), built, reset with seed 0 and warmed on its first request.
WORKER = r"""
import json, sys, time
import gymnasium as gym, numpy as np
import morphenv
from morphenv.envs import ENV_IDS

torque = next(i for i, k in ENV_IDS.items() if (k if isinstance(k, str) else k[0]) == "torque")
num_envs = int(sys.argv[1])
envs = {}
for line in sys.stdin:
    threads, which, steps = line.split()
    threads, steps = int(threads), int(steps)
    if (threads, which) not in envs:
        env = gym.make_vec(torque, num_envs=num_envs, vectorization_mode="vector_entry_point", threads=threads)
        env.reset(seed=0)
        space = env.action_space
        if which == "zero":
            cycle = [np.zeros(space.shape, dtype=space.dtype)]
        else:
            rng = np.random.default_rng(0)
            cycle = [rng.uniform(-1.0, 1.0, space.shape).astype(space.dtype) for _ in range(64)]
        envs[threads, which] = [env, cycle, 0]
        # Starts the thread pool, warms the caches, and lets the rate of ends settle: random-action
        # episodes first end after some 500 steps.
        for k in range(2000):
            env.step(cycle[k % len(cycle)])
    state = envs[threads, which]
    env, cycle, k = state
    n, ended = len(cycle), 0
    start = time.perf_counter()
    for i in range(k, k + steps):
        _, _, terminated, truncated, _ = env.step(cycle[i % n])
        ended += int(np.count_nonzero(terminated | truncated))
    seconds = time.perf_counter() - start
    state[2] = k + steps
    answer = {"seconds": seconds, "episodes": ended, "env_id": torque, "threads": env.unwrapped._batch.threads, "module": morphenv.__file__}
    print(json.dumps(answer), flush=True)
"""


class Worker:
    def __init__(self, label: str, checkout: Path, num_envs: int) -> None:
        self.label, self.checkout, self.num_envs = label, checkout, num_envs
        env = {**os.environ, "PYTHONPATH": str(checkout)}
        self.proc = subprocess.Popen(
            [sys.executable, "-c", WORKER, str(num_envs)], cwd=checkout, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )

    def request(self, threads: int, which: str, steps: int) -> dict:
        self.proc.stdin.write(f"{threads} {which} {steps}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"{self.checkout}: the worker exited with status {self.proc.wait()}")
        return json.loads(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def calibrate(worker: Worker, threads: int, which: str, seconds: float) -> int:
    """Batch steps per sample so that one sample takes about `seconds`."""
    steps = 1
    while True:
        elapsed = worker.request(threads, which, steps)["seconds"]
        if elapsed >= seconds / 4 or steps >= 1 << 20:
            return max(1, round(steps * seconds / max(elapsed, 1e-9)))
        steps *= 2


def ratio(a: list[float], b: list[float]) -> str:
    rs = [x / y for x, y in zip(a, b, strict=True)]
    return f"**{statistics.median(rs):.2f}x** ({min(rs):.2f}-{max(rs):.2f})"


def fmt_rate(rates: list[float]) -> str:
    m = statistics.median(rates)
    return f"{m / 1e6:.2f} M ±{(max(rates) - min(rates)) / 2 / m * 100:.0f}%"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", type=Path, required=True)
    parser.add_argument("--new", type=Path, required=True)
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 0], help="thread counts to time, 0 automatic (default 1 0)")
    parser.add_argument("--repeats", type=int, default=9, help="alternating rounds per thread count (default 9)")
    parser.add_argument("--sample-seconds", type=float, default=0.5, help="length of one timed sample (default 0.5 s)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    load0 = os.getloadavg()
    workers = {"old": Worker("old", args.old.resolve(), args.num_envs), "new": Worker("new", args.new.resolve(), args.num_envs)}
    out = []
    try:
        for label, w in workers.items():
            info = w.request(args.threads[0], "zero", 1)
            out.append(f"{label}: {w.checkout} (`{info['env_id']}`, {info['module']})")
        out.append("")
        out.append(
            f"num_envs={args.num_envs}, {args.repeats} alternating rounds of ~{args.sample_seconds:g} s samples; env steps/s, median ± half the range;"
            " ratios: median of the per-round ratios (range)"
        )
        out.append("")
        out.append("| threads | actions | old | new | new / old | ended per step (old, new) |")
        out.append("|---|---|---|---|---|---|")
        summary = []
        for threads in args.threads:
            keys = [(label, which) for which in ACTIONS for label in workers]
            print(f"threads={threads}: calibrating ...", file=sys.stderr, flush=True)
            plan = {k: calibrate(workers[k[0]], threads, k[1], args.sample_seconds) for k in keys}
            rates = {k: [] for k in keys}
            ended = {k: [0, 0] for k in keys}
            resolved = None
            for r in range(args.repeats):
                for j in range(len(keys)):
                    k = keys[(j + r) % len(keys)]
                    a = workers[k[0]].request(threads, k[1], plan[k])
                    rates[k].append(args.num_envs * plan[k] / a["seconds"])
                    ended[k][0] += a["episodes"]
                    ended[k][1] += plan[k]
                    resolved = a["threads"]
                print(f"threads={threads}: round {r + 1}/{args.repeats}", file=sys.stderr, flush=True)
            shown = f"{threads} (auto: {resolved})" if threads == 0 else str(threads)
            for which in ACTIONS:
                old, new = rates["old", which], rates["new", which]
                per = ", ".join(f"{ended[lbl, which][0] / ended[lbl, which][1]:.2f}" for lbl in workers)
                out.append(f"| {shown} | {which} | {fmt_rate(old)} | {fmt_rate(new)} | {ratio(new, old)} | {per} |")
            for label in workers:
                summary.append(f"- threads={shown}, {label}: random / zero {ratio(rates[label, 'random'], rates[label, 'zero'])}")
    finally:
        for w in workers.values():
            w.close()
    out.append("")
    out.extend(summary)
    out.append("")
    out.append(f"load average at the start: {' '.join(f'{v:.2f}' for v in load0)}; at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    out.append(f"command: `python benchmarks/bench_vec_checkouts.py {' '.join(sys.argv[1:])}`, {time.perf_counter() - t0:.0f} s")
    print("\n".join(out))


if __name__ == "__main__":
    main()
