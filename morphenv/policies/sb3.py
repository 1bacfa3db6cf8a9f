"""The ``sb3`` loader: a stable-baselines3 model ``.zip`` or the directory ``morphenv train``
wrote (its ``config.json`` gives the algorithm, library, env id and training env kwargs; a
``vecnormalize.pkl`` beside it normalises the observations as in training). A model of another
library with SB3's interface (:data:`~morphenv.algorithms.LIBRARIES`: sbx) loads alike, told by
``config.json``'s ``library`` or by the module of the zip's policy class (``sbx.sac.policies``).
The library is imported only to load a model.
"""

from __future__ import annotations

import functools
import json
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from morphenv.algorithms import BY_NAME, LIBRARIES, LOADED_BY_SCORE, library_of_module
from morphenv.baselines import BASELINES
from morphenv.envs import V2_OF, V3_KWARGS, env_info, resolve_env_id
from morphenv.errors import ParameterError
from morphenv.policies import Policy

__all__ = [
    "ALGOS",
    "DeterministicActions",
    "DeterministicJaxActions",
    "NormalizedObservations",
    "env_id_for_action_dim",
    "fast_predictor",
    "load",
    "matches",
    "normalization_file",
]

#: SB3 algorithms the ``sb3`` loader recognises, by the name ``morphenv train`` records.
ALGOS = LOADED_BY_SCORE


def matches(spec: Any) -> bool:
    """A path that exists, or names a ``.zip`` (a missing one is then refused by name)."""
    if not isinstance(spec, (str, Path)):
        return False
    path = Path(spec)
    return str(spec).endswith(".zip") or path.exists() or path.with_suffix(".zip").is_file()


def env_id_for_action_dim(dim: int) -> str | None:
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


def _zip_data(path: Path) -> dict[str, Any]:
    try:
        with zipfile.ZipFile(path) as z:
            return json.loads(z.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise ParameterError(f"{path} is not a stable-baselines3 model .zip: {exc}") from None


def _policy_module(data: Mapping[str, Any]) -> str:
    return str(data.get("policy_class", {}).get("__module__", ""))


def _zip_library(path: Path) -> str:
    """The library of an SB3-interface zip, from its policy class's module (``sbx.sac.policies``: sbx)."""
    return library_of_module(_policy_module(_zip_data(path)))


def _zip_algo(path: Path) -> str | None:
    """The algorithm of an SB3 zip, from its policy class's module (``stable_baselines3.sac.policies``)."""
    data = _zip_data(path)
    module = _policy_module(data)
    for name in ALGOS:
        if f".{name}." in f".{module}.":
            return name
    # On-policy actor-critic policies live in common.policies (PPO, A2C): tell them apart by keys.
    if "n_epochs" in data or "clip_range" in data:
        return "ppo"
    if "n_steps" in data:
        return "a2c"
    return None


def _check_spaces(model: Any, env_id: str | None, path: Path, env_kwargs: dict[str, Any], privileged: Any = None) -> None:
    if env_id is None:
        raise ParameterError(f"cannot tell which env {path} was trained on (action shape {model.action_space.shape}): pass --env")
    # The observation's shape depends on the training env's observation and history (v3).
    carried = {k: v for k, v in env_kwargs.items() if k in V3_KWARGS and env_id in V2_OF}
    info = env_info(env_id, **carried)
    obs_dim, act_dim = info["obs_dim"], info["act_dim"]
    if privileged is not None:  # the conditions' vector, appended (morphenv.privileged)
        from morphenv.privileged import names

        obs_dim += len(names(privileged))
    if tuple(model.observation_space.shape) != (obs_dim,) or tuple(model.action_space.shape) != (act_dim,):
        raise ParameterError(
            f"{path} has observation shape {model.observation_space.shape} and action shape {model.action_space.shape}; "
            f"{env_id} has ({obs_dim},) and ({act_dim},)"
        )


def load(spec: str | Path, *, env_id: str | None, device: str) -> Policy:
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
    library = str(config.get("library") or _zip_library(model_path))
    if library not in BY_NAME[algo].libraries:
        raise ParameterError(f"{model_path}: {algo} models of library {library!r} are not loaded (only {', '.join(BY_NAME[algo].libraries)})")
    try:
        import importlib

        import stable_baselines3  # noqa: F401  (every library here has SB3's interface and builds on it)

        module = importlib.import_module(LIBRARIES[library].module)
    except ImportError:
        what = LIBRARIES[library]
        raise ParameterError(f"scoring a {what.distribution} model needs {what.distribution}: pip install 'morphenv[{what.extra}]'") from None
    model = fast_predictor(getattr(module, ALGOS[algo]).load(str(model_path), device=device))
    if env_id is None and config.get("env_id"):
        env_id = resolve_env_id(config["env_id"])
    if env_id is None:
        env_id = env_id_for_action_dim(model.action_space.shape[0])
    train_kwargs = config.get("env_kwargs") or {}
    privileged = train_kwargs.get("dispersion") if config.get("privileged") else None
    _check_spaces(model, env_id, model_path, train_kwargs, privileged)
    stats = normalization_file(model_path)
    if stats.is_file():
        model = NormalizedObservations(model, _load_normalization(stats))
    elif config.get("normalize"):
        raise ParameterError(f"{model_path} was trained on normalised observations (config.json: normalize) but {stats} is missing")
    if config.get("privileged"):
        from morphenv.privileged import PrivilegedPolicy

        model = PrivilegedPolicy(model, privileged)
    return Policy(model, env_id, ALGOS[algo], env_kwargs=train_kwargs, source=str(model_path), algo=algo, loader="sb3")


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


class DeterministicActions:
    """A torch SB3 model whose deterministic ``predict`` on a batch of observations skips SB3's
    per-call overhead: ``set_training_mode`` on every module, the action distribution object
    and ``obs_to_tensor``'s checks, about two thirds of a call's time for morphenv's small MLPs
    (an evaluation of 3600-step episodes makes one call a step). It runs the same modules on the
    same float32 tensor and the same clip or rescale as ``BasePolicy.predict``, so its actions are
    SB3's bit for bit (tests/test_train.py); anything else (stochastic actions, a single
    observation, recurrent state) is SB3's own ``predict``. Every other attribute is the model's.
    """

    def __init__(self, model: Any, actions: Any) -> None:
        self.model = model
        self._actions = actions  # obs tensor -> action tensor, before the clip or rescale

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False) -> Any:
        policy = self.model.policy
        if not deterministic or state is not None or getattr(observation, "ndim", 0) != 2:
            return self.model.predict(observation, state=state, episode_start=episode_start, deterministic=deterministic)
        import torch

        if policy.training:  # SB3's predict does this on every call; learning turns it back on
            policy.set_training_mode(False)
        with torch.no_grad():
            # preprocess_obs of a Box space: .float() (a float64 array from VecNormalize becomes float32 there too)
            actions = self._actions(torch.as_tensor(observation, device=policy.device).float())
        actions = actions.cpu().numpy().reshape((-1, *policy.action_space.shape))
        if policy.squash_output:
            return policy.unscale_action(actions), None
        return np.clip(actions, policy.action_space.low, policy.action_space.high), None

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)


