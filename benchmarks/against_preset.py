"""A ``morphenv benchmark`` row's seeds against a gains preset on the row's own suite: each seed's
mean ATAE, ASE and TEC over the preset's (the same scenarios), and across seeds the IQM of those
ratios with its 95 % CI (``morphenv.confidence.iqm_ci``); the failures per seed beside the
preset's. For a preset the benchmark does not score beside (e.g. ``tuned-robust-mmfac-v0``).

    python benchmarks/against_preset.py runs/bench20-ppo-gaintuning-v3/results.json tuned-robust-mmfac-v0
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import morphenv
from morphenv import suites
from morphenv.confidence import iqm_ci

INDICES = ("atae", "ase", "tec")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results")
    parser.add_argument("preset")
    parser.add_argument("--controller", default="mmfac")
    args = parser.parse_args()
    results = json.loads(open(args.results).read())
    suite = suites.get(results["suite"]["name"])
    res = morphenv.evaluate_gains(args.controller, [morphenv.gains.resolve(args.preset)], suite)
    ok = ~np.asarray(res.failed[0], dtype=bool)
    preset = {k: float(np.mean(np.asarray(getattr(res, k)[0])[ok])) for k in INDICES}
    print(f"{args.preset} on {suite.name}: " + ", ".join(f"{k.upper()} {v:.6g}" for k, v in preset.items()) + f", failures {int((~ok).sum())}")
    ratios = {k: [s["means"][k] / preset[k] for s in results["per_seed"]] for k in INDICES}
    for s in results["per_seed"]:
        ratio = ", ".join(f"{k.upper()} {s['means'][k] / preset[k]:.4f}" for k in INDICES)
        print(f"  seed {s['seed']}: {ratio} x {args.preset}, failures {s['failures']}")
    for k in INDICES:
        c = iqm_ci(np.array(ratios[k]))
        print(f"  IQM {k.upper()} ratio over {len(ratios[k])} seeds: {c['iqm']:.4f} [{c['low']:.4f}, {c['high']:.4f}]")


if __name__ == "__main__":
    main()
