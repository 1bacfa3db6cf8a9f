"""Turns what a user names as a policy into something that flies: :func:`load_policy` and its
registry of loaders.

>>> from morphenv.policies import load_policy
>>> load_policy("mmfac")                                  # doctest: +SKIP
LoadedPolicy('MMFAC', env_id='morphenv/Torque-v2')
>>> load_policy("runs/ppo")                               # doctest: +SKIP
LoadedPolicy('PPO', env_id='morphenv/GainTuning-v2')

A :class:`LoadedPolicy` is an object with SB3's ``predict(obs, state, episode_start,
deterministic)``, the env id it flies and the training env kwargs that came with it. A policy is
named (on the command line, or in Python) as anything a loader of :data:`REGISTRY` takes:

============ ====================================================================================
``baseline`` ``"mmfac"`` / ``"pd-mfac"``: :mod:`morphenv.baselines` with the paper's gains
``gains``    a gains file (``.json``, see :mod:`morphenv.gains`) or a gains preset name: the
             controller the file names (MMFAC when it names none) flying those gains
``sb3``      an SB3 model ``.zip`` or the directory ``morphenv train`` wrote (its ``config.json``
             gives the algorithm, env id and training env kwargs; a ``vecnormalize.pkl``
             beside it normalises the observations as in training); needs stable-baselines3
============ ====================================================================================

From Python it may also be an object with ``predict`` that no loader claims (its ``env_id``
attribute or action space tells which env it flies), or a :class:`LoadedPolicy`.

A new kind of policy is one :func:`register_loader` call; ``morphenv score --policy`` and
:func:`morphenv.rollout.evaluate` accept it from then on::

    from morphenv.policies import LoadedPolicy, register_loader

    def load_lqr(spec, *, env_id, device):
        return LoadedPolicy(MyLqrPolicy.load(spec), "morphenv/Torque-v2", "LQR", source=str(spec))

    register_loader("lqr", lambda spec: str(spec).endswith(".lqr"), load_lqr,
                    description="an LQR design (.lqr)")

The newest loader whose ``matches`` accepts the spec loads it, so a later registration can claim
specs a built-in would take (the ``sb3`` loader takes every other string or path).
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from morphenv import _core
from morphenv import gains as gains_module
from morphenv.algorithms import LOADED_BY_SCORE
from morphenv.baselines import BASELINES, LABELS, make_baseline
from morphenv.envs import ENV_IDS, env_info, resolve_env_id
from morphenv.errors import ParameterError

__all__ = ["ALGOS", "REGISTRY", "LoadedPolicy", "PolicyLoader", "load_policy", "policy_kinds", "register_loader"]

#: SB3 algorithms the ``sb3`` loader recognises, by the name ``morphenv train`` records.
ALGOS = LOADED_BY_SCORE


class LoadedPolicy:
    """A policy ready to fly: ``policy`` (has ``predict``), its ``env_id``, a display ``label``,
    the training ``env_kwargs`` (from ``config.json``, else ``{}``), ``source`` (path or name)
    and ``algo`` (the SB3 algorithm or baseline name, if any)."""

    def __init__(
        self, policy: Any, env_id: str, label: str, env_kwargs: Mapping[str, Any] | None = None, source: str | None = None, algo: str | None = None
    ) -> None:
        self.policy = policy
        self.env_id = env_id
        self.label = label
        self.env_kwargs = dict(env_kwargs or {})
        self.source = source
        self.algo = algo

    def __repr__(self) -> str:
        return f"LoadedPolicy({self.label!r}, env_id={self.env_id!r})"


#: ``load(spec, *, env_id, device)``: ``env_id`` is the registered id the caller asked for, or None.
Load = Callable[..., LoadedPolicy]


@dataclass(frozen=True)
class PolicyLoader:
    """One kind of policy: ``matches(spec)`` says whether ``load`` takes ``spec``;
    ``description`` completes "a policy is ..." in help texts and errors."""

    name: str
    matches: Callable[[Any], bool]
    load: Load
    description: str


#: Loaders by name, in registration order; :func:`load_policy` tries the newest first.
REGISTRY: dict[str, PolicyLoader] = {}


def register_loader(name: str, matches: Callable[[Any], bool], load: Load, *, description: str | None = None, replace: bool = False) -> PolicyLoader:
    """Registers a kind of policy for :func:`load_policy` (so for ``morphenv score --policy``).

    Args:
        name: the loader's name, unique unless ``replace``.
        matches: ``matches(spec) -> bool``, cheap and without side effects: whether ``load``
            takes ``spec`` (a string from the command line, or any object from Python).
        load: ``load(spec, *, env_id, device) -> LoadedPolicy``. ``env_id`` is the registered
            id the caller asked for (None: the loader decides); ``device`` the torch device.
            Bad input is a :class:`~morphenv.errors.ParameterError`.
        description: what it loads, e.g. ``"a gains file (.json)"`` (default: ``name``).
        replace: replace a loader of the same name instead of refusing it.
    """
    if not isinstance(name, str) or not name:
        raise ParameterError(f"a policy loader's name must be a non-empty string, got {name!r}")
    if not callable(matches) or not callable(load):
        raise ParameterError(f"policy loader {name!r}: matches and load must be callable")
    if name in REGISTRY and not replace:
        raise ParameterError(f"a policy loader named {name!r} is already registered (pass replace=True to replace it)")
    REGISTRY.pop(name, None)  # a replaced loader moves to the front of the search
    loader = PolicyLoader(name, matches, load, description or name)
    REGISTRY[name] = loader
    return loader


def policy_kinds() -> str:
    """What a policy may be named as, for help texts and errors: the loaders' descriptions, newest first."""
    return "; ".join(loader.description for loader in reversed(REGISTRY.values()))