class DeterministicJaxActions:
    """An sbx model whose deterministic ``predict`` on a batch of observations skips sbx's
    per-call overhead: ``prepare_obs``'s copy and checks, and handing the actor's whole
    ``TrainState`` (parameters and optimiser state, a few dozen arrays) to the compiled action
    function, which flattens every array of it on every call. It compiles the same function on the
    parameters alone (the distribution's mode, as sbx's ``select_action``) and makes the same clip
    or rescale as sbx's ``predict``, so its actions are sbx's bit for bit (tests/test_train.py). An
    evaluation of a Torque-v2 policy (three batches, 21 752 episode steps) takes 1.01 s against
    sbx's 1.22 s (``benchmarks/fast_predictor_speed.py``). Anything else is sbx's own ``predict``; every other attribute is the model's."""

    def __init__(self, model: Any, distribution: bool) -> None:
        self.model = model
        self._distribution = distribution  # the actor returns a distribution (take its mode), not the action

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False) -> Any:
        policy = self.model.policy
        if not deterministic or state is not None or getattr(observation, "ndim", 0) != 2:
            return self.model.predict(observation, state=state, episode_start=episode_start, deterministic=deterministic)
        actor = policy.actor_state
        actions = np.array(_jax_action(actor.apply_fn, self._distribution, actor.params, np.asarray(observation)))
        actions = actions.reshape((-1, *policy.action_space.shape))
        if policy.squash_output:
            return policy.unscale_action(np.clip(actions, -1, 1)), None
        return np.clip(actions, policy.action_space.low, policy.action_space.high), None

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)


def _jax_action(apply_fn: Any, distribution: bool, params: Any, observation: Any) -> Any:
    """sbx's ``select_action`` on the parameters alone, compiled once per actor function."""
    return _compiled_jax_action()(apply_fn, distribution, params, observation)


