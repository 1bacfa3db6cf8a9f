"""``morphenv tune``: :func:`tune` runs an optimiser over a search space on a training suite,
chooses the winner on a validation suite, scores it on a test suite beside the paper's gains and
writes ``out/``:

- ``gains.json``: the winner as a gains file (``gains=`` anywhere), plus a ``provenance`` key
  (command, commit, versions, seeds, wall clock, budget, objective, suites, validation score);
- ``history.csv``: one row per evaluated candidate (generation, candidate, the parameters, mean
  indices, objective, violation, penalised, failed, feasible, episodes so far, elapsed s);
- ``config.json``: the command line, settings, search space, versions and seeds;
- ``convergence.png``: the best objective so far against episodes;
- ``pareto.csv`` and ``pareto.png`` for ``nsga2``; ``test.json``: the test-suite comparison;
- ``checkpoint.pkl`` (cmaes) or ``study.journal`` (Optuna, unless ``storage`` is given).

Every file is written atomically (a temporary file in ``out/`` then ``os.replace``): an
interrupted run never leaves a half-written file.

**Budget.** ``budget`` counts the candidates' episodes (candidate x scenario). Every candidate
flies all ``scenarios`` scenarios of its generation, so a run spends ``budget // scenarios *
scenarios`` episodes exactly (the last generation is truncated to fit; a remainder below
``scenarios`` stays unspent). Not counted: the paper gains on each scenario set (the constraint's
reference), the finalists on the validation suite, the test-suite scoring.

**Scenarios.** Every candidate of a generation flies the same scenarios: ``suite.head(K)``, or
with ``resample`` ``suite.sample(K, seed + generation)`` (for Optuna, a batch's generation is the
number of its first trial).

**Final gains.** The :data:`DEFAULTS` ``["finalists"]`` best candidates by training score
(:func:`morphenv.tuning.objective.rank_key`, duplicates dropped) are flown on the validation suite
(default ``val-v0``); the best there by the same rule wins.

**Resume (cmaes).** After every generation the optimiser's state (with its random state), the
generation, the episodes spent and the history are pickled to ``out/checkpoint.pkl``. ``resume``
continues from it to exactly the budget and gives the gains an uninterrupted run with the same
seed gives. The checkpoint is trusted input (pickle): resume only your own runs.

**Storage and parallel workers (Optuna).** Trials live in Optuna's storage: ``storage`` is
``journal:PATH`` (``JournalStorage(JournalFileBackend(PATH))``, a file several processes on one
machine share, the default being ``out/study.journal``), ``sqlite:///PATH``, or any RDB URL that
SQLAlchemy takes, e.g. ``postgresql+psycopg2://user:pass@host/db`` for workers on several
machines (each runs the same ``morphenv tune`` command with the same ``--storage``/``--study``).
Each trial is told (and so stored) as soon as its batch is evaluated: a worker killed with SIGKILL
loses only the batch in flight. The budget is ``budget // scenarios`` COMPLETE trials: a worker
asks at most the open slots, and a trial asked past the budget (a race between workers) is told
FAIL with ``user_attrs["discarded"] = "over budget"``. A worker records ``host:pid`` on each
trial; a RUNNING trial whose worker on this host is no longer alive (or that has no worker after
:data:`STALE_S` seconds) is told FAIL and its slot asked again, so a restarted worker completes
the study to exactly the budget. A RUNNING trial of a dead worker on another machine cannot be
seen as dead from here: mark it FAIL (``study.tell(number, state=optuna.trial.TrialState.FAIL)``)
or run the restarted worker on that machine. A worker that finds no open slot waits for the other
workers' running trials, then writes its results from the storage (the same for every worker).
Every worker of a study must run the same settings (checked against ``study.user_attrs``). One
worker with one seed is deterministic; concurrent workers are not.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import math
import os
import pickle
import socket
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from morphenv import gains as gains_module
from morphenv._checks import check_choice, check_int
from morphenv._files import write_atomic
from morphenv._provenance import git_commit as _git_commit
from morphenv._provenance import versions as _versions
from morphenv.errors import ParameterError
from morphenv.tuning.objective import INDICES, Evaluator, Objective, Score, parse_objective, rank_key
from morphenv.tuning.optimizers import CMAES, CONSTRAINED_SAMPLERS, MULTI_OBJECTIVE, OPTIMIZERS, Cmaes, default_population, optuna_sampler
from morphenv.tuning.space import Space, space_for

__all__ = ["DEFAULTS", "score_on_test", "tune"]

#: The defaults of :func:`tune` and ``morphenv tune``, in one place. ``budget`` and
#: ``scenarios`` set the default run's length (episodes = budget; each candidate flies
#: ``scenarios`` training scenarios); ``population`` None is CMA-ES's ``4 + floor(3 ln d)`` (also
#: the Optuna batch); ``finalists`` are re-scored on ``val_suite``; ``test_suite`` scores the
#: winner at the end (None: skip).
DEFAULTS: dict[str, Any] = {
    "controller": "mmfac",
    "optimizer": "cmaes",
    "objective": "atae;tec<=1.05x",
    "suite": "train-v0",
    "scenarios": 32,
    "budget": 200_000,
    "seed": 0,
    "population": None,
    "finalists": 5,
    "val_suite": "val-v0",
    "test_suite": "test-v0",
    "study": "morphenv-tune",
    "threads": 0,
}

#: A RUNNING trial with no worker recorded this long after it started is taken as abandoned.
STALE_S = 60.0
#: How often a worker with no open slot looks at the other workers' trials (s).
POLL_S = 0.5

CHECKPOINT = "checkpoint.pkl"
JOURNAL = "study.journal"


# --------------------------------------------------------------------------------------------
# files


def _json(value: Any) -> str:
    return json.dumps(value, indent=2, default=_plain) + "\n"


def _plain(value: Any) -> Any:
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


# --------------------------------------------------------------------------------------------
# history


class History:
    """Every evaluated candidate as a row, in evaluation order."""

    def __init__(self, space: Space, rows: list[dict[str, Any]] | None = None) -> None:
        self.space = space
        self.rows: list[dict[str, Any]] = rows or []

    @property
    def columns(self) -> list[str]:
        return ["generation", "candidate", *self.space.names, *INDICES, "objective", "violation", "penalised", "failed", "feasible", "episodes", "elapsed_s"]

    def add(self, generation: int, candidate: int, values: Mapping[str, float], score: Score, episodes: int, elapsed: float) -> None:
        self.rows.append(
            {
                "generation": generation,
                "candidate": candidate,
                **{k: float(values[k]) for k in self.space.names},
                **score.means,
                "objective": score.value,
                "violation": score.violation,
                "penalised": score.penalised,
                "failed": score.failed,
                "feasible": score.feasible,
                "episodes": episodes,
                "elapsed_s": round(elapsed, 3),
            }
        )

    def score(self, row: Mapping[str, Any]) -> Score:
        return Score({k: row[k] for k in INDICES}, row["objective"], row["violation"], row["failed"], 0, row["penalised"], math.nan)

    def best(self) -> dict[str, Any] | None:
        return min(self.rows, key=lambda r: rank_key(self.score(r))) if self.rows else None

    def finalists(self, n: int) -> list[dict[str, Any]]:
        seen, out = set(), []
        for row in sorted(self.rows, key=lambda r: rank_key(self.score(r))):
            key = tuple(row[k] for k in self.space.names)
            if key not in seen:
                seen.add(key)
                out.append(row)
            if len(out) == n:
                break
        return out

    def csv(self) -> str:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns, lineterminator="\n")
        w.writeheader()
        for row in self.rows:
            w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
        return buf.getvalue()


# --------------------------------------------------------------------------------------------
# progress


class Progress:
    """Best so far, episodes/s and ETA: a tqdm bar on stderr when tqdm is installed, else a line
    rewritten in place."""

    def __init__(self, total: int, enabled: bool, done: int = 0) -> None:
        self.total, self.enabled, self.done = total, enabled, done
        self.start = time.perf_counter()
        self.start_done = done
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=done, unit="ep", file=sys.stderr, dynamic_ncols=True, desc="tune")
            except ImportError:
                self.bar = None

    def update(self, done: int, best: float | None) -> None:
        if not self.enabled:
            return
        step, self.done = done - self.done, done
        best_text = f"{best:.6g}" if best is not None else "-"
        if self.bar is not None:
            self.bar.set_postfix_str(f"best {best_text}", refresh=False)
            self.bar.update(step)
            return
        elapsed = time.perf_counter() - self.start
        rate = (done - self.start_done) / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else math.inf
        print(f"\rtune: {done}/{self.total} episodes, best {best_text}, {rate:.0f} ep/s, ETA {eta:.0f} s", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr)


# --------------------------------------------------------------------------------------------
# test scoring


def score_on_test(
    controller: str,
    gains: Any,
    suite: Any = "test-v0",
    *,
    threads: int = 0,
    overrides: Mapping[str, Any] | None = None,
    evaluate: Callable[..., Any] | None = None,
) -> dict[str, Any]:
    """``gains`` beside the paper's on ``suite``: per index the mean of each, the relative change
    (ratio of the means minus one) and the failures."""
    if evaluate is None:
        from morphenv.evaluation import evaluate_gains as evaluate
    suite = _suites().get(suite) if isinstance(suite, str) else suite
    res = evaluate(controller, [gains, None], suite, threads=threads, **dict(overrides or {}))
    out: dict[str, Any] = {"suite": suite.name, "episodes": int(np.asarray(res.ase).size), "tuned": {}, "paper": {}, "relative": {}, "relative_ci": {}}
    for row, key in ((0, "tuned"), (1, "paper")):
        out[key] = {k: float(np.mean(getattr(res, k)[row])) for k in INDICES}
        out[key]["failed"] = int(np.sum(res.failed[row]))
    for k in INDICES:
        out["relative"][k] = out["tuned"][k] / out["paper"][k] - 1 if out["paper"][k] else math.nan
    try:
        from morphenv.confidence import MissingScipy, relative_change
    except ImportError:
        return out
    # the paired bootstrap CI of the relative change, over the scenarios neither side diverged on
    both = ~(np.asarray(res.failed[0], dtype=bool) | np.asarray(res.failed[1], dtype=bool))
    try:
        for k in INDICES:
            values = np.asarray(getattr(res, k), dtype=float)
            out["relative_ci"][k] = relative_change(values[0][both], values[1][both], n_resamples=TEST_RESAMPLES)
    except MissingScipy:
        pass
    return out


#: Bootstrap resamples of the test-suite comparison's CIs (``morphenv score --suite`` gives the
#: full report: every index, paired differences, failure bounds, a verdict).
TEST_RESAMPLES = 2000


def format_test(result: Mapping[str, Any]) -> str:
    lines = [f"test suite {result['suite']} ({result['episodes'] // 2} scenarios), means:", f"  {'':<8}{'ATAE':>12}{'ASE':>14}{'TEC':>12}{'failed':>8}"]
    for key in ("paper", "tuned"):
        r = result[key]
        lines.append(f"  {key:<8}{r['atae']:>12.4f}{r['ase']:>14.6g}{r['tec']:>12.5f}{r['failed']:>8d}")
    rel = result["relative"]
    lines.append(f"  {'change':<8}{rel['atae']:>+12.1%}{rel['ase']:>+14.1%}{rel['tec']:>+12.1%}")
    cis = result.get("relative_ci") or {}
    if cis:

        def ci(k: str) -> str:
            c = cis.get(k) or {}
            return "[-]" if c.get("low") is None else f"[{c['low']:+.1%}, {c['high']:+.1%}]"

        lines.append(f"  {'95% CI':<8}{ci('atae'):>20}{ci('ase'):>20}{ci('tec'):>20}  (paired bootstrap of the ratio of means)")
    lines.append(f"  full report: morphenv score --policy <out>/gains.json --suite {result['suite']}")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the run


def _suites() -> Any:
    from morphenv import suites

    return suites


class _Run:
    """One tuning run's settings and shared state (validated by :func:`tune`)."""

    def __init__(self, **kw: Any) -> None:
        self.__dict__.update(kw)
        self.history = History(self.space)
        self.episodes = 0
        self.elapsed0 = 0.0
        self.t0 = time.perf_counter()

    @property
    def trials_budget(self) -> int:
        return self.budget // self.scenarios

    def elapsed(self) -> float:
        return self.elapsed0 + time.perf_counter() - self.t0

    def scenario_set(self, generation: int) -> Any:
        if self.resample:
            return self.suite.sample(self.scenarios, self.seed + generation)
        return self.suite.head(self.scenarios)

    def fingerprint(self) -> dict[str, Any]:
        """The settings a resumed run or a second worker must share."""
        return {
            "controller": self.controller,
            "optimizer": self.optimizer,
            "objective": self.objective.text(),
            "suite": self.suite.name,
            "scenarios": self.scenarios,
            "budget": self.budget,
            "seed": self.seed,
            "resample": self.resample,
            "population": self.population,
            "space": self.space.describe(),
            "overrides": {k: _plain(v) if not isinstance(v, (int, float, str, bool, type(None))) else v for k, v in self.overrides.items()},
            "dispersions": self.dispersions,
        }

    def check_fingerprint(self, stored: Mapping[str, Any], where: str, name: str) -> None:
        mine = json.loads(json.dumps(self.fingerprint(), default=_plain))
        for key, value in mine.items():
            if stored.get(key) != value:
                raise ParameterError(
                    f"{where} was made with {key} = {stored.get(key)!r}, this run has {value!r}: run with the same settings, or choose another {name}",
                    name=key,
                )

    def best_value(self) -> float | None:
        best = self.history.best()
        return None if best is None else best["penalised"]


