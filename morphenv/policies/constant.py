"""The ``constant-action`` loader: a file of :func:`morphenv.constant_action.search` (or its dict)
as a :class:`ConstantAction`, the policy that always takes one action::

    {"constant_action": [...], "env_id": "morphenv/GainTuning-v2", "env_kwargs": {...}, "search": {...}}
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from morphenv.envs import ACTION_DIMS, resolve_env_id
from morphenv.errors import ParameterError
from morphenv.policies import Policy

__all__ = ["ConstantAction", "load", "matches"]


class ConstantAction:
    """A policy that always takes ``action`` (SB3's ``predict`` protocol)."""

    def __init__(self, action: Any, env_id: str, label: str = "constant action") -> None:
        self.env_id = resolve_env_id(env_id)
        self.action = np.asarray(action, dtype=np.float32)
        if self.action.shape != (ACTION_DIMS[self.env_id],) or not np.isfinite(self.action).all():
            raise ParameterError(f"constant_action must be {ACTION_DIMS[self.env_id]} finite values for {self.env_id}, got {action!r}", name="constant_action")
        self.label = label

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        n = len(np.asarray(obs))
        return np.tile(self.action, (n, 1)), None


def matches(spec: Any) -> bool:
    if isinstance(spec, Mapping):
        return "constant_action" in spec
    if not isinstance(spec, (str, Path)) or not str(spec).endswith(".json"):
        return False
    try:
        return "constant_action" in json.loads(Path(spec).read_text())
    except (OSError, ValueError):
        return False


def load(spec: Any, *, env_id: str | None = None, device: str = "cpu") -> Policy:
    """A :class:`~morphenv.policies.Policy` for a constant-action file (or its dict)."""
    data = dict(spec) if isinstance(spec, Mapping) else json.loads(Path(spec).read_text())
    own = resolve_env_id(data.get("env_id", ""))
    if env_id is not None and resolve_env_id(env_id) != own:
        raise ParameterError(f"a constant action for {own} cannot fly {env_id}", name="env_id")
    label = f"constant action ({Path(str(spec)).stem})" if not isinstance(spec, Mapping) else "constant action"
    return Policy(
        ConstantAction(data["constant_action"], own, label),
        own,
        label,
        env_kwargs=data.get("env_kwargs") or {},
        source=str(spec),
        algo="constant",
        loader="constant-action",
    )
