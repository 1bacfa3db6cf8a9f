"""Compatibility names of the former all-in-one scoring module (``morphenv eval --policy``).

Scoring now lives in one module per job: :mod:`morphenv.policies` (loading, the loader
registry), :mod:`morphenv.rollout` (flying policies over the benchmark sets, :func:`evaluate`),
:mod:`morphenv.statistics` (:func:`summarize`) and :mod:`morphenv.report` (text and JSON). The
command is ``morphenv score``. This module re-exports the public names it had, so existing
imports keep working; new code should import from their homes.
"""

from __future__ import annotations

from morphenv.envs import resolve_env_id
from morphenv.policies import ALGOS, LoadedPolicy, load_policy
from morphenv.report import format_report
from morphenv.rollout import (
    CARRIED_KWARGS,
    HELD_OUT_EPISODES,
    HELD_OUT_SEED,
    PAPER_SEED,
    VALIDATION_SEED,
    eval_kwargs,
    evaluate,
    evaluation_sets,
    rollout,
)
from morphenv.statistics import summarize

__all__ = [
    "ALGOS",
    "CARRIED_KWARGS",
    "HELD_OUT_EPISODES",
    "HELD_OUT_SEED",
    "LoadedPolicy",
    "PAPER_SEED",
    "VALIDATION_SEED",
    "eval_kwargs",
    "evaluate",
    "evaluation_sets",
    "format_report",
    "load_policy",
    "resolve_env_id",
    "rollout",
    "summarize",
]
