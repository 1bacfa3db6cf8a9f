"""Figures of the paper scenario, like the paper's Figures 3-10, as PNG, PDF or SVG files.

:func:`plot_paper` takes ``{(case, controller): Trajectory}`` (e.g.
``morphenv.paper.evaluate_paper().trajectories``) and writes, per case present (``EXT`` is the
format: ``png``, ``pdf`` or ``svg``); :func:`paper_figures` returns the same figures unsaved:

================================ ==========================================================
file                             what it shows (paper figure)
================================ ==========================================================
``case{N}_attitude.EXT``         reference (grey, dashed) and actual roll, yaw, pitch, deg (5, 8)
``case{N}_error.EXT``            attitude error ``|reference - actual|`` per channel, deg, log scale
``case{N}_torque.EXT``           torque commands M_cmd per channel with the torque limit, N m (6, 9)
``case{N}_rudder.EXT``           rudder deflections per channel with the deflection limit, deg (7, 10)
``case{N}_disturbance.EXT``      disturbance torques d per channel, N m (case 2 only)
``phases.EXT``                   span ratio and desired attitude per phase (3, 4), once
================================ ==========================================================

Every channel figure has one panel per channel in body-axis order x, y, z (roll, yaw, pitch), the
phase letters A-E along the top and the phase boundaries as dotted lines. A panel's y-range is set
by the data from :data:`START_TRANSIENT` on (and the references); the start-up transient from the
initial attitude joins it only if it widens it by :data:`TRANSIENT_WIDENING` at most, else it
leaves the axes and the panel's top-right note says how far it goes. The limits are drawn as
dash-dotted red lines; one outside the data's range is named in that note instead of stretching
the scale. The legend sits below the panels, never over the data. Columns are read by name, so
their order does not matter. ``docs/figures.md`` explains what the figures show, including the
one-step jump of MMFAC's yaw torque between t = 33.94 s and 33.95 s in Case 2.

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas, so nothing
needs a display and pyplot's global backend is left untouched. matplotlib is imported only when a
figure is drawn (0.6 s), so the CLI can read :data:`FORMATS` and :data:`DPI_RANGE` from here.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from morphenv import _core, control
from morphenv._checks import check_int
from morphenv.errors import ParameterError
from morphenv.paper import CONTROLLER_LABELS, PHASES, VEHICLE
from morphenv.trajectory import Trajectory

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: File formats :func:`plot_paper` writes.
FORMATS = ("png", "pdf", "svg")
#: Default resolution, dots per inch (raster formats; the vector formats' embedded rasters).
DPI = 150
#: Valid resolutions, inclusive: below, text is unreadable; above, a PNG needs gigabytes.
DPI_RANGE = (20, 1200)
#: Seconds from the start whose data do not set a panel's y-range: the start-up transient from the
#: initial attitude (5 deg off the reference) would otherwise flatten everything after it...
START_TRANSIENT = 1.0
#: ...unless including them widens the range by this factor at most (then they are shown whole).
TRANSIENT_WIDENING = 1.5

STYLE = {"mmfac": {"color": "tab:blue", "lw": 1.3}, "pd-mfac": {"color": "tab:orange", "lw": 1.3}}
#: Drawn under the controllers' curves, so a curve that tracks it is not hidden by it.
REF_STYLE = {"color": "0.45", "ls": (0, (4, 2)), "lw": 1.1, "zorder": 1.8}
LIMIT_STYLE = {"color": "tab:red", "ls": (0, (6, 2, 1, 2)), "lw": 1.0, "zorder": 1.6}
#: Channel panels, body axes x, y, z: (attitude column, axis suffix of the torque columns, name).
ROWS = (("gamma", "x", "roll"), ("psi", "y", "yaw"), ("phi", "z", "pitch"))
GREEK = {"phi": "\\varphi", "psi": "\\psi", "gamma": "\\gamma"}
CASE_TITLE = {1: "Case 1 (no disturbance)", 2: "Case 2 (eq. 43 disturbance torques)"}
#: (case, figure kind) -> the paper's figure number
PAPER_FIGURE = {
    (1, "attitude"): 5,
    (1, "torque"): 6,
    (1, "rudder"): 7,
    (2, "attitude"): 8,
    (2, "torque"): 9,
    (2, "rudder"): 10,
}
#: the paper's eq. 43, per torque axis
EQ43 = {"x": "1.5 (1 + \\sin(\\pi t / 2))", "y": "10 (1 + \\sin(\\pi t / 2))", "z": "10 (1 + \\sin(\\pi t / 2))"}
KIND_TITLE = {
    "attitude": "attitude tracking",
    "error": "attitude error |reference - actual|",
    "torque": "torque commands",
    "rudder": "rudder deflections",
}
#: the gains loop of each controller, as simulate's ``gains`` override spells it


def check_format(fmt: str) -> str:
    """``fmt`` if it is one of :data:`FORMATS`, else :class:`ParameterError` naming ``format``."""
    if fmt not in FORMATS:
        raise ParameterError(f"unknown format {fmt!r}: valid formats are {', '.join(FORMATS)}")
    return fmt


def check_dpi(dpi: int) -> int:
    """``dpi`` if it is an int in :data:`DPI_RANGE`, else :class:`ParameterError` naming ``dpi``."""
    return check_int("dpi", dpi, *DPI_RANGE)


# --------------------------------------------------------------------------------------------
# limits in force


def _overrides(tr: Trajectory) -> dict:
    return tr.meta.get("overrides") or {}


def torque_limit(tr: Trajectory, channel: str) -> float:
    """The attitude controller's torque limit ``u_max`` (N m) for ``channel`` in run ``tr``: a
    limit of the controller config, not a gain, so the paper's (200 N m) in every run."""
    return float(_core.TORQUE_LIMIT)


