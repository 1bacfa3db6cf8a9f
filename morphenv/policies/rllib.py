"""The ``rllib`` loader: a ``morphenv train --framework rllib`` directory, its checkpoint, or
another RLlib new-API-stack Algorithm checkpoint, as an :class:`~morphenv.rllib.RLlibPolicy`.
Ray is imported only to load one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from morphenv.envs import env_info, resolve_env_id
from morphenv.errors import ParameterError
from morphenv.policies import Policy
from morphenv.rllib import _MODULE_PATH, CHECKPOINT_DIR, CONFIG_FILE, FRAMEWORK, INSTALL_HINT, RLlibPolicy

__all__ = ["load", "matches"]


def _rllib_dirs(spec: Any) -> tuple[Path, dict[str, Any]] | None:
    """``(checkpoint dir, config.json contents)`` when ``spec`` names a ``train_rllib`` output
    directory or its checkpoint (an RLlib checkpoint elsewhere: an empty config); else None."""
    if not isinstance(spec, (str, Path)):
        return None
    path = Path(spec)
    if not path.is_dir():
        return None
    for config_path in (path / CONFIG_FILE, path.parent / CONFIG_FILE):
        if config_path.is_file():
            try:
                config = json.loads(config_path.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(config, dict) and config.get("framework") == FRAMEWORK:
                checkpoint = path if config_path.parent != path else path / str((config.get("files") or {}).get("checkpoint") or CHECKPOINT_DIR)
                return checkpoint, config
    if (path / "rllib_checkpoint.json").is_file():
        return path, {}
    return None


def load(spec: str | Path, *, env_id: str | None = None, device: str = "cpu") -> Policy:
    """A ``train_rllib`` output directory, its
    checkpoint, or another RLlib new-stack Algorithm checkpoint (then ``env_id`` is needed)."""
    found = _rllib_dirs(spec)
    if found is None:
        raise ParameterError(f"{spec} is not an RLlib checkpoint nor a `morphenv train --framework rllib` directory", name="policy")
    checkpoint, config = found
    module_dir = checkpoint.joinpath(*_MODULE_PATH)
    if not module_dir.is_dir():
        raise ParameterError(f"{checkpoint} holds no single-agent RLModule ({'/'.join(_MODULE_PATH)}): is it an RLlib new-API-stack Algorithm checkpoint?")
    if env_id is None and config.get("env_id"):
        env_id = resolve_env_id(config["env_id"])
    if env_id is None:
        raise ParameterError(f"cannot tell which env {checkpoint} was trained on (no {CONFIG_FILE} of train_rllib beside it): pass --env", name="env_id")
    try:
        from ray.rllib.core.rl_module.rl_module import RLModule
    except ImportError:
        raise ParameterError(f"scoring an RLlib checkpoint needs ray[rllib] and torch: {INSTALL_HINT}") from None
    module = RLModule.from_checkpoint(str(module_dir.resolve()))
    info = env_info(env_id, **(config.get("env_kwargs") or {}))
    obs_dim, act_dim = info["obs_dim"], info["act_dim"]
    obs_shape, act_shape = tuple(module.observation_space.shape), tuple(module.action_space.shape)
    if obs_shape != (obs_dim,) or act_shape != (act_dim,):
        raise ParameterError(
            f"{checkpoint} has observation shape {obs_shape} and action shape {act_shape}; {env_id} has ({obs_dim},) and ({act_dim},)",
            name="env_id",
        )
    policy = RLlibPolicy(module, normalize_actions=config.get("normalize_actions", True), clip_actions=config.get("clip_actions", False), device=device)
    label = f"RLlib {str(config.get('algo') or 'ppo').upper()}"
    return Policy(policy, env_id, label, env_kwargs=config.get("env_kwargs") or {}, source=str(checkpoint), algo=config.get("algo") or "ppo", loader="rllib")


def matches(spec: Any) -> bool:
    return _rllib_dirs(spec) is not None
