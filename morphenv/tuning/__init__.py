"""Tuning agents: optimisers that set a controller's gains to minimise an objective over a
scenario suite (``morphenv tune``).

- :mod:`morphenv.tuning.space`: the search spaces per controller and the unit-cube encoding;
- :mod:`morphenv.tuning.objective`: objectives, constraints and the scoring of a generation;
- :mod:`morphenv.tuning.optimizers`: CMA-ES (package ``cmaes``, IPOP restarts) and the Optuna
  samplers, driven generation by generation (batch by batch);
- :mod:`morphenv.tuning.run`: :func:`tune`, its output files, checkpoints and storage.

Needs ``cmaes`` and ``optuna`` (imported by the optimisers only).
"""

from morphenv.tuning.objective import DEFAULT_OBJECTIVE, Objective, parse_objective
from morphenv.tuning.space import Dimension, Space, space_for

__all__ = ["DEFAULT_OBJECTIVE", "Dimension", "Objective", "Space", "parse_objective", "space_for"]
