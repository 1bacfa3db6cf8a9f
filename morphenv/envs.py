"""Gymnasium environments: the morphing vehicle flown by an agent.

Six ids are registered on ``import morphenv`` (Gymnasium 1.x has no plugin entry points, so
``gym.make("morphenv:morphenv/Torque-v3")`` imports the package for you), three kinds in two
versions:

=============================== ================================================================
id                              the action
=============================== ================================================================
``morphenv/Torque-v3``          the three torque commands (the rudder MFAC loop realises them)
``morphenv/GainTuning-v3``      MMFAC's gains per channel, every ``decision_interval`` steps
``morphenv/Residual-v3``        a bounded torque added to MMFAC's command (residual RL)
=============================== ================================================================

The ``-v2`` ids (same kinds, ``TorqueEnv``, ``GainTuningEnv``, ``ResidualEnv``) observe the 18
``blind`` values only and take neither ``observation`` nor ``history``; the ``-v3`` ids
(``TorqueEnvV3``, ...) observe ``observation="adaptive"`` by default (the controllers' online
estimates and the env's last action besides) and stack ``history`` frames.

Every id has a ``vector_entry_point``: ``gym.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")`` gives :class:`morphenv.vector.MorphVectorEnv`, all N
sub-environments stepped in one Rust call. Each class's docstring is its full specification.
The ``-v0`` and ``-v1`` ids are gone (v1 rewarded the raw index terms, unbounded; v0's
triplets were pitch first): asked for one, the error names ``-v2``; each class's version history
and ``CHANGELOG.md`` say what changed.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from morphenv import _core
from morphenv import gains as gains_module
from morphenv.errors import ParameterError, UnknownArgumentError
from morphenv.schema import defaults, describe, fields

__all__ = [
    "ACTION_DIMS",
    "ALL_ENV_IDS",
    "ENV_IDS",
    "ENV_IDS_V3",
    "GainTuningEnv",
    "GainTuningEnvV3",
    "MorphEnv",
    "ResidualEnv",
    "ResidualEnvV3",
    "TorqueEnv",
    "TorqueEnvV3",
    "core_config",
    "env_info",
    "resolve_env_id",
]

OBS_NAMES: tuple[str, ...] = tuple(_core.OBS_NAMES)
OBS_DIM: int = _core.OBS_DIM
OBS_CLIP: float = _core.OBS_CLIP
#: The random scenarios' ranges by default (``morphenv.schema.fields("randomization")`` documents each).
RANDOMIZATION_DEFAULTS: dict[str, float] = defaults("randomization")

#: The v2 ids and their Rust kind (v2's observation: the 18 blind values, one frame).
ENV_IDS: dict[str, str] = {
    "morphenv/Torque-v2": "torque",
    "morphenv/GainTuning-v2": "gain_tuning",
    "morphenv/Residual-v2": "residual",
}
#: The v3 ids and their Rust kind.
ENV_IDS_V3: dict[str, str] = {env_id.replace("-v2", "-v3"): kind for env_id, kind in ENV_IDS.items()}
#: Every registered id and its Rust kind, v2 first.
ALL_ENV_IDS: dict[str, str] = {**ENV_IDS, **ENV_IDS_V3}
#: The env config fields only the v3 ids take (v2's observation is frozen: ``blind``, one frame).
V3_KWARGS = ("observation", "history")
#: Where a v3 id's defaults differ from the core's (which are v2's).
V3_DEFAULTS: dict[str, Any] = {"observation": "adaptive"}
#: Each v3 id and the v2 id of its kind: v3 changes only the observation, so the v3 ids take
#: v2's shipped hyperparameters where their files have no v3 entry (``morphenv.hyperparams.entry``).
V2_OF: dict[str, str] = {env_id: env_id.replace("-v3", "-v2") for env_id in ENV_IDS_V3}

#: Action values per registered id (from the core).
ACTION_DIMS: dict[str, int] = {env_id: _core.env_info({"kind": kind})["act_dim"] for env_id, kind in ALL_ENV_IDS.items()}


_D = defaults("env config")
#: Keyword arguments every env takes, and the ones only some kinds take (the core's env config
#: fields, plus ``sensor_noise`` (a shorthand) and ``render_mode``).
COMMON_KWARGS = (
    "scenario",
    "case",
    "randomization",
    "episode_steps",
    "max_episode_steps",
    "sensor_angle_std",
    "sensor_rate_std",
    "sensor_noise",
    "delay_steps",
    "input_delay_steps",
    "sensor_bias",
    "vehicle_scale",
    "reward_weights",
    "gains",
    "dispersion",
    "render_mode",
)
KIND_KWARGS = {"torque": ("actuator",), "gain_tuning": ("decision_interval",), "residual": ("residual_limit",)}


def _kind_of(kind_or_id: str) -> tuple[str, tuple[str, ...], dict[str, Any]]:
    """``(kind, the version's own keywords, its defaults)`` for a kind (``"torque"``: every
    field, the core's defaults) or an env id (its version's)."""
    if kind_or_id in KIND_KWARGS:
        return kind_or_id, V3_KWARGS, {}
    env_id = resolve_env_id(kind_or_id)
    if env_id in V2_OF:
        return ALL_ENV_IDS[env_id], V3_KWARGS, V3_DEFAULTS
    return ALL_ENV_IDS[env_id], (), {}


def core_config(kind: str, **kwargs: Any) -> dict[str, Any]:
    """The Rust ``Env`` config dict for the keyword arguments of a morphenv Gymnasium env.

    ``kind`` is a kind (``"torque"``, ``"gain_tuning"``, ``"residual"``: every core field
    accepted, the core's defaults) or an env id (``"morphenv/Torque-v3"``: that version's
    keywords and defaults; a v2 id refuses ``observation`` and ``history``).

    Shared by the single env, :class:`morphenv.vector.MorphVectorEnv` and
    :class:`morphenv.sb3.MorphVecEnv`, so the three accept exactly the same arguments with the
    same meaning. The core checks every value; this only maps the Python conveniences
    (``sensor_noise``, ``gains`` in any of its forms) and refuses keywords the kind does not take.
    ``render_mode`` is accepted and ignored here.
    """
    from morphenv.simulation import split_sensor_noise

    kind, version_kwargs, version_defaults = _kind_of(kind)
    allowed = COMMON_KWARGS + KIND_KWARGS[kind] + version_kwargs
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise UnknownArgumentError(
            f"unknown keyword argument {unknown[0]!r} for kind {kind!r}: valid arguments are {', '.join(allowed)}",
            name=unknown[0],
            valid=", ".join(allowed),
        )
    config = {**version_defaults, **{k: v for k, v in kwargs.items() if k != "render_mode" and v is not None}}
    config["kind"] = kind
    if "sensor_noise" in config:
        noise = config.pop("sensor_noise")
        clash = [k for k in ("sensor_angle_std", "sensor_rate_std") if k in config]
        if clash:
            raise ParameterError(f"sensor_noise and {clash[0]} set the same thing: give one", name="sensor_noise")
        config.update(split_sensor_noise(noise))
    if "dispersion" in config:
        from morphenv.conditions import resolve

        config["dispersion"] = resolve(config["dispersion"])
    if isinstance(config.get("randomization"), Mapping) and any(k.startswith("vehicle_scale_") for k in config["randomization"]):
        import warnings

        warnings.warn(
            "randomization.vehicle_scale_min/max is deprecated: use dispersion= (per-quantity vehicle scales drawn per scenario) "
            "or vehicle_scale= (a fixed, known offset); see CHANGELOG.md",
            DeprecationWarning,
            stacklevel=3,
        )
    if "gains" in config:
        gain_set = gains_module.resolve(config["gains"])
        gain_set.attitude_loop_for("mmfac")
        config["gains"] = gain_set.table()
    for table in ("randomization", "reward_weights"):
        if table in config and not isinstance(config[table], Mapping):
            raise ParameterError(f"{table} must be a dict of {', '.join(fields(fields('env config')[table]['table']))}, got {config[table]!r}", name=table)
    return config


def env_info(kind: str, **kwargs: Any) -> dict[str, Any]:
    """What the keyword arguments mean for an env of ``kind`` (a kind or an env id, as
    :func:`core_config` takes it), from the core without building one: ``config`` (every field),
    ``act_dim``, ``action_names``, ``obs_dim``, ``obs_names``, ``frame_dim``,
    ``episode_control_steps``, ``control_steps_per_env_step`` and ``env_steps_per_episode``."""
    return _core.env_info(core_config(kind, **kwargs))


def resolve_env_id(env_id: str) -> str:
    """``"morphenv/Torque-v2"`` (or ``"morphenv:morphenv/Torque-v2"``, or ``"Torque-v2"``) as the
    registered id; :class:`~morphenv.errors.ParameterError` for anything else, naming ``-v2``
    for a ``-v0`` or ``-v1`` id."""
    if not isinstance(env_id, str):
        raise ParameterError(f"env id must be a string, got {env_id!r}", name="env_id")
    name = env_id.split(":", 1)[1] if env_id.startswith("morphenv:") else env_id
    if name not in ALL_ENV_IDS and f"morphenv/{name}" in ALL_ENV_IDS:
        name = f"morphenv/{name}"
    if name not in ALL_ENV_IDS:
        newer = name.replace("-v0", "-v2").replace("-v1", "-v2")
        hint = f" ({env_id!r} was removed: use {newer!r}, see CHANGELOG.md)" if newer in ALL_ENV_IDS or f"morphenv/{newer}" in ALL_ENV_IDS else ""
        raise ParameterError(f"unknown env id {env_id!r}: valid ids are {', '.join(ALL_ENV_IDS)}{hint}", name="env_id", valid=", ".join(ALL_ENV_IDS))
    return name


#: v2's 18 observation values, the first 18 of every v3 frame.
_OBS_V2_TABLE = """
    | index | name | value | scale |
    |---|---|---|---|
    | 0-2 | ``error_roll/yaw/pitch`` | next reference minus measured angle | / 0.1 rad |
    | 3-5 | ``rate_*`` | measured Euler-angle rates | / 0.5 rad/s |
    | 6-8 | ``ref_rate_*`` | reference rates (0 between the reference's steps) | / 0.1 rad/s |
    | 9 | ``morph`` | morphing fraction (span ratio - 1) / 0.5: 0 = State I, 1 = State II | 1 |
    | 10 | ``morph_rate`` | span-ratio rate | / (0.5 / 3 s) |
    | 11-13 | ``torque_*`` | last torque command | / torque limit (200 N m) |
    | 14-16 | ``deflection_*`` | last rudder deflections | / rudder limit (0.52 rad) |
    | 17 | ``time_left`` | fraction of the episode's own length left (1 after reset, 0 at its end) | 1 |
"""

_OBS_V2 = """
    ## Observation space

    ``Box(-10, 10, (18,), float32)``; every value is normalised to order 1 and clipped to the
    bounds. Triplets are in body-axis order roll, yaw, pitch (x, y, z: the order of ``M_x, M_y,
    M_z`` and of every action); measured values carry the scenario's sensor noise and delay
    (exactly what the controllers see).

{v2_table}"""

_OBS_V3 = """
    ## Observation space

    ``Box(-10, 10, (history * frame_dim,), float32)``: the last ``history`` frames (default
    {history}; at most {max_history}), oldest first; right after a reset every one of them is the
    first frame. A frame's values are each normalised to order 1 and clipped to the bounds; they
    are never NaN. ``morphenv.envs.env_info(id, **kwargs)["obs_names"]`` names every value (an
    older frame's suffixed ``@t-j``, ``j`` env steps ago).

    ``observation="blind"``: a frame is v2's 18 values (below). ``observation="adaptive"``
    (default): those 18, then what the controllers have learnt online and the env's own last
    action, so that an agent can infer a hidden change of the vehicle (a loss of control
    effectiveness, a delay) from what the loops estimate rather than from the attitude alone:

    | index | name | value | scale |
    |---|---|---|---|
{additions}

    The rudder loop's estimate ``phi_c`` is the moment per radian of deflection it has learnt;
    a channel whose control effectiveness drops moves it down (slowly: the loop's step size
    ``eta`` is small). Under ``actuator="ideal"`` the rudder loop does not fly and its values
    stay 1. MMFAC's estimate ``phi_hat`` is the rate response per unit torque it has learnt (a
    change of inertia or an input delay moves it). Torque-v3 has no MMFAC values: MMFAC does not
    fly there.

    The first 18 values of a frame, in either mode:

{v2_table}"""

_ADDITION_DOCS = {
    "rudder_estimate": ("the rudder MFAC loop's estimate ``phi_c``", "/ its initial value (``gains`` ``rudder.*.phi_init``)"),
    "mmfac_estimate": ("MMFAC's estimate ``phi_hat``", "/ its initial value (``gains`` ``mmfac.*.phi_init``)"),
    "last_residual": ("the last action (clipped to [-1, 1]; 0 after reset)", "1"),
    "last": ("the last action, per gain (clipped to [-1, 1]; 0 after reset)", "1"),
}


def _additions_table(kind: str) -> str:
    """The rows of the adaptive frame's values after the first 18, from the core's names."""
    names = _core.env_info({"kind": kind, "observation": "adaptive"})["obs_names"][OBS_DIM:]
    rows, i = [], 0
    while i < len(names):
        group = next(g for g in _ADDITION_DOCS if names[i].startswith(g + "_"))
        j = i
        while j < len(names) and names[j].startswith(group + "_") and (group != "last" or not names[j].startswith("last_residual")):
            j += 1
        value, scale = _ADDITION_DOCS[group]
        rows.append(f"    | {OBS_DIM + i}-{OBS_DIM + j - 1} | ``{names[i]}`` ... ``{names[j - 1]}`` | {value} | {scale} |")
        i = j
    return "\n".join(rows)


_SPEC = """
    ## Reward

    Made for learning, apart from the paper's indices (exact in ``info`` at the episode's end and
    in ``env.unwrapped.indices``). Every control step that does not crash earns

    ``r = 1 - w_t (1 - exp(-E / s_t)) - w_e (1 - exp(-D / s_e))``, in ``[0, 1]``,

    ``E`` the summed absolute attitude error (rad; ATAE's term before its time weighting) and
    ``D`` the summed absolute rudder deflection (rad; TEC's term): linear while the errors are
    small against the scales, saturating however far the vehicle strays. An env step earns the
    mean of its control steps'. A step in which the run diverges earns ``-crash`` instead: as
    every other step earns at least 0, crashing from any state is worse than every way of
    flying on. With the defaults the paper's MMFAC earns about 0.86 a step. The weights
    (``w_t + w_e <= 1``) and scales are ``reward_weights``:

{reward}

    ## Starting state

    ``scenario="random"`` (default): each episode draws a fresh scenario from the ranges of
    ``randomization`` (initial speed, altitude and attitude, 0-2 morphing manoeuvres, a
    piecewise-constant attitude reference, sinusoidal and band-limited disturbance torques; every
    range and its default in ``morphenv.schema.fields("randomization")``).
    ``scenario="paper"`` with ``case=1`` or ``2``: the paper's Section 4 scenario (Table 2 initial
    state, phases A-E, eq. 43 disturbance for case 2).

    ## Episode end

    Terminated when the run fails, as the core defines it: a non-finite state, ``|alpha|`` >
    {alpha_max:g} rad, ``|beta|`` > {beta_max:g} rad, ``|psi|`` > {psi_max:g} rad (the Euler
    singularity), the altitude outside {altitude_min:g}-{altitude_max:g} m, an attitude error above
    {attitude_error_max:.4g} rad or a body rate above {body_rate_max:.4g} rad/s in any channel (a
    tumbling vehicle); ``info["termination"]`` names the reason (one of
    ``morphenv._core.FAILURE_TERMINATIONS``; ``"none"`` otherwise, on every step). Truncated at the end of the episode's own length
    (``episode_steps``), or earlier at ``max_episode_steps`` (Gymnasium's time limit: the same
    as ``gym.make(..., max_episode_steps=N)``'s ``TimeLimit`` wrapper, in every way of making the
    env). At the end ``info`` also holds the episode's ``ase``, ``atae`` and ``tec``. The
    observation is never NaN.

    ## Arguments

{arguments}
    - ``sensor_noise``: shorthand for ``sensor_angle_std`` (a float) or ``(sensor_angle_std,
      sensor_rate_std)`` (a pair).
    - ``gains`` takes a :class:`morphenv.gains.GainSet`, a gains file's content, a gains table
      ``{{loop: {{channel: {{gain: value}}}}}}`` overriding the paper's, a preset name or a gains file path.
    - ``render_mode``: ``None`` or ``"rgb_array"`` (attitude, reference and deflection histories).

    ``None`` for any argument means its default. Bad values raise
    :class:`morphenv.errors.ParameterError` (a ``ValueError``, with ``.name`` and ``.valid``) at
    construction. A NaN or infinite action, or one of the wrong shape, raises ``ParameterError``
    and changes nothing; finite actions outside ``[-1, 1]`` are clipped. A step before ``reset``
    or after the episode ended raises :class:`morphenv.errors.StateError`.

    ## Seeding

    ``reset(seed=s)`` seeds the env's episode stream; later ``reset()`` calls continue it, so a
    run of episodes after one seeded reset is reproducible bit for bit. An unseeded first reset
    draws its seed from Gymnasium's ``np_random``. ``info["episode_seed"]`` after a reset names the
    episode. With ``dispersion`` (a name such as ``"default-v0"``, a spec dict or a JSON / TOML
    file; see ``docs/conditions.md``) every reset draws hidden conditions (vehicle scales, delays,
    sensor noise and bias, faults with an onset) from the episode's noise seed, exactly those
    ``morphenv.simulate(scenario="random", seed=s, dispersion=...)`` flies for ``reset(seed=s)``;
    ``info["conditions"]`` after the reset holds them (a dict), the observation never does.
    Sub-env ``i`` of a vector env reset with seed ``s`` follows exactly this env reset with
    ``s + i``.

    ## Version history

    - v3: the ``observation`` (``"adaptive"`` by default: the controllers' estimates and the last
      action besides v2's values; ``"blind"``: v2's) and ``history`` (frames stacked) arguments.
      Everything else is v2's, bit for bit with ``observation="blind"``.
    - v2: the bounded reward above (v1's was ``-(w_ase e^2 + w_tec D)`` per step plus
      ``w_div`` per step left at a divergence: unbounded, and past 1 rad of error a crash paid);
      GainTuning's action moves five gains per channel over wider spans, ``mu`` among them.
    - v1: every triplet (observation, GainTuning action) in body-axis order roll, yaw, pitch;
      ``episode_steps`` (the episode's own length) apart from ``max_episode_steps`` (Gymnasium's
      time limit); ``gains=``; ``sensor_angle_std``/``sensor_rate_std``; ``StateError``.
    - v0: initial release (observation triplets and GainTuning actions pitch first).
"""


def _spec(kind: str, version: int = 2) -> str:
    names = [n for n in COMMON_KWARGS if n in _D] + list(KIND_KWARGS[kind]) + (list(V3_KWARGS) if version >= 3 else [])
    rest = _SPEC.format(reward=describe("reward_weights"), arguments=describe("env config", names), **_core.DIVERGENCE_LIMITS)
    if version < 3:
        return _OBS_V2.format(v2_table=_OBS_V2_TABLE) + rest
    history = fields("env config")["history"]
    return _OBS_V3.format(additions=_additions_table(kind), history=history["default"], max_history=_core.MAX_HISTORY, v2_table=_OBS_V2_TABLE) + rest


class MorphEnv(gym.Env[np.ndarray, np.ndarray]):
    """Common machinery; use :class:`TorqueEnv`, :class:`GainTuningEnv` or :class:`ResidualEnv`,
    whose docstrings are the full specification."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
    kind: ClassVar[str] = "torque"
    env_id: ClassVar[str] = "morphenv/Torque-v2"
    #: The v3 classes' own arguments (``observation``, ``history``), set before ``_setup``.
    _version_kwargs: dict[str, Any] = {}

    def _setup(self, kwargs: dict[str, Any]) -> None:
        render_mode = kwargs.get("render_mode")
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"unknown render_mode {render_mode!r}: valid choices are None, 'rgb_array'", name="render_mode", valid="None, 'rgb_array'")
        self.render_mode = render_mode
        self._kwargs = {**{k: v for k, v in kwargs.items() if k != "render_mode"}, **self._version_kwargs}
        from morphenv.simulation import shorthand_names

        with shorthand_names(self._kwargs):
            self._core = _core.Env(core_config(self.env_id, **self._kwargs))
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(self._core.obs_dim,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self._core.act_dim,), dtype=np.float32)
        self._seeded = False
        self._actions: list[np.ndarray] = []
        from morphenv.rendering import RenderHistory

        self._history = RenderHistory()

    # -- Gymnasium API ---------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ParameterError(f"reset takes no options, got {sorted(options)}", name="options")
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**63))
        self._seeded = True
        obs = self._core.reset(seed)
        self._actions.clear()
        self._record()
        # A NumPy uint64, so vector envs batch it into a uint64 array (seeds use all 64 bits).
        info: dict[str, Any] = {"episode_seed": np.uint64(self._core.episode_seed)}
        conditions = self._core.conditions()
        if conditions is not None:
            info["conditions"] = conditions
        return obs, info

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

    @property
    def config(self) -> dict[str, Any]:
        """The core's full env config (every field, defaults filled in)."""
        return self._core.config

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
        self._setup({"render_mode": state["render_mode"], **state["kwargs"]})
        self._np_random = None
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
    kind = "torque"
    env_id = "morphenv/Torque-v2"

    def __init__(
        self,
        *,
        scenario: str = _D["scenario"],
        case: int | None = _D["case"],
        randomization: Mapping[str, float] | None = None,
        episode_steps: int | None = _D["episode_steps"],
        max_episode_steps: int | None = _D["max_episode_steps"],
        sensor_angle_std: float | None = None,
        sensor_rate_std: float | None = None,
        sensor_noise: float | tuple[float, float] | None = None,
        delay_steps: int = _D["delay_steps"],
        input_delay_steps: int = _D["input_delay_steps"],
        sensor_bias: Mapping[str, float] | None = None,
        vehicle_scale: Mapping[str, float] | None = None,
        reward_weights: Mapping[str, float] | None = None,
        gains: Any = None,
        dispersion: Any = None,
        actuator: str = _D["actuator"],
        render_mode: str | None = None,
    ) -> None:
        self._setup({k: v for k, v in locals().items() if k not in ("self", "__class__")})


