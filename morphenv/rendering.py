"""``render_mode="rgb_array"`` frames: attitude, reference and deflection histories of the episode.

Frames are drawn straight into a NumPy ``uint8`` array (no matplotlib) so that ``RecordVideo``
can film whole episodes: every series is reduced to one vertical run of pixels per pixel column
(the polyline's extent over that column), so a frame costs the same whether the history holds
ten steps or a whole episode. Labels use a 3x5 bitmap font drawn at twice its size.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

_CHANNELS = (("roll", 0, 0), ("yaw", 1, 1), ("pitch", 2, 2))  # name, index in (gamma, psi, phi), body axis

_INK = (40, 40, 40)
_AXES = (110, 110, 110)
_GRID = (228, 228, 228)
_REFERENCE = (0, 0, 0)
_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44))  # matplotlib's first three, as before

# 3x5 glyphs, rows top to bottom, 1 = ink.
# fmt: off
_GLYPHS_3X5 = {
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001001001001",
    "8": "111101111101111", "9": "111101111001111", ".": "000000000000010", "-": "000000111000000",
    "+": "000010111010000", "/": "001001010100100", "(": "010100100100010", ")": "010001001001010",
    " ": "000000000000000", "_": "000000000000111", ":": "000010000010000", "=": "000111000111000",
    "?": "111001010000010",
    "A": "010101111101101", "B": "110101110101110", "C": "011100100100011", "D": "110101101101110",
    "E": "111100110100111", "F": "111100110100100", "G": "011100101101011", "H": "101101111101101",
    "I": "111010010010111", "J": "001001001101010", "K": "101101110101101", "L": "100100100100111",
    "M": "101111111101101", "N": "110101101101101", "O": "010101101101010", "P": "110101110100100",
    "Q": "010101101110011", "R": "110101110101101", "S": "011100010001110", "T": "111010010010010",
    "U": "101101101101111", "V": "101101101101010", "W": "101101111111101", "X": "101101010101101",
    "Y": "101101010010010", "Z": "111001010100111",
}
# fmt: on
_SCALE = 2
_GLYPHS = {c: np.kron(np.array([int(b) for b in bits], dtype=bool).reshape(5, 3), np.ones((_SCALE, _SCALE), dtype=bool)) for c, bits in _GLYPHS_3X5.items()}
_GLYPH_H, _GLYPH_W = 5 * _SCALE, 3 * _SCALE
_ADVANCE = _GLYPH_W + _SCALE


class RenderHistory:
    """An episode's rendered quantities, one row a step, in a growable NumPy buffer: appending is
    O(1) amortised and a frame reads views, never a list of dicts."""

    # t, attitude (gamma, psi, phi), reference (same order), deflection (body axes roll, yaw, pitch)
    _WIDTH = 10

    def __init__(self, capacity: int = 1024) -> None:
        self._data = np.empty((max(1, capacity), self._WIDTH))
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def clear(self) -> None:
        self._size = 0

    def append(self, snapshot: Mapping[str, Any]) -> None:
        """Adds a row from ``Env.snapshot()`` (``t``, ``attitude``, ``reference``, ``deflection``)."""
        if self._size == len(self._data):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        row = self._data[self._size]
        row[0] = snapshot["t"]
        row[1:4] = snapshot["attitude"]
        row[4:7] = snapshot["reference"]
        row[7:10] = snapshot["deflection"]
        self._size += 1

    @property
    def t(self) -> np.ndarray:
        return self._data[: self._size, 0]

    @property
    def attitude(self) -> np.ndarray:
        return self._data[: self._size, 1:4]

    @property
    def reference(self) -> np.ndarray:
        return self._data[: self._size, 4:7]

    @property
    def deflection(self) -> np.ndarray:
        return self._data[: self._size, 7:10]


def render_history(history: RenderHistory | Iterable[Mapping[str, Any]], title: str = "morphenv", size: tuple[int, int] = (640, 480)) -> np.ndarray:
    """An ``(H, W, 3)`` uint8 frame of the episode so far (``size`` is ``(W, H)``): one panel per
    attitude channel (reference dashed) and one of the three rudder deflections, in degrees
    against time in seconds."""
    if not isinstance(history, RenderHistory):
        rows = history
        history = RenderHistory()
        for row in rows:
            history.append(row)
    width, height = int(size[0]), int(size[1])
    if width < 160 or height < 160:
        from morphenv.errors import ParameterError

        raise ParameterError(f"size must be at least (160, 160), got {size}", name="size", valid=">= (160, 160)")
    frame = np.full((height, width, 3), 255, dtype=np.uint8)  # white

    left, right, top, bottom, header = 8 * _ADVANCE - _SCALE, 10, _GLYPH_H + 8, 2 * _GLYPH_H + 12, _GLYPH_H + 6
    panel_h = (height - top - bottom) // 4
    plot_w = width - left - right
    _text(frame, (width - _ADVANCE * len(title)) // 2, 3, title, _INK)

    t = history.t
    t0, t1 = (float(t[0]), float(t[-1])) if len(t) else (0.0, 1.0)
    if t1 <= t0:
        t1 = t0 + 1.0
    x_ticks = _ticks(t0, t1, max(2, plot_w // 90))
    attitude, reference, deflection = np.degrees(history.attitude), np.degrees(history.reference), np.degrees(history.deflection)
    panels: list[tuple[str, list[tuple[np.ndarray, tuple[int, int, int], int, bool]]]] = [
        (f"{name} (deg)", [(reference[:, k], _REFERENCE, 1, True), (attitude[:, k], _COLORS[0], 2, False)]) for name, k, _ in _CHANNELS
    ]
    panels.append(("rudder (deg)", [(deflection[:, axis], _COLORS[i], 1, False) for i, (_, _, axis) in enumerate(_CHANNELS)]))
    x_pixels = _to_pixels(t, t0, t1, plot_w)

    for n, (label, series) in enumerate(panels):
        y0 = top + n * panel_h + header
        plot_h = panel_h - header - 4
        view = frame[y0 : y0 + plot_h, left : left + plot_w]
        _text(frame, left, y0 - header + 2, label, _INK)
        lo, hi = _limits([s[0] for s in series])
        y_ticks = _ticks(lo, hi, max(2, plot_h // 24))
        for value in y_ticks:
            row = _to_pixels(value, hi, lo, plot_h)
            view[int(round(row)), :] = _GRID
            text = _label(value, y_ticks)
            _text(frame, left - 4 - _ADVANCE * len(text) + _SCALE, y0 + int(round(row)) - _GLYPH_H // 2, text, _INK)
        for value in x_ticks:
            view[:, int(round(_to_pixels(value, t0, t1, plot_w)))] = _GRID
        for values, color, line_width, dashed in series:
            _polyline(view, x_pixels, _to_pixels(values, hi, lo, plot_h), color, line_width, dashed)
        _box(view, _AXES)

    x_top = top + 4 * panel_h  # under the last panel's box
    for value in x_ticks:
        text = _label(value, x_ticks)
        text_w = _ADVANCE * len(text) - _SCALE
        x = left + int(round(_to_pixels(value, t0, t1, plot_w))) - text_w // 2
        _text(frame, min(x, width - 1 - text_w), x_top, text, _INK)
    _text(frame, left + plot_w - _ADVANCE * 8 + _SCALE, x_top + _GLYPH_H + 3, "time (s)", _INK)
    legend_x = left + plot_w
    for i, (name, _, _) in reversed(list(enumerate(_CHANNELS))):
        legend_x -= _ADVANCE * len(name) + 24
        y = top + 3 * panel_h + 2
        frame[y + _GLYPH_H // 2 - 1 : y + _GLYPH_H // 2 + 1, legend_x : legend_x + 14] = _COLORS[i]
        _text(frame, legend_x + 18, y, name, _INK)
    return frame


def _to_pixels(values: Any, start: float, end: float, extent: int) -> Any:
    """Data to pixel coordinates along an axis of ``extent`` pixels, ``start`` at pixel 2 and
    ``end`` at ``extent - 3`` (a margin so that lines at the limits clear the box)."""
    return 2.0 + (np.asarray(values, dtype=np.float64) - start) * ((extent - 5) / (end - start))


def _limits(series: list[np.ndarray]) -> tuple[float, float]:
    """The panel's data range with a 5 % margin; a flat or empty range spans 1 either side."""
    finite = [s[np.isfinite(s)] for s in series]
    finite = [s for s in finite if s.size]
    if not finite:
        return -1.0, 1.0
    lo, hi = min(float(s.min()) for s in finite), max(float(s.max()) for s in finite)
    if hi - lo < 1e-9 * max(1.0, abs(hi)):
        return lo - 1.0, hi + 1.0
    pad = 0.05 * (hi - lo)
    return lo - pad, hi + pad