def rudder_limit(tr: Trajectory, channel: str) -> float:
    """The rudder deflection limit (rad) of run ``tr``: the ``rudder_limit`` override, else the
    rudder loop's default ``delta_max``."""
    limit = _overrides(tr).get("rudder_limit")
    return float(limit) if limit is not None else float(control.RudderMfac.paper(channel).params["delta_max"])


# --------------------------------------------------------------------------------------------
# axes helpers


def _phase_marks(ax, letters: bool = False) -> None:
    """Dotted lines at the phase boundaries; with ``letters``, the phase letters along the top (a
    secondary axis, so the layout makes room for them)."""
    for p in PHASES[1:]:
        ax.axvline(p.start, color="0.7", lw=0.8, ls=":", zorder=0)
    if letters:
        top = ax.secondary_xaxis("top")
        top.set_xticks([(p.start + p.end) / 2 for p in PHASES], [p.name for p in PHASES])
        top.tick_params(length=0, labelsize=9, labelcolor="0.3", pad=2)


def _padded(lo: float, hi: float, pad: float = 0.06) -> tuple[float, float]:
    span = hi - lo
    if span <= 0:
        span = max(abs(hi), 1.0) * 0.1
    return lo - pad * span, hi + pad * span


def _after_transient(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    return y[t >= START_TRANSIENT]


def _note(ax, parts: Sequence[str]) -> None:
    if parts:
        ax.set_title("off scale: " + "; ".join(parts), loc="right", fontsize=7.5, color="0.3", pad=3)


def _transient_note(curves: Sequence[tuple[np.ndarray, np.ndarray]], lo: float, hi: float, unit: str) -> list[str]:
    """How far the start-up transient leaves [lo, hi], if it does."""
    early = [y[t < START_TRANSIENT] for t, y in curves]
    early = np.concatenate(early) if early else np.empty(0)
    parts = []
    if early.size and early.max() > hi:
        parts.append(f"t < {START_TRANSIENT:g} s up to {early.max():.3g}{unit}")
    if early.size and early.min() < lo:
        parts.append(f"t < {START_TRANSIENT:g} s down to {early.min():.3g}{unit}")
    return parts


def _linear_panel(ax, curves, limits: Sequence[float], unit: str, extra: Sequence[np.ndarray] = ()) -> None:
    """Sets the panel's y-range from ``curves`` (``(t, y)`` pairs) after the start transient and
    ``extra`` values (references), draws each limit ``+-L`` inside that range as a line and names
    the others and the transient's excursion in the panel's note."""
    extra = [np.asarray(e) for e in extra]
    kept = np.concatenate([_after_transient(t, y) for t, y in curves] + extra)
    every = np.concatenate([y for _, y in curves] + extra)
    lo, hi = float(kept.min()), float(kept.max())
    if every.max() - every.min() <= TRANSIENT_WIDENING * (hi - lo):
        lo, hi = float(every.min()), float(every.max())
    lo, hi = _padded(lo, hi)
    span = hi - lo
    # a limit just beyond the data joins the range: it is the scale the reader looks for
    for limit in limits:
        if hi < limit <= hi + 0.25 * span:
            hi = limit + 0.04 * span
        if lo - 0.25 * span <= -limit < lo:
            lo = -limit - 0.04 * span
    ax.set_ylim(lo, hi)
    parts = _transient_note(curves, lo, hi, unit)
    for limit in sorted(set(limits)):
        shown = [s * limit for s in (1, -1) if lo <= s * limit <= hi]
        for y in shown:
            ax.axhline(y, **LIMIT_STYLE)
        if not shown:
            parts.append(f"limit \u00b1{limit:.3g}{unit}")
        elif len(shown) == 1:
            parts.append(f"limit {-shown[0]:+.3g}{unit}".replace("-", "\u2212"))
    _note(ax, parts)


def _log_panel(ax, curves) -> None:
    """Log y-range in whole decades: the top from the data after the start transient, the bottom
    at the decade below the lowest 1 % of them (the dips where an error changes sign go below)."""
    from matplotlib.ticker import LogLocator

    kept = np.concatenate([_after_transient(t, y) for t, y in curves])
    positive = kept[kept > 0]
    if positive.size == 0:
        return
    top = 10.0 ** math.ceil(math.log10(float(positive.max())))
    bottom = 10.0 ** math.floor(math.log10(float(np.percentile(positive, 1))))
    ax.set_yscale("log")
    ax.set_ylim(max(bottom, top * 1e-9), top)
    ax.yaxis.set_major_locator(LogLocator(base=10, numticks=12))
    _note(ax, _transient_note(curves, bottom, top, "\u00b0"))


def _new(nrows: int, title: str, height: float = 2.3) -> tuple[Figure, list]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.5, 0.9 + height * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = list(np.atleast_1d(fig.subplots(nrows, 1, sharex=True)))
    fig.suptitle(title, fontsize=11)
    return fig, axes


def _legend(fig: Figure, handles: list) -> None:
    """One legend for the figure, in a row below the panels (never over the data)."""
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8.5, frameon=False)


