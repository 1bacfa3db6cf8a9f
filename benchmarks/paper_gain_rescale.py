"""The factor by which a ratio "x / MMFAC's" measured before Table 3's yaw lambda was corrected
(1.2e-10 -> 2e-11) moves when re-scored against the corrected paper gains on the same scenarios:
``old MMFAC mean / new MMFAC mean`` per index. A ratio whose numerator does not fly the paper's
MMFAC gains (a tuned gain set, a learned policy) is re-scored exactly by multiplying by it.

    python benchmarks/paper_gain_rescale.py --suite val-v0 --scenarios 30 50 --ratios 0.642,1.049
"""

from __future__ import annotations

import argparse

import numpy as np

import morphenv
from morphenv import suites
from morphenv.gains import GainSet

OLD = GainSet.from_overrides({"mmfac": {"yaw": {"lam": 1.2e-10}}}, controller="mmfac")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", default="val-v0")
    parser.add_argument("--scenarios", type=int, nargs="+", default=[30, 50])
    parser.add_argument("--ratios", nargs="*", default=[], help="ATAE,TEC pairs measured against the old MMFAC, to re-score")
    args = parser.parse_args()
    for n in args.scenarios:
        suite = suites.get(args.suite).head(n)
        res = morphenv.evaluate_gains("mmfac", [OLD, GainSet.paper("mmfac")], suite)
        assert not np.asarray(res.failed).any()
        f = {k: float(np.asarray(getattr(res, k))[0].mean() / np.asarray(getattr(res, k))[1].mean()) for k in ("atae", "ase", "tec")}
        print(f"{args.suite}[:{n}]: old / new MMFAC mean: ATAE {f['atae']:.5f}, ASE {f['ase']:.5f}, TEC {f['tec']:.5f}")
        for pair in args.ratios:
            atae, tec = (float(v) for v in pair.split(","))
            print(f"  ATAE {atae:.3f} -> {atae * f['atae']:.3f}, TEC {tec:.3f} -> {tec * f['tec']:.3f}")


if __name__ == "__main__":
    main()
