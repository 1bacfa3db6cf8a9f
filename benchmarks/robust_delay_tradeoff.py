"""The price of a wider delay margin: MMFAC tuned as ``tuned-robust-mmfac-v0`` was (the same
command's settings), but on ``default-v0`` with the input delay drawn over 0-45 control steps
instead of 0-10, so that the delay margin the robustness grid measures can reach the paper gains'
45 steps. It writes a gains file to OUT (not a shipped preset); compare it with
``benchmarks/robust_presets.py``'s figures and a ``morphenv robustness --grid`` run.

    python benchmarks/robust_delay_tradeoff.py --out runs/robust-delay45 [--budget N] [--scenarios K]
"""

from __future__ import annotations

import argparse

from morphenv import conditions, suites
from morphenv.tuning.run import tune


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True)
    parser.add_argument("--budget", type=int, default=300_000)
    parser.add_argument("--scenarios", type=int, default=64)
    parser.add_argument("--delay-max", type=int, default=45)
    args = parser.parse_args()
    spec = dict(conditions.spec("default-v0"))
    spec["input_delay_steps"] = {"dist": "uniform", "low": 0, "high": args.delay_max}
    name = f"delay0-{args.delay_max}"
    options = {"dispersion": spec}
    what = f"under default-v0, input delay 0-{args.delay_max}"
    train = suites.Suite(f"train-{name}", "train", f"train-v0 {what}", seeds=suites.get("train-v0").seeds, options=options)
    val = suites.Suite(f"val-{name}", "val", f"val-v0 {what}", seeds=suites.get("val-v0").seeds, options=options)
    summary = tune(
        controller="mmfac",
        suite=train,
        scenarios=args.scenarios,
        budget=args.budget,
        val_suite=val,
        test_suite="test-dispersed-v0",
        out=args.out,
        progress=False,
        command=["python", "benchmarks/robust_delay_tradeoff.py", "--out", args.out, "--budget", str(args.budget)]
        + ["--scenarios", str(args.scenarios), "--delay-max", str(args.delay_max)],
    )
    print({k: summary[k] for k in ("val", "test") if k in summary})


if __name__ == "__main__":
    main()