def _run_cmaes(run: _Run) -> dict[str, Any]:
    path = run.out / CHECKPOINT
    if path.exists() and not run.resume:
        raise ParameterError(f"out {str(run.out)!r} holds a cmaes run ({CHECKPOINT}): pass resume (--resume) to continue it, or choose another out", name="out")
    generation = 0
    if run.resume and path.exists():
        state = pickle.loads(path.read_bytes())
        run.check_fingerprint(state["fingerprint"], f"the checkpoint {str(path)!r}", "out")
        optimizer: Cmaes = state["optimizer"]
        generation, run.episodes, run.elapsed0 = state["generation"], state["episodes"], state["elapsed"]
        run.history.rows = state["history"]
    else:
        optimizer = Cmaes(run.space.encode(), seed=run.seed, population=run.population, lr_adapt=run.resample)
    progress = Progress(run.trials_budget * run.scenarios, run.progress, run.episodes)
    try:
        while True:
            points = optimizer.ask()
            n = min(len(points), (run.budget - run.episodes) // run.scenarios)
            if n <= 0:
                break
            chosen = points[:n]
            values = [dict(zip(run.space.names, (d.from_unit(x) for d, x in zip(run.space.dimensions, p, strict=True)), strict=True)) for p in chosen]
            scores, _ = run.evaluator.score([run.space.table(v) for v in values], run.scenario_set(generation))
            for i, (v, s) in enumerate(zip(values, scores, strict=True)):
                run.episodes += run.scenarios
                run.history.add(generation, i, v, s, run.episodes, run.elapsed())
            if n == len(points):
                optimizer.tell(points, Evaluator.cma_values(scores))
            generation += 1
            state = {
                "fingerprint": run.fingerprint(),
                "optimizer": optimizer,
                "generation": generation,
                "episodes": run.episodes,
                "elapsed": run.elapsed(),
                "history": run.history.rows,
            }
            data = pickle.dumps(state)
            write_atomic(run.out / "history.csv", run.history.csv())
            write_atomic(path, data)
            # cmaes.CMA does not pickle bit for bit (it stores the covariance's triangle and drops
            # its eigendecomposition): going on with the unpickled state makes an uninterrupted
            # run fly exactly what a resumed one flies.
            optimizer = pickle.loads(data)["optimizer"]
            progress.update(run.episodes, run.best_value())
    finally:
        progress.close()
    return {"generations": generation, **optimizer.state()}


# --------------------------------------------------------------------------------------------
# Optuna


def open_storage(storage: str | None, out: Path) -> Any:
    """The Optuna storage of ``storage`` (see the module docs); None: ``out/study.journal``."""
    import optuna
    from optuna.storages.journal import JournalFileBackend

    if storage is None:
        storage = f"journal:{out / JOURNAL}"
    if storage.startswith("journal:"):
        path = Path(storage[len("journal:") :])
        path.parent.mkdir(parents=True, exist_ok=True)
        return optuna.storages.JournalStorage(JournalFileBackend(str(path)))
    if "://" not in storage:
        raise ParameterError(
            f"storage {storage!r}: expected journal:PATH, sqlite:///PATH or an RDB URL", name="storage", valid="journal:PATH, sqlite:///PATH, an RDB URL"
        )
    return storage


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _fail_stale(study: Any, me: str) -> None:
    """Tells FAIL every RUNNING trial whose worker on this host is dead (see the module docs)."""
    from optuna.trial import TrialState

    host = socket.gethostname()
    now = time.time()
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        worker = t.user_attrs.get("worker")
        if worker is None:
            started = t.datetime_start.timestamp() if t.datetime_start else now
            stale = now - started > STALE_S
        else:
            w_host, _, pid = worker.rpartition(":")
            stale = worker != me and w_host == host and not _alive(int(pid))
        if stale:
            try:
                study.tell(t.number, state=TrialState.FAIL)
            except (RuntimeError, ValueError):  # another worker told it first
                pass


def _run_optuna(run: _Run) -> dict[str, Any]:
    import optuna
    from optuna.trial import TrialState

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = open_storage(run.storage, run.out)
    multi = run.optimizer in MULTI_OBJECTIVE
    batch = run.population or default_population(len(run.space))
    directions = ["minimize", "minimize"] if multi else ["minimize"]
    probe = optuna.create_study(study_name=run.study, storage=storage, directions=directions, load_if_exists=True)
    stored = probe.user_attrs.get("morphenv")
    if stored is None:
        probe.set_user_attr("morphenv", json.loads(json.dumps(run.fingerprint(), default=_plain)))
    else:
        run.check_fingerprint(stored, f"the study {run.study!r}", "study")
    existing = len(probe.get_trials(deepcopy=False))
    # one fresh worker: the seed itself (deterministic); a later or restarted one: a stream of its own
    sampler_seed = run.seed if existing == 0 else int(np.random.SeedSequence([run.seed, existing, os.getpid()]).generate_state(1)[0])
    run.sampler_seed = sampler_seed
    sampler = optuna_sampler(run.optimizer, run.space, sampler_seed, batch, run.resample)
    study = optuna.load_study(study_name=run.study, storage=storage, sampler=sampler)
    me = f"{socket.gethostname()}:{os.getpid()}"
    target = run.trials_budget
    complete_now = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
    progress = Progress(target * run.scenarios, run.progress, complete_now * run.scenarios)
    told, best = 0, None
    try:
        while True:
            _fail_stale(study, me)
            trials = study.get_trials(deepcopy=False)
            complete = sum(t.state == TrialState.COMPLETE for t in trials)
            running = [t for t in trials if t.state in (TrialState.RUNNING, TrialState.WAITING)]
            progress.update(complete * run.scenarios, best)
            slots = target - complete - len(running)
            if slots <= 0:
                if not running:
                    break
                time.sleep(POLL_S)
                continue
            asked = []
            for _ in range(min(batch, slots)):
                # the worker is recorded before sampling (which can take a while), so a worker
                # killed while a trial has no owner yet is rare; such a trial waits STALE_S
                trial = study.ask()
                trial.set_user_attr("worker", me)
                for d in run.space.dimensions:
                    trial.suggest_float(d.name, d.low, d.high, log=d.log)
                asked.append(trial)
            alive = sorted(t.number for t in study.get_trials(deepcopy=False) if t.state in (TrialState.COMPLETE, TrialState.RUNNING, TrialState.WAITING))
            keep = []
            for trial in asked:
                if alive.index(trial.number) < target:
                    keep.append(trial)
                else:
                    trial.set_user_attr("discarded", "over budget")
                    study.tell(trial, state=TrialState.FAIL)
            if not keep:
                continue
            generation = keep[0].number
            values = [{d.name: trial.params[d.name] for d in run.space.dimensions} for trial in keep]
            scenario_set = run.scenario_set(generation)
            scores, _ = run.evaluator.score([run.space.table(v) for v in values], scenario_set)
            ref = run.evaluator.reference(scenario_set)
            for trial, score in zip(keep, scores, strict=True):
                _tell(study, trial, score, ref, run, generation, scenario_set)
                told += 1
                if score.failed == 0 and (best is None or score.penalised < best):
                    best = score.penalised
    finally:
        progress.close()
    _history_from_study(run, study)
    if multi:
        run.pareto = [t for t in study.best_trials]
    return {"trials_told_here": told, "sampler_seed": sampler_seed, "batch": batch}


def _tell(study: Any, trial: Any, score: Score, ref: Mapping[str, float], run: _Run, generation: int, scenario_set: Any) -> None:
    for key, value in {**score.as_dict(), "generation": generation, "scenarios": scenario_set.name}.items():
        trial.set_user_attr(key, value)
    if run.optimizer in CONSTRAINED_SAMPLERS:
        if run.optimizer not in MULTI_OBJECTIVE:
            limits = run.evaluator.limits(scenario_set)
            for c, lim in zip(run.objective.constraints, limits, strict=True):
                trial.set_constraint(c.index, score.means[c.index] / lim - 1 if score.failed == 0 else 1.0)
        trial.set_constraint("diverged", float(score.failed))
    if run.optimizer in MULTI_OBJECTIVE:
        tec = score.means["tec"] if score.failed == 0 else score.penalised / max(abs(score.reference_value), 1e-300) * ref["tec"]
        values: Any = [score.value if score.failed == 0 else score.penalised, tec]
    elif run.optimizer in CONSTRAINED_SAMPLERS and score.failed == 0:
        values = score.value
    else:
        values = score.penalised
    study.tell(trial, values)


def _history_from_study(run: _Run, study: Any) -> None:
    from optuna.trial import TrialState

    trials = sorted(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)), key=lambda t: (t.datetime_complete, t.number))
    start = min((t.datetime_start for t in trials), default=None)
    run.history.rows = []
    for i, t in enumerate(trials):
        a = t.user_attrs
        score = Score({k: a[k] for k in INDICES}, a["objective"], a["violation"], a["failed"], run.scenarios, a["penalised"], math.nan)
        elapsed = (t.datetime_complete - start).total_seconds() if start else 0.0
        run.history.add(a["generation"], t.number, t.params, score, (i + 1) * run.scenarios, elapsed)
    run.episodes = len(trials) * run.scenarios


