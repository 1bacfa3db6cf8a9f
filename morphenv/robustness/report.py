"""The statistics of a robustness study, computed from its results file (so a resumed study
reports exactly what an uninterrupted one does).

Per policy (and per grid cell):

- **success**: the count of runs meeting the requirement, its rate, and the one-sided 95 %
  Clopper-Pearson lower bound of the rate (:func:`morphenv.confidence.success_lower_bound`):
  "the requirement is met in at least this fraction of dispersed runs, at 95 % confidence";
- **percentiles** 0.135, 1, 5, 50, 95, 99, 99.865 of every index (ASE, ATAE, TEC, the peak
  attitude error per channel) over the runs that did not fail (a diverged run's indices describe
  its flight up to the divergence, not a score); the count they are over is beside them;
- **pairwise** (every pair of policies, on the same draws): McNemar's exact test on the paired
  success outcomes (:func:`morphenv.confidence.mcnemar`), and per index the paired bootstrap CI
  of the mean difference A - B over the runs where neither failed
  (:func:`morphenv.confidence.paired_difference`);
- **sensitivity** (:func:`sensitivity`): Spearman's rank correlation of each dispersed quantity
  with ATAE (runs that did not fail) and with the 0/1 failure outcome (all runs; Spearman with a
  binary variable, ties at their mean rank: a rank point-biserial correlation), with p-values;
- **delay margin** (a grid with a delay axis): per policy and value of the other axis, the
  largest delay such that it and every smaller delay of the grid have a success lower bound of
  at least 95 % (None when the smallest delay already falls short).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from morphenv import confidence
from morphenv.robustness.dispersions import Dispersions

__all__ = ["INDEX_COLUMNS", "MARGIN_LEVEL", "PERCENTILES", "Study", "delay_margins", "sensitivity", "summary"]

#: Percentiles of every index in the summary (0.135 / 99.865: the 3-sigma points of a normal).
PERCENTILES = (0.135, 1.0, 5.0, 50.0, 95.0, 99.0, 99.865)
#: The indices summarised per policy.
INDEX_COLUMNS = ("ase", "atae", "tec", "peak_error_roll", "peak_error_yaw", "peak_error_pitch")
PAIRED_INDICES = ("ase", "atae", "tec")
#: The success lower bound a delay must reach to lie inside the delay margin.
MARGIN_LEVEL = 0.95
CONFIDENCE = 0.95
SENSITIVITY_METHOD = (
    "Spearman rank correlation (scipy.stats.spearmanr) of each dispersed quantity with ATAE over the runs "
    "that did not fail, and with the 0/1 failure outcome over all runs (ties at mean ranks: a rank point-biserial correlation)"
)


@dataclass
class Study:
    """A finished study's rows (``table``: column -> array, rows in (cell, policy, run) order)."""

    labels: list[str]
    table: dict[str, np.ndarray]
    spec: Dispersions
    runs: int
    grid: list[tuple[str, list[float]]]
    dispersed: list[str]
    phases: list[str]

    def mask(self, policy: str, cell: int | None = None) -> np.ndarray:
        m = self.table["policy"] == policy
        if cell is not None:
            m &= self.table["cell"] == cell
        return m

    @property
    def cells(self) -> list[dict[str, float]]:
        import itertools

        return [dict(zip([n for n, _ in self.grid], v, strict=True)) for v in itertools.product(*(v for _, v in self.grid))] or [{}]


