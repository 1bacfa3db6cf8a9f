"""Scores of a set of episodes: :func:`summarize`, what ``morphenv score`` reports per set and
controller, and what ``morphenv train`` logs per evaluation.

A diverged episode (terminated before the time limit) counts as a failure; its indices are those
of a vehicle tumbling out of its envelope, not a score, so the means leave it out and the
worst-decile ASE counts it as infinitely bad.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from morphenv.errors import ParameterError

__all__ = ["summarize"]


def summarize(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Scores of a set of episode records (:func:`morphenv.rollout.rollout`'s).

    ``ase``, ``atae``, ``tec``: means over the episodes that did not diverge (NaN when all did: a
    diverged episode's indices are those of a vehicle tumbling out of its envelope, not a score);
    ``failures`` and ``failure_rate``: diverged episodes; ``worst_decile_ase``: the mean ASE of the
    worst ``ceil(n / 10)`` episodes, a diverged episode counting as infinitely bad (so it is
    ``inf`` once 10 % of the episodes diverge); ``mean_return`` over all episodes.
    """
    n = len(records)
    if n == 0:
        raise ParameterError("no episodes to summarize")
    ok = [r for r in records if not r["diverged"]]
    mean = (lambda key: float(np.mean([r[key] for r in ok]))) if ok else (lambda key: math.nan)
    ase = np.array([math.inf if r["diverged"] else r["ase"] for r in records], dtype=np.float64)
    worst = int(math.ceil(n / 10))
    return {
        "episodes": n,
        "ase": mean("ase"),
        "atae": mean("atae"),
        "tec": mean("tec"),
        "failures": n - len(ok),
        "failure_rate": (n - len(ok)) / n,
        "worst_decile_ase": float(np.sort(ase)[::-1][:worst].mean()),
        "mean_return": float(np.mean([r["return"] for r in records])),
    }