def _finish(fig: Figure, axes) -> Figure:
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0, PHASES[-1].end)
    axes[-1].set_xlabel("time $t$ (s)")
    return fig


def _ordered(trajs: Mapping[str, Trajectory]):
    return [(c, trajs[c]) for c in CONTROLLER_LABELS if c in trajs]


def _line(**style):
    """A legend handle (a line not drawn in any axes)."""
    from matplotlib.lines import Line2D

    return Line2D([], [], **style)


def _controller_handles(trajs) -> list:
    return [_line(label=CONTROLLER_LABELS[c], **STYLE[c]) for c, _ in _ordered(trajs)]


# --------------------------------------------------------------------------------------------
# figures


def _channel_figure(case: int, trajs: Mapping[str, Trajectory], kind: str) -> Figure:
    figure = PAPER_FIGURE.get((case, kind))
    cf = f"cf. paper Fig. {figure}; " if figure else ""
    fig, axes = _new(3, f"{CASE_TITLE.get(case, f'Case {case}')}: {KIND_TITLE[kind]}  ({cf}vehicle {VEHICLE})")
    handles = _controller_handles(trajs)
    for i, (ax, (ang, axis, name)) in enumerate(zip(axes, ROWS, strict=True)):
        _phase_marks(ax, letters=i == 0)
        curves = []
        for controller, tr in _ordered(trajs):
            t = tr["t"]
            if kind == "attitude":
                y = np.degrees(tr[ang])
            elif kind == "error":
                y = np.abs(np.degrees(tr[f"{ang}_ref"] - tr[ang]))
            elif kind == "torque":
                y = tr[f"M_cmd_{axis}"]
            else:
                y = np.degrees(tr[f"delta_{axis}"])
            ax.plot(t, y, **STYLE[controller])
            curves.append((t, y))
        first = _ordered(trajs)[0][1]
        if kind == "attitude":
            # the same for every controller: drawn once
            ref = np.degrees(first[f"{ang}_ref"])
            ax.plot(first["t"], ref, **REF_STYLE)
            _linear_panel(ax, curves, (), "\u00b0", extra=[ref])
            ax.set_ylabel(f"{name} ${GREEK[ang]}$ (deg)")
        elif kind == "error":
            _log_panel(ax, curves)
            ax.set_ylabel(f"{name} $|{GREEK[ang]}^* - {GREEK[ang]}|$ (deg)")
        elif kind == "torque":
            limits = [torque_limit(tr, name) for _, tr in _ordered(trajs)]
            _linear_panel(ax, curves, limits, " N m")
            ax.set_ylabel(f"{name} $M_{{{axis},\\mathrm{{cmd}}}}$ (N m)")
        else:
            limits = [math.degrees(rudder_limit(tr, name)) for _, tr in _ordered(trajs)]
            _linear_panel(ax, curves, limits, "\u00b0")
            ax.set_ylabel(f"{name} $\\delta_{axis}$ (deg)")
    if kind == "attitude":
        handles.append(_line(label="reference", **REF_STYLE))
    elif kind == "torque":
        values = sorted({torque_limit(tr, name) for _, tr in _ordered(trajs) for _, _, name in ROWS})
        handles.append(_line(label=f"torque limit \u00b1{', '.join(f'{v:g}' for v in values)} N m", **LIMIT_STYLE))
    elif kind == "rudder":
        values = sorted({math.degrees(rudder_limit(tr, name)) for _, tr in _ordered(trajs) for _, _, name in ROWS})
        handles.append(_line(label=f"deflection limit \u00b1{', '.join(f'{v:.3g}' for v in values)}\u00b0", **LIMIT_STYLE))
    _legend(fig, handles)
    return _finish(fig, axes)