def plain(value: Any) -> Any:
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def policy_stats(study: Study, m: np.ndarray) -> dict[str, Any]:
    t = study.table
    n, k = int(m.sum()), int(t["success"][m].sum())
    failed = t["failed"][m]
    ok = m & ~t["failed"]
    names, counts = np.unique(t["termination"][m].astype(str), return_counts=True)
    out: dict[str, Any] = {
        "runs": n,
        "successes": k,
        "success_rate": k / n if n else None,
        "success_lower_bound": confidence.success_lower_bound(k, n, CONFIDENCE) if n else None,
        "failures": int(failed.sum()),
        "terminations": {str(a): int(b) for a, b in zip(names, counts, strict=True)},
        "percentiles_over": int(ok.sum()),
        "percentiles": {},
        "mean": {},
    }
    for c in INDEX_COLUMNS:
        x = t[c][ok]
        x = x[np.isfinite(x)]
        out["percentiles"][c] = {f"{p:g}": (float(np.percentile(x, p)) if x.size else None) for p in PERCENTILES}
        out["mean"][c] = float(x.mean()) if x.size else None
    return out


def pairwise(study: Study, n_resamples: int) -> list[dict[str, Any]]:
    t, out = study.table, []
    for a_i, a in enumerate(study.labels):
        for b in study.labels[a_i + 1 :]:
            ma, mb = study.mask(a), study.mask(b)
            both = ~t["failed"][ma] & ~t["failed"][mb]
            entry: dict[str, Any] = {
                "a": a,
                "b": b,
                "mcnemar_success": confidence.mcnemar(t["success"][ma], t["success"][mb]),
                "pairs_compared": int(both.sum()),
            }
            entry["difference_a_minus_b"] = {
                k: confidence.paired_difference(t[k][ma][both], t[k][mb][both], confidence=CONFIDENCE, n_resamples=n_resamples) for k in PAIRED_INDICES
            }
            out.append(entry)
    return out


def _spearman(x: np.ndarray, y: np.ndarray) -> tuple[float | None, float | None]:
    from scipy.stats import spearmanr

    if x.size < 3 or np.all(x == x[0]) or np.all(y == y[0]):
        return None, None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = spearmanr(x, y)
    return _finite(float(res.statistic)), _finite(float(res.pvalue))


def sensitivity(study: Study) -> list[dict[str, Any]]:
    """One row per policy and dispersed quantity (see the module docs), ranked by |rho| with ATAE."""
    t, rows = study.table, []
    for label in study.labels:
        m = study.mask(label)
        ok = m & ~t["failed"]
        mine = []
        for q in study.dispersed:
            rho_a, p_a = _spearman(t[q][ok], t["atae"][ok])
            rho_f, p_f = _spearman(t[q][m], t["failed"][m].astype(float))
            mine.append(
                {
                    "policy": label,
                    "quantity": q,
                    "spearman_atae": rho_a,
                    "p_atae": p_a,
                    "runs_atae": int(ok.sum()),
                    "spearman_failure": rho_f,
                    "p_failure": p_f,
                    "runs": int(m.sum()),
                }
            )
        mine.sort(key=lambda r: -abs(r["spearman_atae"] or 0.0))
        rows += mine
    return rows


def delay_axis(grid: Sequence[tuple[str, list[float]]]) -> tuple[int, int | None] | None:
    """(index of the grid's delay quantity, index of the other or None), None without a delay."""
    names = [n for n, _ in grid]
    for d in ("input_delay_steps", "delay_steps"):
        if d in names:
            i = names.index(d)
            return i, (1 - i if len(names) == 2 else None)
    return None


def delay_margins(study: Study, cells: Sequence[Mapping[str, Any]]) -> dict[str, Any] | None:
    axes = delay_axis(study.grid)
    if axes is None:
        return None
    d_i, o_i = axes
    d_name = study.grid[d_i][0]
    o_name = study.grid[o_i][0] if o_i is not None else None
    delays = sorted(study.grid[d_i][1])
    others = study.grid[o_i][1] if o_i is not None else [None]
    lb = {
        (c["values"][d_name], c["values"].get(o_name) if o_name else None, label): s["success_lower_bound"] for c in cells for label, s in c["policies"].items()
    }
    # a margin equal to the grid's largest delay is a lower bound of the margin: the grid did not reach the limit
    out: dict[str, Any] = {"delay": d_name, "by": o_name, "level": MARGIN_LEVEL, "largest_delay_flown": int(delays[-1]), "margins": {}}
    for label in study.labels:
        per = {}
        for o in others:
            margin = None
            for d in delays:
                if lb[(d, o, label)] >= MARGIN_LEVEL:
                    margin = int(d)
                else:
                    break
            per["all" if o is None else f"{o:g}"] = margin
        out["margins"][label] = per
    return out


