"""``morphenv headroom``: how much better than fixed gains ``G`` constant gains tuned for one
scenario alone fly that scenario. For each scenario of a suite (or its first ``scenarios``),
CMA-ES starts at ``G`` and spends ``budget`` episodes on that scenario only, with the tuner's
objective and constraints (:mod:`morphenv.tuning.objective`); the scenario's best (``G`` itself
when nothing beat it, so the ratio never exceeds 1 on a scenario where ``G`` is feasible) is
compared with ``G`` on the same scenario: the ratio best/G of ATAE, ASE and TEC, and over the
scenarios the mean ratio with its 95 % bootstrap CI (:func:`morphenv.confidence.mean_ci`).

**What it is.** The per-scenario gains are clairvoyant: tuned on the scenario they are scored on.
Their ratio is a *lower bound* on what gains adapted to the scenario could win over ``G`` (a
budget this small finds part of it), not a claim about held-out scenarios. That is why a test
suite is allowed here: headroom is measured on the suite it reports.

**The constraint.** An ``x``-relative limit (the default objective's ``tec<=1.05x``) is relative
to ``G``'s own mean on the scenario's *nominal twin* (the same seed without the suite's condition
options, :meth:`morphenv.suites.Suite.nominal`), ``reference="gains"``: the per-scenario best may
spend at most that factor of the control effort ``G`` spends on the nominal task, so on a nominal
scenario ``G`` is always feasible and the search cannot buy ATAE with TEC beyond the factor
(``"atae;tec<=1x"``: at or below ``G``'s TEC). ``reference="paper"`` makes it the paper gains'
instead, as ``morphenv tune`` has it; ``reference="flown"`` makes it ``G``'s mean on the scenario
as flown, conditions included: the best may spend at most that factor of what ``G`` itself spends
there, so ``G`` is feasible on every scenario (under conditions the question "what could other
gains do here for the effort ``G`` spends"). Under a condition (a delay, noise, a dispersion) ``G`` may
break the nominal limit it meets nominally (a delayed loop chatters); the best is then the best
feasible candidate, and ``G``'s violation is reported.

**Files** in ``out/``: ``settings.json`` (what a rerun must share), ``scenario-NNNNN.json`` for
each finished scenario (written atomically as it finishes), ``headroom.json`` (the summary, when
every scenario is done). A rerun with the same ``out`` and settings skips the finished scenarios;
Ctrl-C keeps them. Each scenario's search is seeded by ``(seed, its index)``: the same settings
give the same bits, resumed or not.

**Faults.** On a scenario with a fault (an effectiveness or a disturbance fault drawn by the
suite's dispersion, read from :func:`morphenv._core.scenario_conditions`) the search tunes a
two-piece gain set: ``gains`` until the first fault onset, ``fault_gains`` from it on (the core
switches at the step the fault sets in, estimates kept: docs/conditions.md). Both pieces start
at ``G`` and are searched together, ``2 x`` the space's dimensions, with the same objective,
constraint, population, budget and seed rule; the row says ``two-piece, onset 12.3 s``. Its
candidates fly through :func:`morphenv.evaluation.evaluate_runs` (each its own pair); the other
scenarios tune one piece as before. ``G`` itself is the pair ``(G, G)``, which flies bit for bit
as ``G``.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from morphenv import gains as gains_module
from morphenv._checks import check_choice, check_float, check_int
from morphenv._files import write_atomic
from morphenv._provenance import git_commit, versions
from morphenv.conditions import FAULTS
from morphenv.errors import ParameterError
from morphenv.tuning.objective import INDICES, Evaluator, Score, parse_objective, rank_key
from morphenv.tuning.optimizers import SIGMA0, Cmaes, default_population
from morphenv.tuning.space import space_for

__all__ = ["CAVEAT", "DEFAULTS", "REFERENCES", "TwoPiece", "format_headroom", "headroom", "two_piece_evaluate"]

#: The defaults of :func:`headroom` and ``morphenv headroom``. ``budget`` is episodes per
#: scenario; ``population`` None is CMA-ES's ``4 + floor(3 ln d)``; ``scenarios`` None: all;
#: ``sigma`` None is the tuner's initial step, :data:`morphenv.tuning.optimizers.SIGMA0`.
DEFAULTS: dict[str, Any] = {
    "controller": "mmfac",
    "objective": "atae;tec<=1.05x",
    "suite": "test-v0",
    "scenarios": None,
    "budget": 240,
    "population": None,
    "sigma": None,
    "seed": 0,
    "reference": "gains",
    "threads": 0,
}
#: What an ``x``-relative limit refers to: ``G`` itself, or the paper gains (both on the nominal twin).
REFERENCES = ("gains", "paper", "flown")
#: The smallest initial step ``sigma`` takes (on the unit cube).
MIN_SIGMA = 1e-6
#: How a fault scenario is tuned (in the settings of a run with one, so a run made before, which
#: flew constant gains through its faults, is not resumed).
FAULT_CASE = "two-piece: gains, then fault_gains from the first fault onset"
CAVEAT = (
    "a lower bound on what adaptation can win over the fixed gains: each scenario's gains are tuned on that scenario "
    "(clairvoyant) and scored on it, not a claim about held-out scenarios"
)

SETTINGS = "settings.json"
SUMMARY = "headroom.json"


def _scenario_file(i: int) -> str:
    return f"scenario-{i:05d}.json"


def _json(value: Any) -> str:
    from morphenv.report import to_json

    return to_json(value) + "\n"


def _merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in base.items()}
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else v
    return out


@dataclass(frozen=True)
class TwoPiece:
    """A candidate of a fault scenario: ``gains`` until the first fault onset, ``fault_gains`` from it on."""

    gains: Mapping[str, Any]
    fault_gains: Mapping[str, Any]


def _faults(ref: Any, options: Mapping[str, Any]) -> dict[str, Any]:
    """The faults scenario ``ref`` draws with the run ``options`` (core ones), by entry; {} for none."""
    from morphenv import _core

    conditions = _core.scenario_conditions(ref.core(), dict(options)) or {}
    return {k: conditions[k] for k in FAULTS if conditions.get(k) is not None}


def two_piece_evaluate(evaluate_runs: Callable[..., Any] | None = None) -> Callable[..., Any]:
    """``evaluate(controller, gain_sets, suite, threads=0, backend=None, **overrides)`` as
    ``evaluate_gains`` (an :class:`~morphenv.evaluation.EvaluationResult`, arrays ``(G, S)``),
    where a gain set may be a :class:`TwoPiece`: each episode one run of ``evaluate_runs``."""
    from morphenv import evaluation
    from morphenv import suites as suites_module

    runner = evaluate_runs or evaluation.evaluate_runs

    def evaluate(controller: str, gain_sets: Sequence[Any], suite: Any, threads: int = 0, backend: Any = None, **overrides: Any) -> Any:
        suite = suites_module.get(suite)
        runs = []
        for g in gain_sets:
            pieces = {"gains": g.gains, "fault_gains": g.fault_gains} if isinstance(g, TwoPiece) else ({} if g is None else {"gains": g})
            runs.extend((ref, {**suite.options, **overrides, **pieces}) for ref in suite)
        start = time.perf_counter()
        res = runner(controller, runs, threads=threads, **({} if backend is None else {"backend": backend}))
        return evaluation.EvaluationResult.from_runs(controller, suite, res, len(gain_sets), time.perf_counter() - start)

    return evaluate


def _summary(results: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The mean ratio best/G per index with its CI over the scenarios neither side failed, and
    the failures."""
    ok = [r for r in results if r["fixed"]["failed"] == 0 and r["best"]["failed"] == 0]
    out: dict[str, Any] = {
        "scenarios": len(results),
        "paired": len(ok),
        "fixed_failed": sum(r["fixed"]["failed"] > 0 for r in results),
        "best_failed": sum(r["best"]["failed"] > 0 for r in results),
        "fixed_infeasible": sum(not r["fixed"]["feasible"] for r in results),
        "best_is_fixed": sum(r["best_is_fixed"] for r in results),
        "two_piece": sum(r.get("two_piece") is not None for r in results),
        "ratio": {},
    }
    for k in INDICES:
        ratios = np.array([r["ratio"][k] for r in ok], dtype=float)
        ratios = ratios[np.isfinite(ratios)]
        entry: dict[str, Any] = {"mean": float(ratios.mean()) if ratios.size else None, "low": None, "high": None, "n": int(ratios.size)}
        entry["min"] = float(ratios.min()) if ratios.size else None
        entry["max"] = float(ratios.max()) if ratios.size else None
        try:
            from morphenv.confidence import MissingScipy, mean_ci

            try:
                ci = mean_ci(ratios)
                entry.update(low=ci["low"], high=ci["high"], method=ci["method"])
            except MissingScipy:
                pass
        except ImportError:
            pass
        out["ratio"][k] = entry
    return out


