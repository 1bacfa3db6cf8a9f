"""Learning per minute: a reference row's ``morphenv benchmark`` results before and after a change
of configuration, side by side: the IQM ratio (with its 95 % CI over seeds) against the row's
reference baseline on each index, and each seed's training wall clock (``train_wall_s``:
collection, updates and the periodic evaluations, what ``morphenv train`` reports as ``wall_s``).

    python benchmarks/learning_per_minute.py OLD/results.json NEW/results.json [OLD2 NEW2 ...]
    python benchmarks/learning_per_minute.py e4410fa:docs/results/ppo-residual/results.json docs/results/ppo-residual/results.json

A file given as ``COMMIT:PATH`` is read from git (``git show COMMIT:PATH``): the results a
reference row had at that commit.

It checks issue 19's criterion per pair: at the same ``n_timesteps``, the new IQM ratio's CI upper
bound at most the old IQM + 0.01 on each index where lower is better (ATAE, ASE), in at most a
third of the old per-seed wall clock (compared on the median seed and on the slowest seed); and
it says whether the new IQM is below the old one with the two CIs apart ("improves").
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MARGIN = 0.01
WALL_FRACTION = 1 / 3
INDICES = ("atae", "ase")


def read(spec: str) -> dict:
    """A results.json by path, or as ``COMMIT:PATH`` from git."""
    if not Path(spec).exists() and ":" in spec:
        text = subprocess.run(["git", "show", spec], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    else:
        text = Path(spec).read_text()
    return json.loads(text)


def walls(results: dict) -> list[float]:
    return [float(s["train_wall_s"]) for s in results["per_seed"]]


def fmt(value: float | None) -> str:
    """A ratio; None where the IQM is not finite (seeds whose policies diverged everywhere)."""
    return "inf" if value is None else f"{value:.3f}"


def compare(old: dict, new: dict, baseline: str) -> list[str]:
    lines = []
    name = f"{new['env_id'].split('/')[-1]} {new['algo']}"
    steps = (old["per_seed"][0]["num_timesteps"], new["per_seed"][0]["num_timesteps"])
    lines.append(f"{name}: {old['seeds']} old seeds, {new['seeds']} new; steps per seed {steps[0]:,} and {steps[1]:,}; ratios to {baseline}")
    ok = True
    for index in INDICES:
        o, n = old["aggregate"][baseline][index], new["aggregate"][baseline][index]
        within = n["high"] is not None and o["iqm"] is not None and n["high"] <= o["iqm"] + MARGIN
        improves = n["high"] is not None and o["low"] is not None and n["high"] < o["low"]
        ok &= within
        lines.append(
            f"  {index.upper():<4} old {fmt(o['iqm'])} [{fmt(o['low'])}, {fmt(o['high'])}]  new {fmt(n['iqm'])} [{fmt(n['low'])}, {fmt(n['high'])}]"
            f"  new upper <= old + {MARGIN}: {'yes' if within else 'NO'}{'; improves (CIs apart)' if improves else ''}"
        )
    wo, wn = walls(old), walls(new)
    median_ratio = statistics.median(wn) / statistics.median(wo)
    slowest_ratio = max(wn) / max(wo)
    fast = median_ratio <= WALL_FRACTION and slowest_ratio <= WALL_FRACTION
    ok &= fast
    lines.append(f"  wall per seed old {', '.join(f'{w:.0f}' for w in wo)} s; new {', '.join(f'{w:.0f}' for w in wn)} s")
    lines.append(f"  new / old: median seed {median_ratio:.3f}, slowest seed {slowest_ratio:.3f} (at most {WALL_FRACTION:.3f}: {'yes' if fast else 'NO'})")
    failures = (old["failures"]["policy_per_seed"], new["failures"]["policy_per_seed"])
    lines.append(f"  failures per seed old {failures[0]}, new {failures[1]} of {new['suite']['episodes']}")
    lines.append(f"  criterion: {'met' if ok else 'NOT met'}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("pairs", nargs="+", help="OLD NEW results.json pairs (a path, or COMMIT:PATH)")
    parser.add_argument("--baseline", default=None, help="the baseline of the ratios (default each file's reference)")
    args = parser.parse_args()
    if len(args.pairs) % 2:
        raise SystemExit("give results.json files in OLD NEW pairs")
    for old_path, new_path in zip(args.pairs[::2], args.pairs[1::2], strict=True):
        old, new = read(old_path), read(new_path)
        if old["env_id"] != new["env_id"] or old["algo"] != new["algo"] or old["suite"]["fingerprint"] != new["suite"]["fingerprint"]:
            raise SystemExit(f"{old_path} and {new_path} are not the same row (env, algo, suite)")
        for line in compare(old, new, args.baseline or new["reference"]):
            print(line)
        print()


if __name__ == "__main__":
    main()