def _ticks(lo: float, hi: float, most: int) -> np.ndarray:
    """The most round values (1, 2, 2.5 or 5 times a power of ten apart) inside [lo, hi], at
    most ``most`` of them; counted exactly, as an estimate from the span alone can leave one."""
    power = 10.0 ** np.floor(np.log10((hi - lo) / most))
    for step in (m * power for m in (1.0, 2.0, 2.5, 5.0, 10.0, 20.0)):
        ticks = np.arange(np.ceil(lo / step), np.floor(hi / step) + 1) * step
        if len(ticks) <= most:
            return ticks
    return ticks


def _label(value: float, ticks: np.ndarray) -> str:
    step = float(ticks[1] - ticks[0]) if len(ticks) > 1 else 1.0
    if max(abs(float(ticks[0])), abs(float(ticks[-1]))) >= 1e5:
        return f"{value:.1e}"
    decimals = max(0, int(-np.floor(np.log10(step) + 1e-9))) + (1 if round(step / 10.0 ** np.floor(np.log10(step) + 1e-9), 6) == 2.5 else 0)
    text = f"{value:.{decimals}f}"
    return "0" if float(text) == 0 else text


def _polyline(view: np.ndarray, x: np.ndarray, y: np.ndarray, color: tuple[int, int, int], line_width: int, dashed: bool) -> None:
    """Draws the polyline through (x, y) (pixel coordinates, x increasing) as, per pixel column,
    the run of rows the line crosses inside that column: exact for sparse and dense samples alike,
    at a cost set by the view's size, not the number of points."""
    height, width = view.shape[:2]
    if len(x) == 0:
        return
    y = np.clip(np.nan_to_num(y, nan=-1.0, posinf=-1.0, neginf=height), -1.0, float(height))
    columns = np.arange(width, dtype=np.float64)
    low = np.full(width, np.inf)
    high = np.full(width, -np.inf)
    inside = (columns + 0.5 >= x[0]) & (columns - 0.5 <= x[-1])
    if len(x) > 1:
        for edge in (np.maximum(columns - 0.5, x[0]), np.minimum(columns + 0.5, x[-1])):
            at_edge = np.interp(edge, x, y)
            low = np.where(inside, np.minimum(low, at_edge), low)
            high = np.where(inside, np.maximum(high, at_edge), high)
    sample_columns = np.clip(np.floor(x + 0.5).astype(np.int64), 0, width - 1)
    starts = np.flatnonzero(np.diff(sample_columns, prepend=-1))  # x increases: columns are sorted
    occupied = sample_columns[starts]
    low[occupied] = np.minimum(low[occupied], np.minimum.reduceat(y, starts))
    high[occupied] = np.maximum(high[occupied], np.maximum.reduceat(y, starts))
    drawn = np.flatnonzero(np.isfinite(low))
    # Pixels are listed run by run, so the cost is the pixels drawn, not the view's area.
    half = (line_width - 1) / 2.0
    first = np.clip(np.floor(low[drawn] - half + 0.5), 0, height - 1).astype(np.int64)
    last = np.clip(np.floor(high[drawn] + half + 0.5), 0, height - 1).astype(np.int64)
    lengths = last - first + 1
    ends = np.cumsum(lengths)
    cols = np.repeat(drawn, lengths)
    rows = np.repeat(first - (ends - lengths), lengths) + np.arange(int(ends[-1]) if len(ends) else 0)
    if dashed:
        # Dashes along rows and columns alike, so steps in the reference stay dashed, not hidden.
        keep = ((rows + cols) // 5) % 2 == 0
        rows, cols = rows[keep], cols[keep]
    view[rows, cols] = color
    if line_width > 1:
        right = cols < width - 1
        view[rows[right], cols[right] + 1] = color


def _box(view: np.ndarray, color: tuple[int, int, int]) -> None:
    view[0, :] = view[-1, :] = color
    view[:, 0] = view[:, -1] = color


def _text(frame: np.ndarray, x: int, y: int, text: str, color: tuple[int, int, int]) -> None:
    """Writes ``text`` (upper-cased; unknown characters as ``?``) with its top-left corner at
    (x, y), clipped to the frame."""
    height, width = frame.shape[:2]
    for char in text.upper():
        glyph = _GLYPHS.get(char, _GLYPHS["?"])
        x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + _GLYPH_W, width), min(y + _GLYPH_H, height)
        if x0 < x1 and y0 < y1:
            frame[y0:y1, x0:x1][glyph[y0 - y : y1 - y, x0 - x : x1 - x]] = color
        x += _ADVANCE
