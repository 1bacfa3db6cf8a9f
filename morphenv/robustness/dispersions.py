"""Dispersion specs: which uncertain quantities a Monte Carlo study draws, from which
distribution, and what a run must achieve to count as a success.

A spec is a dict (or a JSON / TOML file holding one) naming each dispersed quantity::

    {"vehicle_scale.mass": {"dist": "truncnormal", "sigma": 0.0167, "low": 0.95, "high": 1.05},
     "sensor_bias.pitch": {"dist": "uniform", "low": -0.002, "high": 0.002},
     "input_delay_steps": {"dist": "fixed", "value": 2},
     "requirement": {"no_failure": true, "atae": 40.0, "end_of_phase_error_deg": 1.0}}

In TOML, ``[vehicle_scale.mass]`` tables nest; both spellings are read. Distributions:

=============== ========================= ==================================================
``normal``      ``sigma``, ``mean``       mean defaults to the quantity's nominal value
``truncnormal`` ``sigma``, ``low``,       a normal truncated to ``[low, high]`` (absolute
                ``high``, ``mean``        values of the quantity; ``scipy.stats.truncnorm``)
``uniform``     ``low``, ``high``
``fixed``       ``value``                 consumes no random draw
=============== ========================= ==================================================

Quantities (:data:`QUANTITIES`): ``vehicle_scale.<name>`` for every ``morphenv.vehicle``
parameter (a multiplicative scale, nominal 1), ``sensor_angle_std``, ``sensor_rate_std``,
``sensor_bias.roll|yaw|pitch`` (additive, nominal 0), ``delay_steps``, ``input_delay_steps``
(integers: a drawn value is rounded to the nearest integer, halves to even, ``numpy.rint``),
``rudder_lag`` (nominal 0 s), ``rudder_rate_limit`` (nominal infinite: a ``normal`` on it needs
a ``mean``) and ``rudder_limit`` (nominal 0.52 rad).

**Sampling** (:func:`sample`): run ``i`` of a study seeded ``seed`` draws from
``numpy.random.default_rng([seed, i])``, first a 63-bit episode seed (the sensor-noise stream of
a paper-case run), then one value per non-fixed quantity in :data:`QUANTITIES` order (not the
spec's order, so reordering a file changes nothing). A run's values are therefore a pure
function of ``(seed, i)``: the same on any backend, in any chunking, after any resume.

:data:`DEFAULT` is the spec ``--dispersions default`` flies (see ``docs/robustness.md``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from morphenv.conditions import QUANTITIES as _CORE_QUANTITIES
from morphenv.conditions import read_table
from morphenv.errors import ParameterError
from morphenv.vehicle import PARAMETERS as _VEHICLE_PARAMETERS

__all__ = ["DEFAULT", "DISTRIBUTIONS", "QUANTITIES", "Dispersions", "Distribution", "Quantity", "Requirement", "load", "parse", "sample"]

BIAS_CHANNELS = ("roll", "yaw", "pitch")


@dataclass(frozen=True)
class Quantity:
    """A dispersible quantity: its nominal value, valid range (``low_open``: the lower bound
    itself is refused) and whether it is an integer."""

    name: str
    nominal: float
    low: float
    high: float
    low_open: bool = False
    integer: bool = False
    meaning: str = ""

    @property
    def valid(self) -> str:
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"

    def contains(self, v: float) -> bool:
        return (v > self.low if self.low_open else v >= self.low) and v <= self.high


def _core_range(name: str) -> tuple[float, float, bool]:
    """``(low, high, low_open)`` of a quantity the core's hidden conditions share with this
    module (``morphenv.conditions.QUANTITIES``): its range has one home, the run options' schema."""
    valid = _CORE_QUANTITIES[name]["valid"]
    low, high = (float(v) for v in valid[1:-1].split(","))
    return low, high, valid[0] == "("


