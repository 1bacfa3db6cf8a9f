"""Robust tuning (``morphenv tune --dispersions FILE``): an ``evaluate_gains`` replacement that
flies every scenario of a set on a dispersed vehicle, so an optimiser scores its candidates
across the uncertainty rather than at the nominal vehicle alone.

Scenario ``s`` of a set flies the values :func:`~morphenv.robustness.dispersions.sample` draws
for ``(seed, s)``, whatever the candidate: the candidates of a generation, and the paper gains
they are measured against, meet the same draws. The scenario keeps its own seed (its noise
stream); the draw's episode seed is not used here.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from morphenv import suites as suites_module
from morphenv.robustness import dispersions as disp

__all__ = ["dispersed_evaluate"]


def dispersed_evaluate(spec: Any, seed: int) -> Callable[..., Any]:
    """``evaluate(controller, gain_sets, suite, threads=0, backend=None, **overrides)`` returning
    an :class:`morphenv.evaluation.EvaluationResult` (arrays ``(G, S)``) as ``evaluate_gains``
    does, each scenario dispersed by ``spec`` (see the module docs)."""
    from morphenv import evaluation

    spec = disp.parse(spec)
    cache: dict[int, dict[str, Any]] = {}

    def drawn(s: int) -> dict[str, Any]:
        if s not in cache:
            cache[s] = disp.overrides(disp.sample(spec, seed, s)[1])
        return cache[s]

    def evaluate(controller: str, gain_sets: Sequence[Any], suite: Any, threads: int = 0, backend: Any = None, **overrides: Any) -> Any:
        suite = suites_module.get(suite)
        base = {**suite.options, **overrides}
        runs = []
        for g in gain_sets:
            for s, ref in enumerate(suite):
                o = disp.merge(base, drawn(s))
                if g is not None:
                    o["gains"] = g
                runs.append((ref, o))
        start = time.perf_counter()
        res = evaluation.evaluate_runs(controller, runs, threads=threads, backend=backend)
        shape = (len(gain_sets), len(suite))
        return evaluation.EvaluationResult(
            controller=controller,
            suite=suite.name,
            refs=suite.refs,
            ase=np.asarray(res.ase, dtype=np.float64).reshape(shape),
            atae=np.asarray(res.atae, dtype=np.float64).reshape(shape),
            tec=np.asarray(res.tec, dtype=np.float64).reshape(shape),
            termination=np.asarray(res.termination).reshape(shape),
            steps=np.asarray(res.steps, dtype=np.int64).reshape(shape),
            seconds=time.perf_counter() - start,
        )

    return evaluate
