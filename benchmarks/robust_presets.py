"""The robust presets against the paper's gains, on the dispersed and the nominal test suites.

For each controller (MMFAC, PD-MFAC): the paper gains, the nominal preset (``tuned-*-v0``) and the
robust one (``tuned-robust-*-v0``, tuned on ``train-dispersed-v0``) fly ``test-dispersed-v0`` and
its nominal twin ``test-v0`` (the same 300 scenario seeds without the conditions). Printed:

- each gain set's mean ATAE, ASE, TEC and failures on each suite;
- the paired difference of the robust preset minus the paper gains, ATAE and ASE, per scenario,
  with its 95 % bootstrap CI (``morphenv.confidence.paired_difference``) on the scenarios neither
  diverged on: on the dispersed suite, the gain of robustness; on the nominal one, its price;
- the robust preset's mean TEC on the dispersed suite over the paper gains' mean TEC on the
  nominal twin: the acceptance's effort limit (at most 1.05);
- the paper's comparison anew: robust MMFAC minus robust PD-MFAC, paired, on both suites.

- with ``--grid DIR`` (a ``morphenv robustness --grid`` study of the paper gains and the robust
  preset), per cell the paired ATAE difference robust minus paper on the runs neither diverged on,
  its 95 % bootstrap CI, and whether it lies below 0 where the paper's success lower bound is at
  least 95 %; then the delay margins the study found.

    python benchmarks/robust_presets.py [--scenarios N] [--threads T] [--grid DIR] [--grid-only]
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

import morphenv
from morphenv import suites
from morphenv.confidence import paired_difference
from morphenv.gains import GainSet

CONTROLLERS = ("mmfac", "pd-mfac")
SUITES = ("test-dispersed-v0", "test-v0")


def gain_sets(controller: str) -> dict[str, GainSet]:
    return {
        "paper": GainSet.paper(controller),
        f"tuned-{controller}-v0": morphenv.gains.resolve(f"tuned-{controller}-v0"),
        f"tuned-robust-{controller}-v0": morphenv.gains.resolve(f"tuned-robust-{controller}-v0"),
    }


def ci(d: dict) -> str:
    return f"{d['mean']:+.4g} [{d['low']:+.4g}, {d['high']:+.4g}] (n {d['n']})"


def paired(a, b, index: str) -> str:
    """``a - b`` on ``index`` over the scenarios neither run diverged on."""
    ok = ~(np.asarray(a.failed[0], dtype=bool) | np.asarray(b.failed[0], dtype=bool))
    return ci(paired_difference(np.asarray(getattr(a, index)[0])[ok], np.asarray(getattr(b, index)[0])[ok]))


def grid_report(study: Path, robust: str = "tuned-robust-mmfac-v0", paper: str = "mmfac") -> None:
    """The grid's cells: robust minus paper ATAE, paired by run, where the paper holds."""
    summary = json.loads((study / "summary.json").read_text())
    atae: dict[tuple[int, str], dict[int, float]] = defaultdict(dict)
    with open(study / "grid.csv", newline="") as f:
        for row in csv.DictReader(f):
            if row["termination"] == "none":
                atae[(int(row["cell"]), row["policy"])][int(row["run"])] = float(row["atae"])
    print(f"grid {study}: {robust} - {paper}, ATAE paired by run (runs neither diverged on)")
    held = below = 0
    for cell in summary["grid"]["cells"]:
        k, values = cell["cell"], cell["values"]
        lb = cell["policies"][paper]["success_lower_bound"]
        a, b = atae[(k, robust)], atae[(k, paper)]
        both = sorted(set(a) & set(b))
        label = ", ".join(f"{n}={v:g}" for n, v in values.items())
        counted = lb >= 0.95
        held += counted
        success = f"paper success >= {lb:.3f}, robust {cell['policies'][robust]['success_lower_bound']:.3f}"
        if len(both) < 2:
            print(f"  {label:<40} {success}; fewer than 2 runs both succeed{'  NOT below 0' if counted else ''}")
            continue
        d = paired_difference(np.array([a[r] for r in both]), np.array([b[r] for r in both]))
        verdict = ""
        if counted:
            below += d["high"] < 0
            verdict = "below 0" if d["high"] < 0 else "NOT below 0"
        print(f"  {label:<40} {success}  {ci(d)}  {verdict}")
    print(f"  cells where the paper's success lower bound >= 0.95: {held}; the robust preset's CI below 0 in {below}")
    print(f"  delay margins: {json.dumps(summary.get('delay_margin'))}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios", type=int, default=300, help="the suites' first N scenarios (default all 300)")
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--grid", type=Path, default=None, help="a morphenv robustness --grid output directory")
    parser.add_argument("--grid-only", action="store_true", help="only the grid's report")
    args = parser.parse_args()
    if args.grid is not None:
        grid_report(args.grid)
        if args.grid_only:
            return
    results: dict[tuple[str, str, str], object] = {}
    for controller in CONTROLLERS:
        sets = gain_sets(controller)
        print(f"{controller}:")
        for name in SUITES:
            suite = suites.get(name).head(args.scenarios)
            for label, gains in sets.items():
                res = morphenv.evaluate_gains(controller, [gains], suite, threads=args.threads)
                results[(controller, label, name)] = res
                fails = int(np.sum(res.failed[0]))
                print(
                    f"  {name:<18} {label:<24} ATAE {np.mean(res.atae[0]):8.3f}  ASE {np.mean(res.ase[0]):.6f}  "
                    f"TEC {np.mean(res.tec[0]):.4f}  failures {fails}/{len(suite)}"
                )
        robust, paper = f"tuned-robust-{controller}-v0", "paper"
        for name, what in (("test-dispersed-v0", "gain under the conditions"), ("test-v0", "price on the nominal suite")):
            a, b = results[(controller, robust, name)], results[(controller, paper, name)]
            print(f"  {robust} - paper on {name} ({what}): ATAE {paired(a, b, 'atae')}; ASE {paired(a, b, 'ase')}")
        tec_ratio = float(np.mean(results[(controller, robust, "test-dispersed-v0")].tec[0]) / np.mean(results[(controller, paper, "test-v0")].tec[0]))
        print(f"  {robust}'s TEC on test-dispersed-v0 / the paper gains' on the nominal twin test-v0: {tec_ratio:.4f} (at most 1.05)")
    print("the paper's comparison anew, tuned-robust-mmfac-v0 - tuned-robust-pd-mfac-v0:")
    for name in SUITES:
        a, b = results[("mmfac", "tuned-robust-mmfac-v0", name)], results[("pd-mfac", "tuned-robust-pd-mfac-v0", name)]
        print(f"  {name:<18} ATAE {paired(a, b, 'atae')}; ASE {paired(a, b, 'ase')}")


if __name__ == "__main__":
    main()