def _quantities() -> dict[str, Quantity]:
    q: dict[str, Quantity] = {}
    for name, meaning in _VEHICLE_PARAMETERS.items():
        low, high, low_open = _core_range(f"vehicle_scale.{name}")
        q[f"vehicle_scale.{name}"] = Quantity(f"vehicle_scale.{name}", 1.0, low, high, low_open=low_open, meaning=f"scale of {meaning or name}")
    for name, meaning in (("sensor_angle_std", "Euler-angle noise std, rad"), ("sensor_rate_std", "body-rate noise std, rad/s")):
        low, high, low_open = _core_range(name)
        q[name] = Quantity(name, 0.0, low, high, low_open=low_open, meaning=meaning)
    for ch in BIAS_CHANNELS:
        low, high, low_open = _core_range(f"sensor_bias.{ch}")
        q[f"sensor_bias.{ch}"] = Quantity(f"sensor_bias.{ch}", 0.0, low, high, low_open=low_open, meaning=f"{ch} angle measurement bias, rad")
    for name, meaning in (("delay_steps", "measurement delay"), ("input_delay_steps", "torque-command (input) delay")):
        low, high, low_open = _core_range(name)
        q[name] = Quantity(name, 0.0, low, high, low_open=low_open, integer=True, meaning=f"{meaning}, control steps")
    q["rudder_lag"] = Quantity("rudder_lag", 0.0, 0.0, math.inf, meaning="rudder first-order lag, s")
    q["rudder_rate_limit"] = Quantity("rudder_rate_limit", math.inf, 0.0, math.inf, low_open=True, meaning="rudder rate limit, rad/s")
    q["rudder_limit"] = Quantity("rudder_limit", 0.52, 0.0, 1.0, low_open=True, meaning="rudder deflection limit, rad")
    return q


#: Every dispersible quantity, in sampling order.
QUANTITIES: dict[str, Quantity] = _quantities()

#: Each distribution's parameters: (required, optional).
DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "normal": (("sigma",), ("mean",)),
    "truncnormal": (("sigma", "low", "high"), ("mean",)),
    "uniform": (("low", "high"), ()),
    "fixed": (("value",), ()),
}


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where}.{key}: expected a number, got {type(value).__name__} {value!r}", name=f"{where}.{key}", valid="a finite number")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{where}.{key} = {v} is not finite", name=f"{where}.{key}", valid="a finite number")
    return v


@dataclass(frozen=True)
class Distribution:
    """One quantity's distribution: ``dist`` and its parameters (see the module docs)."""

    quantity: str
    dist: str
    params: Mapping[str, float]

    @property
    def fixed(self) -> bool:
        return self.dist == "fixed"

    def draw(self, rng: np.random.Generator) -> float:
        p, q = self.params, QUANTITIES[self.quantity]
        if self.dist == "fixed":
            v = p["value"]
        elif self.dist == "uniform":
            v = float(rng.uniform(p["low"], p["high"]))
        elif self.dist == "normal":
            v = p.get("mean", q.nominal) + p["sigma"] * float(rng.standard_normal())
        else:
            from scipy.stats import truncnorm

            mean, sigma = p.get("mean", q.nominal), p["sigma"]
            # The inverse CDF of one uniform draw: one draw per value whatever scipy's sampler does.
            v = float(truncnorm.ppf(rng.uniform(), (p["low"] - mean) / sigma, (p["high"] - mean) / sigma, loc=mean, scale=sigma))
        return float(np.rint(v)) if q.integer else v

    def to_dict(self) -> dict[str, Any]:
        return {"dist": self.dist, **self.params}