def summary(study: Study, n_resamples: int = confidence.N_RESAMPLES) -> dict[str, Any]:
    """What ``summary.json`` holds (see the module docs)."""
    out: dict[str, Any] = {"runs_per_policy": study.runs, "confidence": CONFIDENCE, "percentiles_of": "runs that did not fail"}
    if not study.grid:
        out["policies"] = {label: policy_stats(study, study.mask(label)) for label in study.labels}
        out["pairwise"] = pairwise(study, n_resamples)
        out["sensitivity_method"] = SENSITIVITY_METHOD
        out["sensitivity"] = sensitivity(study)
        return out
    cells = []
    for c, values in enumerate(study.cells):
        cells.append({"cell": c, "values": values, "policies": {label: policy_stats(study, study.mask(label, c)) for label in study.labels}})
    out["grid"] = {"quantities": [n for n, _ in study.grid], "values": {n: v for n, v in study.grid}, "cells": cells}
    out["delay_margin"] = delay_margins(study, cells)
    return out


def _fmt(x: float | None, spec: str = ".4g") -> str:
    return "-" if x is None else format(x, spec)


def format_summary(summary: Mapping[str, Any], out: Any) -> str:
    """The summary as the command line prints it."""
    lines = [f"requirement: {summary.get('requirement')}"]
    if "policies" in summary:
        lines.append(f"{summary['runs_per_policy']} dispersed runs per policy")
        for label, s in summary["policies"].items():
            p = s["percentiles"]["atae"]
            lines.append(
                f"  {label:<20} success {s['successes']}/{s['runs']} = {s['success_rate']:.4f} (>= {s['success_lower_bound']:.4f} at 95 %), "
                f"failures {s['failures']}; ATAE median {_fmt(p['50'])}, 99.865 % {_fmt(p['99.865'])}"
            )
        for pair in summary["pairwise"]:
            m, d = pair["mcnemar_success"], pair["difference_a_minus_b"]["atae"]
            lines.append(
                f"  {pair['a']} vs {pair['b']}: McNemar p = {m['p']:.3g} ({m['a_only']} vs {m['b_only']} discordant), "
                f"ATAE difference {_fmt(d['mean'])} [{_fmt(d['low'])}, {_fmt(d['high'])}]"
            )
        if summary.get("sensitivity"):
            lines.append("  sensitivity (Spearman with ATAE, top 3 per policy):")
            for label in summary["policies"]:
                top = [r for r in summary["sensitivity"] if r["policy"] == label][:3]
                lines.append(f"    {label}: " + ", ".join(f"{r['quantity']} {_fmt(r['spearman_atae'], '+.2f')}" for r in top))
    else:
        g = summary["grid"]
        lines.append(f"grid {' x '.join(g['quantities'])}, {summary['runs_per_policy']} runs per policy and cell")
        for c in g["cells"]:
            cell = ", ".join(f"{k}={v:g}" for k, v in c["values"].items())
            parts = [f"{label} {s['success_rate']:.3f} (>= {s['success_lower_bound']:.3f})" for label, s in c["policies"].items()]
            lines.append(f"  {cell}: " + "; ".join(parts))
        dm = summary.get("delay_margin")
        if dm is not None:
            lines.append(f"delay margin ({dm['delay']}, success lower bound >= {dm['level']:g}):")
            for label, per in dm["margins"].items():
                lines.append(f"  {label}: " + ", ".join(f"{dm['by'] or 'all'}={k}: {v}" for k, v in per.items()))
    lines.append(f"wrote {out}: summary.json, provenance.json, " + ", ".join(summary.get("files", [])))
    return "\n".join(lines)
