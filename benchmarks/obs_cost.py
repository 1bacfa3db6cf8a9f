"""What the v3 observation costs the batch step, in instructions (callgrind): exact where
wall-clock timings on a shared 2-core machine swing by tens of percent.

    python benchmarks/obs_cost.py [--old /path/to/old/checkout] [--num-envs 64] [--steps 300]

Runs ``rust/morphenv-core/examples/batch_throughput`` (built with ``cargo build --release -p
morphenv-core --example batch_throughput`` in each checkout) under ``valgrind --tool=callgrind``
for each configuration, once with ``--steps STEPS`` and once with ``--steps 0``; the difference
over ``num_envs * STEPS`` is the steady-state cost of one env step (zero actions, one thread,
NextStep autoreset, the default random scenarios). ``--old`` adds the old checkout's binary with
its defaults (v2's observation, as the new one's ``blind``) for the before/after of the v2 path.
Prints instructions per env step and each one's ratio to the new checkout's ``blind`` of its kind.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BINARY = Path("target/release/examples/batch_throughput")
CONFIGS = [
    ("torque", []),
    ("torque", ["--observation", "adaptive"]),
    ("torque", ["--observation", "adaptive", "--history", "4"]),
    ("residual", []),
    ("residual", ["--observation", "adaptive"]),
    ("residual", ["--observation", "adaptive", "--history", "4"]),
    ("gain_tuning", []),
    ("gain_tuning", ["--observation", "adaptive"]),
]


def instructions(binary: Path, args: list[str]) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(binary), *args], check=True, capture_output=True)
        summary = re.search(r"^summary: (\d+)", out.read_text(), re.MULTILINE)
        assert summary is not None, "callgrind wrote no summary"
        return int(summary.group(1))


def per_env_step(binary: Path, kind: str, extra: list[str], num_envs: int, steps: int) -> float:
    base = [str(num_envs), "--threads", "1", "--kind", kind, *extra, "--steps"]
    return (instructions(binary, [*base, str(steps)]) - instructions(binary, [*base, "0"])) / (num_envs * steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, help="an older checkout, its batch_throughput built")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    rows = []
    blind: dict[str, float] = {}
    for kind, extra in CONFIGS:
        if args.old is not None and not extra:
            old = per_env_step(args.old / BINARY, kind, [], args.num_envs, args.steps)
            rows.append((f"old {kind}", kind, old))
        cost = per_env_step(ROOT / BINARY, kind, extra, args.num_envs, args.steps)
        if not extra:
            blind[kind] = cost
        rows.append((f"new {kind} {' '.join(extra) or '(blind, history 1)'}", kind, cost))
    print(f"instructions per env step: num_envs {args.num_envs}, {args.steps} steps, zero actions, threads 1")
    for label, kind, cost in rows:
        print(f"{label:<58} {cost:>12.1f}   x{cost / blind[kind]:.4f} of new blind")


if __name__ == "__main__":
    main()
