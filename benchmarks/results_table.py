"""The README's reference-results table, printed from ``morphenv benchmark`` results files (so
no number in it is typed by hand).

    python benchmarks/results_table.py docs/results/*/results.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def cell(aggregate: dict, baseline: str, index: str) -> str:
    a = aggregate[baseline][index]
    if a["iqm"] is None:
        return "n/a"
    ci = "" if a["low"] is None else f" [{a['low']:.3f}, {a['high']:.3f}]"
    return f"{a['iqm']:.3f}{ci}"


def row(results: dict) -> str:
    agg = results["aggregate"]
    failures = results["failures"]
    per_seed = "/".join(str(f) for f in failures["policy_per_seed"])
    steps = results["per_seed"][0]["num_timesteps"]
    budget = f"{steps:,} episodes" if results["algo"] == "constant" else f"{steps:,} steps"
    verdict = "beats MMFAC" if results["verdicts"]["mmfac"]["beats"] else "does not beat MMFAC"
    tuned = "; beats tuned" if results["verdicts"]["tuned-mmfac-v0"]["beats"] else ""
    return (
        f"| {results['env_id'].split('/')[-1]} | {results['algo']} | {results['seeds']} | {budget} | {results['wall_s'] / 60:.1f} min "
        f"| {cell(agg, 'mmfac', 'atae')} | {cell(agg, 'mmfac', 'ase')} | {cell(agg, 'mmfac', 'tec')} | {cell(agg, 'tuned-mmfac-v0', 'atae')} "
        f"| {per_seed} of {results['suite']['episodes']} | {verdict}{tuned} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", nargs="+", type=Path)
    args = parser.parse_args()
    print("| env | algo | seeds | per seed | wall clock | ATAE / MMFAC | ASE / MMFAC | TEC / MMFAC | ATAE / tuned MMFAC | failures per seed | verdict |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    commands = []
    for path in args.results:
        results = json.loads(path.read_text())
        print(row(results))
        commands.append(results["command"])
    print()
    for c in commands:
        print(f"    {c}")


if __name__ == "__main__":
    main()
