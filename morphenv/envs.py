"""Gymnasium environments: the morphing vehicle flown by an agent.

Three ids are registered on ``import morphenv`` (Gymnasium 1.x has no plugin entry points, so
``gym.make("morphenv:morphenv/Torque-v0")`` imports the package for you):

=========================== ================================================================
id                          the action
=========================== ================================================================
``morphenv/Torque-v0``      the three torque commands (the rudder MFAC loop realises them)
``morphenv/GainTuning-v0``  MMFAC's gains per channel, every ``decision_interval`` steps
``morphenv/Residual-v0``    a bounded torque added to MMFAC's command (residual RL)
=========================== ================================================================

Every id has a ``vector_entry_point``: ``gym.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")`` gives :class:`morphenv.vector.MorphVectorEnv`, all N
sub-environments stepped in one Rust call. Each class's docstring is its full specification.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from morphenv import _core
from morphenv.errors import ParameterError

__all__ = ["GainTuningEnv", "MorphEnv", "ResidualEnv", "TorqueEnv", "core_config", "ENV_IDS", "resolve_env_id"]

OBS_NAMES: tuple[str, ...] = tuple(_core.OBS_NAMES)
OBS_DIM: int = _core.OBS_DIM
OBS_CLIP: float = _core.OBS_CLIP
RANDOMIZATION_DEFAULTS: dict[str, float] = dict(_core.RANDOMIZATION_DEFAULTS)

#: Registered ids, their Rust kind and their default episode length in env steps.
ENV_IDS: dict[str, tuple[str, int]] = {
    "morphenv/Torque-v0": ("torque", 3600),
    "morphenv/GainTuning-v0": ("gain_tuning", 360),
    "morphenv/Residual-v0": ("residual", 3600),
}

# Keyword arguments every env takes, and the ones only some kinds take.
COMMON_KWARGS = ("scenario", "case", "randomization", "sensor_noise", "delay_steps", "reward_weights", "max_episode_steps", "render_mode")
KIND_KWARGS = {"torque": ("actuator",), "gain_tuning": ("decision_interval",), "residual": ("residual_limit",)}
REWARD_KEYS = ("ase", "tec", "divergence")


def core_config(kind: str, **kwargs: Any) -> dict[str, Any]:
    """The Rust ``Env`` config dict for the keyword arguments of a morphenv Gymnasium env.

    Shared by the single env, :class:`morphenv.vector.MorphVectorEnv` and
    :class:`morphenv.sb3.MorphVecEnv`, so the three accept exactly the same arguments (see
    :class:`MorphEnv`). Raises :class:`~morphenv.errors.ParameterError` naming any unknown key or
    bad value; ``render_mode`` is accepted and ignored here.
    """
    allowed = COMMON_KWARGS + KIND_KWARGS[kind]
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise ParameterError(f"unknown keyword argument {unknown[0]!r} for kind {kind!r}: valid arguments are {', '.join(allowed)}")
    config: dict[str, Any] = {"kind": kind, "scenario": kwargs.get("scenario", "random")}
    if kwargs.get("case") is not None:
        config["case"] = kwargs["case"]
    if kwargs.get("randomization") is not None:
        r = kwargs["randomization"]
        if not isinstance(r, Mapping):
            raise ParameterError(f"randomization must be a dict of {', '.join(RANDOMIZATION_DEFAULTS)}, got {r!r}")
        config["randomization"] = dict(r)
    noise = kwargs.get("sensor_noise", 0.0)
    if isinstance(noise, (tuple, list)):
        if len(noise) != 2:
            raise ParameterError(f"sensor_noise must be a float (angle std, rad) or (angle std rad, rate std rad/s), got {noise!r}")
        config["sensor_angle_std"], config["sensor_rate_std"] = noise
    else:
        config["sensor_angle_std"] = noise
    config["delay_steps"] = kwargs.get("delay_steps", 0)
    weights = kwargs.get("reward_weights") or {}
    if not isinstance(weights, Mapping) or set(weights) - set(REWARD_KEYS):
        raise ParameterError(f"reward_weights must be a dict with keys among {', '.join(REWARD_KEYS)}, got {weights!r}")
    for key in REWARD_KEYS:
        if key in weights:
            config[f"reward_{key}"] = weights[key]
    decision_interval = kwargs.get("decision_interval", 10)
    if kind == "gain_tuning":
        if isinstance(decision_interval, bool) or not isinstance(decision_interval, (int, np.integer)) or decision_interval < 1:
            raise ParameterError(f"decision_interval must be an int >= 1 (control steps per env step), got {decision_interval!r}")
        config["decision_interval"] = int(decision_interval)
    default_steps = ENV_IDS[next(i for i, (k, _) in ENV_IDS.items() if k == kind)][1]
    max_steps = kwargs.get("max_episode_steps")
    max_steps = default_steps if max_steps is None else max_steps
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise ParameterError(f"max_episode_steps must be an int >= 1, got {max_steps!r}")
    # The core counts control steps; a GainTuning env step is `decision_interval` of them.
    config["episode_steps"] = int(max_steps) * (config["decision_interval"] if kind == "gain_tuning" else 1)
    if kind == "torque":
        config["actuator"] = kwargs.get("actuator", "mfac")
    if kind == "residual":
        config["residual_limit"] = kwargs.get("residual_limit", 50.0)
    return config


def resolve_env_id(env_id: str) -> str:
    """``"morphenv/Torque-v0"`` (or ``"morphenv:morphenv/Torque-v0"``, or ``"Torque-v0"``) as the
    registered id; :class:`~morphenv.errors.ParameterError` for anything else."""
    if not isinstance(env_id, str):
        raise ParameterError(f"env id must be a string, got {env_id!r}")
    name = env_id.split(":", 1)[1] if env_id.startswith("morphenv:") else env_id
    if name not in ENV_IDS and f"morphenv/{name}" in ENV_IDS:
        name = f"morphenv/{name}"
    if name not in ENV_IDS:
        raise ParameterError(f"unknown env id {env_id!r}: valid ids are {', '.join(ENV_IDS)}")
    return name


class MorphEnv(gym.Env[np.ndarray, np.ndarray]):
    """Common machinery; use :class:`TorqueEnv`, :class:`GainTuningEnv` or :class:`ResidualEnv`.

    ## Observation space

    ``Box(-10, 10, (18,), float32)``; every value is normalised to order 1 and clipped to the
    bounds. Triplets are in channel order pitch, yaw, roll; measured values carry the scenario's
    sensor noise and delay (exactly what the controllers see).

    | index | name | value | scale |
    |---|---|---|---|
    | 0-2 | ``error_*`` | next reference minus measured angle | / 0.1 rad |
    | 3-5 | ``rate_*`` | measured Euler-angle rates | / 0.5 rad/s |
    | 6-8 | ``ref_rate_*`` | reference rates (0 between the reference's steps) | / 0.1 rad/s |
    | 9 | ``morph`` | morphing fraction (span ratio - 1) / 0.5: 0 = State I, 1 = State II | 1 |
    | 10 | ``morph_rate`` | span-ratio rate | / (0.5 / 3 s) |
    | 11-13 | ``torque_*`` | last torque command | / torque limit (200 N m) |
    | 14-16 | ``deflection_*`` | last rudder deflections | / rudder limit (0.52 rad) |
    | 17 | ``time_left`` | fraction of the episode left (1 after reset, 0 at the time limit) | 1 |

    ## Reward

    Per control step ``i``: ``r_i = -(w_ase * e_i + w_tec * d_i)``, ``e_i`` the squared attitude
    error (rad^2) and ``d_i`` the summed absolute deflections (rad): the very terms of the paper's
    ASE and TEC, so an episode of ``N`` control steps that does not diverge returns
    ``-(w_ase N ASE + w_tec N TEC)``. A divergence also costs ``w_divergence`` per control step
    left, so crashing never pays. Defaults ``w_ase = 1000``, ``w_tec = 0.1``,
    ``w_divergence = 1000`` (``reward_weights={"ase": .., "tec": .., "divergence": ..}``).

    ## Starting state

    ``scenario="random"`` (default): each episode draws a fresh scenario from the documented ranges
    of ``morphenv.envs.RANDOMIZATION_DEFAULTS`` (initial speed 3000-3500 m/s, altitude 42-48 km,
    attitude, 0-2 morphing manoeuvres, a piecewise-constant attitude reference, sinusoidal and
    band-limited disturbance torques), overridable with ``randomization={...}``.
    ``scenario="paper"`` with ``case=1`` or ``2``: the paper's Section 4 scenario (Table 2 initial
    state, phases A-E, eq. 43 disturbance for case 2).

    ## Episode end

    Terminated when the run diverges (non-finite state, ``|alpha|`` > 0.7 rad, ``|beta|`` > 0.5 rad,
    ``|psi|`` > 1.48 rad, altitude outside 0-86 km); ``info["termination"]`` names the reason.
    Truncated after ``max_episode_steps`` env steps. At the end ``info`` also holds the episode's
    ``ase``, ``atae`` and ``tec``. The observation is never NaN.

    ## Arguments

    - ``scenario``: ``"random"`` or ``"paper"``; ``case``: 1 or 2 (paper only);
      ``randomization``: dict overriding ``RANDOMIZATION_DEFAULTS`` (random only).
    - ``sensor_noise``: std of the angle noise (rad), or ``(angle std rad, rate std rad/s)``; 0.
    - ``delay_steps``: measurement delay in control steps (0-100); 0.
    - ``reward_weights``: see Reward.
    - ``max_episode_steps``: env steps before truncation: the episode length the env itself knows
      (its ``time_left`` observation, the random scenario's duration). ``gym.make`` keeps this
      keyword for its own ``TimeLimit`` wrapper, so to change the env's episode length pass it in
      ``kwargs`` of ``gym.register`` or construct the class; ``make_vec`` passes it through.
    - ``render_mode``: ``None`` or ``"rgb_array"`` (attitude, reference and deflection histories).

    Bad values raise :class:`morphenv.errors.ParameterError` (a ``ValueError``) at construction.
    A NaN or infinite action, or one of the wrong shape, raises ``ParameterError`` and changes
    nothing; finite actions outside ``[-1, 1]`` are clipped.

    ## Seeding

    ``reset(seed=s)`` seeds the env's episode stream; later ``reset()`` calls continue it, so a
    run of episodes after one seeded reset is reproducible bit for bit. An unseeded first reset
    draws its seed from Gymnasium's ``np_random``. Sub-env ``i`` of a vector env reset with seed
    ``s`` follows exactly this env reset with ``s + i``.

    ## Version history

    - v0: initial release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
    kind = "torque"

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"unknown render_mode {render_mode!r}: valid choices are None, 'rgb_array'")
        self.render_mode = render_mode
        self._kwargs = dict(kwargs)
        self._core = _core.Env(core_config(self.kind, **kwargs))
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self._core.act_dim,), dtype=np.float32)
        self._seeded = False
        self._actions: list[np.ndarray] = []
        self._history: list[dict[str, Any]] = []

    # -- Gymnasium API ---------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ParameterError(f"reset takes no options, got {sorted(options)}")
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**63))
        self._seeded = True
        obs = self._core.reset(seed)
        self._actions.clear()
        self._record()
        # A NumPy uint64, so vector envs batch it into a uint64 array (seeds use all 64 bits).
        return obs, {"episode_seed": np.uint64(self._core.episode_seed)}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = np.asarray(action, dtype=np.float64)
        obs, reward, terminated, truncated, info = self._core.step(action)
        self._actions.append(action.copy())
        self._record()
        return obs, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from morphenv.rendering import render_history

        return render_history(self._history, title=self.spec.id if self.spec is not None else type(self).__name__)

    def close(self) -> None:
        self._history.clear()

    # -- extras ----------------------------------------------------------------------------

    @property
    def indices(self) -> dict[str, float]:
        """ASE, ATAE and TEC of the episode so far."""
        return self._core.indices

    @property
    def action_names(self) -> list[str]:
        return list(self._core.action_names)

    def _record(self) -> None:
        if self.render_mode == "rgb_array":
            if self._core.step_index == 0:
                self._history.clear()
            self._history.append(self._core.snapshot())

    # -- pickling: rebuild the Rust env and replay the episode (the core is deterministic) ----

    def __getstate__(self) -> dict[str, Any]:
        return {
            "kwargs": self._kwargs,
            "render_mode": self.render_mode,
            "seeded": self._seeded,
            "np_random_state": self._np_random.bit_generator.state if self._np_random is not None else None,
            "stream_state": self._core.episode_stream_state() if self._seeded else None,
            "actions": [a.tolist() for a in self._actions],
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(render_mode=state["render_mode"], **state["kwargs"])
        if state["np_random_state"] is not None:
            self.np_random  # noqa: B018 (creates the generator)
            self._np_random.bit_generator.state = state["np_random_state"]
        self._seeded = state["seeded"]
        if state["stream_state"] is not None:
            self._core.reset_from_stream_state(tuple(state["stream_state"]))
            self._record()
            for a in state["actions"]:
                self.step(a)


class TorqueEnv(MorphEnv):
    """``morphenv/Torque-v0``: the agent commands the three torques.

    ## Action space

    ``Box(-1, 1, (3,), float32)``: torque commands in body-axis order (roll ``M_x``, yaw ``M_y``,
    pitch ``M_z``) as fractions of the 200 N m torque limit. With ``actuator="mfac"`` (default) the
    paper's rudder MFAC loop turns them into rudder deflections; with ``actuator="ideal"`` they act
    directly as moments and the rudders stay at 0.

    One env step is one 0.01 s control step; ``max_episode_steps`` defaults to 3600 (36 s).
    Observation, reward, start state, episode end, seeding and the common arguments are those of
    :class:`MorphEnv`.
    """

    kind = "torque"


class GainTuningEnv(MorphEnv):
    """``morphenv/GainTuning-v0``: the agent tunes MMFAC's gains while MMFAC flies.

    ## Action space

    ``Box(-1, 1, (12,), float32)``: per channel in the order pitch, yaw, roll, four values
    ``a = (a_rho1, a_rho2, a_lambda, a_eta)`` mapped around the paper's Table 3 gains ``p``:
    ``rho1 = p * 4^a``, ``rho2 = min(p * 1.1^a, 1)``, ``lambda = p * 10^a``, ``eta = min(p * 4^a, 1)``.
    The all-zero action is exactly the paper's gains. The gains are applied, then MMFAC and the
    rudder loop fly ``decision_interval`` control steps (default 10): one env step, whose reward
    sums those steps'. ``max_episode_steps`` defaults to 360 env steps (36 s).
    """

    kind = "gain_tuning"


class ResidualEnv(MorphEnv):
    """``morphenv/Residual-v0``: the agent adds a bounded torque to MMFAC's command.

    ## Action space

    ``Box(-1, 1, (3,), float32)``: body-axis order (roll, yaw, pitch), times ``residual_limit``
    (default 50 N m), added to MMFAC's torque command; the sum is clipped to the 200 N m torque
    limit and realised by the rudder MFAC loop. The all-zero action is MMFAC itself.
    ``max_episode_steps`` defaults to 3600.
    """

    kind = "residual"


def register_envs() -> None:
    """Registers the three ids with Gymnasium (idempotent)."""
    classes = {"torque": TorqueEnv, "gain_tuning": GainTuningEnv, "residual": ResidualEnv}
    for env_id, (kind, steps) in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        name = classes[kind].__name__
        gym.register(
            id=env_id,
            entry_point=f"morphenv.envs:{name}",
            vector_entry_point=f"morphenv.vector:make_{kind}",
            max_episode_steps=steps,
        )

