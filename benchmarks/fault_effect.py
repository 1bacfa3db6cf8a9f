"""What a fault does to the paper's MMFAC gains, tuned-mmfac-v0 and the robust preset
(tuned-robust-mmfac-v0): the ATAE and ASE of each on N scenarios with and without each fault at a
fixed onset, the paired differences (faulted minus nominal) with their bootstrap CIs
(``morphenv.confidence.paired_difference``) and the failures.

The faults are ``default-v0``'s (docs/conditions.md) at a fixed onset, each scenario flown with and
without it, so the difference is the fault's alone: an effectiveness fault on each channel at the
middle (0.55) and the low end (0.3) of default-v0's fraction range, and a disturbance fault at the
top of its ranges (scale 2, 20 N m on every channel) and, past them, at twice that (scale 4,
40 N m): how large a regime change the controllers notice.

Then (``--hardness N``, 0 to skip) how hard ``default-v0`` is: the same two gain sets on the
first N scenarios of ``test-v0`` and of ``test-dispersed-v0`` (ATAE mean and median, failures).

    python benchmarks/fault_effect.py --suite val-v0 --scenarios 60 --onset 10 --hardness 60
"""

from __future__ import annotations

import argparse

import numpy as np

import morphenv
from morphenv import suites
from morphenv.confidence import paired_difference
from morphenv.gains import GainSet


def faults(onset: float) -> dict[str, dict]:
    out = {}
    for fraction in (0.55, 0.3):
        for channel in ("roll", "yaw", "pitch"):
            out[f"effectiveness {channel} x{fraction}"] = {
                "effectiveness_fault": {"probability": 1.0, "channel": channel, "fraction": fraction, "onset": onset}
            }
    for scale, torque in ((2.0, 20.0), (4.0, 40.0)):
        out[f"disturbance x{scale:g} + {torque:g} N m"] = {
            "disturbance_fault": {"probability": 1.0, "onset": onset, "scale": scale, "torque": dict.fromkeys(("roll", "yaw", "pitch"), torque)}
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", default="val-v0")
    parser.add_argument("--scenarios", type=int, default=60)
    parser.add_argument("--onset", type=float, default=10.0, help="fault onset, s")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--hardness", type=int, default=60, help="scenarios of test-v0 / test-dispersed-v0 to fly (0: skip)")
    args = parser.parse_args()
    suite = suites.get(args.suite).head(args.scenarios)
    gain_sets = {"paper": GainSet.paper("mmfac"), **{name: morphenv.gains.resolve(name) for name in ("tuned-mmfac-v0", "tuned-robust-mmfac-v0")}}
    names = list(gain_sets)
    nominal = morphenv.evaluate_gains("mmfac", list(gain_sets.values()), suite, threads=args.threads)
    print(
        f"{suite.name}, onset {args.onset:g} s; ATAE mean (failures) nominal:",
        ", ".join(f"{n} {np.mean(nominal.atae[g]):.2f} ({int(np.sum(nominal.failed[g]))})" for g, n in enumerate(names)),
    )
    print(f"{'fault':<28} {'gains':<22} {'ATAE':>8} {'fail':>5} {'ATAE faulted - nominal [95% CI]':>34} {'ASE faulted / nominal - 1 [95% CI]':>38}")
    for label, dispersion in faults(args.onset).items():
        res = morphenv.evaluate_gains("mmfac", list(gain_sets.values()), suite, threads=args.threads, dispersion=dispersion)
        for g, n in enumerate(names):
            d = paired_difference(np.asarray(res.atae[g]), np.asarray(nominal.atae[g]))
            ci = f"{d['mean']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]"
            # ASE is a few 1e-3: its difference relative to the nominal mean, in per cent
            base = float(np.mean(nominal.ase[g]))
            e = paired_difference(np.asarray(res.ase[g]), np.asarray(nominal.ase[g]))
            ase_ci = f"{100 * e['mean'] / base:+.1f} % [{100 * e['low'] / base:+.1f}, {100 * e['high'] / base:+.1f}]"
            print(f"{label:<28} {n:<22} {np.mean(res.atae[g]):>8.2f} {int(np.sum(res.failed[g])):>5} {ci:>34} {ase_ci:>38}")
    if args.hardness:
        print(f"default-v0's hardness, first {args.hardness} scenarios:")
        for name in ("test-v0", "test-dispersed-v0"):
            held_out = suites.get(name).head(args.hardness)
            res = morphenv.evaluate_gains("mmfac", list(gain_sets.values()), held_out, threads=args.threads)
            for g, n in enumerate(names):
                atae = np.asarray(res.atae[g])
                fails = f"{int(np.sum(res.failed[g]))}/{len(atae)}"
                print(f"  {held_out.name:<24} {n:<22} ATAE mean {atae.mean():7.2f} median {np.median(atae):7.2f}  failures {fails}")


if __name__ == "__main__":
    main()
