"""The privileged observation: an episode's hidden conditions (``info["conditions"]`` at reset,
docs/conditions.md) as a fixed-length vector appended to the observation, for a *teacher* that
knows what a controller does not (issue 20's teacher-student step). Opt in with the training key
``privileged: true`` (morphenv/hyperparams): ``morphenv train`` wraps its ``MorphVecEnv`` in
:class:`PrivilegedObservations`, config.json records the key, and the SB3 loader flies the saved
model through :class:`PrivilegedPolicy`, which :func:`morphenv.policies.flying.fly` hands each
batch's conditions at reset, so ``morphenv score`` and ``benchmark`` score it on any suite.

The vector (:func:`layout` names its entries) is normalised to the ranges of the *training*
dispersion's spec (:func:`morphenv.conditions.spec`, the core's one home), in the spec's order:

- every quantity the spec disperses (a ``fixed`` one carries nothing and is left out):
  ``2 (v - low) / (high - low) - 1`` over its distribution's bounds (in ``[-1, 1]``), a
  ``normal`` one ``(v - mean) / sigma``;
- per fault of the spec: ``<fault>.present`` (1 or 0), then its drawn values, 0 when the episode
  has none: ``effectiveness_fault.channel.roll|yaw|pitch`` (one-hot), and every distribution of
  the fault (``fraction``, ``onset``; ``onset``, ``scale``, ``torque.roll|yaw|pitch``) normalised
  as a quantity is.

An episode without conditions (a nominal suite) is the nominal vehicle: each quantity its nominal
value (:data:`morphenv.conditions.QUANTITIES`), no fault.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnvWrapper

from morphenv import _core
from morphenv import conditions as conditions_module
from morphenv.errors import ParameterError, StateError

__all__ = ["PrivilegedObservations", "PrivilegedPolicy", "layout", "names", "vector"]

FAULTS = conditions_module.FAULTS
CHANNELS = tuple(_core.CHANNELS)


class _Entry:
    """One entry of the vector: where its value is in a conditions dict and how it is scaled."""

    __slots__ = ("name", "path", "offset", "scale", "nominal")

    def __init__(self, name: str, path: tuple[str, ...], dist: Mapping[str, Any], nominal: float) -> None:
        self.name, self.path, self.nominal = name, path, nominal
        if dist["dist"] == "normal":
            self.offset, self.scale = float(dist["mean"]), float(dist["sigma"])
        else:
            low, high = float(dist["low"]), float(dist["high"])
            self.offset, self.scale = 0.5 * (low + high), 0.5 * (high - low)

    def value(self, v: float) -> float:
        return (float(v) - self.offset) / self.scale


def _dispersed(dist: Any) -> bool:
    return isinstance(dist, Mapping) and "dist" in dist and dist["dist"] != "fixed"


def layout(dispersion: Any) -> tuple[list[_Entry], list[tuple[str, list[Any]]]]:
    """``(quantities, faults)`` of ``dispersion``'s vector: each dispersed quantity's entry, and
    per fault its name and its entries (a channel name for the one-hot, else an entry)."""
    spec = conditions_module.spec(dispersion)
    if not spec:
        raise ParameterError(f"privileged observation: dispersion {dispersion!r} draws no conditions (nothing to observe)", name="dispersion")
    quantities: list[_Entry] = []
    faults: list[tuple[str, list[Any]]] = []
    for key, value in spec.items():
        if key in FAULTS:
            parts: list[Any] = []
            for sub, dist in value.items():
                if sub == "channel":
                    parts += [f"channel.{c}" for c in CHANNELS]
                elif _dispersed(dist):
                    parts.append(_Entry(f"{key}.{sub}", (sub,), dist, 0.0))
                elif isinstance(dist, Mapping) and all(isinstance(d, Mapping) for d in dist.values()):
                    parts += [_Entry(f"{key}.{sub}.{c}", (sub, c), d, 0.0) for c, d in dist.items() if _dispersed(d)]
            faults.append((key, parts))
        elif _dispersed(value):
            quantities.append(_Entry(key, (key,), value, float(conditions_module.QUANTITIES[key]["nominal"])))
    return quantities, faults


def names(dispersion: Any) -> list[str]:
    """The vector's entries, in order."""
    quantities, faults = layout(dispersion)
    out = [q.name for q in quantities]
    for fault, parts in faults:
        out.append(f"{fault}.present")
        out += [f"{fault}.{p}" if isinstance(p, str) else p.name for p in parts]
    return out


