"""Robust tuning (``morphenv tune --dispersions FILE``): an ``evaluate_gains`` replacement that
flies every scenario of a set on a dispersed vehicle, so an optimiser scores its candidates
across the uncertainty rather than at the nominal vehicle alone.

A scenario flies the values :func:`~morphenv.robustness.dispersions.sample` draws for
``(seed, scenario_key(ref))``, whatever the candidate: the candidates of a generation, and the
paper gains they are measured against, meet the same draws. The key is the scenario itself (a
random scenario's reset seed; a paper case's number and noise seed, kept apart from the random
ones), not its position in a set: the training, validation and test suites hold different
scenarios, so they meet different draws, and the validation and test conditions stay held out
(before, scenario ``s`` of every set flew draw ``(seed, s)``, the same in all three). The scenario
keeps its own seed (its noise stream); the draw's episode seed is not used here.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from morphenv import suites as suites_module
from morphenv.robustness import dispersions as disp

__all__ = ["dispersed_evaluate", "scenario_key"]

#: The first element of a scenario's draw key, by kind: a paper case never shares a random
#: scenario's stream.
_KIND_KEY = {"random": 0, "paper": 1}


def scenario_key(ref: suites_module.ScenarioRef) -> tuple[int, ...]:
    """The draw key of scenario ``ref`` (see the module docs)."""
    return (_KIND_KEY[ref.kind], ref.seed) if ref.kind == "random" else (_KIND_KEY[ref.kind], int(ref.case or 0), ref.seed)


def dispersed_evaluate(spec: Any, seed: int) -> Callable[..., Any]:
    """``evaluate(controller, gain_sets, suite, threads=0, backend=None, **overrides)`` returning
    an :class:`morphenv.evaluation.EvaluationResult` (arrays ``(G, S)``) as ``evaluate_gains``
    does, each scenario dispersed by ``spec`` (see the module docs)."""
    from morphenv import evaluation

    spec = disp.parse(spec)
    cache: dict[tuple[int, ...], dict[str, Any]] = {}

    def drawn(ref: suites_module.ScenarioRef) -> dict[str, Any]:
        key = scenario_key(ref)
        if key not in cache:
            cache[key] = disp.overrides(disp.sample(spec, seed, key)[1])
        return cache[key]

    def evaluate(controller: str, gain_sets: Sequence[Any], suite: Any, threads: int = 0, backend: Any = None, **overrides: Any) -> Any:
        suite = suites_module.get(suite)
        base = {**suite.options, **overrides}
        runs = []
        for g in gain_sets:
            for ref in suite:
                o = disp.merge(base, drawn(ref))
                if g is not None:
                    o["gains"] = g
                runs.append((ref, o))
        start = time.perf_counter()
        res = evaluation.evaluate_runs(controller, runs, threads=threads, backend=backend)
        return evaluation.EvaluationResult.from_runs(controller, suite, res, len(gain_sets), time.perf_counter() - start)

    return evaluate
