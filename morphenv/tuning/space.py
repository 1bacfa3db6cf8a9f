"""Search spaces of the tuners: which gains a tuner may move, within which bounds, on which scale,
and the encoding between the optimiser's unit cube and a gains table.

Every dimension is one gain of one loop and channel, named ``loop.channel.gain``
(``"mmfac.roll.rho1"``). Per channel (roll, yaw, pitch), with ``p`` the paper's value of that
gain on that channel (``morphenv.gains.GainSet.paper()``, Tables 3-5):

=========  =============  =====================  =====  ====================================
loop       gain           bounds                 scale  why
=========  =============  =====================  =====  ====================================
mmfac      eta            [1e-3, 1]              log    paper 0.01-0.05; a CMA-ES found 0.30
mmfac      mu             [1e-2, 1e2]            log    paper 1: a regulariser, decades
mmfac      rho1           [1e-4, 1]              log    paper 0.008-0.01
mmfac      rho2           [1e-2, 1]              log    paper 0.8-0.9; a CMA-ES found 0.28-0.41
mmfac      lam            [p/1e3, p*1e3]         log    paper 2e-11 to 1e-8: scales with J
mmfac      phi_init       [p/100, p*100]         log    about T/J: scales with the channel
pd-mfac    eta            [1e-3, 1]              log    paper 0.1-0.5
pd-mfac    mu             [1e-2, 1e2]            log    paper 1
pd-mfac    rho            [1e-2, 1]              log    paper 0.4-0.9
pd-mfac    lam            [p/1e3, p*1e3]         log    paper 2e-7 to 1e-5
pd-mfac    k_y            [p/30, p*30]           log    paper 9e3 to 6.5e4 N m/rad
pd-mfac    k_dy           [p/30, p*30]           log    paper 800 to 8e3 N m s/rad
pd-mfac    xi_init        [p/100, p*100]         log    paper 3.5e-4 to 0.017
rudder     eta            [1e-3, 1]              log    paper 0.5 (only with include_rudder)
rudder     rho            [1e-2, 1]              log    paper 0.5-0.75
rudder     lam            [p/1e3, p*1e3]         log    paper 1
rudder     phi_init       [p/30, p*30]           log    paper 800-3100 N m/rad
=========  =============  =====================  =====  ====================================

Each bound is then clipped into the gain's valid range as the core declares it
(``morphenv.schema.fields("mmfac gains by channel")`` etc.): an open end ``(a, ...`` becomes
``a * (1 + 1e-3)`` (e.g. PD-MFAC's ``xi_init`` must stay above the reset threshold 1e-4), so every
point of the space is a gain set the core accepts. Every gain spans a decade or more here, so
every dimension is log-scaled; :class:`Dimension` also supports linear ones (``bounds=`` with
``log=False``).

The optimiser sees the unit cube ``[0, 1]^d``: ``u = (log v - log low) / (log high - log low)``
on a log dimension, ``(v - low) / (high - low)`` on a linear one (:meth:`Space.encode`,
:meth:`Space.decode`). Gains outside the space keep the paper's values.
"""

from __future__ import annotations

import fnmatch
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from morphenv import gains as gains_module
from morphenv._checks import check_choice
from morphenv.errors import ParameterError
from morphenv.schema import fields

__all__ = ["Dimension", "Space", "space_for"]

#: Per loop: gain -> ("abs", low, high) absolute bounds, or ("rel", down, up): [p / down, p * up].
_RULES: dict[str, dict[str, tuple[str, float, float]]] = {
    "mmfac": {
        "eta": ("abs", 1e-3, 1.0),
        "mu": ("abs", 1e-2, 1e2),
        "rho1": ("abs", 1e-4, 1.0),
        "rho2": ("abs", 1e-2, 1.0),
        "lam": ("rel", 1e3, 1e3),
        "phi_init": ("rel", 100.0, 100.0),
    },
    "pd-mfac": {
        "eta": ("abs", 1e-3, 1.0),
        "mu": ("abs", 1e-2, 1e2),
        "rho": ("abs", 1e-2, 1.0),
        "lam": ("rel", 1e3, 1e3),
        "k_y": ("rel", 30.0, 30.0),
        "k_dy": ("rel", 30.0, 30.0),
        "xi_init": ("rel", 100.0, 100.0),
    },
    "rudder": {
        "eta": ("abs", 1e-3, 1.0),
        "rho": ("abs", 1e-2, 1.0),
        "lam": ("rel", 1e3, 1e3),
        "phi_init": ("rel", 30.0, 30.0),
    },
}