def distribution(quantity: str, spec: Any) -> Distribution:
    """``spec`` (``{"dist": ..., params}``) checked for ``quantity``."""
    if quantity not in QUANTITIES:
        raise ParameterError(
            f"unknown dispersed quantity {quantity!r}: valid quantities are {', '.join(QUANTITIES)}", name=quantity, valid=", ".join(QUANTITIES)
        )
    q = QUANTITIES[quantity]
    if not isinstance(spec, Mapping) or "dist" not in spec:
        raise ParameterError(f"{quantity}: expected a table {{dist = ..., parameters}}, got {spec!r}", name=quantity)
    dist = spec["dist"]
    if dist not in DISTRIBUTIONS:
        raise ParameterError(
            f"{quantity}: unknown distribution {dist!r}: valid distributions are {', '.join(DISTRIBUTIONS)}",
            name=f"{quantity}.dist",
            valid=", ".join(DISTRIBUTIONS),
        )
    required, optional = DISTRIBUTIONS[dist]
    unknown = sorted(set(spec) - {"dist", *required, *optional})
    if unknown:
        raise ParameterError(
            f"{quantity}: unknown parameter {unknown[0]!r} of a {dist} distribution: it takes {', '.join((*required, *optional))}",
            name=f"{quantity}.{unknown[0]}",
        )
    missing = [k for k in required if k not in spec]
    if missing:
        raise ParameterError(f"{quantity}: a {dist} distribution needs {missing[0]!r}", name=f"{quantity}.{missing[0]}")
    p = {k: _number(quantity, k, spec[k]) for k in (*required, *optional) if k in spec}
    if "sigma" in p and (p["sigma"] < 0 or (dist == "truncnormal" and p["sigma"] == 0)):
        raise ParameterError(
            f"{quantity}.sigma = {p['sigma']} must be {'> 0' if dist == 'truncnormal' else '>= 0'}",
            name=f"{quantity}.sigma",
            valid="(0, inf)" if dist == "truncnormal" else "[0, inf)",
        )
    if "low" in p and not p["low"] < p["high"]:
        raise ParameterError(
            f"{quantity}: bounds inverted or empty: low = {p['low']} must be below high = {p['high']}", name=f"{quantity}.low", valid="low < high"
        )
    for key in ("low", "high", "value"):
        if key in p and not q.contains(p[key]):
            raise ParameterError(f"{quantity}.{key} = {p[key]} is outside the quantity's valid range {q.valid}", name=f"{quantity}.{key}", valid=q.valid)
    if dist == "normal" and "mean" not in p and not math.isfinite(q.nominal):
        raise ParameterError(f"{quantity}: its nominal value is infinite, so a normal distribution on it needs a 'mean'", name=f"{quantity}.mean")
    return Distribution(quantity, dist, p)


#: Index names a requirement may limit.
INDEX_LIMITS = ("ase", "atae", "tec")


@dataclass(frozen=True)
class Requirement:
    """What a run must achieve to count as a success: no failure (the core's divergence
    terminations) when ``no_failure``; each index at most its limit in ``limits``; on the paper
    scenario, with ``end_of_phase_error_deg``, every channel's attitude error at the end of each
    of ``phases`` at most that many degrees in magnitude (read from the run's recorded error:
    its last sample before the phase's end)."""

    no_failure: bool = True
    limits: Mapping[str, float] = field(default_factory=dict)
    end_of_phase_error_deg: float | None = None
    phases: tuple[str, ...] = ("A", "C", "E")

    def to_dict(self) -> dict[str, Any]:
        return {"no_failure": self.no_failure, **self.limits, "end_of_phase_error_deg": self.end_of_phase_error_deg, "phases": list(self.phases)}

    def text(self) -> str:
        parts = ["no failure"] if self.no_failure else []
        parts += [f"{k} <= {v:g}" for k, v in self.limits.items()]
        if self.end_of_phase_error_deg is not None:
            parts.append(f"|end-of-phase error| <= {self.end_of_phase_error_deg:g} deg in phases {', '.join(self.phases)}")
        return ", ".join(parts) or "none (every run succeeds)"