_TORQUE_ACTION = """
    ## Action space

    ``Box(-1, 1, (3,), float32)``: torque commands in body-axis order (roll ``M_x``, yaw ``M_y``,
    pitch ``M_z``) as fractions of the 200 N m torque limit. With ``actuator="mfac"`` (default) the
    paper's rudder MFAC loop turns them into rudder deflections; with ``actuator="ideal"`` they act
    directly as moments and the rudders stay at 0. One env step is one 0.01 s control step.
    """
TorqueEnv.__doc__ = (
    """``morphenv/Torque-v2``: the agent commands the three torques.
    """
    + _TORQUE_ACTION
    + _spec("torque")
)


def _spans_table() -> str:
    """GainTuning's action table, from the core's spans (``morphenv._core.GAIN_TUNING_SPANS``)."""
    rows = ["    | value | gain | span | range |", "    |---|---|---|---|"]
    for i, (gain, span) in enumerate(_core.GAIN_TUNING_SPANS):
        rows.append(f"    | {i} | ``{gain}`` | {span:g} | ``p / {span:g}`` to ``p * {span:g}`` |")
    return "\n".join(rows)


class GainTuningEnv(MorphEnv):
    kind = "gain_tuning"
    env_id = "morphenv/GainTuning-v2"

    def __init__(
        self,
        *,
        scenario: str = _D["scenario"],
        case: int | None = _D["case"],
        randomization: Mapping[str, float] | None = None,
        episode_steps: int | None = _D["episode_steps"],
        max_episode_steps: int | None = _D["max_episode_steps"],
        sensor_angle_std: float | None = None,
        sensor_rate_std: float | None = None,
        sensor_noise: float | tuple[float, float] | None = None,
        delay_steps: int = _D["delay_steps"],
        input_delay_steps: int = _D["input_delay_steps"],
        sensor_bias: Mapping[str, float] | None = None,
        vehicle_scale: Mapping[str, float] | None = None,
        reward_weights: Mapping[str, float] | None = None,
        gains: Any = None,
        dispersion: Any = None,
        decision_interval: int = _D["decision_interval"],
        render_mode: str | None = None,
    ) -> None:
        self._setup({k: v for k, v in locals().items() if k not in ("self", "__class__")})


