"""One paper episode (3600 steps, MMFAC + rudder loop, Case 2) through ``morphenv.simulate``
against the pure-NumPy reference implementation, side by side in one run.

    python benchmarks/bench_simulate.py [--repeats N]

The two are timed alternately, so machine noise hits both alike; the ratio is what to read.
"""

import argparse
import importlib.util
import pathlib
import platform
import statistics
import time

import morphenv

ROOT = pathlib.Path(__file__).resolve().parents[1]


def load_reference():
    spec = importlib.util.spec_from_file_location("numpy_reference", ROOT / "tests" / "numpy_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=15, help="alternating timed repeats of each (default 15)")
    args = parser.parse_args()
    ref = load_reference()
    substeps = morphenv.DEFAULT_SUBSTEPS

    def rust():
        return morphenv.simulate(case=2, controller="mmfac")

    def numpy():
        return ref.simulate_paper(case=2, controller="mmfac", substeps=substeps)

    rust(), numpy()  # warm-up (imports, caches)
    rust_times, numpy_times, ratios = [], [], []
    for _ in range(args.repeats):
        # Each NumPy run between ten Rust runs on either side: the ratio of the pair is what the
        # machine's drift (20 % or more within minutes here) cancels out of.
        around = [timed(rust) for _ in range(10)]
        numpy_times.append(timed(numpy))
        around += [timed(rust) for _ in range(10)]
        rust_times += around
        ratios.append(numpy_times[-1] / statistics.median(around))
    r, n = statistics.median(rust_times), statistics.median(numpy_times)
    steps = 3600
    print(f"paper episode, case 2, MMFAC + rudder loop, {steps} steps, RK4 substeps {substeps}; {platform.processor() or platform.machine()}")
    print("| implementation | median episode | steps/s | speed-up (median of repeats) |")
    print("|---|---|---|---|")
    print(f"| morphenv.simulate (Rust) | {r * 1e3:.2f} ms | {steps / r / 1e6:.2f} M | {statistics.median(ratios):.0f}x |")
    print(f"| tests/numpy_reference.py | {n * 1e3:.1f} ms | {steps / n / 1e3:.1f} k | 1x |")
    print(f"speed-up of each of the {len(ratios)} repeats: {', '.join(f'{x:.0f}x' for x in sorted(ratios))}")


if __name__ == "__main__":
    main()
