"""The figures of a robustness study (matplotlib, Agg canvas: no display needed, pyplot's global
state untouched), each written atomically:

- ``envelope.png`` (paper case): per channel the attitude error over time, per policy the median
  and the band between the 0.135 and 99.865 percentiles over the runs (1 and 99 with fewer than
  2000 runs, too few to place a 3-sigma point), NaN after a run's divergence ignored;
- ``histograms.png``: ASE, ATAE, TEC of the runs that did not fail, per policy;
- ``sensitivity.png`` and ``sensitivity.csv``: the rank correlations of
  :func:`morphenv.robustness.report.sensitivity`;
- ``grid_atae.png``, ``grid_success.png`` (a grid): per policy a heatmap of the median ATAE and
  of the success rate (its lower bound in each cell's label).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from morphenv._files import write_atomic
from morphenv.robustness import report

CHANNELS = ("roll", "yaw", "pitch")
#: Runs from which the envelope shows the 3-sigma (0.135 / 99.865) percentiles.
ENVELOPE_3SIGMA_RUNS = 2000


def _figure(rows: int, cols: int, w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w * cols, h * rows), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def envelope(times: np.ndarray, errors: dict[str, np.ndarray], runs: int) -> bytes:
    lo, hi = (0.135, 99.865) if runs >= ENVELOPE_3SIGMA_RUNS else (1.0, 99.0)
    fig, axes = _figure(3, 1, 8.0, 2.4)
    for ch, ax in enumerate(axes[:, 0]):
        for k, (label, err) in enumerate(errors.items()):
            e = np.degrees(err[:, : len(times), ch].astype(np.float64))
            with np.errstate(all="ignore"):
                import warnings

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # all-NaN columns late in a diverged set
                    p = np.nanpercentile(e, [lo, 50.0, hi], axis=0)
            color = f"C{k}"
            ax.fill_between(times, p[0], p[2], color=color, alpha=0.25, linewidth=0)
            ax.plot(times, p[1], color=color, linewidth=1.0, label=f"{label} (median, {lo:g}-{hi:g} %)")
        ax.set_ylabel(f"{CHANNELS[ch]} error, deg")
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_title(f"attitude error envelope, {runs} dispersed runs per policy")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("t, s")
    return _png(fig)


def histograms(study: report.Study) -> bytes:
    t = study.table
    fig, axes = _figure(1, 3, 4.0, 3.2)
    for ax, index in zip(axes[0], ("ase", "atae", "tec"), strict=True):
        for k, label in enumerate(study.labels):
            m = study.mask(label) & ~t["failed"]
            x = t[index][m]
            x = x[np.isfinite(x)]
            if x.size:
                ax.hist(x, bins=40, histtype="step", color=f"C{k}", label=f"{label} ({x.size})")
        ax.set_xlabel(index.upper())
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("runs")
    axes[0, 0].legend(fontsize=7)
    return _png(fig)


def sensitivity_png(rows: list[dict[str, Any]], labels: list[str]) -> bytes:
    fig, axes = _figure(1, len(labels), 4.5, 0.5 + 0.28 * max(1, len({r["quantity"] for r in rows})))
    for ax, label in zip(axes[0], labels, strict=True):
        mine = [r for r in rows if r["policy"] == label]
        y = np.arange(len(mine))
        ax.barh(y - 0.2, [r["spearman_atae"] or 0.0 for r in mine], height=0.4, label="with ATAE")
        ax.barh(y + 0.2, [r["spearman_failure"] or 0.0 for r in mine], height=0.4, label="with failure")
        ax.set_yticks(y, [r["quantity"] for r in mine], fontsize=7)
        ax.invert_yaxis()
        ax.axvline(0.0, color="k", linewidth=0.5)
        ax.set_xlim(-1, 1)
        ax.set_xlabel("Spearman rho")
        ax.set_title(label, fontsize=9)
    axes[0, 0].legend(fontsize=7)
    return _png(fig)


def sensitivity_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    cols = ["policy", "quantity", "spearman_atae", "p_atae", "runs_atae", "spearman_failure", "p_failure", "runs", "method"]
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else r[c] for c in cols[:-1]] + [report.SENSITIVITY_METHOD])
    return buf.getvalue()


def grid_heatmap(study: report.Study, cells: list[dict[str, Any]], what: str) -> bytes:
    names = [n for n, _ in study.grid]
    ys = study.grid[0][1]
    xs = study.grid[1][1] if len(names) == 2 else [0.0]
    # Two policies a row: one row of four made every cell's numbers unreadably small.
    cols = min(2, len(study.labels))
    rows = -(-len(study.labels) // cols)
    fig, axes = _figure(rows, cols, 0.9 * len(xs) + 2.0, 0.6 * len(ys) + 1.6)
    for ax in axes.flat[len(study.labels) :]:
        ax.set_axis_off()
    for ax, label in zip(axes.flat, study.labels, strict=False):
        z = np.full((len(ys), len(xs)), np.nan)
        text = [["" for _ in xs] for _ in ys]
        for c in cells:
            v = c["values"]
            i, j = ys.index(v[names[0]]), (xs.index(v[names[1]]) if len(names) == 2 else 0)
            s = c["policies"][label]
            if what == "success":
                z[i, j] = s["success_rate"]
                text[i][j] = f"{s['success_rate']:.2f}\n>={s['success_lower_bound']:.2f}"
            else:
                med = s["percentiles"]["atae"]["50"]
                z[i, j] = np.nan if med is None else med
                text[i][j] = "-" if med is None else f"{med:.3g}"
        im = ax.imshow(
            z,
            origin="lower",
            aspect="auto",
            cmap="viridis" if what == "success" else "magma_r",
            vmin=0 if what == "success" else None,
            vmax=1 if what == "success" else None,
        )
        for i in range(len(ys)):
            for j in range(len(xs)):
                ax.text(j, i, text[i][j], ha="center", va="center", fontsize=8, color="k", bbox={"facecolor": "w", "alpha": 0.6, "linewidth": 0, "pad": 1})
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        ax.set_ylabel(names[0])
        if len(names) == 2:
            ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
            ax.set_xlabel(names[1])
        else:
            ax.set_xticks([])
        ax.set_title(f"{label}: {'success rate (lower bound)' if what == 'success' else 'median ATAE'}", fontsize=8)
        fig.colorbar(im, ax=ax)
    return _png(fig)


def write_all(study: report.Study, out: Path, errors: tuple[np.ndarray, dict[str, np.ndarray]] | None, summary: dict[str, Any] | None = None) -> list[str]:
    """Writes the study's figures (and ``sensitivity.csv``) into ``out``; returns their names."""
    written = []

    def put(name: str, data: bytes | str) -> None:
        write_atomic(out / name, data)
        written.append(name)

    if study.grid:
        cells = summary["grid"]["cells"] if summary is not None else report.summary(study)["grid"]["cells"]
        put("grid_atae.png", grid_heatmap(study, cells, "atae"))
        put("grid_success.png", grid_heatmap(study, cells, "success"))
        return written
    if errors is not None:
        times, per = errors
        put("envelope.png", envelope(times, per, study.runs))
    put("histograms.png", histograms(study))
    rows = summary["sensitivity"] if summary is not None else report.sensitivity(study)
    put("sensitivity.csv", sensitivity_csv(rows))
    if rows:
        put("sensitivity.png", sensitivity_png(rows, study.labels))
    return written