_GAIN_TUNING_ACTION = """
    ## Action space

    ``Box(-1, 1, (15,), float32)``: per channel in body-axis order roll, yaw, pitch, five values
    ``a``, one per MMFAC gain, each mapped log-scaled around the base gains ``p`` (``gains``, by
    default the paper's Table 3; a gains file or preset such as ``"tuned-mmfac-v0"`` centres the
    action on it, so an agent learns a schedule around the best fixed gains): ``gain = p *
    span^a``, then at most 1 for ``rho1``, ``rho2`` and ``eta``:

{spans}

    The spans cover what the tuners find from the paper's gains (``tuned-mmfac-v0``: ``rho2``
    0.11 from 0.9, ``mu`` 16 and 0.02 from 1, roll ``lam`` 2e-11 from 1e-8). Every action scales
    the base gains, never the previous action's, and a reset restores them; the all-zero action
    is exactly the base gains. The gains are applied, then MMFAC and the rudder loop fly
    ``decision_interval`` control steps: one env step, whose reward is those steps' mean. An
    episode of the default 36 s is 360 env steps.
    """.replace("{spans}", _spans_table())

GainTuningEnv.__doc__ = (
    """``morphenv/GainTuning-v2``: the agent tunes MMFAC's gains while MMFAC flies.
    """
    + _GAIN_TUNING_ACTION
    + _spec("gain_tuning")
)


