"""The paper's published results as data, and the reproduction of its Table 6.

Che et al., Drones 2023, 7(8), 495, Section 4. :data:`TABLE6` holds the paper's performance
indices (eqs. 44-46), :data:`PHASES` its five flight phases, and :func:`evaluate_paper` runs the
paper scenario on morphenv and sets each index beside the paper's.

The vehicle is the calibrated ``paper-surrogate`` of ``docs/vehicle.md``: the paper publishes no
mass, inertia or aerodynamic data, so our numbers are expected to be of the paper's order, not
equal to it.

>>> from morphenv.paper import evaluate_paper
>>> results = evaluate_paper()
>>> [(r["case"], r["controller"], round(r["ratio"]["tec"], 2)) for r in results]  # doctest: +SKIP
>>> results.trajectories[(1, "mmfac")]                                            # doctest: +SKIP
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from morphenv.errors import ParameterError
from morphenv.simulation import CASES, simulate
from morphenv.trajectory import Trajectory

#: The vehicle every paper reproduction uses (a calibrated surrogate, see docs/vehicle.md).
VEHICLE = "paper-surrogate"

#: One line to print wherever the reproduction's numbers are shown.
SURROGATE_NOTE = (
    "The vehicle is the calibrated 'paper-surrogate' (docs/vehicle.md), not the paper's vehicle: the paper "
    "publishes no mass, inertia or aerodynamic data. 'paper' values are the paper's Table 6; expect the "
    "same order of magnitude, not equality."
)

#: The paper's Table 6: ``TABLE6[(case, controller)] = {"ase": rad^2, "atae": rad, "tec": rad}``.
TABLE6: dict[tuple[int, str], dict[str, float]] = {
    (1, "pd-mfac"): {"ase": 0.0012, "atae": 25.3916, "tec": 0.1740},
    (1, "mmfac"): {"ase": 0.0010, "atae": 19.1274, "tec": 0.1709},
    (2, "pd-mfac"): {"ase": 0.0012, "atae": 27.4523, "tec": 0.1899},
    (2, "mmfac"): {"ase": 0.0010, "atae": 21.2048, "tec": 0.1868},
}

#: Index names, in Table 6's column order, with their units.
INDICES: dict[str, str] = {"ase": "rad^2", "atae": "rad", "tec": "rad"}

#: Display names of the controllers, in Table 6's row order.
CONTROLLER_LABELS: dict[str, str] = {"pd-mfac": "PD-MFAC", "mmfac": "MMFAC"}

#: Euler-angle channels: column name -> (display name, paper symbol).
CHANNELS: dict[str, str] = {"phi": "pitch", "psi": "yaw", "gamma": "roll"}


class Phase(NamedTuple):
    """One phase of the paper scenario (docs/model.md#13-the-paper-scenario)."""

    name: str
    start: float  #: s
    end: float  #: s
    morphing: str
    desired_deg: tuple[float, float, float]  #: (phi, psi, gamma), deg


#: The paper's five phases (Section 4, Figures 3-4).
PHASES: tuple[Phase, ...] = (
    Phase("A", 0.0, 10.0, "State I", (10.0, 0.0, 0.0)),
    Phase("B", 10.0, 13.0, "State I to II", (10.0, 0.0, 0.0)),
    Phase("C", 13.0, 23.0, "State II", (15.0, 2.0, 2.0)),
    Phase("D", 23.0, 26.0, "State II to I", (10.0, 0.0, 0.0)),
    Phase("E", 26.0, 36.0, "State I", (10.0, 0.0, 0.0)),
)

#: Phases whose end-of-phase attitude error :func:`evaluate_paper` reports.
REPORTED_PHASES: tuple[str, ...] = ("A", "C", "E")


class PaperEvaluation(list):
    """The list of result dicts :func:`evaluate_paper` returns (JSON-serialisable as it is), plus
    ``trajectories``: ``{(case, controller): Trajectory}`` for plotting and export."""

    trajectories: dict[tuple[int, str], Trajectory]

    def __init__(self, results=(), trajectories=None):
        super().__init__(results)
        self.trajectories = dict(trajectories or {})


def phase(name: str) -> Phase:
    """The :class:`Phase` called ``name`` (``"A"`` to ``"E"``)."""
    for p in PHASES:
        if p.name == name:
            return p
    raise ParameterError(f"unknown phase {name!r}: valid phases are {', '.join(p.name for p in PHASES)}")


def end_of_phase_errors(traj: Trajectory, phases=REPORTED_PHASES) -> dict[str, dict[str, float] | None]:
    """Attitude error ``desired - actual`` per channel, in degrees, at the last control step of
    each phase (e.g. t = 9.99 s for phase A). ``None`` for a phase the run did not reach."""
    t = np.asarray(traj["t"])
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.01
    out: dict[str, dict[str, float] | None] = {}
    for name in phases:
        end = phase(name).end
        idx = int(np.searchsorted(t, end - 0.5 * dt)) - 1  # last row with t < end
        if idx < 0 or t[-1] < end - 1.5 * dt:
            out[name] = None
            continue
        out[name] = {ch: math.degrees(float(traj[f"{ch}_ref"][idx] - traj[ch][idx])) for ch in CHANNELS}
    return out


def _normalise(values, valid: tuple, name: str) -> list:
    """Deduplicates ``values`` and puts them in ``valid``'s order, refusing unknown ones."""
    if isinstance(values, (str, int)):
        values = (values,)
    values = list(values)
    for v in values:
        if v not in valid or isinstance(v, bool):
            raise ParameterError(f"unknown {name} {v!r}: valid choices are {', '.join(map(repr, valid))}")
    if not values:
        raise ParameterError(f"no {name} given: choose from {', '.join(map(repr, valid))}")
    return [v for v in valid if v in values]


def evaluate_paper(
    cases=(1, 2), controllers=("pd-mfac", "mmfac"), seed: int | None = 0, **overrides: Any
) -> PaperEvaluation:
    """Runs the paper scenario for each case and controller and compares with Table 6.

    Args:
        cases: any of ``1`` (no disturbance), ``2`` (eq. 43 disturbance).
        controllers: any of ``"pd-mfac"``, ``"mmfac"``. Rows come in Table 6's order (case, then
            PD-MFAC before MMFAC) whatever the order given; duplicates are dropped.
        seed: passed to :func:`morphenv.simulate` (the paper scenario is noise-free, so it only
            matters with a ``sensor_noise`` override); fixed by default so runs repeat exactly.
        **overrides: passed to :func:`morphenv.simulate` (e.g. ``substeps=20``).

    Returns:
        A :class:`PaperEvaluation`: a list of dicts with ``case``, ``controller``, ``ours``,
        ``paper`` and ``ratio`` (``ours / paper``), each ``{"ase", "atae", "tec"}``;
        ``termination`` (``"none"`` for a complete run); ``end_of_phase_error_deg``
        (``{"A"|"C"|"E": {"phi", "psi", "gamma"} or None}``, desired - actual, deg); ``rows``
        and ``seed``. Its ``trajectories`` attribute maps ``(case, controller)`` to the run.

    Raises:
        ParameterError: for an unknown case, controller or override, or a bad override value.
    """
    cases = _normalise(cases, CASES, "case")
    controllers = _normalise(controllers, tuple(CONTROLLER_LABELS), "controller")
    results, trajectories = [], {}
    for case in cases:
        for controller in controllers:
            traj = simulate(scenario="paper", case=case, controller=controller, seed=seed, **overrides)
            ours = {k: float(traj.indices[k]) for k in INDICES}
            paper = dict(TABLE6[(case, controller)])
            ratio = {k: (ours[k] / paper[k] if paper[k] else math.nan) for k in INDICES}
            results.append(
                {
                    "case": case,
                    "controller": controller,
                    "ours": ours,
                    "paper": paper,
                    "ratio": ratio,
                    "termination": traj.termination,
                    "end_of_phase_error_deg": end_of_phase_errors(traj),
                    "rows": len(traj),
                    "seed": traj.meta.get("seed"),
                }
            )
            trajectories[(case, controller)] = traj
    return PaperEvaluation(results, trajectories)


def tec_steps(results) -> dict[str, dict[str, float]]:
    """``TEC(case 2) - TEC(case 1)`` per controller that has both cases in ``results``:
    ``{controller: {"ours": rad, "paper": rad}}`` (the paper's step is about 0.016 rad)."""
    by_key = {(r["case"], r["controller"]): r for r in results}
    out = {}
    for controller in CONTROLLER_LABELS:
        r1, r2 = by_key.get((1, controller)), by_key.get((2, controller))
        if r1 and r2:
            out[controller] = {
                "ours": r2["ours"]["tec"] - r1["ours"]["tec"],
                "paper": round(r2["paper"]["tec"] - r1["paper"]["tec"], 10),
            }
    return out
