"""Is there headroom for a time-dependent gain schedule? A CMA-ES over a piecewise-constant
schedule of GainTuning-v2's action (``--pieces`` equal parts of the episode, centred on
``tuned-mmfac-v0``), minimising ATAE / MMFAC's plus 10 per unit of TEC ratio above 1.05 on
training scenarios, then scored on ``val-v0``'s first 50 beside the tuned constant. ATAE weights
late errors more than early ones; a fixed gain set cannot spend its effort where that weight is,
a schedule can.

    python benchmarks/schedule_probe.py --pieces 2
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from morphenv import _core, suites
from morphenv.envs import ACTION_DIMS, core_config
from morphenv.evaluation import evaluate_gains

ENV_KWARGS = {"gains": "tuned-mmfac-v0"}
DIM = ACTION_DIMS["morphenv/GainTuning-v2"]
DECISIONS = 360  # GainTuning-v2 steps in a 36 s episode


def fly(schedules: np.ndarray, seeds: list[int], pieces: int) -> np.ndarray:
    """``(C, S, 3)`` indices of each schedule on each scenario."""
    n_cand, n_scen = len(schedules), len(seeds)
    batch = _core.EnvBatch(core_config("gain_tuning", **ENV_KWARGS), num_envs=n_cand * n_scen, autoreset="same_step")
    batch.reset_each([s for _ in range(n_cand) for s in seeds])
    done = np.zeros(n_cand * n_scen, dtype=bool)
    indices = np.zeros((n_cand * n_scen, 3))
    step = 0
    while not done.all():
        piece = min(step * pieces // DECISIONS, pieces - 1)
        actions = np.repeat(schedules[:, piece * DIM : (piece + 1) * DIM], n_scen, axis=0).astype(np.float32)
        _, _, terminated, truncated = batch.step(actions)
        step += 1
        ended = (np.asarray(terminated) | np.asarray(truncated)) & ~done
        if ended.any():
            indices[ended] = np.asarray(batch.episode_indices())[ended]
        done |= ended
    return indices.reshape(n_cand, n_scen, 3)


def main() -> None:
    from cmaes import CMA

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pieces", type=int, default=2)
    parser.add_argument("--generations", type=int, default=25)
    parser.add_argument("--scenarios", type=int, default=24)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    train = [int(s) for s in rng.integers(0, 10**9, args.scenarios)]
    paper = evaluate_gains("mmfac", [None], suites.Suite("probe", "train", "schedule probe scenarios", seeds=train))
    paper_atae, paper_tec = np.asarray(paper.atae)[0].mean(), np.asarray(paper.tec)[0].mean()
    dim = DIM * args.pieces
    optimizer = CMA(mean=np.zeros(dim), sigma=0.2, bounds=np.tile([-1.0, 1.0], (dim, 1)), population_size=12, seed=0)
    t0 = time.time()
    for _ in range(args.generations):
        candidates = np.array([optimizer.ask() for _ in range(optimizer.population_size)])
        found = fly(candidates, train, args.pieces)
        atae = found[:, :, 1].mean(axis=1) / paper_atae
        tec = found[:, :, 2].mean(axis=1) / paper_tec
        optimizer.tell(list(zip(candidates, atae + 10 * np.maximum(0.0, tec - 1.05), strict=True)))
    val = suites.get("val-v0").head(50)
    base = evaluate_gains("mmfac", [None], val)
    found = fly(np.array([optimizer.mean]), [int(r.seed) for r in val.refs], args.pieces)[0]
    tuned = evaluate_gains("mmfac", ["tuned-mmfac-v0"], val)
    ratio = {k: lambda x, k=k: x / np.asarray(getattr(base, k))[0].mean() for k in ("atae", "tec")}
    print(f"{args.pieces}-piece schedule, {args.generations} generations x 12 on {args.scenarios} training scenarios ({time.time() - t0:.0f} s)")
    print(f"  val-v0[:50]: schedule ATAE {ratio['atae'](found[:, 1].mean()):.3f} TEC {ratio['tec'](found[:, 2].mean()):.3f} x MMFAC")
    tuned_atae, tuned_tec = ratio["atae"](np.asarray(tuned.atae)[0].mean()), ratio["tec"](np.asarray(tuned.tec)[0].mean())
    print(f"               tuned-mmfac-v0 ATAE {tuned_atae:.3f} TEC {tuned_tec:.3f} x MMFAC")


if __name__ == "__main__":
    main()