# --------------------------------------------------------------------------------------------
# outputs


def _plot_convergence(run: _Run) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    best, xs, ys = math.inf, [], []
    for row in run.history.rows:
        if row["failed"] == 0 and row["penalised"] < best:
            best = row["penalised"]
        xs.append(row["episodes"])
        ys.append(best)
    ax.step(xs, ys, where="post")
    ax.set_xlabel("episodes")
    ax.set_ylabel(f"best penalised objective ({run.objective.text()})")
    ax.set_title(f"morphenv tune: {run.optimizer}, {run.controller}")
    ax.grid(True, alpha=0.3)
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def _write_pareto(run: _Run) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = run.space.names
    rows = sorted(({"trial": t.number, "objective": t.values[0], "tec": t.values[1], **t.params} for t in run.pareto), key=lambda r: r["objective"])
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=["trial", "objective", "tec", *names], lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    write_atomic(run.out / "pareto.csv", buf.getvalue())
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ok = [r for r in run.history.rows if r["failed"] == 0]
    ax.scatter([r["tec"] for r in ok], [r["objective"] for r in ok], s=6, alpha=0.3, label="trials")
    ax.plot([r["tec"] for r in rows], [r["objective"] for r in rows], "o-", color="C3", label="Pareto set")
    ax.set_xlabel("mean TEC (rad)")
    ax.set_ylabel(f"objective ({' + '.join(run.objective.weights)})")
    ax.legend()
    ax.grid(True, alpha=0.3)
    png = io.BytesIO()
    fig.tight_layout()
    fig.savefig(png, format="png")
    plt.close(fig)
    write_atomic(run.out / "pareto.png", png.getvalue())


