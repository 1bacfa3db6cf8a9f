"""A selection table: candidate configurations' ``morphenv benchmark`` results on a validation
suite, one row each (so no number of a choice is typed by hand).

    python benchmarks/candidates_table.py "shipped=runs/sel19/sac-S0" "ent 1e-3=runs/sel19/sac-S4"

Each argument is ``LABEL=DIR`` (DIR holding a benchmark's ``results.json``). A row gives the
``--algo-kwargs`` the candidate was run with, the IQM ratio to MMFAC (paper gains) of ATAE, ASE and
TEC with its 95 % CI over seeds, the failures per seed and the per-seed training wall clock.
"""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

from results_table import cell


def algo_kwargs(command: str) -> str:
    words = shlex.split(command)
    return words[words.index("--algo-kwargs") + 1] if "--algo-kwargs" in words else "{}"


def row(label: str, results: dict) -> str:
    agg = results["aggregate"]
    failures = "/".join(str(f) for f in results["failures"]["policy_per_seed"])
    walls = ", ".join(f"{s['train_wall_s']:.0f}" for s in results["per_seed"])
    return (
        f"| {label} | `{algo_kwargs(results['command'])}` | {results['seeds']} | {cell(agg, 'mmfac', 'atae')} | {cell(agg, 'mmfac', 'ase')} "
        f"| {cell(agg, 'mmfac', 'tec')} | {failures} of {results['suite']['episodes']} | {walls} s |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("candidates", nargs="+", help="LABEL=DIR")
    args = parser.parse_args()
    rows = []
    for spec in args.candidates:
        label, sep, directory = spec.partition("=")
        if not sep:
            raise SystemExit(f"{spec!r}: expected LABEL=DIR")
        results = json.loads((Path(directory) / "results.json").read_text())
        rows.append(row(label, results))
    suite = results["suite"]
    print(f"scored on {suite['name']}, {suite['episodes']} scenarios; ratios to MMFAC (paper gains), IQM over seeds [95 % CI]")
    print()
    print("| candidate | `--algo-kwargs` | seeds | ATAE / MMFAC | ASE / MMFAC | TEC / MMFAC | failures per seed | train wall per seed |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
