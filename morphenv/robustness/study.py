"""``morphenv robustness``: a Monte Carlo dispersion study, N dispersed runs per policy on one
scenario (a paper case) or a suite, every policy on the same draws, or a grid of two quantities
(the noise-and-delay question) with the dispersion spec in every cell.

>>> from morphenv.robustness import robustness
>>> summary = robustness(["mmfac", "pd-mfac"], case=2, runs=2000, seed=0, out="runs/robust")  # doctest: +SKIP
>>> summary["policies"]["mmfac"]["success_lower_bound"]                                       # doctest: +SKIP

**Runs and files.** Run ``i`` flies the values :func:`~morphenv.robustness.dispersions.sample`
draws for ``(seed, i)``: on a paper case with the drawn episode seed as its sensor-noise seed,
on a suite its scenario ``i mod len(suite)``. The runs go through
:func:`morphenv.evaluation.evaluate_runs` in chunks of ``chunk`` runs; each chunk's rows (every
policy) are appended to ``runs.csv`` (``grid.csv`` for a grid) in one write, flushed and fsynced,
so a killed study loses at most the chunk in flight (a model, an SB3 ``.zip``, flies its own
env instead, the chunk's runs stepped together: :func:`fly_model`). ``resume=True`` reads the
file back (a torn last line is dropped), checks the study's settings against ``study.json`` and
flies only the ``(cell, run, policy)`` triples it lacks: every run exactly once, the same
numbers as an uninterrupted study (the summary is computed from the file, rows in run order).
The attitude error every 0.1 s of paper-case runs is kept beside it (``errors/``) for the
envelope figure.

**Outputs**: ``summary.json`` (:mod:`morphenv.robustness.report`), ``provenance.json``
(command, commit, versions, seed, settings, wall clock of every session), ``study.json``, and
the figures of :mod:`morphenv.robustness.figures`.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from morphenv import gains as gains_module
from morphenv import suites as suites_module
from morphenv._checks import check_choice, check_int
from morphenv._files import write_atomic
from morphenv._provenance import git_commit, versions
from morphenv.errors import ParameterError
from morphenv.robustness import dispersions as disp
from morphenv.simulation import CASES, run_options

__all__ = ["DEFAULT_GRID_RUNS", "DEFAULT_RUNS", "ENV_OVERRIDES", "Policy", "fly_model", "model_env_kwargs", "parse_grid", "resolve_policy", "robustness"]

#: Runs per policy of a study, and per policy and cell of a grid.
DEFAULT_RUNS = 2000
DEFAULT_GRID_RUNS = 200
#: Runs per evaluate_runs call (and per append to the results file).
CHUNK = 200
#: Control steps between the recorded attitude-error samples of a paper-case run (0.1 s).
RECORD_EVERY = 10
#: The grid's shorthand quantities: ``sensor_noise`` is simulate's float shorthand, the angle noise.
GRID_ALIASES = {"sensor_noise": "sensor_angle_std"}
RESULT_COLUMNS = ("ase", "atae", "tec", "termination", "failed", "steps", "peak_error_roll", "peak_error_yaw", "peak_error_pitch")
STR_COLUMNS = ("policy", "scenario", "termination")


# --------------------------------------------------------------------------------------------
# policies


@dataclass(frozen=True)
class Policy:
    """A policy as the study flies it and records it (``study.json``): its ``label``,
    ``controller`` and gains table (None: the paper's); or, with ``controller`` ``"env"``,
    ``model`` (a :class:`~morphenv.policies.Policy`) flying its env with ``env_kwargs`` (the
    action kwargs of its training config). Made by :func:`resolve_policy`."""

    label: str
    controller: str
    gains: Mapping[str, Any] | None = None
    model: Any = field(default=None, compare=False, repr=False)
    env_kwargs: Mapping[str, Any] | None = None

    def describe(self) -> dict[str, Any]:
        if self.model is not None:
            return {
                "label": self.label,
                "controller": self.controller,
                "env_id": self.model.env_id,
                "source": self.model.source,
                "env_kwargs": dict(self.env_kwargs or {}),
            }
        return {"label": self.label, "controller": self.controller, "gains": None if self.gains is None else gains_module.resolve(dict(self.gains)).overrides()}


def resolve_policy(spec: Any) -> Policy:
    """The study's :class:`Policy` for ``spec``, anything :func:`morphenv.policies.resolve` takes:
    one of the paper's controllers (a name, a gains preset or file) flies
    :func:`morphenv.evaluation.evaluate_runs`; any other policy (an SB3 model, a constant-action
    file, an RLlib checkpoint, a registered kind, from Python an object with ``predict``) flies its
    env (:func:`fly_model`) with the action kwargs of its training config."""
    from morphenv import policies

    if isinstance(spec, Policy):
        return spec
    text = str(spec) if isinstance(spec, (str, os.PathLike)) else None
    try:
        resolved = policies.resolve(spec)
    except ParameterError as exc:
        raise ParameterError(f"policy {text or spec!r}: {exc}", name="policy", valid=exc.valid or policies.policy_kinds()) from exc
    if resolved.kind == "controller":
        resolved.gains.attitude_loop_for(resolved.controller)
        # a controller named by name flies the paper's gains, as evaluate_runs' default
        return Policy(text or resolved.label, resolved.controller, None if resolved.loader == "baseline" else resolved.gains.table())
    from morphenv.envs import core_config

    carried = policies.action_kwargs(resolved)  # only what gives the actions their meaning: the study defines the runs
    core_config(resolved.env_id, **carried)
    return Policy(text or resolved.label, "env", model=resolved, env_kwargs=carried)


#: The simulate overrides a run of a policy flown through its env may have (the env kwargs of the
#: same name; ``steps``, in control steps, becomes the env's ``episode_steps``).
ENV_OVERRIDES = ("vehicle_scale", "sensor_angle_std", "sensor_rate_std", "sensor_bias", "delay_steps", "input_delay_steps", "steps")


def model_env_kwargs(policy: Policy, case: int, options: Mapping[str, Any]) -> dict[str, Any]:
    """The env kwargs of one run of ``policy`` (flown through its env) on paper case ``case``
    with the run's simulate ``options``; ParameterError naming an option the env does not take."""
    from morphenv.envs import ALL_ENV_IDS, env_info

    unknown = [k for k in options if k not in ENV_OVERRIDES]
    if unknown:
        raise ParameterError(
            f"policy {policy.label!r} flies {policy.model.env_id}, which has no {unknown[0]!r}: "
            f"a policy flown through its env takes only {', '.join(ENV_OVERRIDES)} (drop {unknown[0]} from the dispersions, grid and overrides)",
            name=unknown[0],
            valid=", ".join(ENV_OVERRIDES),
        )
    kind = ALL_ENV_IDS[policy.model.env_id]
    kwargs = {**(policy.env_kwargs or {}), "scenario": "paper", "case": case, **{k: v for k, v in options.items() if k != "steps"}}
    if "steps" in options:
        per = int(env_info(kind, **kwargs)["control_steps_per_env_step"])
        steps = int(options["steps"])
        if steps % per:
            raise ParameterError(f"steps = {steps}: {policy.label!r} flies {per} control steps per env step, give a multiple of {per}", name="steps")
        kwargs["episode_steps"] = steps // per
    env_info(kind, **kwargs)  # the core's checks, before anything flies
    return kwargs


def _control_steps_per_env_step(policy: Policy, kwargs: Mapping[str, Any], record_every: int) -> int:
    """Control steps of one env step of ``policy``'s env; refused unless they divide ``record_every``
    (the error is seen only between env steps)."""
    from morphenv.envs import env_info

    per = int(env_info(policy.model.env_id, **kwargs)["control_steps_per_env_step"])
    if record_every and record_every % per:
        raise ParameterError(
            f"policy {policy.label!r}: decision_interval = {per}: the study records the attitude error "
            f"every {record_every} control steps, so it must divide {record_every}",
            name="decision_interval",
            valid=f"a divisor of {record_every}",
        )
    return per


def fly_model(policy: Policy, runs: Sequence[tuple[Mapping[str, Any], int]], record_every: int) -> Any:
    """Flies ``policy`` (a model, through its env) once per ``(env_kwargs, episode_seed)`` and
    returns what :func:`morphenv.evaluation.evaluate_runs` returns (a ``RunsResult``).

    The runs fly :func:`morphenv.policies.fly`, each run its own group (the runs' kwargs differ)
    reset with its episode seed, all stepping together. The true attitude error is read before
    every env step of a run still flying: its peak per channel, and every ``record_every``
    control steps the envelope sample (NaN past the end). A GainTuning model's env step is
    ``decision_interval`` control steps, so its error is seen only at env steps: its peak is over
    those, and ``record_every`` must be a multiple of ``decision_interval``. A noisy run's noise
    stream is the env's, drawn from the episode seed, not the one ``evaluate_runs`` draws for a
    controller.
    """
    from morphenv import _core
    from morphenv.envs import ALL_ENV_IDS, env_info
    from morphenv.evaluation import RunsResult
    from morphenv.policies import fly

    started = time.perf_counter()
    kind = ALL_ENV_IDS[policy.model.env_id]
    infos = [env_info(kind, **kw) for kw, _ in runs]
    per = _control_steps_per_env_step(policy, runs[0][0], record_every)
    n = len(runs)
    samples = max(math.ceil(int(info["episode_control_steps"]) / record_every) for info in infos) if record_every else 0
    errors = np.full((n, samples, 3), np.nan, dtype=np.float32)
    peak = np.zeros((n, 3))
    control_steps = [0]  # flown by every run still flying

    def observe(batches: Sequence[Any], done: Sequence[np.ndarray]) -> None:
        k = control_steps[0]
        record = record_every and k % record_every == 0
        for i in np.flatnonzero(~np.concatenate(done)).tolist():  # the runs still flying (one sub-env a batch)
            e = batches[i].attitude_errors()[0]
            np.maximum(peak[i], np.abs(e), out=peak[i])
            if record:
                errors[i, k // record_every] = e
        control_steps[0] = k + per

    flown = fly(
        policy.model,
        [(kw, [int(seed)]) for kw, seed in runs],
        before_step=observe,
        extra=lambda batch, i: {"control_steps": int(batch.episode_lengths()[i])},
    )
    records = [group[0] for group in flown]
    indices = np.array([[r["ase"], r["atae"], r["tec"]] for r in records], dtype=np.float64).reshape(n, 3)
    steps = np.array([r["control_steps"] for r in records], dtype=np.int64)
    termination = np.array([r["termination"] for r in records], dtype=object)
    if record_every:
        errors = errors[:, : max(math.ceil(int(s) / record_every) for s in steps)]
    return RunsResult(
        controller=policy.label,
        ase=indices[:, 0],
        atae=indices[:, 1],
        tec=indices[:, 2],
        termination=termination,
        steps=steps,
        peak_error=peak,
        errors=errors if record_every else None,
        times=np.arange(errors.shape[1]) * record_every * _core.CONTROL_STEP if record_every else None,
        seconds=time.perf_counter() - started,
    )


# --------------------------------------------------------------------------------------------
# the grid


def parse_grid(grid: Any) -> list[tuple[str, list[float]]]:
    """``["sensor_noise=0,1e-4", "input_delay_steps=0,1,2"]`` (or ``{name: [values]}``) as
    ``[(name, values)]``: one or two quantities (any of the dispersion quantities, or
    ``sensor_noise`` for the angle noise), each value in its valid range."""
    if isinstance(grid, str):
        grid = grid.replace(";", " ").split()
    if isinstance(grid, Mapping):
        items = [(str(k), list(v) if isinstance(v, (list, tuple)) else [v]) for k, v in grid.items()]
    else:
        items = []
        for part in grid:
            name, sep, values = str(part).partition("=")
            if not sep or not values.strip():
                raise ParameterError(f"grid: expected QUANTITY=V1,V2,..., got {part!r}", name="grid", valid="e.g. sensor_noise=0,1e-4 input_delay_steps=0,1,2")
            try:
                items.append((name.strip(), [float(v) for v in values.split(",")]))
            except ValueError as exc:
                raise ParameterError(f"grid: {name.strip()}: values must be numbers, got {values!r}", name=f"grid.{name.strip()}") from exc
    if not 1 <= len(items) <= 2:
        raise ParameterError(f"grid: give one or two quantities, got {len(items)}", name="grid")
    names = [GRID_ALIASES.get(n, n) for n, _ in items]
    if len(set(names)) != len(names):
        raise ParameterError(f"grid: {items[0][0]} and {items[1][0]} set the same quantity", name="grid")
    out = []
    for name, values in items:
        quantity = GRID_ALIASES.get(name, name)
        if quantity not in disp.QUANTITIES:
            valid = ", ".join([*GRID_ALIASES, *disp.QUANTITIES])
            raise ParameterError(f"grid: unknown quantity {name!r}: valid quantities are {valid}", name=f"grid.{name}", valid=valid)
        q = disp.QUANTITIES[quantity]
        if not values or len(set(values)) != len(values):
            raise ParameterError(f"grid.{name}: give distinct values, got {values!r}", name=f"grid.{name}")
        checked = []
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)) or not q.contains(float(v)):
                raise ParameterError(f"grid.{name} = {v!r} is outside its valid range {q.valid}", name=f"grid.{name}", valid=q.valid)
            if q.integer and float(v) != int(v):
                raise ParameterError(f"grid.{name} = {v!r}: {name} is an integer", name=f"grid.{name}", valid=f"integers in {q.valid}")
            checked.append(float(v))
        out.append((name, checked))
    return out


