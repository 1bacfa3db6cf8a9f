"""The one table of RL algorithms: each declared once, with its stable-baselines3 class, whether
``morphenv score`` loads the models it saves, whether ``morphenv train`` trains it (with SB3 and
with RLlib), the libraries of SB3's interface that train it (:data:`LIBRARIES`: SB3 itself, or
sbx, SB3 in JAX) and its shipped hyperparameters file (:mod:`morphenv.hyperparams`).

The per-use tables below are read from it; :mod:`morphenv.policies`, :mod:`morphenv.train`,
:mod:`morphenv.hyperparams`, :mod:`morphenv.rllib` and the command line's ``--algo`` choices
read those, so adding an algorithm is one line of :data:`ALGORITHMS`.

>>> TRAINED_BY_SB3
{'ppo': 'PPO', 'sac': 'SAC', 'td3': 'TD3'}
>>> TRAINED_BY_RLLIB
('ppo',)
>>> {name: a.libraries for name, a in BY_NAME.items() if a.trains}
{'ppo': ('sb3', 'sbx'), 'sac': ('sb3', 'sbx'), 'td3': ('sb3', 'sbx')}
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "ALGORITHMS",
    "BY_NAME",
    "DEFAULT_LIBRARY",
    "LIBRARIES",
    "LOADED_BY_SCORE",
    "TRAINED_BY_RLLIB",
    "TRAINED_BY_SB3",
    "WITH_HYPERPARAMS",
    "Algorithm",
    "Library",
    "library_of_module",
]


@dataclass(frozen=True)
class Library:
    """A library with stable-baselines3's interface (``Algo("MlpPolicy", env, ...)``, ``learn``,
    ``save`` / ``Algo.load``, ``predict``) that ``morphenv train`` can train with.

    Attributes:
        name: the name the hyperparameters' ``library`` key and ``config.json`` give (``"sbx"``).
        module: the importable module holding the algorithm classes (``"sbx"``).
        distribution: its package on PyPI (``"sbx-rl"``), for ``config.json``'s versions.
        extra: the morphenv extra that installs it (``pip install 'morphenv[sbx]'``).
        deps: the other distributions whose versions a run records (its numerical back end).
        trainers: classes ``morphenv train`` trains with in place of the library's own, by SB3
            class name, as ``"module:Class"``: the same algorithm, results and saved models,
            faster (their models load with the library's own class).
    """

    name: str
    module: str
    distribution: str
    extra: str
    deps: tuple[str, ...] = ()
    trainers: tuple[tuple[str, str], ...] = ()

    def trainer(self, sb3_class: str) -> str:
        """The ``"module:Class"`` that trains ``sb3_class`` (``"PPO"``) with this library."""
        return dict(self.trainers).get(sb3_class, f"{self.module}:{sb3_class}")


#: The libraries, by the name the hyperparameters' ``library`` key takes. sbx is SB3's PPO,
#: SAC and TD3 in JAX: the same interface and buffers, its updates JIT-compiled (issue 19: SB3's
#: torch SAC, and PPO in small minibatches, are bound by per-update dispatch, which sbx compiles
#: away). Its PPO trains as :class:`morphenv.sbx_ppo.PPO`, the same updates bit for bit with
#: each rollout's epochs and each step's sampling compiled whole.
LIBRARIES: dict[str, Library] = {
    "sb3": Library("sb3", "stable_baselines3", "stable-baselines3", "sb3", ("torch",)),
    "sbx": Library("sbx", "sbx", "sbx-rl", "sbx", ("jax", "jaxlib", "flax", "optax"), (("PPO", "morphenv.sbx_ppo:PPO"),)),
}
#: The library of a hyperparameters entry without a ``library`` key (and of every run before it).
DEFAULT_LIBRARY = "sb3"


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
        libraries: the :data:`LIBRARIES` that train it and whose models ``morphenv score`` loads
            (its class has the same name in each).
    """

    name: str
    sb3_class: str
    loads: bool = True
    trains: bool = False
    rllib: bool = False
    hyperparams: str | None = None
    libraries: tuple[str, ...] = (DEFAULT_LIBRARY,)


#: Every algorithm, in the order the choices and messages list them.
ALGORITHMS: tuple[Algorithm, ...] = (
    Algorithm("ppo", "PPO", trains=True, rllib=True, hyperparams="ppo.yml", libraries=("sb3", "sbx")),
    Algorithm("sac", "SAC", trains=True, hyperparams="sac.yml", libraries=("sb3", "sbx")),
    Algorithm("td3", "TD3", trains=True, hyperparams="td3.yml", libraries=("sb3", "sbx")),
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


def library_of_module(module: str) -> str:
    """The library whose package holds ``module`` (a saved policy class's, e.g.
    ``"sbx.sac.policies"``); :data:`DEFAULT_LIBRARY` for any other."""
    top = module.split(".", 1)[0]
    return next((lib.name for lib in LIBRARIES.values() if lib.module == top), DEFAULT_LIBRARY)