#: How far inside an open end of a valid range a bound is placed (relative).
_OPEN_MARGIN = 1e-3

_RANGE = re.compile(r"^\s*([\[(])\s*([^,]+?)\s*,\s*([^\])]+?)\s*([\])])\s*$")


@dataclass(frozen=True)
class ValidRange:
    """A gain's valid range as the core's schema states it, e.g. ``(0, 1]``."""

    low: float
    high: float
    low_open: bool
    high_open: bool

    @classmethod
    def parse(cls, text: str) -> ValidRange:
        m = _RANGE.match(text)
        if m is None:
            raise ValueError(f"cannot read the valid range {text!r}")
        return cls(float(m.group(2)), float(m.group(3)), m.group(1) == "(", m.group(4) == ")")

    def contains(self, v: float) -> bool:
        above = v > self.low if self.low_open else v >= self.low
        below = v < self.high if self.high_open else v <= self.high
        return above and below

    def clip(self, low: float, high: float) -> tuple[float, float]:
        """``[low, high]`` moved inside this range (an open end by :data:`_OPEN_MARGIN`)."""
        lo_min = self.low * (1 + _OPEN_MARGIN) if self.low_open and self.low > 0 else self.low
        hi_max = self.high * (1 - _OPEN_MARGIN) if self.high_open and math.isfinite(self.high) else self.high
        return max(low, lo_min), min(high, hi_max)

    def __str__(self) -> str:
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"


def valid_range(loop: str, gain: str) -> ValidRange:
    """The valid range of ``gain`` of ``loop`` from the core's schema."""
    return ValidRange.parse(fields(f"{loop} gains by channel")[gain]["valid"])