def load_policy(policy: Any, env_id: str | None = None, device: str = "cpu") -> LoadedPolicy:
    """Resolves ``policy`` (whatever a registered loader takes: a baseline name, an SB3 model path
    or directory, ...; else an object with ``predict``) into a :class:`LoadedPolicy`.

    For an SB3 model the env id comes from ``env_id`` if given, else from the ``config.json``
    that ``morphenv train`` wrote beside the model, else from the action space (15 values:
    GainTuning-v2, 3: Torque-v2; a Residual-v2 model without its config needs ``env_id``); the
    algorithm comes from the config, else from the zip's policy class.
    """
    if isinstance(policy, LoadedPolicy):
        return policy
    if env_id is not None:
        env_id = resolve_env_id(env_id)
    for loader in reversed(list(REGISTRY.values())):
        if loader.matches(policy):
            loaded = loader.load(policy, env_id=env_id, device=device)
            if not isinstance(loaded, LoadedPolicy):
                raise TypeError(f"policy loader {loader.name!r} returned {type(loaded).__name__}, not a LoadedPolicy")
            return loaded
    if hasattr(policy, "predict"):
        return _wrap_object(policy, env_id)
    raise ParameterError(f"cannot load policy {policy!r}: give {policy_kinds()}; or an object with SB3's predict()")


# --------------------------------------------------------------------------------------------
# the built-in loaders


def _baseline_name(spec: Any) -> str | None:
    if not isinstance(spec, str):
        return None
    name = spec.lower().replace("_", "-")
    return name if name in BASELINES else None


def _load_baseline(spec: str, *, env_id: str | None, device: str) -> LoadedPolicy:
    name = spec.lower().replace("_", "-")
    if env_id not in (None, "morphenv/Torque-v2"):
        raise ParameterError(f"the {name} baseline flies morphenv/Torque-v2, not {env_id}")
    return LoadedPolicy(make_baseline(name), "morphenv/Torque-v2", LABELS[name], source=name, algo=name)


def _is_gains(spec: Any) -> bool:
    return (isinstance(spec, str) and spec in gains_module.PRESETS) or (isinstance(spec, (str, Path)) and str(spec).endswith(".json"))