class ResidualEnv(MorphEnv):
    kind = "residual"
    env_id = "morphenv/Residual-v2"

    def __init__(
        self,
        *,
        scenario: str = _D["scenario"],
        case: int | None = _D["case"],
        randomization: Mapping[str, float] | None = None,
        episode_steps: int | None = _D["episode_steps"],
        max_episode_steps: int | None = _D["max_episode_steps"],
        sensor_angle_std: float | None = None,
        sensor_rate_std: float | None = None,
        sensor_noise: float | tuple[float, float] | None = None,
        delay_steps: int = _D["delay_steps"],
        input_delay_steps: int = _D["input_delay_steps"],
        sensor_bias: Mapping[str, float] | None = None,
        vehicle_scale: Mapping[str, float] | None = None,
        reward_weights: Mapping[str, float] | None = None,
        gains: Any = None,
        dispersion: Any = None,
        residual_limit: float = _D["residual_limit"],
        render_mode: str | None = None,
    ) -> None:
        self._setup({k: v for k, v in locals().items() if k not in ("self", "__class__")})


_RESIDUAL_ACTION = """
    ## Action space

    ``Box(-1, 1, (3,), float32)``: body-axis order (roll, yaw, pitch), times ``residual_limit``,
    added to the command of MMFAC (flying ``gains``, by default the paper's); the sum is clipped to
    the 200 N m torque limit and realised by the rudder MFAC loop. The all-zero action is MMFAC
    itself.
    """
