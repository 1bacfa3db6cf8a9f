"""``morphenv.evaluate_gains`` on one thread against two, and its per-episode cost against a plain
``morphenv.simulate`` of the same episode; and the dispersed runs of a robustness study
(``morphenv.evaluation.evaluate_runs``, each run with its own vehicle) on one thread against two;
side by side in one run.

    python benchmarks/bench_evaluate.py [--repeats N] [--episodes N]

Each repeat times the three alternately (one thread, two threads, simulate), so machine noise
hits them alike; the ratios are what to read. The per-episode cost against the raw Rust episode
(no Python, no trajectory) is criterion's: ``cargo bench -p morphenv-core --bench plant --
evaluate`` prints ``raw_episode_paper_case2_mmfac`` beside ``evaluate_gains_paper_case2_mmfac_1_thread``.
"""

import argparse
import os
import platform
import statistics
import time

import morphenv
from morphenv import suites


def timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=7, help="alternating timed repeats (default 7)")
    parser.add_argument("--episodes", type=int, default=200, help="episodes per evaluate_gains call: 10 gain sets x N/10 scenarios (default 200)")
    args = parser.parse_args()
    suite = suites.get("val-v0").head(max(1, args.episodes // 10))
    gain_sets = [{"mmfac": {"roll": {"rho1": 0.008 * (1 + 0.1 * g)}}} for g in range(10)]
    episodes = len(gain_sets) * len(suite)

    def one():
        return morphenv.evaluate_gains("mmfac", gain_sets, suite, threads=1)

    def two():
        return morphenv.evaluate_gains("mmfac", gain_sets, suite, threads=2)

    refs = list(suite)  # the same scenarios, one simulate call each

    def simulate():
        for ref in refs:
            morphenv.simulate(**ref.simulate_kwargs())

    # A robustness study's runs: paper Case 2, each run its own dispersed vehicle (the default spec).
    from morphenv.evaluation import evaluate_runs
    from morphenv.robustness import dispersions

    spec = dispersions.parse("default")
    case2 = suites.get("paper")[1]
    runs = [(case2, dispersions.overrides(dispersions.sample(spec, 0, i)[1])) for i in range(episodes)]

    def runs_one():
        return evaluate_runs("mmfac", runs, threads=1)

    def runs_two():
        return evaluate_runs("mmfac", runs, threads=2)

    one(), two(), simulate(), runs_one(), runs_two()  # warm-up
    t1, t2, ts, speedups, r1, r2, run_speedups = [], [], [], [], [], [], []
    for _ in range(args.repeats):
        t1.append(timed(one) / episodes)
        t2.append(timed(two) / episodes)
        ts.append(timed(simulate) / len(refs))
        speedups.append(t1[-1] / t2[-1])
        r1.append(timed(runs_one) / len(runs))
        r2.append(timed(runs_two) / len(runs))
        run_speedups.append(r1[-1] / r2[-1])
    m1, m2, ms = (statistics.median(t) for t in (t1, t2, ts))
    print(f"evaluate_gains, MMFAC, {episodes} episodes of 36 s (val-v0) per call; {os.cpu_count()} cores, {platform.processor() or platform.machine()}")
    print("| run | per episode | episodes/s |")
    print("|---|---|---|")
    print(f"| evaluate_gains, 1 thread | {m1 * 1e3:.3f} ms | {1 / m1:,.0f} |")
    print(f"| evaluate_gains, 2 threads | {m2 * 1e3:.3f} ms | {1 / m2:,.0f} |")
    print(f"| simulate (one call per episode, trajectory recorded) | {ms * 1e3:.3f} ms | {1 / ms:,.0f} |")
    print(f"2 threads / 1 thread: {statistics.median(speedups):.2f}x (median of {args.repeats} repeats; range {min(speedups):.2f}-{max(speedups):.2f})")
    print(f"simulate / evaluate_gains on 1 thread: {ms / m1:.2f}x")
    q1, q2 = statistics.median(r1), statistics.median(r2)
    print(f"dispersed runs (evaluate_runs, paper Case 2, default dispersion, {len(runs)} a call): 1 thread {1 / q1:,.0f} runs/s, 2 threads {1 / q2:,.0f}")
    lo, hi = min(run_speedups), max(run_speedups)
    print(f"2 threads / 1 thread: {statistics.median(run_speedups):.2f}x (median of {args.repeats} repeats; range {lo:.2f}-{hi:.2f})")


if __name__ == "__main__":
    main()