def vector(plan: tuple[list[_Entry], list[tuple[str, list[Any]]]], drawn: Mapping[str, Any] | None) -> np.ndarray:
    """The vector of one episode's drawn conditions (``info["conditions"]``; None: nominal), float32."""
    quantities, faults = plan
    drawn = drawn or {}
    out = [q.value(drawn.get(q.name, q.nominal)) for q in quantities]
    for fault, parts in faults:
        got = drawn.get(fault)
        out.append(1.0 if got else 0.0)
        for p in parts:
            if not got:
                out.append(0.0)
            elif isinstance(p, str):
                out.append(1.0 if got.get("channel") == p.removeprefix("channel.") else 0.0)
            else:
                v: Any = got
                for k in p.path:
                    v = v[k]
                out.append(p.value(v))
    return np.asarray(out, dtype=np.float32)


def _check_dispersion(dispersion: Any) -> Any:
    if dispersion in (None, "none"):
        raise ParameterError("privileged: true needs a dispersion in env_kwargs (the conditions it observes), e.g. default-v0", name="privileged")
    return dispersion


class PrivilegedObservations(VecEnvWrapper):
    """An SB3 ``VecEnvWrapper`` over a :class:`~morphenv.sb3.MorphVecEnv` (whose ``reset_infos``
    hold each episode's conditions): every observation with the vector of its episode's
    conditions appended, ``terminal_observation`` with the ended episode's. ``dispersion``: the
    spec the vector is normalised to (the env's own)."""

    def __init__(self, venv: Any, dispersion: Any) -> None:
        self.plan = layout(_check_dispersion(dispersion))
        self.names = names(dispersion)
        base, k = venv.observation_space, len(self.names)
        low = np.concatenate([base.low, np.full(k, -np.inf, np.float32)])
        high = np.concatenate([base.high, np.full(k, np.inf, np.float32)])
        super().__init__(venv, observation_space=spaces.Box(low, high, dtype=np.float32))
        self._extra = np.zeros((venv.num_envs, k), dtype=np.float32)

    def _refresh(self, rows: Any) -> None:
        for i in rows:
            self._extra[i] = vector(self.plan, self.venv.reset_infos[i].get("conditions"))

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._refresh(range(self.num_envs))
        return np.concatenate([obs, self._extra], axis=1)

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        ended = np.flatnonzero(dones)
        for i in ended:
            infos[i]["terminal_observation"] = np.concatenate([infos[i]["terminal_observation"], self._extra[i]])
        self._refresh(ended)  # the autoreset's episodes: their reset_infos are the new ones
        return np.concatenate([obs, self._extra], axis=1), rewards, dones, infos


class PrivilegedPolicy:
    """A model trained on :class:`PrivilegedObservations`, flown by :func:`~morphenv.policies.flying.fly`:
    ``observe_conditions`` (fly calls it at reset with every sub-env's conditions, in its rows'
    order) sets the vectors that ``predict`` appends to each observation. Every other attribute
    is the model's."""

    def __init__(self, model: Any, dispersion: Any) -> None:
        self.model = model
        self.plan = layout(_check_dispersion(dispersion))
        self.size = len(names(dispersion))
        self._extra: np.ndarray | None = None

    def observe_conditions(self, drawn: Sequence[Mapping[str, Any] | None]) -> None:
        self._extra = np.stack([vector(self.plan, c) for c in drawn]) if len(drawn) else np.zeros((0, self.size), np.float32)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False) -> Any:
        observation = np.asarray(observation, dtype=np.float32)
        if self._extra is None or observation.ndim != 2 or len(observation) != len(self._extra):
            raise StateError("a privileged policy flies through morphenv.policies.fly (it needs each episode's conditions at reset)")
        return self.model.predict(np.concatenate([observation, self._extra], axis=1), state=state, episode_start=episode_start, deterministic=deterministic)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)
