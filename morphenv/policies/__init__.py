"""Policies: :func:`resolve`, the one place a policy spec is read, the :class:`Policy` it returns,
and :func:`fly`, the one batched rollout every evaluator flies policies with.

>>> from morphenv.policies import resolve
>>> resolve("mmfac")                                      # doctest: +SKIP
Policy('MMFAC', env_id='morphenv/Torque-v2')
>>> resolve("runs/ppo")                                   # doctest: +SKIP
Policy('PPO', env_id='morphenv/GainTuning-v2')

A policy is named (on the command line, or in Python) as anything a loader of :data:`REGISTRY`
takes; every policy slot (``morphenv score``, ``morphenv robustness``,
:func:`morphenv.scoring.score_suites`, :func:`morphenv.rollout.evaluate`, the robustness study)
reads it through :func:`resolve`, so a spec means one thing everywhere:

=================== ==========================================================================
``baseline``        ``"mmfac"`` / ``"pd-mfac"`` (any case, ``_`` for ``-``): the paper's gains
``gains``           a gains file (``.json``, see :mod:`morphenv.gains`) or a gains preset
                    (``paper``, ``tuned-mmfac-v0``, ...): the controller the file names (MMFAC
                    when it names none) flying those gains
``constant-action`` a constant-action file (``.json`` with ``constant_action``, from
                    :func:`morphenv.constant_action.search`)
``sb3``             an SB3 model ``.zip`` or the directory ``morphenv train`` wrote (its
                    ``config.json`` gives the algorithm, env id and training env kwargs; a
                    ``vecnormalize.pkl`` beside it normalises the observations as in training)
``rllib``           an RLlib checkpoint or a ``morphenv train --framework rllib`` directory
=================== ==========================================================================

From Python it may also be a :class:`Policy`, or an object with SB3's ``predict`` that no loader
claims (its ``env_id`` attribute or action space tells which env it flies).

A :class:`Policy` has ``kind`` ``"controller"`` (one of the paper's controllers with a gain set:
``.controller``, ``.gains``; evaluators may fly it exactly through
:func:`morphenv.evaluation.evaluate_gains`) or ``"model"`` (anything else, flown through its env
``.env_id`` with :func:`fly`); ``.act`` (and ``.predict``) is SB3's ``predict``.

A new kind of policy is one :func:`register_loader` call; every policy slot accepts it from then on::

    from morphenv.policies import Policy, register_loader

    def load_lqr(spec, *, env_id, device):
        return Policy(MyLqrPolicy.load(spec), "morphenv/Torque-v2", "LQR", source=str(spec))

    register_loader("lqr", lambda spec: str(spec).endswith(".lqr"), load_lqr,
                    description="an LQR design (.lqr)")

``matches`` and ``load`` may also be given as ``"module:attribute"`` names, imported the first time
a spec is resolved: that is how the built-in loaders are registered, so this package imports none
of the modules behind them (no import circle; SB3, torch and Ray are imported only to load a model
of theirs). The newest loader whose ``matches`` accepts the spec loads it, so a later registration
can claim specs a built-in would take.

Baseline slots (``morphenv score --baselines``, ``morphenv benchmark``'s baselines,
``evaluate(baselines=...)``) read their specs with :func:`resolve_baseline`: the same resolver,
refusing a model with one clear error.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from morphenv.baselines import BASELINES, ControllerPolicy
from morphenv.errors import ParameterError
from morphenv.gains import PRESETS
from morphenv.policies.flying import fly

__all__ = [
    "ACTION_KWARGS",
    "ALGOS",
    "REGISTRY",
    "LoadedPolicy",
    "NormalizedObservations",
    "Policy",
    "PolicyLoader",
    "action_kwargs",
    "fly",
    "load_policy",
    "normalization_file",
    "policy_kinds",
    "register_loader",
    "resolve",
    "resolve_baseline",
]

#: Env kwargs that give a policy's actions their meaning: they carry over from its training
#: config to wherever it is evaluated (the evaluator defines the scenarios, noise included).
#: ``gains`` is the centre of GainTuning's action and the MMFAC under Residual; a v3 env's
#: ``observation`` and ``history`` make the policy's input.
ACTION_KWARGS = ("actuator", "decision_interval", "residual_limit", "reward_weights", "gains", "observation", "history")


class Policy:
    """A resolved policy, ready to fly.

    ``policy`` (has SB3's ``predict``), ``env_id`` (the env it flies), ``label`` (display name),
    ``env_kwargs`` (its training env kwargs, ``{}`` if none), ``source`` (path or name), ``algo``
    (the SB3 algorithm or controller name, if any), ``controller`` and ``gains`` (set for one of
    the paper's controllers: its name and :class:`~morphenv.gains.GainSet`; taken from ``policy``
    when it is a :class:`~morphenv.baselines.ControllerPolicy`), ``loader`` (the name of the
    loader that made it; None for a wrapped object).
    """

    def __init__(
        self,
        policy: Any,
        env_id: str,
        label: str,
        env_kwargs: Mapping[str, Any] | None = None,
        source: str | None = None,
        algo: str | None = None,
        *,
        controller: str | None = None,
        gains: Any = None,
        loader: str | None = None,
    ) -> None:
        self.policy = policy
        self.env_id = env_id
        self.label = label
        self.env_kwargs = dict(env_kwargs or {})
        self.source = source
        self.algo = algo
        if controller is None and isinstance(policy, ControllerPolicy) and policy.name in BASELINES:
            controller, gains = policy.name, policy.gains  # a loader's Policy holding one of the paper's controllers is that controller
        self.controller = controller
        self.gains = gains
        self.loader = loader

    @property
    def kind(self) -> str:
        """``"controller"`` (one of the paper's controllers with ``gains``) or ``"model"``."""
        return "controller" if self.controller is not None else "model"

    def act(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[Any, Any]:
        """SB3's ``predict``: ``(actions, state)``."""
        return self.policy.predict(observation, state=state, episode_start=episode_start, deterministic=deterministic)

    predict = act

    def __repr__(self) -> str:
        return f"Policy({self.label!r}, env_id={self.env_id!r})"


#: The former name of :class:`Policy` (kept: loaders written against it keep working).
LoadedPolicy = Policy

#: ``load(spec, *, env_id, device)``: ``env_id`` is the registered id the caller asked for, or None.
Load = Callable[..., Policy]


@dataclass(frozen=True)
class PolicyLoader:
    """One kind of policy: ``matches(spec)`` says whether ``load`` takes ``spec``;
    ``description`` completes "a policy is ..." in help texts and errors. Either may be a
    ``"module:attribute"`` name, imported on first use."""

    name: str
    matches: Callable[[Any], bool] | str
    load: Load | str
    description: str

    def accepts(self, spec: Any) -> bool:
        return bool(_named(self.matches)(spec))

    def __call__(self, spec: Any, *, env_id: str | None, device: str) -> Policy:
        return _named(self.load)(spec, env_id=env_id, device=device)


def _named(target: Any) -> Any:
    if not isinstance(target, str):
        return target
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(module), attribute)


#: Loaders by name, in registration order; :func:`resolve` tries the newest first.
REGISTRY: dict[str, PolicyLoader] = {}


def register_loader(
    name: str, matches: Callable[[Any], bool] | str, load: Load | str, *, description: str | None = None, replace: bool = False
) -> PolicyLoader:
    """Registers a kind of policy for :func:`resolve` (so for every policy slot).

    Args:
        name: the loader's name, unique unless ``replace``.
        matches: ``matches(spec) -> bool``, cheap and without side effects: whether ``load``
            takes ``spec`` (a string from the command line, or any object from Python).
        load: ``load(spec, *, env_id, device) -> Policy``. ``env_id`` is the registered id the
            caller asked for (None: the loader decides); ``device`` the torch device. Bad input is
            a :class:`~morphenv.errors.ParameterError`.
        description: what it loads, e.g. ``"a gains file (.json)"`` (default: ``name``).
        replace: replace a loader of the same name instead of refusing it.

    ``matches`` and ``load`` may be ``"module:attribute"`` names, imported when first needed.
    """
    if not isinstance(name, str) or not name:
        raise ParameterError(f"a policy loader's name must be a non-empty string, got {name!r}")
    if not (callable(matches) or _is_name(matches)) or not (callable(load) or _is_name(load)):
        raise ParameterError(f"policy loader {name!r}: matches and load must be callable (or 'module:attribute' names)")
    if name in REGISTRY and not replace:
        raise ParameterError(f"a policy loader named {name!r} is already registered (pass replace=True to replace it)")
    REGISTRY.pop(name, None)  # a replaced loader moves to the front of the search
    loader = PolicyLoader(name, matches, load, description or name)
    REGISTRY[name] = loader
    return loader


def _is_name(target: Any) -> bool:
    return isinstance(target, str) and ":" in target and all(target.partition(":")[::2])


def policy_kinds() -> str:
    """What a policy may be named as, for help texts and errors: the loaders' descriptions, newest first."""
    return "; ".join(loader.description for loader in reversed(REGISTRY.values()))


def resolve(spec: Any, env_id: str | None = None, device: str = "cpu") -> Policy:
    """The :class:`Policy` ``spec`` names (see the module docs): the one reader of policy specs.

    Args:
        spec: whatever a registered loader takes (a controller name, a gains preset or file, an
            SB3 model, ...), a :class:`Policy`, or an object with SB3's ``predict``.
        env_id: the env the policy must fly (None: the loader's choice, e.g. from the model's
            ``config.json`` or its action space).
        device: the torch device a model is loaded on.

    Raises:
        ParameterError: naming ``policy`` and what a policy may be, when nothing takes ``spec``.
    """
    if isinstance(spec, Policy):
        return spec
    from morphenv.envs import resolve_env_id

    if env_id is not None:
        env_id = resolve_env_id(env_id)
    for loader in reversed(list(REGISTRY.values())):
        if loader.accepts(spec):
            policy = loader(spec, env_id=env_id, device=device)
            if not isinstance(policy, Policy):
                raise TypeError(f"policy loader {loader.name!r} returned {type(policy).__name__}, not a Policy")
            return policy
    if hasattr(spec, "predict"):
        return _wrap_object(spec, env_id)
    valid = f"{policy_kinds()}; or an object with SB3's predict()"
    raise ParameterError(f"cannot load policy {spec!r}: a policy is {valid}", name="policy", valid=valid)


#: The former name of :func:`resolve`.
load_policy = resolve


def resolve_baseline(spec: Any) -> Policy:
    """A baseline slot's spec (``mmfac``, ``pd-mfac``, a gains preset or file) as a controller
    :class:`Policy`, labelled as baselines are (``MMFAC``, ``MMFAC (tuned-mmfac-v0 gains)``);
    ParameterError naming ``baselines`` for anything else, a model included."""
    from morphenv.baselines import LABELS

    valid = f"mmfac, pd-mfac (the paper's gains), a gains preset ({', '.join(PRESETS)}) or a gains file"
    try:
        policy = resolve(spec)
    except ParameterError as exc:
        raise ParameterError(f"unknown baseline {spec!r}: valid baselines are {valid} ({exc})", name="baselines", valid=valid) from exc
    if policy.kind != "controller":
        raise ParameterError(
            f"baseline {spec!r} is a model ({policy.label} flying {policy.env_id}), not a controller: valid baselines are {valid}",
            name="baselines",
            valid=valid,
        )
    label = LABELS[policy.controller] if policy.loader == "baseline" else f"{LABELS[policy.controller]} ({spec} gains)"
    return Policy(
        policy.policy, policy.env_id, label, source=policy.source, algo=policy.algo, controller=policy.controller, gains=policy.gains, loader=policy.loader
    )


def action_kwargs(policy: Policy) -> dict[str, Any]:
    """The :data:`ACTION_KWARGS` of ``policy``'s training env kwargs that its env takes: what
    carries over to an evaluation (the evaluator defines the scenarios)."""
    from morphenv.envs import ALL_ENV_IDS, COMMON_KWARGS, KIND_KWARGS, V2_OF, V3_KWARGS

    kind = ALL_ENV_IDS[policy.env_id]
    allowed = COMMON_KWARGS + KIND_KWARGS[kind] + (V3_KWARGS if policy.env_id in V2_OF else ())
    return {k: v for k, v in policy.env_kwargs.items() if k in ACTION_KWARGS and k in allowed}


def _wrap_object(policy: Any, env_id: str | None) -> Policy:
    from morphenv.envs import resolve_env_id
    from morphenv.policies.sb3 import env_id_for_action_dim

    if env_id is None:
        env_id = getattr(policy, "env_id", None)
        env_id = resolve_env_id(env_id) if isinstance(env_id, str) else None
    if env_id is None and getattr(policy, "action_space", None) is not None:
        env_id = env_id_for_action_dim(policy.action_space.shape[0])
    if env_id is None:
        raise ParameterError(f"cannot tell which env {policy!r} flies: pass env_id", name="env_id")
    wrapped = Policy(policy, env_id, getattr(policy, "label", None) or type(policy).__name__, source=repr(policy))
    # An object handed over bare flies its env as it is, even one of the paper's controllers (that
    # is what wrapping one's own predict means); the controller itself is named "mmfac", a preset, ...
    wrapped.controller = wrapped.gains = None
    return wrapped


def __getattr__(name: str) -> Any:
    # the loaders' own public names, from their modules when first asked for (no import at load time)
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'morphenv.policies' has no attribute {name!r}")


_LAZY = {
    "ALGOS": "morphenv.policies.sb3",
    "NormalizedObservations": "morphenv.policies.sb3",
    "normalization_file": "morphenv.policies.sb3",
}

# Registered oldest first: the search runs newest first, so a controller name wins over a path.
register_loader("sb3", "morphenv.policies.sb3:matches", "morphenv.policies.sb3:load", description="an SB3 model .zip or a `morphenv train --out` directory")
register_loader(
    "baseline", "morphenv.policies.controllers:is_baseline", "morphenv.policies.controllers:load_baseline", description=f"{' or '.join(BASELINES)} (a baseline)"
)
register_loader(
    "gains",
    "morphenv.policies.controllers:is_gains",
    "morphenv.policies.controllers:load_gains",
    description=f"a gains file (.json) or preset ({', '.join(PRESETS)})",
)
register_loader(
    "constant-action",
    "morphenv.policies.constant:matches",
    "morphenv.policies.constant:load",
    description="a constant-action file (.json with constant_action, from morphenv.constant_action.search)",
)
register_loader(
    "rllib",
    "morphenv.policies.rllib:matches",
    "morphenv.policies.rllib:load",
    description="an RLlib checkpoint or a `morphenv train --framework rllib` directory",
)