def headroom(
    controller: str | None = None,
    gains: Any = None,
    suite: Any = None,
    *,
    out: str | os.PathLike[str] | None = None,
    scenarios: int | None = None,
    budget: int | None = None,
    population: int | None = None,
    sigma: float | None = None,
    seed: int | None = None,
    objective: Any = None,
    reference: str | None = None,
    params: str | Sequence[str] | None = None,
    threads: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    backend: Any = None,
    evaluate: Callable[..., Any] | None = None,
    evaluate_runs: Callable[..., Any] | None = None,
    progress: bool = True,
    command: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Per-scenario tuned gains against the fixed ``gains`` on ``suite`` (see the module docs);
    returns the summary that ``out/headroom.json`` holds. None takes :data:`DEFAULTS`.

    Args:
        controller: ``"mmfac"`` or ``"pd-mfac"``.
        gains: ``G``, anything ``gains=`` takes (a preset such as ``"tuned-mmfac-v0"``, a gains
            file); None is the paper's.
        suite: a suite's name or a Suite (a test suite is allowed: see the module docs); its
            ``options`` (conditions such as ``input_delay_steps``) fly with every episode.
        out: the output directory (a rerun with the same one resumes).
        scenarios: the suite's first N scenarios (default all).
        budget: episodes per scenario, at least ``population``.
        population: CMA-ES's population (None: ``4 + floor(3 ln d)``).
        sigma: CMA-ES's initial step on the unit cube, in ``[MIN_SIGMA, 1]`` (None: the
            tuner's ``SIGMA0``); a smaller one searches closer to ``G``.
        seed: seeds each scenario's search, with the scenario's index.
        objective: as ``morphenv tune``'s (default ``atae;tec<=1.05x``).
        reference: what an ``x``-relative limit refers to, one of :data:`REFERENCES`.
        params: restrict the search space (:func:`morphenv.tuning.space.space_for`); the gains
            outside it keep ``G``'s values.
        threads, backend: where the episodes run, as ``morphenv tune`` takes them.
        overrides: simulate overrides on top of the suite's options (conditions count as the
            suite's: the nominal twin drops them too).
        evaluate: replaces ``morphenv.evaluate_gains`` (same signature) on the one-piece scenarios.
        evaluate_runs: replaces ``morphenv.evaluation.evaluate_runs`` (same signature), what the
            two-piece scenarios fly through.
        progress: a line per finished scenario on stderr.
        command: the command line recorded in the outputs.

    Raises:
        ParameterError: naming the refused argument (``controller``, ``gains``, ``suite``,
            ``scenarios``, ``budget``, ``population``, ``seed``, ``objective``, ``reference``,
            ``out``, ``params``), an unknown override or ``fault_gains`` among them (the search
            gives it), or settings that differ from ``out``'s.
    """
    d = DEFAULTS
    from morphenv import suites as suites_module

    controller = check_choice("controller", d["controller"] if controller is None else controller, gains_module.CONTROLLERS)
    try:
        fixed = gains_module.resolve(gains)
        fixed.attitude_loop_for(controller)
    except ParameterError as exc:
        text = str(exc)
        raise ParameterError(text if text.startswith("gains") else f"gains: {text}", name="gains", valid=exc.valid) from exc
    the_suite = suites_module.get(d["suite"] if suite is None else suite)
    n = check_int("scenarios", len(the_suite) if scenarios is None else scenarios, 1, len(the_suite))
    parsed = parse_objective(d["objective"] if objective is None else objective)
    reference = check_choice("reference", d["reference"] if reference is None else reference, REFERENCES)
    space = space_for(controller, params=params)
    population = default_population(len(space)) if population is None else check_int("population", population, 2)
    budget = check_int("budget", d["budget"] if budget is None else budget, 1)
    if budget < population:
        raise ParameterError(
            f"budget = {budget} episodes per scenario cannot fly one CMA-ES generation of population = {population}: give budget >= population",
            name="budget",
            valid=f"an integer >= {population}",
        )
    sigma = SIGMA0 if sigma is None else check_float("sigma", sigma, MIN_SIGMA, 1.0)
    seed = check_int("seed", d["seed"] if seed is None else seed, 0, 2**32 - 1)
    threads = check_int("threads", d["threads"] if threads is None else threads, 0)
    overrides = dict(overrides or {})
    if "gains" in overrides:
        raise ParameterError("overrides: gains is given as gains=, not as an override", name="overrides")
    if "fault_gains" in overrides:
        raise ParameterError("overrides: fault_gains is what the search tunes on a fault scenario, not an override", name="overrides")
    from morphenv.simulation import run_options

    try:
        run_options(overrides, controller)
        options = run_options({**the_suite.options, **overrides}, controller)
    except ParameterError as exc:
        raise ParameterError(f"overrides: {exc}", name="overrides", valid=exc.valid) from exc
    if out is None:
        raise ParameterError("out: give the output directory", name="out")
    faults = [_faults(r, options) for r in the_suite.refs[:n]]

    from morphenv.backends import resolve_backend

    backend = resolve_backend(backend, needs="run")
    if backend is not None:
        from morphenv.evaluation import evaluate_gains
        from morphenv.evaluation import evaluate_runs as runs_default

        if any(faults):
            resolve_backend(backend, needs="run_many")
        evaluate = functools.partial(evaluate or evaluate_gains, backend=backend)
        evaluate_runs = functools.partial(evaluate_runs or runs_default, backend=backend)
    fixed_table = fixed.table()
    gains_name = gains if isinstance(gains, str) else ("paper" if gains is None else "G")
    settings = {
        "controller": controller,
        "gains": gains_name,
        "gains_table": fixed_table,
        "suite": the_suite.name,
        "suite_options": dict(the_suite.options),
        "refs": [r.core() for r in the_suite.refs[:n]],
        "scenarios": n,
        "budget": budget,
        "population": population,
        "sigma": sigma,
        "seed": seed,
        "objective": parsed.text(),
        "reference": reference,
        "space": space.describe(),
        "overrides": overrides,
        # only where a scenario has a fault: a nominal run made before this still resumes
        **({"faults": FAULT_CASE} if any(faults) else {}),
    }
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stored_path = out / SETTINGS
    mine = json.loads(_json(settings))
    if stored_path.exists():
        stored = json.loads(stored_path.read_text())
        for key, value in mine.items():
            if stored.get(key) != value:
                raise ParameterError(
                    f"out {str(out)!r} holds a headroom run with {key} = {stored.get(key)!r}, this one has {value!r}: "
                    "rerun with the same settings to resume, or choose another out",
                    name="out",
                )
    else:
        write_atomic(stored_path, _json(mine))

    x0 = space.encode(fixed_table)
    results: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for i in range(n):
        path = out / _scenario_file(i)
        if path.exists():
            results.append(json.loads(path.read_text()))
            continue
        one = the_suite.one(i)
        chosen = two_piece_evaluate(evaluate_runs) if faults[i] else evaluate
        evaluator = Evaluator(
            controller,
            parsed,
            threads,
            overrides,
            reference_gains=None if reference == "paper" else fixed_table,
            reference_name="paper" if reference == "paper" else gains_name,
            constraint_on_twin=reference != "flown",
            **({"evaluate": chosen} if chosen is not None else {}),
        )
        result = _one_scenario(i, one, evaluator, space, fixed_table, x0, budget, population, sigma, seed, faults[i])
        write_atomic(path, _json(result))
        results.append(result)
        if progress:
            r = result["ratio"]
            print(
                f"headroom: scenario {i + 1}/{n} ({result['scenario']['label']}): ATAE x{r['atae']:.4f}, TEC x{r['tec']:.4f} in {result['wall_s']:.1f} s",
                file=sys.stderr,
                flush=True,
            )
    summary = {
        **settings,
        "caveat": CAVEAT,
        "command": list(command) if command is not None else None,
        "commit": git_commit(),
        "versions": versions(),
        "constraint_reference": results[0]["constraint_reference"] if results else None,
        "wall_clock_s_this_run": round(time.perf_counter() - t0, 3),
        "summary": _summary(results),
        "per_scenario": results,
    }
    write_atomic(out / SUMMARY, _json(summary))
    return summary


def _one_scenario(
    i: int,
    one: Any,
    evaluator: Evaluator,
    space: Any,
    fixed_table: Mapping[str, Any],
    x0: np.ndarray,
    budget: int,
    population: int,
    sigma: float,
    seed: int,
    faults: Mapping[str, Any],
) -> dict[str, Any]:
    start = time.perf_counter()
    pieces = 2 if faults else 1
    (fixed_score,), _ = evaluator.score([fixed_table], one)
    best: tuple[Score, list[dict[str, float]] | None] = (fixed_score, None)
    optimizer = Cmaes(np.tile(x0, pieces), seed=int(np.random.SeedSequence([seed, i]).generate_state(1)[0]), population=population, sigma0=sigma)
    d = len(space)

    def decode(p: np.ndarray) -> list[dict[str, float]]:
        return [
            dict(zip(space.names, (dim.from_unit(x) for dim, x in zip(space.dimensions, p[j * d : (j + 1) * d], strict=True)), strict=True))
            for j in range(pieces)
        ]

    def candidate(values: list[dict[str, float]]) -> Any:
        tables = [_merge(fixed_table, space.table(v)) for v in values]
        return TwoPiece(*tables) if pieces == 2 else tables[0]

    spent = 0
    while True:
        points = optimizer.ask()
        k = min(len(points), budget - spent)
        if k <= 0:
            break
        values = [decode(p) for p in points[:k]]
        scores, _ = evaluator.score([candidate(v) for v in values], one)
        spent += k
        for v, s in zip(values, scores, strict=True):
            if rank_key(s) < rank_key(best[0]):
                best = (s, v)
        if k == len(points):
            optimizer.tell(points, Evaluator.cma_values(scores))
    ref = one[0]
    best_score, best_pieces = best
    best_values = None if best_pieces is None else best_pieces[0]
    onsets = [f["onset"] for f in faults.values()]

    def ratio(key: str) -> float:
        g = fixed_score.means[key]
        return best_score.means[key] / g if g and math.isfinite(g) else math.nan

    return {
        "index": i,
        "scenario": {"kind": ref.kind, "seed": ref.seed, "case": ref.case, "label": ref.label},
        "fixed": fixed_score.as_dict(),
        "best": {
            **best_score.as_dict(),
            "params": best_values,
            **({"fault_params": None if best_pieces is None else best_pieces[1]} if pieces == 2 else {}),
        },
        "best_is_fixed": best_pieces is None,
        "two_piece": {"onset": min(onsets), "faults": dict(faults)} if pieces == 2 else None,
        "ratio": {k: ratio(k) for k in INDICES},
        "episodes": spent,
        "limits": dict(zip((c.text() for c in evaluator.objective.constraints), evaluator.limits(one), strict=True)),
        "constraint_reference": evaluator.describe_reference(),
        "wall_s": round(time.perf_counter() - start, 3),
    }


def format_headroom(result: Mapping[str, Any]) -> str:
    """The summary as text: per scenario G's indices and the best's, then the mean ratios."""
    from morphenv.report import fmt

    rows = result["per_scenario"]
    lines = [
        f"headroom of {result['gains']} ({result['controller']}) on {result['suite']}: {result['scenarios']} scenarios, "
        f"{result['budget']} episodes each (CMA-ES, population {result['population']}, sigma {result['sigma']:g}, seed {result['seed']}), "
        f"objective {result['objective']}",
        f"  constraint reference: {(result['constraint_reference'] or {}).get('text', '-')}",
        f"  {'scenario':<18}{'G ATAE':>10}{'best ATAE':>11}{'G TEC':>10}{'best TEC':>10}{'G ASE':>11}{'best ASE':>11}{'ATAE x':>9}{'TEC x':>8}  note",
    ]
    for r in rows:
        g, b = r["fixed"], r["best"]
        note = ", ".join(
            t
            for t in (
                "G failed" if g["failed"] else "",
                "best failed" if b["failed"] else "",
                f"G over its limit ({g['violation']:+.1%})" if g["violation"] > 0 else "",
                "G best" if r["best_is_fixed"] else "",
                f"two-piece, onset {r['two_piece']['onset']:.1f} s" if r.get("two_piece") else "",
            )
            if t
        )
        lines.append(
            f"  {r['scenario']['label']:<18}{fmt(g['atae'], '.4f'):>10}{fmt(b['atae'], '.4f'):>11}{fmt(g['tec'], '.4f'):>10}{fmt(b['tec'], '.4f'):>10}"
            f"{fmt(g['ase'], '.3g'):>11}{fmt(b['ase'], '.3g'):>11}{fmt(r['ratio']['atae'], '.4f'):>9}{fmt(r['ratio']['tec'], '.4f'):>8}  {note}"
        )
    s = result["summary"]
    lines.append(
        f"  mean ratio best/G over {s['paired']} scenarios (failed: G {s['fixed_failed']}, best {s['best_failed']}; "
        f"G over its limit on {s['fixed_infeasible']}, G unbeaten on {s['best_is_fixed']}; two-piece on {s.get('two_piece', 0)}), 95% bootstrap CI:"
    )
    for k in ("atae", "ase", "tec"):
        e = s["ratio"][k]
        ci = "[-]" if e.get("low") is None else f"[{e['low']:.4f}, {e['high']:.4f}]"
        lines.append(f"    {k.upper():<5}{fmt(e['mean'], '.4f'):>8}  {ci:<18}  range {fmt(e['min'], '.4f')}-{fmt(e['max'], '.4f')}")
    lines.append(f"  {CAVEAT}")
    return "\n".join(line.rstrip() for line in lines)