def _disturbance_figure(case: int, tr: Trajectory) -> Figure:
    fig, axes = _new(3, f"Case {case}: disturbance torques applied to the vehicle (paper eq. 43)", height=1.8)
    for i, (ax, (_, axis, name)) in enumerate(zip(axes, ROWS, strict=True)):
        _phase_marks(ax, letters=i == 0)
        d = tr[f"d_{axis}"]
        ax.plot(tr["t"], d, color="tab:red", lw=1.2)
        ax.set_ylabel(f"{name} $d_{{M{axis}}}$ (N m)")
        ax.set_ylim(*_padded(min(0.0, float(np.min(d))), float(np.max(d))))
        ax.set_title(f"$d_{{M{axis}}} = {EQ43[axis]}$ N m", loc="right", fontsize=8, pad=3)
    return _finish(fig, axes)


def _phases_figure(tr: Trajectory) -> Figure:
    fig, axes = _new(2, "Paper scenario: morphing state and desired attitude per phase (cf. paper Figs. 3, 4)", height=2.4)
    ax = axes[0]
    _phase_marks(ax, letters=True)
    ax.plot(tr["t"], tr["span"], color="tab:green", lw=1.5)
    ax.set_ylabel("span ratio $\\xi = b / b_0$ (-)")
    ax.set_ylim(0.9, 1.6)
    for p in PHASES:
        ax.text((p.start + p.end) / 2, 0.93, p.morphing, ha="center", va="bottom", fontsize=7.5, color="0.3")
    ax = axes[1]
    _phase_marks(ax)
    refs = {ang: np.degrees(tr[f"{ang}_ref"]) for ang, _, _ in ROWS}
    # channels with the same reference share one line and one label instead of hiding each other
    groups: list[list[str]] = []
    for ang, _, _ in ROWS:
        same = next((g for g in groups if np.array_equal(refs[g[0]], refs[ang])), None)
        if same is None:
            groups.append([ang])
        else:
            same.append(ang)
    names = {ang: name for ang, _, name in ROWS}
    handles = []
    for group, color in zip(groups, ("tab:purple", "tab:brown", "tab:cyan"), strict=False):
        label = " = ".join(f"{names[a]} ${GREEK[a]}^*$" for a in group)
        handles += ax.plot(tr["t"], refs[group[0]], color=color, lw=1.5, label=label)
    t = tr["t"]
    for p in PHASES:
        mid = (p.start + p.end) / 2
        k = min(int(np.searchsorted(t, mid)), len(t) - 1)
        values = ", ".join(f"{refs[ang][k]:.3g}" for ang, _, _ in ROWS)
        ax.text(mid, 17.0, f"({values})", ha="center", va="center", fontsize=7.5, color="0.3")
    ax.set_ylabel("desired attitude (deg)")
    ax.set_ylim(-1.5, 18.5)
    order = ", ".join(f"${GREEK[ang]}^*$" for ang, _, _ in ROWS)
    spelled = ", ".join(name for _, _, name in ROWS)
    ax.set_title(f"numbers: ({order}) = ({spelled}) in deg", loc="right", fontsize=7.5, color="0.3", pad=3)
    _legend(fig, handles)
    return _finish(fig, axes)


