"""The optimisers behind ``morphenv tune``, each driven one generation (one batch of trials) at a
time so that a generation is one ``evaluate_gains`` call.

- ``cmaes``: CMA-ES from the ``cmaes`` package on the unit cube of the space, started at the
  paper's gains with step size :data:`SIGMA0`; IPOP restarts: when ``should_stop()`` says the
  search converged, it restarts at a uniformly drawn point with twice the population (the first
  population is ``4 + floor(3 ln d)`` unless given). With ``resample`` (a new scenario set every
  generation: a noisy objective) it adapts its learning rate (``lr_adapt=True``). Its whole state
  (the CMA object with its random state, the restart generator) pickles, which is what
  checkpoints store.
- Optuna samplers, seeded, asked for ``batch`` trials at a time (:func:`optuna_sampler`): ``tpe``
  (multivariate TPE with the constant liar, so trials of one batch spread out), ``gp``
  (``GPSampler``, for small budgets: its cost per trial grows with the history), ``optuna-cmaes``
  (``CmaEsSampler`` with ``popsize = batch``, started at the centre of the space, where the
  paper's gains are for the gains with relative bounds; Optuna's core has no restarts since 4.4),
  ``nsga2`` (NSGA-II, two objectives: the objective's value and mean TEC;
  the Pareto set is the result) and ``random``. ``tpe`` and ``gp`` take the objective's
  constraints through ``trial.set_constraint`` (``constraints_func`` is deprecated since Optuna
  5.0), ``nsga2`` only "no episode diverged" (its front spans TEC); ``optuna-cmaes`` and
  ``random`` minimise the penalised value (:mod:`morphenv.tuning.objective`).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from morphenv.tuning.space import Space

__all__ = ["CMAES", "OPTIMIZERS", "OPTUNA", "Cmaes", "default_population", "optuna_sampler"]

CMAES = "cmaes"
#: Optuna samplers by optimiser name.
OPTUNA = ("tpe", "gp", "optuna-cmaes", "random", "nsga2")
OPTIMIZERS: tuple[str, ...] = (CMAES, *OPTUNA)
#: The samplers that read ``trial.set_constraint``; the others are told the penalised value.
CONSTRAINED_SAMPLERS = ("tpe", "gp", "nsga2")
MULTI_OBJECTIVE = ("nsga2",)

#: CMA-ES's initial step size on the unit cube: a quarter of every dimension's range.
SIGMA0 = 0.25


def default_population(dimensions: int) -> int:
    """CMA-ES's default population for ``dimensions``, also the batch of the Optuna samplers."""
    return 4 + math.floor(3 * math.log(max(dimensions, 1)))


class Cmaes:
    """CMA-ES with IPOP restarts on ``[0, 1]^d``, asked and told one generation at a time."""

    def __init__(self, x0: np.ndarray, seed: int, population: int | None = None, lr_adapt: bool = False, sigma0: float = SIGMA0) -> None:
        self.dimensions = len(x0)
        self.population = population or default_population(self.dimensions)
        self.lr_adapt = lr_adapt
        self.sigma0 = sigma0
        self.seed = seed
        self.restarts = 0
        self._rng = np.random.default_rng([seed, 0x1905])
        self._cma = self._new(np.asarray(x0, dtype=float))

    def _new(self, mean: np.ndarray) -> Any:
        from cmaes import CMA

        bounds = np.tile([0.0, 1.0], (self.dimensions, 1))
        seed = int(self._rng.integers(0, 2**31 - 1))
        return CMA(mean=np.clip(mean, 0.0, 1.0), sigma=self.sigma0, bounds=bounds, seed=seed, population_size=self.population, lr_adapt=self.lr_adapt)

    def ask(self) -> list[np.ndarray]:
        """A whole generation (``population`` points); restarts first when the last converged."""
        if self._cma.should_stop():
            self.restarts += 1
            self.population *= 2
            self._cma = self._new(self._rng.uniform(0.0, 1.0, self.dimensions))
        return [self._cma.ask() for _ in range(self.population)]

    def tell(self, points: list[np.ndarray], values: list[float]) -> None:
        self._cma.tell(list(zip(points, values, strict=True)))

    # cmaes.CMA drops its RandomState when pickled (and draws a fresh one when unpickled): a
    # resumed run must go on with the very stream, so the checkpoint carries it beside the CMA.
    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_cma_rng": self._cma._rng.get_state()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        rng = state.pop("_cma_rng")
        self.__dict__.update(state)
        self._cma._rng.set_state(rng)

    def state(self) -> dict[str, Any]:
        return {"restarts": self.restarts, "population": self.population, "generation": self._cma.generation}


def optuna_sampler(optimizer: str, space: Space, seed: int, batch: int, resample: bool) -> Any:
    """The seeded Optuna sampler of ``optimizer`` (see the module docs)."""
    import optuna

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    if optimizer == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)
    if optimizer == "gp":
        return optuna.samplers.GPSampler(seed=seed, deterministic_objective=not resample)
    if optimizer == "optuna-cmaes":
        # x0 is deprecated since Optuna 4.9: it starts at the centre of the (log) space
        return optuna.samplers.CmaEsSampler(seed=seed, popsize=batch, lr_adapt=resample)
    if optimizer == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=max(batch, 2), seed=seed)
    if optimizer == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    raise ValueError(optimizer)


def optuna_distributions(space: Space) -> dict[str, Any]:
    import optuna

    return {d.name: optuna.distributions.FloatDistribution(d.low, d.high, log=d.log) for d in space.dimensions}