# --------------------------------------------------------------------------------------------
# backends


def make_backend(backend: Any, address: str | None = None) -> Any:
    """``None``/``"local"``: evaluate_runs' own local backend; ``"ray"``:
    ``morphenv.backends.ray.RayBackend(address)``, connected; an object with ``run_many``: itself
    (:func:`morphenv.backends.resolve_backend`)."""
    from morphenv.backends import resolve_backend

    return resolve_backend(backend, address, needs="run_many")


# --------------------------------------------------------------------------------------------
# the results file


def _cell(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))  # round-trips exactly: a resumed study reads back what it wrote
    return str(value)


def _read_rows(path: Path, columns: Sequence[str]) -> list[dict[str, str]]:
    """The complete rows of a results file; a torn last line (a write cut by a kill) is cut off
    the file."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        data = data[: data.rfind(b"\n") + 1]
        with open(path, "r+b") as f:
            f.truncate(len(data))
    reader = csv.reader(io.StringIO(data.decode()))
    header = next(reader, None)
    if header is None:
        return []
    if header != list(columns):
        raise ParameterError(f"{str(path)!r} has other columns than this study writes: it is another study's; choose another out", name="out")
    return [dict(zip(columns, row, strict=True)) for row in reader if len(row) == len(columns)]


def _columns_to_arrays(rows: list[dict[str, str]], columns: Sequence[str]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for c in columns:
        values = [r[c] for r in rows]
        if c in STR_COLUMNS:
            out[c] = np.array(values, dtype=object)
        elif c in ("cell", "run", "episode_seed", "steps") or c in INTEGER_QUANTITIES:
            out[c] = np.array([int(float(v)) for v in values], dtype=np.int64)
        elif c in ("failed", "success"):
            out[c] = np.array([v == "1" for v in values], dtype=bool)
        else:
            out[c] = np.array([float(v) for v in values], dtype=np.float64)
    return out


INTEGER_QUANTITIES = tuple(k for k, q in disp.QUANTITIES.items() if q.integer)


# --------------------------------------------------------------------------------------------
# progress


class _Progress:
    """tqdm's bar (with its ETA) where tqdm is installed, else a line on stderr per chunk."""

    def __init__(self, total: int, done: int, enabled: bool, what: str) -> None:
        self.enabled, self.total, self.done, self.start, self.start_done, self.bar = enabled, total, done, time.perf_counter(), done, None
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=done, unit="run", desc=what, file=sys.stderr, dynamic_ncols=True)
            except ImportError:
                pass

    def update(self, n: int) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
        elif self.enabled:
            elapsed = time.perf_counter() - self.start
            rate = (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            print(f"\rrobustness: {self.done}/{self.total} runs, {rate:.0f} runs/s, ETA {eta:.0f} s", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr)


# --------------------------------------------------------------------------------------------
# the study


def _phase_end_errors(errors: np.ndarray, times: np.ndarray, phases: Sequence[str]) -> np.ndarray:
    """(R, phases) max |attitude error| over the channels, deg, at each phase's last recorded
    sample before its end; NaN where the run did not fly that far."""
    from morphenv.paper import phase

    out = np.full((errors.shape[0], len(phases)), np.nan)
    spacing = float(times[1] - times[0]) if len(times) > 1 else 0.0
    for j, name in enumerate(phases):
        p = phase(name)
        idx = int(np.searchsorted(times, p.end - 1e-9)) - 1
        if idx < 0 or idx >= errors.shape[1] or p.end - times[idx] > spacing + 1e-9:
            continue  # the scenario ends before this phase does
        out[:, j] = np.degrees(np.max(np.abs(errors[:, idx, :].astype(np.float64)), axis=1))
    return out


def _success(req: disp.Requirement, failed: np.ndarray, indices: Mapping[str, np.ndarray], phase_err: np.ndarray | None) -> np.ndarray:
    ok = ~failed if req.no_failure else np.ones(failed.shape, dtype=bool)
    for k, limit in req.limits.items():
        ok &= indices[k] <= limit
    if req.end_of_phase_error_deg is not None and phase_err is not None:
        # a phase a run did not reach: a violation if the run failed, not applicable if the
        # scenario is shorter than the phase (a steps override)
        reached = np.isfinite(phase_err)
        within = np.where(reached, phase_err <= req.end_of_phase_error_deg, ~failed[:, None])
        ok &= np.all(within, axis=1)
    return ok


def robustness(
    policies: Sequence[Any],
    scenario: str = "paper",
    case: int | None = None,
    suite: Any = None,
    dispersions: Any = "default",
    runs: int | None = None,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
    *,
    backend: Any = None,
    address: str | None = None,
    resume: bool = False,
    grid: Any = None,
    threads: int = 0,
    chunk: int = CHUNK,
    progress: bool = True,
    overrides: Mapping[str, Any] | None = None,
    n_resamples: int | None = None,
    command: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Runs the study (see the module docs) and returns what ``out/summary.json`` holds.

    Args:
        policies: each anything :func:`morphenv.policies.resolve` takes: one of the paper's
            controllers (``"mmfac"``, ``"pd-mfac"``, a gains preset or a gains file); or a model
            (an SB3 ``.zip`` or ``morphenv train`` directory, a constant-action file, a
            registered kind, from Python an object with ``predict``), flown through its env on
            the paper case (:func:`fly_model`; no suite, only the overrides of :data:`ENV_OVERRIDES`).
        scenario, case: ``"paper"`` and its case (default 2); or give ``suite`` (a name or a
            Suite) instead.
        dispersions: ``"default"``, a spec file (JSON/TOML) or a table
            (:mod:`morphenv.robustness.dispersions`).
        runs: runs per policy (default 2000), per policy and cell with ``grid`` (default 200).
        seed: the draws' seed (run ``i`` draws from ``default_rng([seed, i])``).
        out: the output directory.
        backend, address: ``"local"`` (default), ``"ray"`` with its cluster address, or a
            backend object (``run_many``).
        resume: continue the study whose results ``out`` holds.
        grid: ``["Q1=v,v,...", "Q2=v,..."]`` or ``{Q: [v, ...]}`` (:func:`parse_grid`).
        threads: threads of the local backend (0: one per core).
        chunk: runs per evaluate_runs call and per append to the results file.
        progress: a progress bar with its ETA on stderr.
        overrides: simulate overrides every run gets beneath the drawn values (e.g. ``steps``).
        n_resamples: bootstrap resamples of the pairwise CIs (default that of morphenv.confidence).
        command: the command line recorded in the provenance.

    Raises:
        ParameterError: naming the refused argument; nothing in ``out`` is lost.
    """
    from morphenv import evaluation
    from morphenv.robustness import figures, report

    labels_policies = [resolve_policy(p) for p in (policies if not isinstance(policies, (str, Policy)) else [policies])]
    if not labels_policies:
        raise ParameterError("policies: give at least one policy", name="policy")
    labels = [p.label for p in labels_policies]
    if len(set(labels)) != len(labels):
        raise ParameterError(f"policies: {labels!r} names a policy twice", name="policy")
    if suite is not None:
        if case is not None:
            raise ParameterError("case applies to the paper scenario, not with a suite", name="case")
        suite = suites_module.get(suite)
        scenario = "suite"
    else:
        check_choice("scenario", scenario, ("paper",))
        case = check_choice("case", 2 if case is None else case, CASES)
    spec = disp.parse(dispersions)
    cells_axes = parse_grid(grid) if grid is not None else []
    runs = check_int("runs", (DEFAULT_GRID_RUNS if cells_axes else DEFAULT_RUNS) if runs is None else runs, 1, 10**9)
    seed = check_int("seed", seed, 0, 2**63 - 1)
    threads = check_int("threads", threads, 0, 1024)
    chunk = check_int("chunk", chunk, 1, 10**6)
    if out is None:
        raise ParameterError("out: give the output directory", name="out")
    if spec.requirement.end_of_phase_error_deg is not None and suite is not None:
        raise ParameterError("requirement.end_of_phase_error_deg applies to the paper scenario only, not to a suite", name="requirement.end_of_phase_error_deg")
    base = dict(overrides or {})
    if suite is not None:
        base = {**suite.options, **base}
    if "gains" in base:
        raise ParameterError("overrides.gains: the policies carry the gains", name="overrides.gains")
    backend_obj = make_backend(backend, address)

    cells = [dict(zip([n for n, _ in cells_axes], values, strict=True)) for values in itertools.product(*(v for _, v in cells_axes))] or [{}]
    quantity_names = [k for k in disp.QUANTITIES if k in spec.quantities or k in {GRID_ALIASES.get(n, n) for n, _ in cells_axes}]
    record_every = RECORD_EVERY if suite is None else 0
    phases = list(spec.requirement.phases) if suite is None else []
    columns = [
        *(("cell", *(n for n, _ in cells_axes)) if cells_axes else ()),
        "run",
        "policy",
        "scenario",
        "episode_seed",
        *quantity_names,
        *RESULT_COLUMNS,
        *(f"end_error_deg_{p}" for p in phases),
        "success",
    ]
    # every draw first: a refused value (a normal's tail out of range) stops the study before it flies
    draws = [disp.sample(spec, seed, i) for i in range(runs)]

    # the first run's options through simulate's checks: an override this build does not know stops
    # the study before it writes anything
    for policy in labels_policies:
        first_options = disp.merge(base, disp.overrides({**draws[0][1], **{GRID_ALIASES.get(n, n): v for n, v in cells[0].items()}}))
        if policy.model is not None:
            if suite is not None:
                raise ParameterError(f"policy {policy.label!r} flies its env on the paper scenario: give a case, not a suite", name="suite")
            for cell in cells:  # a grid quantity the env does not take is refused here, not mid-study
                kwargs = model_env_kwargs(
                    policy, case, disp.merge(base, disp.overrides({**draws[0][1], **{GRID_ALIASES.get(n, n): v for n, v in cell.items()}}))
                )
            _control_steps_per_env_step(policy, kwargs, record_every)
        else:
            run_options({**first_options, **({"gains": policy.gains} if policy.gains is not None else {})}, policy.controller)

    out = Path(out)
    results = out / ("grid.csv" if cells_axes else "runs.csv")
    settings = {
        "policies": [p.describe() for p in labels_policies],
        "scenario": scenario,
        "case": case,
        "suite": None if suite is None else {"name": suite.name, "fingerprint_scenarios": len(suite)},
        "dispersions": spec.to_dict(),
        "grid": [[n, v] for n, v in cells_axes] or None,
        "runs": runs,
        "seed": seed,
        "overrides": {k: v for k, v in (overrides or {}).items()},
        "columns": columns,
    }
    settings = json.loads(json.dumps(settings, default=str))
    study_file = out / "study.json"
    previous_sessions: list[dict[str, Any]] = []
    if resume:
        if not study_file.exists():
            raise ParameterError(f"resume: {str(out)!r} holds no study (no study.json) to continue", name="resume")
        stored = json.loads(study_file.read_text())
        for key, value in settings.items():
            if stored.get(key) != value:
                raise ParameterError(
                    f"resume: the study in {str(out)!r} was made with another {key} ({stored.get(key)!r}): run it with the same settings", name=key
                )
        prov = out / "provenance.json"
        if prov.exists():
            previous_sessions = json.loads(prov.read_text()).get("sessions", [])
    elif study_file.exists() or results.exists():
        raise ParameterError(f"out {str(out)!r} holds a study: pass resume (--resume) to continue it, or choose another out", name="out")
    out.mkdir(parents=True, exist_ok=True)
    if not resume:
        write_atomic(study_file, json.dumps(settings, indent=2) + "\n")
    done: set[tuple[int, int, str]] = set()
    if results.exists():
        for r in _read_rows(results, columns):
            done.add((int(r.get("cell", 0)), int(r["run"]), r["policy"]))
    else:
        write_atomic(results, ",".join(columns) + "\n")
    keep_errors = record_every > 0 and not cells_axes
    if keep_errors:
        (out / "errors").mkdir(exist_ok=True)

    start, started_unix = time.perf_counter(), round(time.time(), 3)

    def write_provenance(state: str) -> None:
        # written as the session starts too, so a killed session still shows in the record
        session = {"started_unix": started_unix, "wall_clock_s": round(time.perf_counter() - start, 3), "state": state}
        sessions = [*previous_sessions, session]
        provenance = {
            "command": list(command) if command is not None else None,
            "commit": git_commit(),
            "versions": versions(("scipy", "matplotlib", "tqdm")),
            "seed": seed,
            "seeds": f"run i draws from numpy.random.default_rng([{seed}, i]): first its episode seed, then the quantities",
            "backend": repr(backend_obj) if backend_obj is not None else f"local (threads={threads})",
            "chunk": chunk,
            "settings": settings,
            "sessions": sessions,
            "wall_clock_s": round(sum(x["wall_clock_s"] for x in sessions), 3),
        }
        write_atomic(out / "provenance.json", json.dumps(provenance, indent=2, default=str) + "\n")

    write_provenance("running (or killed)")
    total = len(cells) * runs * len(labels_policies)
    bar = _Progress(total, len(done), progress, "robustness")
    ref_of = (lambda i, eseed: suites_module.ScenarioRef("paper", eseed, case)) if suite is None else (lambda i, eseed: suite[i % len(suite)])
    interrupted = False
    try:
        with open(results, "a", newline="") as fh:
            for c, cell in enumerate(cells):
                fixed = {GRID_ALIASES.get(n, n): v for n, v in cell.items()}
                for first in range(0, runs, chunk):
                    lines = io.StringIO()
                    writer = csv.writer(lines, lineterminator="\n")
                    flown = 0
                    for p, policy in enumerate(labels_policies):
                        todo = [i for i in range(first, min(first + chunk, runs)) if (c, i, policy.label) not in done]
                        if not todo:
                            continue
                        values = [{**draws[i][1], **fixed} for i in todo]
                        if policy.model is not None:
                            model_runs = [
                                (model_env_kwargs(policy, case, disp.merge(base, disp.overrides(v))), draws[i][0]) for i, v in zip(todo, values, strict=True)
                            ]
                            res = fly_model(policy, model_runs, record_every)
                        else:
                            batch = []
                            for i, v in zip(todo, values, strict=True):
                                o = disp.merge(base, disp.overrides(v))
                                if policy.gains is not None:
                                    o["gains"] = policy.gains
                                batch.append((ref_of(i, draws[i][0]), o))
                            res = evaluation.evaluate_runs(policy.controller, batch, threads=threads, backend=backend_obj, record_every=record_every)
                        failed = np.asarray(res.failed, dtype=bool)
                        indices = {k: np.asarray(getattr(res, k), dtype=np.float64) for k in ("ase", "atae", "tec")}
                        peak = np.asarray(res.peak_error, dtype=np.float64).reshape(len(todo), 3)
                        phase_err = None
                        if record_every and res.errors is not None:
                            errors = np.asarray(res.errors, dtype=np.float32)
                            times = np.asarray(res.times, dtype=np.float64)
                            phase_err = _phase_end_errors(errors, times, phases) if phases else None
                            if keep_errors:
                                buf = io.BytesIO()
                                np.savez(buf, runs=np.asarray(todo, dtype=np.int64), errors=errors, times=times)
                                write_atomic(out / "errors" / f"p{p}_{todo[0]:09d}_{todo[-1]:09d}.npz", buf.getvalue())
                        success = _success(spec.requirement, failed, indices, phase_err)
                        for j, i in enumerate(todo):
                            row = [*((c, *cell.values()) if cells_axes else ()), i, policy.label, ref_of(i, draws[i][0]).label, draws[i][0]]
                            row += [int(values[j][k]) if k in INTEGER_QUANTITIES else values[j][k] for k in quantity_names]
                            row += [indices["ase"][j], indices["atae"][j], indices["tec"][j], str(res.termination[j]), failed[j], int(res.steps[j]), *peak[j]]
                            row += [phase_err[j, k] if phase_err is not None else math.nan for k in range(len(phases))]
                            row.append(success[j])
                            writer.writerow([_cell(x) for x in row])
                            done.add((c, i, policy.label))
                        flown += len(todo)
                    if flown:
                        fh.write(lines.getvalue())
                        fh.flush()
                        os.fsync(fh.fileno())
                        bar.update(flown)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        bar.close()
        write_provenance("interrupted" if interrupted else "finished")

    table = _columns_to_arrays(_read_rows(results, columns), columns)
    order = np.lexsort((table["run"], np.array([labels.index(x) for x in table["policy"]]), table["cell"] if cells_axes else np.zeros(len(table["run"]))))
    table = {k: v[order] for k, v in table.items()}
    expected = len(cells) * runs * len(labels_policies)
    if len(table["run"]) != expected:
        raise ParameterError(f"{str(results)!r} holds {len(table['run'])} rows, the study has {expected} runs: it was written by something else", name="out")
    study = report.Study(labels, table, spec, runs, cells_axes, [n for n in quantity_names if n in spec.dispersed], phases)
    summary = report.summary(study, **({"n_resamples": n_resamples} if n_resamples is not None else {}))
    summary["requirement"] = spec.requirement.text()
    summary["files"] = figures.write_all(study, out, errors=_load_errors(out, labels, runs) if keep_errors else None, summary=summary)
    write_atomic(out / "summary.json", json.dumps(summary, indent=2, default=report.plain) + "\n")
    return summary


def _load_errors(out: Path, labels: Sequence[str], runs: int) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
    """The recorded attitude errors of every run, per policy ``(runs, T, 3)``, and their times."""
    chunks = []
    times = None
    for path in sorted((out / "errors").glob("p*_*.npz")):
        p = int(path.name[1:].split("_")[0])
        if p >= len(labels):
            continue
        with np.load(path) as z:
            chunks.append((labels[p], z["runs"], z["errors"]))
            times = z["times"] if times is None or len(z["times"]) > len(times) else times
    if times is None:
        return None
    # A chunk whose runs all diverged early records fewer samples than the longest: the rest of
    # each of its runs is NaN, never a shorter array (a policy's first chunk sets no length).
    per: dict[str, np.ndarray] = {}
    for label, idx, err in chunks:
        arr = per.setdefault(label, np.full((runs, len(times), 3), np.nan, dtype=np.float32))
        keep = idx < runs
        arr[idx[keep], : err.shape[1]] = err[keep]
    return times, per
