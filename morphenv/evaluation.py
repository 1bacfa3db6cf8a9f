"""``morphenv.evaluate_gains``: many gain sets, each flown on every scenario of a suite, in Rust
across threads, indices only. What tuners and scorers call.

>>> import morphenv
>>> res = morphenv.evaluate_gains("mmfac", ["paper", {"mmfac": {"roll": {"rho1": 0.016}}}], "val-v0")
>>> res.atae.shape                        # (2, 100): gain set x scenario
>>> res.atae.mean(axis=1)                 # the suite mean of each gain set
>>> res.records(1)[:2]                    # per-episode records of the second gain set

Episode ``(g, s)`` is exactly ``morphenv.simulate(**suite[s].simulate_kwargs(), controller=...,
gains=gain_sets[g], **suite.options, **overrides)``: the same indices and termination, bit for
bit, for any thread count. Ctrl-C stops a call between episodes (``KeyboardInterrupt``); nothing of
it is returned.

Where the episodes run is a backend: an object with ``run(controller, gain_tables, scenarios,
options)`` returning ``(indices (G, S, 3), termination codes (G, S), steps (G, S))`` as
:class:`LocalBackend` does (this machine's threads, GIL released). Another backend (a cluster)
plugs in behind the same method and must return the same numbers.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from morphenv import _core
from morphenv import gains as gains_module
from morphenv import suites as suites_module
from morphenv._checks import check_choice, check_int
from morphenv.errors import ParameterError
from morphenv.simulation import CONTROLLERS, run_options, shorthand_names

__all__ = ["Backend", "EvaluationResult", "LocalBackend", "RunsResult", "evaluate_gains", "evaluate_runs"]

TERMINATION_NAMES = np.array(_core.TERMINATION_NAMES)


class Backend(Protocol):
    """Runs batches of episodes. ``run``: gain tables x core scenario tuples ``(kind, case, seed)``
    with one set of run options (``_core.evaluate_gains``'s result). ``run_many``: runs
    ``((kind, case, seed), run options)`` each with its own options (``_core.evaluate_runs``'s
    result). Either must return exactly what the local core returns for the same input."""

    def run(
        self, controller: str, gain_tables: Sequence[Mapping[str, Any]], scenarios: Sequence[tuple[str, int, int]], options: Mapping[str, Any]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def run_many(
        self, controller: str, runs: Sequence[tuple[tuple[str, int, int], Mapping[str, Any]]], record_every: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]: ...


class LocalBackend:
    """This machine: ``threads`` threads (0: one per core) of the Rust core, GIL released."""

    def __init__(self, threads: int = 0) -> None:
        self.threads = check_int("threads", threads, 0, 1024)

    def run(self, controller, gain_tables, scenarios, options):
        return _core.evaluate_gains(controller, list(gain_tables), list(scenarios), dict(options), self.threads)

    def run_many(self, controller, runs, record_every):
        return _core.evaluate_runs(controller, [(tuple(ref), dict(options)) for ref, options in runs], self.threads, record_every)

    def __repr__(self) -> str:
        return f"LocalBackend(threads={self.threads})"


@dataclass(frozen=True)
class EvaluationResult:
    """The outcome of every ``(gain set, scenario)`` episode: arrays of shape ``(G, S)``.

    ``ase``, ``atae``, ``tec`` (a diverged episode's run up to its divergence), ``termination``
    (names, ``"none"``: flew to the end), ``failed`` (a divergence limit ended it), ``steps``
    (control steps flown); ``refs`` the suite's scenarios, ``seconds`` the wall time.
    """

    controller: str
    suite: str
    refs: tuple[suites_module.ScenarioRef, ...]
    ase: np.ndarray
    atae: np.ndarray
    tec: np.ndarray
    termination: np.ndarray
    steps: np.ndarray
    seconds: float

    @classmethod
    def from_runs(cls, controller: str, suite: Any, runs: Any, gain_sets: int, seconds: float) -> EvaluationResult:
        """``evaluate_runs``' result of ``gain_sets`` x ``len(suite)`` runs (gain set by gain set,
        each over the suite's scenarios in order) as the ``(G, S)`` arrays ``evaluate_gains`` gives."""
        shape = (gain_sets, len(suite))
        return cls(
            controller=controller,
            suite=suite.name,
            refs=suite.refs,
            ase=np.asarray(runs.ase, dtype=np.float64).reshape(shape),
            atae=np.asarray(runs.atae, dtype=np.float64).reshape(shape),
            tec=np.asarray(runs.tec, dtype=np.float64).reshape(shape),
            termination=np.asarray(runs.termination).reshape(shape),
            steps=np.asarray(runs.steps, dtype=np.int64).reshape(shape),
            seconds=seconds,
        )

    @property
    def failed(self) -> np.ndarray:
        return self.termination != "none"

    @property
    def episodes(self) -> int:
        return int(self.ase.size)

    def index(self, name: str) -> np.ndarray:
        """``ase``, ``atae`` or ``tec`` by name."""
        return getattr(self, check_choice("index", name, ("ase", "atae", "tec")))

    def records(self, g: int = 0) -> list[dict[str, Any]]:
        """Gain set ``g``'s episodes as records (``seed``, ``label``, ``case``, the indices,
        ``termination``, ``diverged``, ``length`` in control steps)."""
        return [
            {
                "seed": r.seed,
                "label": r.label,
                "case": r.case,
                "ase": float(self.ase[g, s]),
                "atae": float(self.atae[g, s]),
                "tec": float(self.tec[g, s]),
                "termination": str(self.termination[g, s]),
                "diverged": bool(self.failed[g, s]),
                "length": int(self.steps[g, s]),
            }
            for s, r in enumerate(self.refs)
        ]


def evaluate_gains(
    controller: str,
    gain_sets: Sequence[Any],
    suite: str | suites_module.Suite,
    threads: int = 0,
    backend: Backend | None = None,
    **overrides: Any,
) -> EvaluationResult:
    """Flies each of ``gain_sets`` on every scenario of ``suite`` with ``controller``.

    Args:
        controller: ``"mmfac"`` or ``"pd-mfac"``.
        gain_sets: each anything ``gains=`` takes (a GainSet, a gains table overriding the
            paper's, a gains file's content, a preset name, a path); ``None`` is the paper's.
        suite: a :class:`~morphenv.suites.Suite` or a registered suite's name.
        threads: threads of the default backend (0: one per core); ignored with ``backend``.
        backend: where the episodes run (default :class:`LocalBackend`).
        **overrides: any of ``morphenv.simulation.OVERRIDES`` but ``gains``, on top of the
            suite's own options.

    Returns:
        An :class:`EvaluationResult`.

    Raises:
        ParameterError: an unknown controller, suite or override, a gain set out of range (named
            ``gain_sets[g]...``), an override out of range.
    """
    check_choice("controller", controller, CONTROLLERS)
    suite = suites_module.get(suite)
    if "gains" in overrides:
        raise ParameterError("gains: give the gains as gain_sets, not as an override", name="gains")
    if isinstance(gain_sets, (str, Mapping, gains_module.GainSet)):
        raise ParameterError("gain_sets: expected a sequence of gain sets, e.g. [gains]", name="gain_sets")
    tables = []
    for g, spec in enumerate(gain_sets):
        try:
            gain_set = gains_module.resolve(spec)
            gain_set.attitude_loop_for(controller)
        except ParameterError as exc:
            inner = (exc.name or "gains").removeprefix("gains").lstrip(".")
            name = f"gain_sets[{g}]" + (f".{inner}" if inner else "")
            raise ParameterError(f"gain_sets[{g}]: {exc}", name=name, valid=exc.valid) from exc
        tables.append(gain_set.table())
    given = {**suite.options, **overrides}
    options = run_options(given, controller)
    backend = backend if backend is not None else LocalBackend(threads)
    start = time.perf_counter()
    with shorthand_names(given):
        indices, codes, steps = backend.run(controller, tables, [r.core() for r in suite], options)
    seconds = time.perf_counter() - start
    indices = np.asarray(indices, dtype=np.float64).reshape(len(tables), len(suite), 3)
    return EvaluationResult(
        controller=controller,
        suite=suite.name,
        refs=suite.refs,
        ase=indices[:, :, 0],
        atae=indices[:, :, 1],
        tec=indices[:, :, 2],
        termination=TERMINATION_NAMES[np.asarray(codes, dtype=np.intp)].reshape(len(tables), len(suite)),
        steps=np.asarray(steps, dtype=np.int64).reshape(len(tables), len(suite)),
        seconds=seconds,
    )


@dataclass(frozen=True)
class RunsResult:
    """The outcome of every run of :func:`evaluate_runs`: arrays of shape ``(R,)`` (``ase``,
    ``atae``, ``tec``, ``termination``, ``failed``, ``steps``), ``peak_error`` ``(R, 3)`` (the
    largest ``|attitude error|`` per channel, roll, yaw, pitch, rad), and with ``record_every``
    ``errors`` ``(R, T, 3)`` float32 (the signed attitude error every ``record_every`` control
    steps, NaN past a run's end) at ``times`` ``(T,)`` s; else both None."""

    controller: str
    ase: np.ndarray
    atae: np.ndarray
    tec: np.ndarray
    termination: np.ndarray
    steps: np.ndarray
    peak_error: np.ndarray
    errors: np.ndarray | None
    times: np.ndarray | None
    seconds: float

    @property
    def failed(self) -> np.ndarray:
        return self.termination != "none"

    def index(self, name: str) -> np.ndarray:
        """``ase``, ``atae`` or ``tec`` by name."""
        return getattr(self, check_choice("index", name, ("ase", "atae", "tec")))


def evaluate_runs(
    controller: str,
    runs: Sequence[tuple[suites_module.ScenarioRef, Mapping[str, Any]]],
    threads: int = 0,
    backend: Backend | None = None,
    record_every: int = 0,
) -> RunsResult:
    """Flies each run ``(scenario, overrides)`` with ``controller``, every run with its own
    overrides (any of ``morphenv.simulation.OVERRIDES``, ``gains`` included): what a Monte Carlo
    study of dispersed runs calls. Run ``r`` is exactly ``morphenv.simulate(**scenario.simulate_kwargs(),
    controller=controller, **overrides)``, bit for bit, for any thread count or backend.

    Args:
        controller: ``"mmfac"`` or ``"pd-mfac"``.
        runs: ``(ScenarioRef, overrides)`` pairs.
        threads: threads of the default backend (0: one per core).
        backend: where the runs fly (default :class:`LocalBackend`).
        record_every: also record the attitude error every this many control steps (0: no).

    Raises:
        ParameterError: an unknown controller, an override out of range (named ``runs[r]...``).
    """
    check_choice("controller", controller, CONTROLLERS)
    record_every = check_int("record_every", record_every, 0, _core.MAX_STEPS)
    core_runs = []
    # Runs mostly share their gains (a study's policy): each distinct gains value is resolved and
    # checked once, since that costs a tenth of an episode and would run serially before the batch.
    tables: dict[Any, dict[str, Any]] = {}
    for r, (ref, overrides) in enumerate(runs):
        if not isinstance(ref, suites_module.ScenarioRef):
            raise ParameterError(f"runs[{r}]: expected (ScenarioRef, overrides), got {type(ref).__name__}", name=f"runs[{r}]")
        try:
            rest = dict(overrides)
            gains = rest.pop("gains", None)
            with shorthand_names(rest):
                options = run_options(rest, controller)
            if gains is not None:
                key = _gains_key(gains)
                if key not in tables:
                    gain_set = gains_module.resolve(gains)
                    gain_set.attitude_loop_for(controller)
                    tables[key] = gain_set.table()
                options["gains"] = tables[key]
        except ParameterError as exc:
            raise ParameterError(f"runs[{r}]: {exc}", name=f"runs[{r}].{exc.name}", valid=exc.valid) from exc
        core_runs.append((ref.core(), options))
    backend = backend if backend is not None else LocalBackend(threads)
    start = time.perf_counter()
    indices, codes, steps, peak, errors = backend.run_many(controller, core_runs, record_every)
    seconds = time.perf_counter() - start
    indices = np.asarray(indices, dtype=np.float64).reshape(len(core_runs), 3)
    times = None if errors is None else np.arange(np.shape(errors)[1]) * record_every * _core.CONTROL_STEP
    return RunsResult(
        controller=controller,
        ase=indices[:, 0],
        atae=indices[:, 1],
        tec=indices[:, 2],
        termination=TERMINATION_NAMES[np.asarray(codes, dtype=np.intp)],
        steps=np.asarray(steps, dtype=np.int64),
        peak_error=np.asarray(peak, dtype=np.float64).reshape(len(core_runs), 3),
        errors=None if errors is None else np.asarray(errors),
        times=times,
        seconds=seconds,
    )


def _gains_key(gains: Any) -> Any:
    """A hashable stand-in for a ``gains=`` value: equal keys resolve to the same gain set."""
    if isinstance(gains, gains_module.GainSet):
        return ("gain set", json.dumps(gains.to_dict(), sort_keys=True))
    if isinstance(gains, Mapping):
        return ("table", json.dumps(gains, sort_keys=True, default=str))
    return ("name", str(gains))