ResidualEnv.__doc__ = (
    """``morphenv/Residual-v2``: the agent adds a bounded torque to MMFAC's command.
    """
    + _RESIDUAL_ACTION
    + _spec("residual")
)


class TorqueEnvV3(TorqueEnv):
    env_id = "morphenv/Torque-v3"

    def __init__(self, *, observation: str = V3_DEFAULTS["observation"], history: int = _D["history"], **kwargs: Any) -> None:
        self._version_kwargs = {"observation": observation, "history": history}
        super().__init__(**kwargs)


class GainTuningEnvV3(GainTuningEnv):
    env_id = "morphenv/GainTuning-v3"

    def __init__(self, *, observation: str = V3_DEFAULTS["observation"], history: int = _D["history"], **kwargs: Any) -> None:
        self._version_kwargs = {"observation": observation, "history": history}
        super().__init__(**kwargs)


class ResidualEnvV3(ResidualEnv):
    env_id = "morphenv/Residual-v3"

    def __init__(self, *, observation: str = V3_DEFAULTS["observation"], history: int = _D["history"], **kwargs: Any) -> None:
        self._version_kwargs = {"observation": observation, "history": history}
        super().__init__(**kwargs)


def _v3_signature(cls: type[MorphEnv]) -> None:
    """The v3 ``__init__``'s signature as ``help`` and ``inspect`` show it: the v2 class's
    keywords, then ``observation`` and ``history`` with v3's defaults."""
    init = vars(cls)["__init__"]
    v2 = inspect.signature(vars(cls.__mro__[1])["__init__"])
    own = inspect.signature(init).parameters
    params = [p for p in v2.parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    init.__signature__ = v2.replace(parameters=[*params[:-1], own["observation"], own["history"], params[-1]])


for _cls in (TorqueEnvV3, GainTuningEnvV3, ResidualEnvV3):
    _v3_signature(_cls)

TorqueEnvV3.__doc__ = (
    """``morphenv/Torque-v3``: the agent commands the three torques, observing the rudder loop's estimates.

    The arguments are those of :class:`TorqueEnv` (``morphenv/Torque-v2``) and ``observation``, ``history``.
    """
    + _TORQUE_ACTION
    + _spec("torque", 3)
)
GainTuningEnvV3.__doc__ = (
    """``morphenv/GainTuning-v3``: the agent tunes MMFAC's gains, observing the loops' estimates.

    The arguments are those of :class:`GainTuningEnv` (``morphenv/GainTuning-v2``) and ``observation``, ``history``.
    """
    + _GAIN_TUNING_ACTION
    + _spec("gain_tuning", 3)
)
ResidualEnvV3.__doc__ = (
    """``morphenv/Residual-v3``: the agent adds a torque to MMFAC's, observing the loops' estimates.

    The arguments are those of :class:`ResidualEnv` (``morphenv/Residual-v2``) and ``observation``, ``history``.
    """
    + _RESIDUAL_ACTION
    + _spec("residual", 3)
)

#: The class of every registered id.
ENV_CLASSES: dict[str, type[MorphEnv]] = {c.env_id: c for c in (TorqueEnv, GainTuningEnv, ResidualEnv, TorqueEnvV3, GainTuningEnvV3, ResidualEnvV3)}


def register_envs() -> None:
    """Registers the six ids with Gymnasium (idempotent). No ``max_episode_steps`` is
    registered: each env ends its own episodes, so ``gym.make`` adds no ``TimeLimit`` unless
    asked (``gym.make(id, max_episode_steps=N)``, which then agrees with the env's own
    ``max_episode_steps=N``)."""
    for env_id, kind in ALL_ENV_IDS.items():
        if env_id in gym.registry:
            continue
        suffix = "_v3" if env_id in V2_OF else ""
        gym.register(
            id=env_id,
            entry_point=f"morphenv.envs:{ENV_CLASSES[env_id].__name__}",
            vector_entry_point=f"morphenv.vector:make_{kind}{suffix}",
        )