@dataclass(frozen=True)
class Dimension:
    """One tunable gain: ``name`` is ``loop.channel.gain``; the value lies in ``[low, high]``,
    searched on a log scale when ``log``."""

    name: str
    low: float
    high: float
    log: bool = True

    @property
    def loop(self) -> str:
        return self.name.split(".")[0]

    @property
    def channel(self) -> str:
        return self.name.split(".")[1]

    @property
    def gain(self) -> str:
        return self.name.split(".")[2]

    def to_unit(self, value: float) -> float:
        if self.log:
            return (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (value - self.low) / (self.high - self.low)

    def from_unit(self, u: float) -> float:
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            v = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            v = self.low + u * (self.high - self.low)
        # exp/log rounding must not step outside the bounds (and so out of the valid range)
        return min(max(v, self.low), self.high)


def _dimensions(controller: str, include_rudder: bool) -> list[Dimension]:
    paper = gains_module.GainSet.paper().table()
    loops = [gains_module.CONTROLLERS[controller]] + (["rudder"] if include_rudder else [])
    dims = []
    for loop in loops:
        for channel in gains_module.CHANNELS:
            for gain, (kind, a, b) in _RULES[loop].items():
                p = paper[loop][channel][gain]
                low, high = (a, b) if kind == "abs" else (p / a, p * b)
                low, high = valid_range(loop, gain).clip(low, high)
                dims.append(Dimension(f"{loop}.{channel}.{gain}", low, high, log=True))
    return dims


def _matches(name: str, pattern: str) -> bool:
    """A pattern matches the whole dotted name (``mmfac.*.rho*``) or one of its parts (``roll``,
    ``rho*``)."""
    return fnmatch.fnmatchcase(name, pattern) or any(fnmatch.fnmatchcase(part, pattern) for part in name.split("."))


class Space:
    """An ordered list of :class:`Dimension` for one controller, and the encoding between the
    unit cube and gains tables. Build one with :func:`space_for`."""

    def __init__(self, controller: str, dimensions: Sequence[Dimension]) -> None:
        self.controller = controller
        self.dimensions: tuple[Dimension, ...] = tuple(dimensions)

    def __len__(self) -> int:
        return len(self.dimensions)

    @property
    def names(self) -> list[str]:
        return [d.name for d in self.dimensions]

    def decode(self, u: Sequence[float] | np.ndarray) -> dict[str, Any]:
        """A point of the unit cube as a gains table (only the space's gains)."""
        u = np.asarray(u, dtype=float)
        if u.shape != (len(self),):
            raise ParameterError(f"a point of this space has {len(self)} coordinates, got shape {u.shape}", name="u")
        return self.table(dict(zip(self.names, (d.from_unit(x) for d, x in zip(self.dimensions, u, strict=True)), strict=True)))

    def encode(self, table: Mapping[str, Any] | None = None) -> np.ndarray:
        """A gains table (default: the paper's) as a point of the unit cube, clipped into it."""
        full = gains_module.resolve(table).table() if table is not None else gains_module.GainSet.paper().table()
        return np.array([min(max(d.to_unit(full[d.loop][d.channel][d.gain]), 0.0), 1.0) for d in self.dimensions])

    def values(self, table: Mapping[str, Any] | None = None) -> dict[str, float]:
        """``{dimension name: value}`` of a gains table (default: the paper's)."""
        full = gains_module.resolve(table).table() if table is not None else gains_module.GainSet.paper().table()
        return {d.name: full[d.loop][d.channel][d.gain] for d in self.dimensions}

    def table(self, values: Mapping[str, float]) -> dict[str, Any]:
        """``{dimension name: value}`` as a gains table ``{loop: {channel: {gain: v}}}``."""
        out: dict[str, Any] = {}
        for d in self.dimensions:
            out.setdefault(d.loop, {}).setdefault(d.channel, {})[d.gain] = float(values[d.name])
        return out

    def gain_set(self, values: Mapping[str, float]) -> gains_module.GainSet:
        return gains_module.GainSet.from_overrides(self.table(values), controller=self.controller)

    def describe(self) -> list[dict[str, Any]]:
        """The dimensions as plain dicts (for config.json)."""
        return [{"name": d.name, "low": d.low, "high": d.high, "log": d.log} for d in self.dimensions]


def space_for(
    controller: str,
    *,
    include_rudder: bool = False,
    params: str | Iterable[str] | None = None,
    bounds: Mapping[str, Sequence[Any]] | None = None,
) -> Space:
    """The search space of ``controller`` (``"mmfac"`` or ``"pd-mfac"``), see the module docs.

    Args:
        include_rudder: also tune the rudder loop's ``eta, rho, lam, phi_init`` per channel.
        params: keep only the dimensions matching one of these glob patterns (a comma-separated
            string or a list): a pattern matches the whole name (``"mmfac.*.rho*"``) or one part
            of it (``"roll"``, ``"rho*"``). Each pattern must match something.
        bounds: ``{dimension name: (low, high)}`` or ``(low, high, log)`` replacing the default
            bounds; ``low < high``, both inside the gain's valid range.

    Raises:
        ParameterError: naming ``controller``, ``params`` or ``bounds`` (``bounds.<name>``).
    """
    check_choice("controller", controller, gains_module.CONTROLLERS)
    dims = _dimensions(controller, include_rudder)
    if params is not None:
        patterns = [p.strip() for p in (params.split(",") if isinstance(params, str) else params)]
        patterns = [p for p in patterns if p]
        if not patterns:
            raise ParameterError("params: give at least one pattern", name="params", valid="glob patterns of dimension names")
        for pattern in patterns:
            if not any(_matches(d.name, pattern) for d in dims):
                known = ", ".join(d.name for d in dims)
                raise ParameterError(f"unknown params pattern {pattern!r}: it matches none of {known}", name="params", valid=known)
        dims = [d for d in dims if any(_matches(d.name, p) for p in patterns)]
    if bounds:
        by_name = {d.name: i for i, d in enumerate(dims)}
        for name, spec in bounds.items():
            if name not in by_name:
                known = ", ".join(by_name)
                raise ParameterError(f"bounds: unknown dimension {name!r}: valid names are {known}", name="bounds", valid=known)
            dims[by_name[name]] = _bounded(dims[by_name[name]], spec)
    return Space(controller, dims)


def _bounded(dim: Dimension, spec: Sequence[Any]) -> Dimension:
    key = f"bounds.{dim.name}"
    if isinstance(spec, (str, bytes)) or not isinstance(spec, Sequence) or len(spec) not in (2, 3):
        raise ParameterError(f"{key}: expected (low, high) or (low, high, log), got {spec!r}", name=key)
    low, high = (float(x) for x in spec[:2])
    log = bool(spec[2]) if len(spec) == 3 else dim.log
    if not (math.isfinite(low) and math.isfinite(high)) or low >= high:
        raise ParameterError(f"{key} = ({low:g}, {high:g}): low must be below high (inverted or empty bounds)", name=key, valid="low < high")
    rng = valid_range(dim.loop, dim.gain)
    if not (rng.contains(low) and rng.contains(high)):
        raise ParameterError(f"{key} = ({low:g}, {high:g}) is outside the gain's valid range {rng}", name=key, valid=str(rng))
    if log and low <= 0:
        raise ParameterError(f"{key}: a log-scaled dimension needs low > 0, got {low:g}", name=key, valid="low > 0")
    return replace(dim, low=low, high=high, log=log)