def paper_figures(trajectories: Mapping[tuple[int, str], Trajectory]) -> dict[str, Figure]:
    """The figures for ``{(case, controller): Trajectory}``, by file name without its extension
    (``"case1_attitude"``, ..., ``"phases"``; see the module docstring), in order, unsaved: to
    adjust one before saving it, or to show it in a notebook."""
    figures: dict[str, Figure] = {}
    for case in sorted({case for case, _ in trajectories}):
        trajs = {ctl: tr for (c, ctl), tr in trajectories.items() if c == case}
        for kind in ("attitude", "error", "torque", "rudder"):
            figures[f"case{case}_{kind}"] = _channel_figure(case, trajs, kind)
        if case == 2:
            figures[f"case{case}_disturbance"] = _disturbance_figure(case, _ordered(trajs)[0][1])
    if trajectories:
        figures["phases"] = _phases_figure(next(iter(trajectories.values())))
    return figures


def plot_paper(
    trajectories: Mapping[tuple[int, str], Trajectory],
    outdir: str | os.PathLike,
    fmt: str = "png",
    dpi: int = DPI,
) -> list[Path]:
    """Writes the figures of :func:`paper_figures` into ``outdir`` (created if missing) as
    ``<name>.<fmt>`` files (``fmt`` one of :data:`FORMATS`) at ``dpi`` dots per inch (in
    :data:`DPI_RANGE`) and returns the written paths, in order.

    Raises:
        ParameterError: for an unknown ``fmt`` or a ``dpi`` out of range, before anything is written.
    """
    check_format(fmt)
    dpi = check_dpi(dpi)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, fig in paper_figures(trajectories).items():
        path = outdir / f"{name}.{fmt}"
        fig.savefig(path, format=fmt, dpi=dpi)
        written.append(path)
    return written