def requirement(spec: Any) -> Requirement:
    """A requirement table (``no_failure``, ``ase``/``atae``/``tec`` limits,
    ``end_of_phase_error_deg``, ``phases``) checked."""
    from morphenv.paper import PHASES

    if spec is None:
        return Requirement()
    if not isinstance(spec, Mapping):
        raise ParameterError(f"requirement: expected a table, got {spec!r}", name="requirement")
    keys = ("no_failure", *INDEX_LIMITS, "end_of_phase_error_deg", "phases")
    unknown = sorted(set(spec) - set(keys))
    if unknown:
        raise ParameterError(
            f"requirement: unknown key {unknown[0]!r}: valid keys are {', '.join(keys)}", name=f"requirement.{unknown[0]}", valid=", ".join(keys)
        )
    no_failure = spec.get("no_failure", True)
    if not isinstance(no_failure, bool):
        raise ParameterError(f"requirement.no_failure: expected true or false, got {no_failure!r}", name="requirement.no_failure")
    limits = {}
    for k in INDEX_LIMITS:
        if k in spec:
            limits[k] = _number("requirement", k, spec[k])
            if limits[k] <= 0:
                raise ParameterError(f"requirement.{k} = {limits[k]} must be > 0", name=f"requirement.{k}", valid="(0, inf)")
    eop = spec.get("end_of_phase_error_deg")
    if eop is not None:
        eop = _number("requirement", "end_of_phase_error_deg", eop)
        if eop <= 0:
            raise ParameterError(f"requirement.end_of_phase_error_deg = {eop} must be > 0", name="requirement.end_of_phase_error_deg", valid="(0, inf)")
    names = [p.name for p in PHASES]
    phases = spec.get("phases", ["A", "C", "E"])
    if isinstance(phases, str) or not isinstance(phases, (list, tuple)) or not phases or any(p not in names for p in phases):
        raise ParameterError(
            f"requirement.phases: expected a list of phases from {', '.join(names)}, got {phases!r}", name="requirement.phases", valid=", ".join(names)
        )
    return Requirement(no_failure, limits, eop, tuple(p for p in names if p in phases))


@dataclass(frozen=True)
class Dispersions:
    """A checked dispersion spec: ``quantities`` (in :data:`QUANTITIES` order) and the
    ``requirement``; ``source`` says where it came from."""

    quantities: Mapping[str, Distribution]
    requirement: Requirement = field(default_factory=Requirement)
    source: str = "dict"

    @property
    def dispersed(self) -> list[str]:
        """The quantities that vary from run to run."""
        return [k for k, d in self.quantities.items() if not d.fixed]

    def to_dict(self) -> dict[str, Any]:
        return {**{k: d.to_dict() for k, d in self.quantities.items()}, "requirement": self.requirement.to_dict()}

    def with_fixed(self, values: Mapping[str, float]) -> Dispersions:
        """This spec with ``values`` fixed (a grid cell)."""
        q = dict(self.quantities)
        for k, v in values.items():
            q[k] = distribution(k, {"dist": "fixed", "value": v})
        return Dispersions({k: q[k] for k in QUANTITIES if k in q}, self.requirement, self.source)


def _flatten(spec: Mapping[str, Any]) -> dict[str, Any]:
    """TOML's nested ``[vehicle_scale.mass]`` tables as dotted names."""
    out: dict[str, Any] = {}
    for k, v in spec.items():
        if k in ("vehicle_scale", "sensor_bias") and isinstance(v, Mapping) and "dist" not in v:
            for name, sub in v.items():
                out[f"{k}.{name}"] = sub
        else:
            out[k] = v
    return out


def parse(spec: Any, source: str = "dict") -> Dispersions:
    """A spec as a :class:`Dispersions`: a dict, ``"default"`` (:data:`DEFAULT`), or an existing
    one. Refusals name the quantity, distribution or parameter."""
    if isinstance(spec, Dispersions):
        return spec
    if spec is None or spec == "default":
        return parse(DEFAULT_SPEC, "default")
    if isinstance(spec, (str, os.PathLike)):
        return load(spec)
    if not isinstance(spec, Mapping):
        raise ParameterError(f"dispersions: expected 'default', a file path or a table, got {type(spec).__name__}", name="dispersions")
    flat = _flatten(spec)
    req = requirement(flat.pop("requirement", None))
    dists = {k: distribution(k, v) for k, v in flat.items()}
    return Dispersions({k: dists[k] for k in QUANTITIES if k in dists}, req, source)


def load(path: str | os.PathLike[str]) -> Dispersions:
    """A spec file: ``.toml`` is TOML, anything else JSON (read by
    :func:`morphenv.conditions.read_table`). A file that cannot be read or parsed is refused
    naming it."""
    content = read_table(path, "dispersions")
    try:
        return parse(content, str(path))
    except ParameterError as exc:
        raise ParameterError(f"dispersions file {str(path)!r}: {exc}", name=exc.name, valid=exc.valid) from exc