def _choose(run: _Run) -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, float]]:
    """The winner among the finalists on the validation suite, their validation scores and the
    paper gains' there."""
    finalists = run.history.finalists(run.finalists)
    values = [{k: row[k] for k in run.space.names} for row in finalists]
    scores, _ = run.evaluator.score([run.space.table(v) for v in values], run.val_suite)
    order = sorted(range(len(scores)), key=lambda i: rank_key(scores[i]))
    report = [{"rank": r + 1, "training": finalists[i]["penalised"], **scores[i].as_dict(), "params": values[i]} for r, i in enumerate(order)]
    return values[order[0]], report, run.evaluator.reference(run.val_suite)


def tune(
    controller: str | None = None,
    optimizer: str | None = None,
    objective: str | Mapping[str, float] | Objective | None = None,
    suite: Any = None,
    scenarios: int | None = None,
    budget: int | None = None,
    seed: int | None = None,
    out: str | os.PathLike[str] | None = None,
    *,
    resample: bool = False,
    storage: str | None = None,
    study: str | None = None,
    resume: bool = False,
    threads: int | None = None,
    params: str | Sequence[str] | None = None,
    bounds: Mapping[str, Sequence[Any]] | None = None,
    include_rudder: bool = False,
    population: int | None = None,
    finalists: int | None = None,
    val_suite: Any = None,
    test_suite: Any = "default",
    allow_test_suite: bool = False,
    progress: bool = True,
    overrides: Mapping[str, Any] | None = None,
    command: Sequence[str] | None = None,
    evaluate: Callable[..., Any] | None = None,
    dispersions: Any = None,
    backend: Any = None,
) -> dict[str, Any]:
    """Tunes ``controller``'s gains (see the module docs) and returns the summary that
    ``out/config.json`` holds. None takes the value of :data:`DEFAULTS`.

    Args:
        controller: ``"mmfac"`` or ``"pd-mfac"``.
        optimizer: one of :data:`morphenv.tuning.optimizers.OPTIMIZERS`.
        objective: see :mod:`morphenv.tuning.objective`.
        suite: the training suite (a name or a Suite); a test suite needs ``allow_test_suite``.
        scenarios: K, the training scenarios every candidate flies.
        budget: episodes (candidate x scenario) to spend, at least ``scenarios``.
        seed: seeds the optimiser (and the scenario draws with ``resample``).
        out: the output directory.
        resample: draw a new scenario set every generation.
        storage, study: Optuna's storage URL and study name (Optuna optimisers only).
        resume: continue the cmaes run checkpointed in ``out`` (Optuna runs always continue
            their study).
        threads: evaluate_gains' threads (0: all cores).
        params, bounds, include_rudder: restrict or change the search space
            (:func:`morphenv.tuning.space.space_for`).
        population: CMA-ES's first population, the Optuna batch (None: ``4 + floor(3 ln d)``).
        finalists: candidates re-scored on ``val_suite``.
        val_suite: the suite choosing the winner (default ``val-v0``).
        test_suite: the suite scoring the winner beside the paper's gains; None skips it.
        overrides: simulate's overrides every episode gets (e.g. ``{"steps": 300}``).
        command: the command line recorded in the provenance.
        evaluate: replaces ``morphenv.evaluate_gains`` (same signature).
        dispersions: a dispersion spec (a file, a table, ``"default"``; see
            ``morphenv.robustness.dispersions``): every scenario, training, validation and test
            alike, flies a dispersed vehicle, each scenario the draw keyed by ``seed`` and the
            scenario itself, not its position (``morphenv.robustness.tuning``). None: the nominal vehicle.
        backend: where every episode runs (``backend=`` of evaluate_gains and evaluate_runs):
            ``"local"`` or None (this machine's threads), ``"ray"`` (a local Ray instance), or a
            backend object, e.g. a :class:`morphenv.backends.ray.RayBackend` (see
            :func:`morphenv.backends.resolve_backend`).

    Raises:
        ParameterError: naming the refused argument (``controller``, ``optimizer``,
            ``objective``, ``suite``, ``scenarios``, ``budget``, ``params``, ``bounds.*``, ...).
    """
    d = DEFAULTS
    controller = check_choice("controller", d["controller"] if controller is None else controller, gains_module.CONTROLLERS)
    optimizer = check_choice("optimizer", d["optimizer"] if optimizer is None else optimizer, OPTIMIZERS)
    parsed = parse_objective(d["objective"] if objective is None else objective)
    suites = _suites()
    train = suites.get(d["suite"] if suite is None else suite) if not hasattr(suite, "refs") else suite
    suites.check_tunable(train, allow_test_suite=allow_test_suite)
    scenarios = check_int("scenarios", d["scenarios"] if scenarios is None else scenarios, 1, len(train))
    budget = check_int("budget", d["budget"] if budget is None else budget, 1)
    if budget < scenarios:
        raise ParameterError(
            f"budget = {budget} episodes cannot fly one candidate on scenarios = {scenarios} scenarios: give budget >= scenarios",
            name="budget",
            valid=f"an integer >= {scenarios}",
        )
    seed = check_int("seed", d["seed"] if seed is None else seed, 0, 2**32 - 1)
    threads = check_int("threads", d["threads"] if threads is None else threads, 0)
    if population is not None:
        population = check_int("population", population, 2)
    finalists = check_int("finalists", d["finalists"] if finalists is None else finalists, 1)
    val = suites.get(d["val_suite"] if val_suite is None else val_suite) if not hasattr(val_suite, "refs") else val_suite
    suites.check_tunable(val, allow_test_suite=allow_test_suite)
    test = d["test_suite"] if test_suite == "default" else test_suite
    if isinstance(test, str):
        test = suites.get(test)
    if out is None:
        raise ParameterError("out: give the output directory", name="out")
    if optimizer == CMAES and (storage is not None or study is not None):
        raise ParameterError(
            "storage and study are for the Optuna optimisers; cmaes checkpoints to out/checkpoint.pkl", name="storage" if storage is not None else "study"
        )
    if storage is not None and not isinstance(storage, str):
        raise ParameterError(f"storage: expected a URL string, got {type(storage).__name__}", name="storage")
    space = space_for(controller, include_rudder=include_rudder, params=params, bounds=bounds)
    overrides = dict(overrides or {})
    spec = None
    nominal_evaluate = None
    if dispersions is not None:
        from morphenv.robustness import dispersions as dispersions_module
        from morphenv.robustness.tuning import dispersed_evaluate

        if evaluate is not None:
            raise ParameterError("dispersions: give either dispersions or evaluate, not both", name="dispersions")
        spec = dispersions_module.parse(dispersions)
        evaluate = dispersed_evaluate(spec, seed)
    from morphenv.backends import resolve_backend

    backend = resolve_backend(backend, needs="run_many" if spec is not None else "run")  # dispersed runs fly through evaluate_runs
    if backend is not None:
        from morphenv.evaluation import evaluate_gains

        evaluate = functools.partial(evaluate or evaluate_gains, backend=backend)
    if spec is not None:
        # the dispersion lives in the evaluate function: the nominal twin flies without it
        from morphenv.evaluation import evaluate_gains

        nominal_evaluate = evaluate_gains if backend is None else functools.partial(evaluate_gains, backend=backend)
    evaluator = Evaluator(controller, parsed, threads, overrides, nominal_evaluate=nominal_evaluate, **({"evaluate": evaluate} if evaluate is not None else {}))

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run = _Run(
        controller=controller,
        optimizer=optimizer,
        objective=parsed,
        suite=train,
        scenarios=scenarios,
        budget=budget,
        seed=seed,
        out=out,
        resample=resample,
        storage=storage,
        study=study or d["study"],
        resume=resume,
        population=population,
        finalists=finalists,
        val_suite=val,
        progress=progress,
        overrides=overrides,
        space=space,
        evaluator=evaluator,
        sampler_seed=seed,
        pareto=None,
        dispersions=None if spec is None else spec.to_dict(),
    )
    details = _run_cmaes(run) if optimizer == CMAES else _run_optuna(run)
    winner, val_report, val_paper = _choose(run)
    gain_set = space.gain_set(winner)
    wall = run.elapsed()
    versions = _versions()
    command = list(command) if command is not None else None
    test_result = score_on_test(controller, gain_set, test, threads=threads, overrides=overrides, evaluate=evaluator.evaluate) if test is not None else None
    provenance = {
        "command": command,
        "commit": _git_commit(),
        "versions": versions,
        "controller": controller,
        "optimizer": optimizer,
        "objective": parsed.text(),
        "suite": train.name,
        "scenarios": scenarios,
        "resample": resample,
        "budget": budget,
        "episodes": run.episodes,
        "seed": seed,
        "sampler_seed": run.sampler_seed,
        "wall_clock_s": round(wall, 3),
        "val_suite": val.name,
        "val": val_report[0],
        "val_paper": val_paper,
        "overrides": overrides,
        "dispersions": run.dispersions,
        "constraint_reference": evaluator.describe_reference(),
    }
    gains_module.GainSet(gain_set.table(), controller, json.loads(_json(provenance))).save(out / "gains.json")
    write_atomic(out / "history.csv", run.history.csv())
    config = {
        **provenance,
        "settings": {**run.fingerprint(), "finalists": finalists, "threads": threads, "storage": storage, "study": run.study if optimizer != CMAES else None},
        "optimizer_state": details,
        "reference_episodes": evaluator.reference_episodes,
        "finalists": val_report,
        "defaults": DEFAULTS,
        "test": test_result,
    }
    write_atomic(out / "config.json", _json(config))
    write_atomic(out / "convergence.png", _plot_convergence(run))
    if run.pareto is not None:
        _write_pareto(run)
    if test_result is not None:
        write_atomic(out / "test.json", _json(test_result))
    return config
