"""Times one command in two checkouts of morphenv, alternating old and new, and says whether they
printed the same: for "a refactor changes nothing and is no slower", measured side by side.

Each checkout needs its built extension (``morphenv/_core*.so``); the command runs with the
checkout as the working directory and first on ``sys.path`` (``python -m morphenv ...`` imports
that checkout's package), under the same interpreter.

    python benchmarks/compare_checkouts.py --old /tmp/old --new . --repeats 3 -- \\
        -m morphenv score --policy docs/results/ppo-torque/seed-0 --suite test-v0 --json

Prints each run's wall and CPU seconds, the median of the per-round ratios new / old, and
whether every run printed the same standard output (``--ignore REGEX`` drops matching lines
first, e.g. wall clocks).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path


def run(checkout: Path, command: list[str]) -> tuple[float, float, str]:
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    before = os.times()
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, *command], cwd=checkout, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = os.times()
    if done.returncode:
        raise SystemExit(f"{checkout}: exit {done.returncode}\n{done.stderr[-2000:]}")
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    return wall, cpu, done.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", type=Path, required=True)
    parser.add_argument("--new", type=Path, required=True)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ignore", action="append", default=[], metavar="REGEX", help="drop output lines matching it before comparing")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="after --: the interpreter's arguments")
    args = parser.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    ignore = [re.compile(r) for r in args.ignore]

    def kept(text: str) -> str:
        return "\n".join(line for line in text.splitlines() if not any(r.search(line) for r in ignore))

    outputs, walls, cpus = set(), [], []
    for k in range(args.repeats):
        order = [("old", args.old), ("new", args.new)] if k % 2 == 0 else [("new", args.new), ("old", args.old)]
        times = {}
        for label, checkout in order:
            wall, cpu, out = run(checkout.resolve(), command)
            times[label] = (wall, cpu)
            outputs.add(kept(out))
            print(f"round {k}: {label} wall {wall:.2f} s, cpu {cpu:.2f} s", flush=True)
        walls.append(times["new"][0] / times["old"][0])
        cpus.append(times["new"][1] / times["old"][1])
    print(
        f"new / old, median of {args.repeats} rounds: wall {statistics.median(walls):.3f} ({', '.join(f'{r:.3f}' for r in walls)}), "
        f"cpu {statistics.median(cpus):.3f} ({', '.join(f'{r:.3f}' for r in cpus)})"
    )
    print("outputs: identical" if len(outputs) == 1 else f"outputs: {len(outputs)} different")


if __name__ == "__main__":
    main()