@functools.cache
def _compiled_jax_action() -> Any:
    """The jitted action function, built on first use (JAX is imported only for sbx models)."""
    import jax

    def action(apply_fn: Any, distribution: bool, params: Any, observation: Any) -> Any:
        out = apply_fn(params, observation)
        return out.mode() if distribution else out

    return jax.jit(action, static_argnums=(0, 1))


#: sbx's policy modules whose deterministic action is ``select_action``: whether their actor
#: returns a distribution (PPO, SAC: its mode) or the action itself (TD3).
_JAX_ACTORS = {"sbx.ppo.policies": True, "sbx.sac.policies": True, "sbx.td3.policies": False}


def _plain_layers(module: Any) -> list[Any] | None:
    """``module``'s forward pass as the torch functions it calls on its own parameters (Linear's
    ``F.linear(x, weight, bias)``, Tanh's ``torch.tanh``, ...), in order, without nn.Module's
    per-call machinery: the same operations, so the same bits. None for a module it does not
    know (the caller then calls the modules themselves)."""
    import torch
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from torch import nn

    kind = type(module)
    if kind is nn.Sequential:
        layers: list[Any] = []
        for child in module:
            inner = _plain_layers(child)
            if inner is None:
                return None
            layers += inner
        return layers
    if kind is nn.Linear:
        return [lambda x, m=module: torch.nn.functional.linear(x, m.weight, m.bias)]
    if kind is nn.Tanh:
        return [torch.tanh]
    if kind is nn.ReLU and not module.inplace:
        return [torch.relu]
    if kind is nn.Identity:
        return []
    if kind is nn.Flatten:
        return [lambda x, m=module: x.flatten(m.start_dim, m.end_dim)]
    if kind is FlattenExtractor:
        return _plain_layers(module.flatten)
    return None


def _chain(*parts: Any) -> Any:
    """One function applying ``parts`` (modules or torch functions) in order; each module as its
    plain layers where :func:`_plain_layers` knows them all."""
    layers: list[Any] = []
    for part in parts:
        plain = _plain_layers(part) if hasattr(part, "parameters") else [part]
        layers += plain if plain is not None else [part]

    def run(x: Any) -> Any:
        for layer in layers:
            x = layer(x)
        return x

    return run


def fast_predictor(model: Any) -> Any:
    """``model`` wrapped in :class:`DeterministicActions` when its policy is one whose deterministic
    action is a plain forward pass (PPO/A2C's Gaussian MLP, SAC's squashed Gaussian actor
    without gSDE, TD3/DDPG's actor, on a Box observation); an sbx model with a Box observation
    and action in :class:`DeterministicJaxActions`; else ``model`` itself."""
    policy = getattr(model, "policy", None)
    if library_of_module(type(policy).__module__) == "sbx":
        from gymnasium import spaces

        boxes = isinstance(getattr(policy, "observation_space", None), spaces.Box) and isinstance(getattr(policy, "action_space", None), spaces.Box)
        known = type(policy).__module__ in _JAX_ACTORS and hasattr(getattr(policy, "actor_state", None), "apply_fn")
        return DeterministicJaxActions(model, _JAX_ACTORS[type(policy).__module__]) if boxes and known else model
    try:
        import torch
        from gymnasium import spaces
        from stable_baselines3.common.distributions import DiagGaussianDistribution
        from stable_baselines3.common.policies import ActorCriticPolicy
        from stable_baselines3.sac.policies import SACPolicy
        from stable_baselines3.td3.policies import TD3Policy
    except ImportError:
        return model
    policy = getattr(model, "policy", None)
    if not isinstance(getattr(policy, "observation_space", None), spaces.Box) or not isinstance(getattr(policy, "action_space", None), spaces.Box):
        return model
    if isinstance(policy, ActorCriticPolicy) and type(policy.action_dist) is DiagGaussianDistribution:
        # ActorCriticPolicy.get_distribution(obs).get_actions(deterministic=True): the mean,
        # action_net(mlp_extractor.forward_actor(features)); forward_actor is policy_net
        actions = _chain(policy.pi_features_extractor, policy.mlp_extractor.policy_net, policy.action_net)
    elif isinstance(policy, SACPolicy) and not policy.actor.use_sde:
        # Actor.forward(obs, deterministic=True): the squashed Gaussian's mode, tanh(mu(latent_pi))
        actor = policy.actor
        actions = _chain(actor.features_extractor, actor.latent_pi, actor.mu, torch.tanh)
    elif isinstance(policy, TD3Policy):
        actor = policy.actor
        actions = _chain(actor.features_extractor, actor.mu)
    else:
        return model
    return DeterministicActions(model, actions)
