"""The one table of RL algorithms: each declared once, with its stable-baselines3 class, whether
``morphenv score`` loads the models it saves, whether ``morphenv train`` trains it (with SB3 and
with RLlib) and its shipped hyperparameters file (:mod:`morphenv.hyperparams`).

The per-use tables below are read from it; :mod:`morphenv.policies`, :mod:`morphenv.train`,
:mod:`morphenv.hyperparams`, :mod:`morphenv.rllib` and the command line's ``--algo`` choices
read those, so adding an algorithm is one line of :data:`ALGORITHMS`.

>>> TRAINED_BY_SB3
{'ppo': 'PPO', 'sac': 'SAC', 'td3': 'TD3'}
>>> TRAINED_BY_RLLIB
('ppo',)
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ALGORITHMS", "BY_NAME", "LOADED_BY_SCORE", "TRAINED_BY_RLLIB", "TRAINED_BY_SB3", "WITH_HYPERPARAMS", "Algorithm"]


@dataclass(frozen=True)
class Algorithm:
    """One RL algorithm.

    Attributes:
        name: the name ``--algo`` takes and ``config.json`` records (``"ppo"``).
        sb3_class: its stable-baselines3 class, an attribute of ``stable_baselines3`` (``"PPO"``).
        loads: ``morphenv score`` loads a model .zip it saved.
        trains: ``morphenv train`` (SB3) trains it.
        rllib: ``morphenv train --framework rllib`` trains it.
        hyperparams: its shipped hyperparameters file in ``morphenv/hyperparams/``, or None.
    """

    name: str
    sb3_class: str
    loads: bool = True
    trains: bool = False
    rllib: bool = False
    hyperparams: str | None = None


#: Every algorithm, in the order the choices and messages list them.
ALGORITHMS: tuple[Algorithm, ...] = (
    Algorithm("ppo", "PPO", trains=True, rllib=True, hyperparams="ppo.yml"),
    Algorithm("sac", "SAC", trains=True, hyperparams="sac.yml"),
    Algorithm("td3", "TD3", trains=True, hyperparams="td3.yml"),
    # Loaded only: models saved by RL Zoo or by hand.
    Algorithm("a2c", "A2C"),
    Algorithm("ddpg", "DDPG"),
)

#: Every algorithm by name.
BY_NAME: dict[str, Algorithm] = {a.name: a for a in ALGORITHMS}
#: The SB3 models ``morphenv score`` loads: name -> SB3 class name.
LOADED_BY_SCORE: dict[str, str] = {a.name: a.sb3_class for a in ALGORITHMS if a.loads}
#: What ``morphenv train`` trains with SB3: name -> SB3 class name.
TRAINED_BY_SB3: dict[str, str] = {a.name: a.sb3_class for a in ALGORITHMS if a.trains}
#: The algorithms with a shipped hyperparameters file: name -> SB3 class name.
WITH_HYPERPARAMS: dict[str, str] = {a.name: a.sb3_class for a in ALGORITHMS if a.hyperparams is not None}
#: What ``morphenv train --framework rllib`` trains.
TRAINED_BY_RLLIB: tuple[str, ...] = tuple(a.name for a in ALGORITHMS if a.rllib)
