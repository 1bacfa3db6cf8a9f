"""A native Gymnasium ``VectorEnv``: all sub-environments live in one Rust ``EnvBatch`` and one
call steps them all with the GIL released, across threads, bit for bit the same whatever the
thread count. Observations, rewards and flags come from preallocated buffers; there are no
per-env Python objects on the hot path.

``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", **env_kwargs)`` builds it;
Pass ``autoreset_mode`` and ``threads`` among those keyword arguments (Gymnasium hands a
vector entry point its kwargs, not ``vector_kwargs``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from morphenv import _core
from morphenv._checks import check_int
from morphenv.envs import OBS_CLIP, GainTuningEnv, GainTuningEnvV3, MorphEnv, ResidualEnv, ResidualEnvV3, TorqueEnv, TorqueEnvV3, core_config
from morphenv.errors import ParameterError

_AUTORESET = {AutoresetMode.NEXT_STEP: "next_step", AutoresetMode.SAME_STEP: "same_step"}
_TERMINATION_NAMES = np.array(_core.TERMINATION_NAMES, dtype=object)


def _masked(info: dict[str, Any], keep: np.ndarray) -> dict[str, Any]:
    """``info`` for the sub-envs in ``keep`` only: masks cleared elsewhere, values emptied (None
    for objects, 0 for numbers), as Gymnasium's info arrays hold them."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info[f"_{key}"] & keep
        if not mask.any():
            continue
        out[key] = np.where(mask, value, None if value.dtype == object else value.dtype.type(0)).astype(value.dtype)
        out[f"_{key}"] = mask
    return out


class MorphVectorEnv(VectorEnv):
    """``num_envs`` copies of a morphenv env, stepped together in Rust.

    Args:
        env_class: :class:`~morphenv.envs.TorqueEnv`, :class:`~morphenv.envs.GainTuningEnv` or
            :class:`~morphenv.envs.ResidualEnv`.
        num_envs: number of sub-environments.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (default, Gymnasium 1.x) or ``SAME_STEP``
            (then ``infos["final_obs"]`` and ``infos["final_info"]`` hold the ended episodes').
        threads: worker threads, 0 (default) picks by the work per step.
        **kwargs: the env keyword arguments of :class:`~morphenv.envs.MorphEnv`.

    ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` (a list seeds each explicitly), so sub-env
    ``i`` follows exactly a single env reset with ``s + i``, through every autoreset. ``infos``
    holds exactly what ``gym.make_vec(..., vectorization_mode="sync")`` over the single envs gives,
    keys, masks and values (an alignment test pins it): ``termination`` on every step,
    ``ase``, ``atae``, ``tec`` when an episode ended, ``episode_seed`` after a reset or an
    autoreset, and under ``SAME_STEP`` the ended episodes' ``final_obs`` and ``final_info``.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        env_class: type[MorphEnv] = TorqueEnv,
        num_envs: int = 1,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        threads: int = 0,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if render_mode is not None:
            raise ParameterError(f"MorphVectorEnv does not render (render_mode={render_mode!r}); render a single env instead")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ParameterError(f"unknown autoreset_mode {autoreset_mode!r}: valid choices are 'NextStep', 'SameStep'") from None
        if mode not in _AUTORESET:
            raise ParameterError(f"autoreset_mode {mode} is not supported: use NEXT_STEP or SAME_STEP")
        check_int("num_envs", num_envs, 1)
        self.env_class = env_class
        self._kwargs = dict(kwargs)
        config = core_config(env_class.env_id, **kwargs)
        self._batch = _core.EnvBatch(config, num_envs=int(num_envs), threads=threads, autoreset=_AUTORESET[mode])
        self._dispersed = config.get("dispersion") not in (None, "none")
        self.num_envs = int(num_envs)
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.single_observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(self._batch.obs_dim,), dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(self._batch.act_dim,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._seeded = False
        self._no_termination = np.full(self.num_envs, _TERMINATION_NAMES[0], dtype=object)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        if options:
            raise ParameterError(f"reset takes no options, got {sorted(options)}")
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ParameterError(f"seed list must have num_envs = {self.num_envs} entries, got {len(seed)}")
            obs = self._batch.reset_each([int(s) for s in seed])
        else:
            if seed is None and not self._seeded:
                seed = int(self.np_random.integers(0, 2**62))
            obs = self._batch.reset(seed)
        self._seeded = True
        return obs, self._seed_info(np.ones(self.num_envs, dtype=bool))

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        obs, rewards, terminated, truncated = self._batch.step(actions)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            # A sub-env reset during this step (its episode ended on the last one) reports the
            # reset's info instead of a step's, as SyncVectorEnv over single envs does.
            return obs, rewards, terminated, truncated, self._batch.next_step_info()
        done = terminated | truncated
        if not done.any():
            # Nearly every step: every sub-env stepped and none ended, so every reason is "none".
            return obs, rewards, terminated, truncated, {"termination": self._no_termination.copy(), "_termination": np.ones(self.num_envs, dtype=bool)}
        step_info = self._step_info(done)
        info = _masked(step_info, ~done)
        final = np.full(self.num_envs, None, dtype=object)
        final_obs = self._batch.final_observations()
        for i in np.flatnonzero(done):
            final[i] = final_obs[i]
        info.update({"final_obs": final, "_final_obs": done.copy(), "final_info": _masked(step_info, done), "_final_info": done.copy()})
        info.update(self._seed_info(done))
        return obs, rewards, terminated, truncated, info

    def _step_info(self, done: np.ndarray) -> dict[str, Any]:
        """SAME_STEP: every sub-env's step info as a single env reports it, with Gymnasium's
        masks: the termination reason on every step, the episode's indices when it ended."""
        reasons = _TERMINATION_NAMES[self._batch.termination_codes()]
        info: dict[str, Any] = {"termination": reasons, "_termination": np.ones(self.num_envs, dtype=bool)}
        indices = self._batch.episode_indices()
        for j, name in enumerate(("ase", "atae", "tec")):
            info[name], info[f"_{name}"] = np.where(done, indices[:, j], 0.0), done.copy()
        return info

    def _seed_info(self, which: np.ndarray) -> dict[str, Any]:
        info = {"episode_seed": np.where(which, self._batch.episode_seeds(), np.uint64(0)), "_episode_seed": which.copy()}
        if self._dispersed:
            # Hidden conditions of the episodes just started (a dispersion only): info, never the observation.
            conditions = np.empty(self.num_envs, dtype=object)
            for i, c in enumerate(self._batch.conditions()):
                conditions[i] = c if which[i] else None
            info["conditions"], info["_conditions"] = conditions, which.copy()
        return info

    def close_extras(self, **kwargs: Any) -> None:
        self._batch = None

    @property
    def action_names(self) -> list[str]:
        return list(self._batch.action_names)

    def __repr__(self) -> str:
        return f"MorphVectorEnv({self.env_class.__name__}, num_envs={self.num_envs}, autoreset_mode={self.autoreset_mode.name})"


