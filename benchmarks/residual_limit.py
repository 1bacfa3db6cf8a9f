"""Measures what Residual's ``residual_limit`` allows, to justify its default.

Two things, on training scenarios (never the held-out suites):

1. MMFAC's own torque command: percentiles of ``|M_cmd|`` per channel (the residual's scale
   against the command it corrects);
2. for each limit, Residual-v2 under uniformly random residual actions (the exploration an
   agent starts with) and under the worst constant push (full residual against the error's
   sign): failures, and ATAE and TEC against the zero residual (MMFAC itself).

    python benchmarks/residual_limit.py --scenarios 40
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import morphenv
from morphenv import _core
from morphenv.envs import core_config

LIMITS = (10.0, 25.0, 50.0, 100.0, 200.0)


def fly(limit: float, seeds: list[int], policy: str, rng: np.random.Generator) -> dict[str, float]:
    batch = _core.EnvBatch(core_config("residual", residual_limit=limit), num_envs=len(seeds), autoreset="same_step")
    obs = batch.reset_each(seeds)
    done = np.zeros(len(seeds), dtype=bool)
    failed = np.zeros(len(seeds), dtype=bool)
    indices = np.zeros((len(seeds), 3))
    while not done.all():
        if policy == "zero":
            actions = np.zeros((len(seeds), 3), dtype=np.float32)
        elif policy == "random":
            actions = rng.uniform(-1, 1, (len(seeds), 3)).astype(np.float32)
        else:  # push: full residual along the error, the adversary of a small limit
            actions = -np.sign(obs[:, :3] + 1e-9).astype(np.float32)
        obs, _, terminated, truncated = batch.step(actions)
        ended = (np.asarray(terminated) | np.asarray(truncated)) & ~done
        if ended.any():
            final = np.asarray(batch.episode_indices())
            indices[ended] = final[ended]
            failed[ended] = np.asarray(terminated)[ended]
        done |= ended
    return {"failures": int(failed.sum()), "atae": float(indices[:, 1].mean()), "tec": float(indices[:, 2].mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios", type=int, default=40)
    parser.add_argument("--seed", type=int, default=123)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    seeds = [int(s) for s in rng.integers(0, 10**9, args.scenarios)]
    t0 = time.time()
    commands = np.concatenate([np.abs(np.column_stack([morphenv.simulate("random", seed=s).columns[f"M_cmd_{a}"] for a in "xyz"])) for s in seeds])
    print(f"MMFAC's |torque command| over {args.scenarios} training scenarios (N m), per channel roll, yaw, pitch:")
    for q in (50, 90, 99, 100):
        print(f"  p{q:<3} " + "  ".join(f"{v:7.1f}" for v in np.percentile(commands, q, axis=0)))
    zero = fly(LIMITS[0], seeds, "zero", rng)
    print(f"\nResidual-v2 against MMFAC (zero residual: ATAE {zero['atae']:.3f}, TEC {zero['tec']:.4f}, {zero['failures']} failures):")
    print(f"  {'limit':>6}  {'random: fail':>12}  {'ATAE x':>7}  {'TEC x':>6}  {'push: fail':>10}  {'ATAE x':>7}  {'TEC x':>6}")
    for limit in LIMITS:
        r = fly(limit, seeds, "random", rng)
        p = fly(limit, seeds, "push", rng)
        print(
            f"  {limit:6.0f}  {r['failures']:>12d}  {r['atae'] / zero['atae']:7.3f}  {r['tec'] / zero['tec']:6.3f}"
            f"  {p['failures']:>10d}  {p['atae'] / zero['atae']:7.3f}  {p['tec'] / zero['tec']:6.3f}"
        )
    print(f"\n{time.time() - t0:.1f} s")


if __name__ == "__main__":
    main()
