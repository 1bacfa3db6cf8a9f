"""The best constant action: the honest floor of a learned policy.

A learned policy earns its keep only if it does better than the best *fixed* action in the
same env: in GainTuning a constant action is a fixed gain set, so a policy that cannot beat it
has learned nothing a tuner would not find. :func:`search` finds that action by CMA-ES
(``cmaes``'s ask/tell loop) on the env's own return, every candidate of a generation on the
same training scenarios, all of them in one Rust :class:`~morphenv._core.EnvBatch`; it is scored
like any policy (``morphenv score --policy FILE``, ``morphenv robustness --policy FILE``,
``morphenv benchmark``) through a file (:mod:`morphenv.policies.constant` loads it)::

    {"constant_action": [...], "env_id": "morphenv/GainTuning-v2", "env_kwargs": {...}, "search": {...}}

>>> from morphenv.constant_action import search
>>> found = search("morphenv/GainTuning-v2", {"gains": "tuned-mmfac-v0"}, seed=0)  # doctest: +SKIP
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from morphenv._checks import check_int
from morphenv.envs import ACTION_DIMS, resolve_env_id
from morphenv.errors import ParameterError
from morphenv.policies import fly
from morphenv.policies.constant import ConstantAction, load
from morphenv.suites import SEED_RANGES

__all__ = ["ConstantAction", "episode_returns", "load", "search"]

#: Search settings by default: about a minute on two cores.
DEFAULTS = {"generations": 40, "population": 16, "scenarios": 16, "sigma": 0.3}


class _Candidates:
    """Every candidate's constant action at once: row ``c * S + s`` of the batch flies candidate ``c``."""

    def __init__(self, per_env: np.ndarray) -> None:
        self.per_env = per_env

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self.per_env, None


def episode_returns(env_id: str, env_kwargs: Mapping[str, Any], actions: np.ndarray, seeds: list[int], threads: int = 0) -> np.ndarray:
    """Returns ``(C, S)``: candidate ``c``'s constant action ``actions[c]`` flown for one whole
    episode of each scenario seed, all ``C x S`` episodes in one batch (:func:`morphenv.policies.fly`)."""
    actions = np.asarray(actions, dtype=np.float64)
    n_cand, n_scen = len(actions), len(seeds)
    per_env = np.repeat(actions, n_scen, axis=0).astype(np.float32)
    (records,) = fly(_Candidates(per_env), [(env_kwargs, [int(s) for _ in range(n_cand) for s in seeds])], env_id=env_id, threads=threads)
    return np.array([r["return"] for r in records], dtype=np.float64).reshape(n_cand, n_scen)


def search(
    env_id: str = "morphenv/GainTuning-v2",
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    seed: int = 0,
    generations: int = DEFAULTS["generations"],
    population: int = DEFAULTS["population"],
    scenarios: int = DEFAULTS["scenarios"],
    sigma: float = DEFAULTS["sigma"],
    threads: int = 0,
    out: str | Path | None = None,
) -> dict[str, Any]:
    """CMA-ES over one constant action in ``[-1, 1]^d``, maximising the mean episode return on
    ``scenarios`` random training scenarios (fresh ones every generation, drawn from the
    training seed range with ``seed``), from the zero action (the base gains in GainTuning).
    Returns (and writes to ``out``, if given, as a policy file) the mean of the last generation's
    distribution, with the search settings and the return history."""
    try:
        from cmaes import CMA
    except ImportError:
        raise ParameterError("the constant-action search needs cmaes: pip install 'morphenv[tune]'") from None
    env_id = resolve_env_id(env_id)
    env_kwargs = dict(env_kwargs or {})
    for name, value in (("generations", generations), ("population", population), ("scenarios", scenarios), ("seed", seed)):
        check_int(name, value, 0 if name == "seed" else 1)
    dim = ACTION_DIMS[env_id]
    rng = np.random.default_rng([int(seed), 0xC0])
    optimizer = CMA(mean=np.zeros(dim), sigma=float(sigma), bounds=np.tile([-1.0, 1.0], (dim, 1)), population_size=int(population), seed=int(seed))
    history = []
    t0 = time.time()
    train = SEED_RANGES["train"]
    for g in range(int(generations)):
        seeds = [int(s) for s in rng.integers(train.start, train.stop, int(scenarios))]
        candidates = np.array([optimizer.ask() for _ in range(optimizer.population_size)])
        returns = episode_returns(env_id, env_kwargs, candidates, seeds, threads=threads).mean(axis=1)
        optimizer.tell([(c, -r) for c, r in zip(candidates, returns, strict=True)])
        history.append({"generation": g, "best": float(returns.max()), "mean": float(returns.mean())})
    result = {
        "constant_action": [float(v) for v in optimizer.mean],
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "search": {
            "optimizer": "cmaes",
            "seed": int(seed),
            "generations": int(generations),
            "population": int(population),
            "scenarios": int(scenarios),
            "sigma": float(sigma),
            "seconds": round(time.time() - t0, 2),
        },
        "history": history,
    }
    if out is not None:
        from morphenv._files import write_atomic

        write_atomic(Path(out), json.dumps(result, indent=2) + "\n")
    return result
