"""``evaluate_gains`` on the Ray backend against the local one, on the same machine and the same
CPUs, in steady state.

    python benchmarks/bench_ray.py [--runs 100000] [--steps 600] [--repeats 3] [--chunk 256] [--cpus 2]

One call flies ``runs`` episodes: 100 gain sets x ``runs / 100`` scenarios of train-v0, each
episode cut to ``steps`` control steps (0: the full 3600-step, 36 s episode; about 1 ms each on
one thread here, so 100,000 of them take about 50 s per call on two). The local backend runs
``--cpus`` threads; Ray a local instance of ``--cpus`` CPUs, one single-threaded task per chunk.
Ray starts its workers at nice 15 (``RAY_worker_niceness``) so that they yield to any other
process; on a machine shared with other work that alone slows them against the local threads,
so the benchmark runs them at nice 0 like the local threads unless ``--worker-niceness`` says
otherwise.

Warm-up (not timed): one call of 10,000 episodes on each backend, which starts Ray's worker
processes and imports morphenv in them. Then ``repeats`` timed calls of each, alternating so
machine noise hits both alike; the medians and their ratio are what to read. Every Ray call's
numbers are checked equal to the local call's. On a machine shared with other work the fastest
calls of each, the least disturbed, are printed beside the medians.
"""

import argparse
import os
import platform
import statistics
import time

import numpy as np

import morphenv
from morphenv import suites
from morphenv.backends import RayBackend
from morphenv.evaluation import LocalBackend


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=100_000, help="episodes per call, a multiple of 100 (default 100000)")
    parser.add_argument("--steps", type=int, default=600, help="control steps per episode; 0: full episodes (default 600)")
    parser.add_argument("--repeats", type=int, default=3, help="timed calls of each backend, alternating (default 3)")
    parser.add_argument("--chunk", type=int, default=256, help="RayBackend chunk: episodes per task (default 256)")
    parser.add_argument("--cpus", type=int, default=2, help="local threads and Ray CPUs (default 2)")
    parser.add_argument(
        "--worker-niceness",
        type=int,
        default=0,
        help="nice value of Ray's workers (default 0, the local threads' own; Ray's default is 15, which yields the CPUs to any other work)",
    )
    args = parser.parse_args()
    os.environ["RAY_worker_niceness"] = str(args.worker_niceness)  # read by the raylet ray.init starts
    gain_sets = [{"mmfac": {"roll": {"rho1": 0.008 * (1 + 0.01 * g)}}} for g in range(100)]
    suite = suites.get("train-v0").head(args.runs // len(gain_sets))
    overrides = {"steps": args.steps} if args.steps else {}
    local = LocalBackend(args.cpus)
    start = time.perf_counter()
    far = RayBackend(num_cpus=args.cpus, chunk=args.chunk).connect()
    started = time.perf_counter() - start

    def call(backend, scenarios=suite):
        start = time.perf_counter()
        res = morphenv.evaluate_gains("mmfac", gain_sets, scenarios, backend=backend, **overrides)
        return time.perf_counter() - start, res

    warm = suite.head(100)
    start = time.perf_counter()
    call(far, warm)
    warm_ray = time.perf_counter() - start
    call(local, warm)
    times = {"local": [], "ray": []}
    for _ in range(args.repeats):
        t_local, res_local = call(local)
        t_ray, res_ray = call(far)
        assert all(np.array_equal(getattr(res_ray, k), getattr(res_local, k)) for k in ("ase", "atae", "tec", "termination", "steps"))
        times["local"].append(t_local)
        times["ray"].append(t_ray)
    episodes = len(gain_sets) * len(suite)
    m_local, m_ray = (statistics.median(times[k]) for k in ("local", "ray"))
    length = f"{args.steps} control steps" if args.steps else "full (3600 control steps)"
    print(
        f"evaluate_gains, MMFAC, {episodes:,} episodes of {length} per call; {args.cpus} local threads against Ray "
        f"{__import__('ray').__version__} with {args.cpus} CPUs (workers at nice {args.worker_niceness}), chunk {args.chunk}; "
        f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}"
    )
    print(f"warm-up (untimed in the table): ray.init {started:.1f} s, first Ray call of 10,000 episodes {warm_ray:.1f} s (worker start-up)")
    print("| backend | median call | episodes/s | fastest call | calls |")
    print("|---|---|---|---|---|")
    for name, m in (("local", m_local), ("ray", m_ray)):
        print(f"| {name} | {m:.2f} s | {episodes / m:,.0f} | {min(times[name]):.2f} s | {', '.join(f'{t:.2f}' for t in times[name])} s |")
    b_local, b_ray = min(times["local"]), min(times["ray"])
    print(f"Ray / local time, medians: {m_ray / m_local:.3f} (Ray {100 * (m_ray / m_local - 1):+.1f} %; target within 15 %); results identical bit for bit")
    print(f"Ray / local time, fastest calls (least disturbed by other load): {b_ray / b_local:.3f} ({100 * (b_ray / b_local - 1):+.1f} %)")
    far.close()


if __name__ == "__main__":
    main()
