"""The loaders of the paper's controllers: a baseline name (the paper's gains) and a gains file
or preset. Both give a ``"controller"`` :class:`~morphenv.policies.Policy` (``.controller``,
``.gains``) whose ``policy`` flies the controller from ``Torque-v2``'s observations
(:mod:`morphenv.baselines`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from morphenv import gains as gains_module
from morphenv.baselines import BASELINES, LABELS, make_baseline
from morphenv.errors import ParameterError
from morphenv.policies import Policy

TORQUE = "morphenv/Torque-v2"


def baseline_name(spec: Any) -> str | None:
    """``"mmfac"`` / ``"pd-mfac"`` for a baseline spec (any case, ``_`` for ``-``), else None."""
    if not isinstance(spec, str):
        return None
    name = spec.lower().replace("_", "-")
    return name if name in BASELINES else None


def is_baseline(spec: Any) -> bool:
    return baseline_name(spec) is not None


def load_baseline(spec: str, *, env_id: str | None, device: str) -> Policy:
    name = baseline_name(spec)
    assert name is not None
    if env_id not in (None, TORQUE):
        raise ParameterError(f"the {name} baseline flies {TORQUE}, not {env_id}", name="env_id")
    policy = make_baseline(name)
    return Policy(policy, TORQUE, LABELS[name], source=name, algo=name, controller=name, gains=policy.gains, loader="baseline")


def is_gains(spec: Any) -> bool:
    if isinstance(spec, gains_module.GainSet):
        return True
    return (isinstance(spec, str) and spec in gains_module.PRESETS) or (isinstance(spec, (str, Path)) and str(spec).endswith(".json"))


def load_gains(spec: Any, *, env_id: str | None, device: str) -> Policy:
    """A gains file or preset: its controller (MMFAC when it names none) flying its gains."""
    gain_set = gains_module.resolve(spec)
    controller = gain_set.controller or "mmfac"
    if env_id not in (None, TORQUE):
        raise ParameterError(f"a gains file flies {TORQUE} (as {controller}), not {env_id}", name="env_id")
    policy = make_baseline(controller, gain_set)
    name = "GainSet" if isinstance(spec, gains_module.GainSet) else (Path(str(spec)).stem if str(spec).endswith(".json") else spec)
    return Policy(
        policy, TORQUE, f"{LABELS[controller]} ({name} gains)", source=str(spec), algo=controller, controller=controller, gains=gain_set, loader="gains"
    )
