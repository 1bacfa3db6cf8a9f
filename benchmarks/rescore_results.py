"""Re-scores finished ``morphenv benchmark`` results against today's baselines, without their
models (:func:`morphenv.benchmark.rescore_baselines`): for a change to a baseline, such as a
corrected paper gain, that leaves the policies as they were. Refuses results whose policies
diverged anywhere (those ratios need the models: re-run ``morphenv benchmark``).

    python benchmarks/rescore_results.py docs/results/ppo-gaintuning docs/results/ppo-residual

Prints, per folder, the headline ratios before and after.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from morphenv.benchmark import BASELINES, rescore_baselines_dir


def interval(a: dict) -> str:
    """``IQM [low, high]``; a single seed has no CI."""
    ci = "" if a["low"] is None else f" [{a['low']:.4f}, {a['high']:.4f}]"
    return f"{a['iqm']:.4f}{ci}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="+", type=Path)
    parser.add_argument("--threads", type=int, default=0)
    args = parser.parse_args()
    for folder in args.folders:
        before = json.loads((folder / "results.json").read_text())
        after = rescore_baselines_dir(folder, threads=args.threads)
        print(f"{folder}:")
        for b in BASELINES:
            for k in ("atae", "ase", "tec"):
                old, new = before["aggregate"][b][k], after["aggregate"][b][k]
                print(f"  {b:15s} {k:4s}  IQM {interval(old)} -> {interval(new)}")
            print(f"  {b:15s} verdict: {after['verdicts'][b]['line']}")


if __name__ == "__main__":
    main()