def make_torque(num_envs: int = 1, **kwargs: Any) -> MorphVectorEnv:
    """Vector entry point of ``morphenv/Torque-v2``."""
    return MorphVectorEnv(TorqueEnv, num_envs=num_envs, **kwargs)


def make_gain_tuning(num_envs: int = 1, **kwargs: Any) -> MorphVectorEnv:
    """Vector entry point of ``morphenv/GainTuning-v2``."""
    return MorphVectorEnv(GainTuningEnv, num_envs=num_envs, **kwargs)


def make_residual(num_envs: int = 1, **kwargs: Any) -> MorphVectorEnv:
    """Vector entry point of ``morphenv/Residual-v2``."""
    return MorphVectorEnv(ResidualEnv, num_envs=num_envs, **kwargs)


def make_torque_v3(num_envs: int = 1, **kwargs: Any) -> MorphVectorEnv:
    """Vector entry point of ``morphenv/Torque-v3``."""
    return MorphVectorEnv(TorqueEnvV3, num_envs=num_envs, **kwargs)


def make_gain_tuning_v3(num_envs: int = 1, **kwargs: Any) -> MorphVectorEnv:
    """Vector entry point of ``morphenv/GainTuning-v3``."""
    return MorphVectorEnv(GainTuningEnvV3, num_envs=num_envs, **kwargs)


def make_residual_v3(num_envs: int = 1, **kwargs: Any) -> MorphVectorEnv:
    """Vector entry point of ``morphenv/Residual-v3``."""
    return MorphVectorEnv(ResidualEnvV3, num_envs=num_envs, **kwargs)
