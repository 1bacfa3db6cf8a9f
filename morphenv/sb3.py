"""stable-baselines3 adapter: :class:`MorphVecEnv`, an SB3 ``VecEnv`` over one Rust ``EnvBatch``.

>>> from stable_baselines3 import PPO
>>> from morphenv.sb3 import MorphVecEnv
>>> venv = MorphVecEnv("morphenv/GainTuning-v2", n_envs=8, seed=0)
>>> model = PPO("MlpPolicy", venv, seed=0).learn(100_000)      # doctest: +SKIP

All ``n_envs`` sub-environments live in one :class:`morphenv._core.EnvBatch` (autoreset
``"same_step"``, SB3's convention) and one ``step`` advances them all in Rust with the GIL released.
This module imports stable-baselines3; ``import morphenv`` does not import this module.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from morphenv import _core
from morphenv._checks import check_int, check_seed
from morphenv.envs import ALL_ENV_IDS, OBS_CLIP, MorphEnv, core_config, resolve_env_id
from morphenv.errors import ParameterError, StateError

__all__ = ["MorphVecEnv", "resolve_env_id"]

TERMINATION_NAMES = np.array(_core.TERMINATION_NAMES, dtype=object)


class MorphVecEnv(VecEnv):
    """``n_envs`` copies of a morphenv env as one stable-baselines3 ``VecEnv``, stepped in Rust.

    Args:
        env_id: ``"morphenv/Torque-v2"``, ``"morphenv/GainTuning-v2"`` or ``"morphenv/Residual-v2"``.
        n_envs: number of sub-environments.
        seed: if given, the first :meth:`reset` seeds sub-env ``i`` with ``seed + i`` (as
            :meth:`seed` does); otherwise the first reset draws a random base seed.
        threads: Rust worker threads, 0 (default) picks by the work per step. Results do not depend
            on it.
        **env_kwargs: the keyword arguments of :class:`morphenv.envs.MorphEnv` (``scenario``,
            ``case``, ``max_episode_steps``, ...). ``render_mode`` must be ``None``.

    SB3 semantics, as :class:`~stable_baselines3.common.vec_env.DummyVecEnv` over Monitor-wrapped
    envs would give them:

    - ``step_wait()`` returns ``(obs, rewards, dones, infos)``: float32 ``(n_envs, 18)``, float32
      ``(n_envs,)``, bool ``(n_envs,)`` and a new list of ``n_envs`` dicts. A sub-env whose episode
      ended is reset at once (same-step autoreset): its row of ``obs`` is the next episode's first
      observation and its info holds ``terminal_observation`` (the last observation of the ended
      episode), ``TimeLimit.truncated`` (truncated and not terminated), ``episode`` =
      ``{"r": return, "l": length in env steps, "t": seconds since construction}`` (Monitor's
      keys, which SB3's logger reads for ``rollout/ep_rew_mean``), the episode's ``ase``, ``atae``,
      ``tec`` and its ``termination`` reason (``"none"`` for a time limit). Other infos are empty.
    - :meth:`seed` stores ``seed + i`` for sub-env ``i``, used by the next :meth:`reset` only; a
      reset without stored seeds continues each sub-env's episode stream. Sub-env ``i`` seeded
      ``s`` follows exactly ``gym.make(env_id, ...)`` reset with ``s + i``.
    - ``env_is_wrapped(Monitor)`` is ``[True] * n``: the ``episode`` infos are exactly Monitor's,
      so :func:`~stable_baselines3.common.evaluation.evaluate_policy` trusts them without a
      warning. Every other wrapper class gives ``False``.
    - :meth:`get_attr` knows ``render_mode`` (``None``), ``spec``, ``metadata``,
      ``observation_space``, ``action_space``, ``env_id``, ``kind``, ``action_names``,
      ``max_episode_steps``, ``episode_seed`` and whatever :meth:`set_attr` stored; anything else
      raises ``AttributeError``. :meth:`env_method` runs ``get_wrapper_attr``, ``render`` (which
      returns ``None``: use a single env to render) and ``get_episode_seed``.
    """

    def __init__(self, env_id: str = "morphenv/Torque-v2", n_envs: int = 1, seed: int | None = None, threads: int = 0, **env_kwargs: Any) -> None:
        self.env_id = resolve_env_id(env_id)
        self.kind = ALL_ENV_IDS[self.env_id]
        render_mode = env_kwargs.pop("render_mode", None)
        if render_mode is not None:
            raise ParameterError(f"MorphVecEnv does not render (render_mode={render_mode!r}); render a single env instead", name="render_mode")
        check_int("n_envs", n_envs, 1)
        check_seed("seed", seed)
        self.env_kwargs = dict(env_kwargs)
        self.config = core_config(self.env_id, **env_kwargs)
        self._batch = _core.EnvBatch(self.config, num_envs=int(n_envs), threads=threads, autoreset="same_step")
        self._dispersed = self.config.get("dispersion") not in (None, "none")
        n = int(n_envs)
        self._attrs: list[dict[str, Any]] = [{} for _ in range(n)]
        self.spec = gym.spec(self.env_id)
        self.max_episode_steps = self._batch.episode_steps
        observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(self._batch.obs_dim,), dtype=np.float32)
        action_space = spaces.Box(-1.0, 1.0, shape=(self._batch.act_dim,), dtype=np.float32)
        self.num_envs = n  # get_attr("render_mode") runs inside VecEnv.__init__
        super().__init__(n, observation_space, action_space)
        self._lengths = np.zeros(n, dtype=np.int64)
        self._actions: np.ndarray | None = None
        self._started = False
        self._seeded = False
        self.t_start = time.time()
        if seed is not None:
            self.seed(int(seed))

    # -- the VecEnv protocol ---------------------------------------------------------------

    def reset(self) -> VecEnvObs:
        if any(self._options):
            raise ParameterError(f"morphenv envs take no reset options, got {self._options}")
        seeds = self._seeds
        if all(s is None for s in seeds):
            if self._seeded:
                obs = self._batch.reset(None)  # every sub-env continues its episode stream
            else:
                obs = self._batch.reset(int(np.random.SeedSequence().generate_state(1, np.uint64)[0] >> np.uint64(2)))
        else:
            fill = np.random.SeedSequence().generate_state(self.num_envs, np.uint64) >> np.uint64(2)
            obs = self._batch.reset_each([int(s) if s is not None else int(fill[i]) for i, s in enumerate(seeds)])
        self._seeded = True
        self._started = True
        self._reset_seeds()
        self._reset_options()
        self._lengths[:] = 0
        self.reset_infos = [{"episode_seed": int(s)} for s in self._batch.episode_seeds()]
        if self._dispersed:
            for info, c in zip(self.reset_infos, self._batch.conditions(), strict=True):
                info["conditions"] = c
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if not self._started:
            raise StateError("MorphVecEnv.step before reset: call reset() first")
        actions, self._actions = self._actions, None
        if actions is None:
            raise ParameterError("step_wait without step_async")
        obs, rewards, terminated, truncated = self._batch.step(actions)
        self._lengths += 1
        dones = terminated | truncated
        # The single env's step info: the termination reason on every step, as DummyVecEnv over it gives.
        if dones.any():
            names = TERMINATION_NAMES[self._batch.termination_codes()].tolist()
            infos: list[dict[str, Any]] = [{"termination": t} for t in names]
        else:
            none = TERMINATION_NAMES[0]
            infos = [{"termination": none} for _ in range(self.num_envs)]
        if dones.any():
            self._end_infos(infos, dones, terminated, truncated)
            # The autoreset's info, where DummyVecEnv puts it.
            seeds = self._batch.episode_seeds()
            conditions = self._batch.conditions() if self._dispersed else None
            for i in np.flatnonzero(dones):
                self.reset_infos[i] = {"episode_seed": int(seeds[i])}
                if conditions is not None:
                    self.reset_infos[i]["conditions"] = conditions[i]
        return obs, rewards.astype(np.float32), dones, infos

    def _end_infos(self, infos: list[dict[str, Any]], dones: np.ndarray, terminated: np.ndarray, truncated: np.ndarray) -> None:
        ended = np.flatnonzero(dones)
        final = self._batch.final_observations()
        indices = self._batch.episode_indices()
        returns = self._batch.episode_returns()
        elapsed = round(time.time() - self.t_start, 6)
        for i in ended:
            info = infos[i]
            info["terminal_observation"] = final[i].copy()
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            info["episode"] = {"r": float(returns[i]), "l": int(self._lengths[i]), "t": elapsed}
            info["ase"], info["atae"], info["tec"] = (float(v) for v in indices[i])
        self._lengths[ended] = 0

    def close(self) -> None:
        self._batch = None

    # -- attributes and methods of the sub-envs ----------------------------------------------

    _SHARED_ATTRS = ("env_id", "kind", "spec", "observation_space", "action_space", "max_episode_steps", "env_kwargs")

    def _attr(self, i: int, name: str) -> Any:
        if name in self._attrs[i]:
            return self._attrs[i][name]
        if name == "render_mode":
            return None
        if name == "metadata":
            return {**MorphEnv.metadata, "render_modes": []}
        if name in self._SHARED_ATTRS:
            return getattr(self, name)
        if name == "action_names":
            return list(self._batch.action_names)
        if name == "episode_seed":
            return int(self._batch.episode_seeds()[i])
        raise AttributeError(f"MorphVecEnv sub-envs have no attribute {name!r}")

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [self._attr(i, attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for i in self._get_indices(indices):
            self._attrs[i][attr_name] = value

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        targets = list(self._get_indices(indices))
        if method_name == "get_wrapper_attr":
            return [self._attr(i, *method_args, **method_kwargs) for i in targets]
        if method_name == "render":
            return [None for _ in targets]
        if method_name == "get_episode_seed":
            return [self._attr(i, "episode_seed") for i in targets]
        raise AttributeError(f"MorphVecEnv sub-envs have no method {method_name!r}: valid methods are get_wrapper_attr, render, get_episode_seed")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        wrapped = wrapper_class is Monitor
        return [wrapped for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        warnings.warn("MorphVecEnv does not render: make a single env with render_mode='rgb_array' instead", stacklevel=2)
        return [None for _ in range(self.num_envs)]

    # -- extras ----------------------------------------------------------------------------

    def episode_seeds(self) -> np.ndarray:
        """The seed of each sub-env's current episode, uint64."""
        return self._batch.episode_seeds()

    @property
    def action_names(self) -> list[str]:
        return list(self._batch.action_names)

    @property
    def threads(self) -> int:
        """The Rust thread count a step uses."""
        return self._batch.threads

    def __repr__(self) -> str:
        return f"MorphVecEnv({self.env_id!r}, n_envs={self.num_envs})"