def _load_gains(spec: Any, *, env_id: str | None, device: str) -> LoadedPolicy:
    """A gains file or preset: its controller (MMFAC when it names none) flying its gains."""
    gain_set = gains_module.resolve(spec)
    controller = gain_set.controller or "mmfac"
    if env_id not in (None, "morphenv/Torque-v2"):
        raise ParameterError(f"a gains file flies morphenv/Torque-v2 (as {controller}), not {env_id}", name="env_id")
    label = f"{LABELS[controller]} ({Path(str(spec)).stem if str(spec).endswith('.json') else spec} gains)"
    return LoadedPolicy(make_baseline(controller, gain_set), "morphenv/Torque-v2", label, source=str(spec), algo=controller)


def _env_id_for_action_dim(dim: int) -> str | None:
    from morphenv.envs import ACTION_DIMS

    # Torque first: it and Residual share a dimension, and Residual models carry their config.
    by_dim = {d: env_id for env_id, d in reversed(ACTION_DIMS.items())}
    return by_dim.get(int(dim))


def _model_files(path: Path) -> tuple[Path, Path | None]:
    """``(model.zip, config.json or None)`` for a model file or a ``morphenv train`` directory."""
    if path.is_dir():
        model = path / "model.zip"
        if not model.is_file():
            raise ParameterError(f"{path} holds no model.zip (a `morphenv train --out` directory has one)")
        path = model
    elif not path.is_file():
        if path.suffix != ".zip" and path.with_suffix(".zip").is_file():
            path = path.with_suffix(".zip")
        else:
            raise ParameterError(f"no such policy file: {path} (give an SB3 model .zip, a train directory, or one of {', '.join(BASELINES)})")
    config = path.parent / "config.json"
    return path, (config if config.is_file() else None)


def _zip_algo(path: Path) -> str | None:
    """The algorithm of an SB3 zip, from its policy class's module (``stable_baselines3.sac.policies``)."""
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise ParameterError(f"{path} is not a stable-baselines3 model .zip: {exc}") from None
    module = str(data.get("policy_class", {}).get("__module__", ""))
    for name in ALGOS:
        if f".{name}." in f".{module}.":
            return name
    # On-policy actor-critic policies live in common.policies (PPO, A2C): tell them apart by keys.
    if "n_epochs" in data or "clip_range" in data:
        return "ppo"
    if "n_steps" in data:
        return "a2c"
    return None


def _check_spaces(model: Any, env_id: str | None, path: Path) -> None:
    if env_id is None:
        raise ParameterError(f"cannot tell which env {path} was trained on (action shape {model.action_space.shape}): pass --env")
    act_dim = env_info(ENV_IDS[env_id])["act_dim"]
    if tuple(model.observation_space.shape) != (_core.OBS_DIM,) or tuple(model.action_space.shape) != (act_dim,):
        raise ParameterError(
            f"{path} has observation shape {model.observation_space.shape} and action shape {model.action_space.shape}; "
            f"{env_id} has ({_core.OBS_DIM},) and ({act_dim},)"
        )


def _load_sb3(spec: str | Path, *, env_id: str | None, device: str) -> LoadedPolicy:
    model_path, config_path = _model_files(Path(spec))
    config: dict[str, Any] = {}
    if config_path is not None:
        try:
            config = json.loads(config_path.read_text())
        except (OSError, ValueError) as exc:
            raise ParameterError(f"cannot read {config_path}: {exc}") from None
    algo = str(config.get("algo") or _zip_algo(model_path) or "")
    if algo not in ALGOS:
        raise ParameterError(f'cannot tell which SB3 algorithm saved {model_path}: give a config.json with "algo" (one of {", ".join(ALGOS)})')
    try:
        import stable_baselines3 as sb3
    except ImportError:
        raise ParameterError("scoring an SB3 model needs stable-baselines3: pip install 'morphenv[sb3]'") from None
    model = getattr(sb3, ALGOS[algo]).load(str(model_path), device=device)
    if env_id is None and config.get("env_id"):
        env_id = resolve_env_id(config["env_id"])
    if env_id is None:
        env_id = _env_id_for_action_dim(model.action_space.shape[0])
    _check_spaces(model, env_id, model_path)
    train_kwargs = config.get("env_kwargs") or {}
    stats = normalization_file(model_path)
    if stats.is_file():
        model = NormalizedObservations(model, _load_normalization(stats))
    elif config.get("normalize"):
        raise ParameterError(f"{model_path} was trained on normalised observations (config.json: normalize) but {stats} is missing")
    return LoadedPolicy(model, env_id, ALGOS[algo], env_kwargs=train_kwargs, source=str(model_path), algo=algo)