def sample(spec: Dispersions, seed: int, i: int | tuple[int, ...]) -> tuple[int, dict[str, float]]:
    """Run ``i``'s ``(episode seed, {quantity: value})`` (see the module docs); every quantity
    of the spec has a value, fixed ones included. A drawn value outside the quantity's valid
    range (a normal's tail) is refused naming the quantity and run. ``i`` may be a tuple of
    integers (the stream is then ``default_rng([seed, *i])``): robust tuning keys a scenario's
    draw by the scenario itself (:mod:`morphenv.robustness.tuning`)."""
    rng = np.random.default_rng([seed, *i] if isinstance(i, tuple) else [seed, i])
    episode_seed = int(rng.integers(0, 2**63))
    values = {}
    for name, d in spec.quantities.items():
        v = d.draw(rng)
        q = QUANTITIES[name]
        if not q.contains(v):
            raise ParameterError(
                f"{name}: run {i} drew {v:g}, outside the valid range {q.valid}: use a truncnormal (or a smaller sigma) for it", name=name, valid=q.valid
            )
        values[name] = v
    return episode_seed, values


def overrides(values: Mapping[str, float]) -> dict[str, Any]:
    """Sampled values as ``morphenv.simulate`` overrides (``vehicle_scale`` and
    ``sensor_bias`` tables, integers as ints)."""
    out: dict[str, Any] = {}
    for name, v in values.items():
        group, _, key = name.partition(".")
        if key:
            out.setdefault(group, {})[key] = float(v)
        else:
            out[name] = int(v) if QUANTITIES[name].integer else float(v)
    if "sensor_bias" in out:
        out["sensor_bias"] = {ch: out["sensor_bias"].get(ch, 0.0) for ch in BIAS_CHANNELS}
    return out


def merge(base: Mapping[str, Any], drawn: Mapping[str, Any]) -> dict[str, Any]:
    """``drawn`` on top of ``base`` (tables such as ``vehicle_scale`` merged key by key; the
    ``sensor_noise`` shorthand split so a drawn noise field replaces its half)."""
    from morphenv.simulation import split_sensor_noise

    out = dict(base)
    if "sensor_noise" in out:
        out.update(split_sensor_noise(out.pop("sensor_noise")))
    for k, v in drawn.items():
        out[k] = {**out[k], **v} if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else v
    return out


def _bounded(bound: float) -> dict[str, Any]:
    """Nominal 1 +- ``bound`` at 3 sigma: a normal of sigma bound/3 truncated at 3 sigma."""
    return {"dist": "truncnormal", "sigma": bound / 3.0, "low": 1.0 - bound, "high": 1.0 + bound}


#: The 3-sigma bound of each vehicle scale in :data:`DEFAULT` (see docs/robustness.md for why).
DEFAULT_BOUNDS: dict[str, float] = {
    "mass": 0.05,
    **dict.fromkeys(("inertia_x", "inertia_y", "inertia_z"), 0.10),
    **dict.fromkeys(("C_A", "C_N", "C_Z", "C_m", "C_n", "C_l"), 0.15),
    **dict.fromkeys(("C_m_delta", "C_n_delta", "C_l_delta"), 0.20),
}

#: The default spec as a table: every vehicle scale a normal around 1 with sigma = bound / 3,
#: truncated at 3 sigma (mass +-5 %, each inertia +-10 %, the aerodynamic coefficients +-15 %,
#: the control effectiveness +-20 %), no sensor noise, bias or delay (those are the grid's
#: questions), requirement: no failure.
DEFAULT_SPEC: dict[str, Any] = {f"vehicle_scale.{k}": _bounded(b) for k, b in DEFAULT_BOUNDS.items() if f"vehicle_scale.{k}" in QUANTITIES}

#: :data:`DEFAULT_SPEC` parsed.
DEFAULT: Dispersions = parse(DEFAULT_SPEC, "default")