def normalization_file(model_path: Path) -> Path:
    """Where ``morphenv train`` keeps the ``VecNormalize`` statistics of a model:
    ``vecnormalize.pkl`` beside ``model.zip``, ``<name>_vecnormalize.pkl`` beside ``<name>.zip``."""
    model_path = Path(model_path)
    stem = model_path.name.removesuffix(".zip")
    return model_path.with_name("vecnormalize.pkl" if stem == "model" else f"{stem}_vecnormalize.pkl")


def _load_normalization(path: Path) -> Any:
    import pickle

    try:
        with open(path, "rb") as f:
            stats = pickle.load(f)  # a VecNormalize without its venv (SB3 pickles it so)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError) as exc:
        raise ParameterError(f"cannot read the normalisation statistics {path}: {exc}") from None
    if not hasattr(stats, "normalize_obs"):
        raise ParameterError(f"{path} holds a {type(stats).__name__}, not SB3 VecNormalize statistics")
    stats.training = False
    return stats


class NormalizedObservations:
    """A model trained under ``VecNormalize``: ``predict`` normalises the observations with the
    saved statistics (frozen) first, as the training env did; every other attribute is the model's."""

    def __init__(self, model: Any, stats: Any) -> None:
        self.model = model
        self.stats = stats

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False) -> Any:
        return self.model.predict(self.stats.normalize_obs(observation), state=state, episode_start=episode_start, deterministic=deterministic)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)


def _wrap_object(policy: Any, env_id: str | None) -> LoadedPolicy:
    if env_id is None:
        env_id = getattr(policy, "env_id", None)
        env_id = resolve_env_id(env_id) if isinstance(env_id, str) else None
    if env_id is None and getattr(policy, "action_space", None) is not None:
        env_id = _env_id_for_action_dim(policy.action_space.shape[0])
    if env_id is None:
        raise ParameterError(f"cannot tell which env {policy!r} flies: pass env_id")
    return LoadedPolicy(policy, env_id, getattr(policy, "label", None) or type(policy).__name__, source=repr(policy))


def _constant_action():
    from morphenv import constant_action

    return constant_action


def _constant_action_file(spec: Any) -> bool:
    return _constant_action()._is_constant_action_file(spec)


# Registered oldest first: the search runs newest first, so a baseline name wins over a path.
register_loader("sb3", lambda spec: isinstance(spec, (str, Path)), _load_sb3, description="an SB3 model .zip or a `morphenv train --out` directory")
register_loader("baseline", lambda spec: _baseline_name(spec) is not None, _load_baseline, description=f"{' or '.join(BASELINES)} (a baseline)")
register_loader("gains", _is_gains, _load_gains, description=f"a gains file (.json) or preset ({', '.join(gains_module.PRESETS)})")
register_loader(
    "constant-action",
    _constant_action_file,
    lambda spec, **kw: _constant_action().load(spec, **kw),
    description="a constant-action file (.json with constant_action, from morphenv.constant_action.search)",
)

# Registered last, so tried first: it claims only RLlib checkpoint directories, and imports Ray
# only to load one.
from morphenv import rllib as _rllib  # noqa: E402, F401
