"""Shipped hyperparameters, in the RL Zoo's style: one YAML file per algorithm
(``ppo.yml``, ``sac.yml``, ``td3.yml`` beside this module), keyed by env id, each entry the
keyword arguments of the SB3 algorithm plus a few keys of ``morphenv train`` itself:

======================== ==========================================================================
key                      meaning
======================== ==========================================================================
``n_envs``               sub-environments (default 8); ``--n-envs`` overrides it
``n_timesteps``          the training budget (default 100 000); ``--timesteps`` overrides it
``normalize``            ``true`` / ``false``, or a mapping of SB3 ``VecNormalize`` kwargs
                         (``norm_obs``, ``norm_reward``, ``clip_obs``, ``clip_reward``, ``gamma``,
                         ``epsilon``): the env is wrapped in ``VecNormalize`` and its statistics saved
                         beside the model (``vecnormalize.pkl``)
``env_kwargs``           the env's keyword arguments the entry was found with (e.g. ``gains`` to centre
                         GainTuning on a gains file); ``--env-kwargs`` overrides keys
``policy``               only ``MlpPolicy``
``library``              ``sb3`` (default: stable-baselines3, torch) or ``sbx`` (the same
                         algorithm in JAX, its updates JIT-compiled: the ``sbx`` extra); the
                         algorithm's keyword arguments are then that library's
``action_noise``         SAC/TD3: Gaussian exploration noise, std as a fraction of the action range
``zero_init_action``     PPO: ``true`` sets the policy's last action layer (``action_net``'s weight
                         and bias) to zero once the model is built, so the initial mean action is
                         exactly 0: the base controller (Residual) or the centre gains (GainTuning),
                         as residual policy learning starts (Silver et al. 2018,
                         k-r-allen/residual-policy-learning); default ``false`` (SB3's orthogonal
                         init, gain 0.01)
``critic_warmup_steps``  PPO: for the first N env steps (counted over all envs) only the value
                         function learns: the actor's gradients (its network, ``action_net``,
                         ``log_std``) are zeroed in every update whose rollout ended at or before step
                         N, so the critic learns the returns of the initial policy (with
                         ``zero_init_action``, the base controller's) before the actor moves;
                         default 0 (none)
``privileged``           ``true``: the observation has the episode's hidden conditions appended
                         (:mod:`morphenv.privileged`: a teacher that sees what the controller does not;
                         needs a dispersion in ``env_kwargs``); the saved model is flown with them
                         wherever it is scored; default ``false``
``policy_kwargs``        a mapping (not the Zoo's Python string: nothing here is ``eval``-ed);
                         ``activation_fn`` by name (``relu``, ``tanh``, ``elu``, ``leaky_relu``: the
                         torch module, or with ``sbx`` the flax function, of that name)
anything else            a keyword argument of the algorithm's constructor (checked against it)
======================== ==========================================================================

>>> from morphenv.hyperparams import entry
>>> entry("ppo", "morphenv/Torque-v2")            # doctest: +SKIP
{'n_envs': 8, 'normalize': True, 'n_steps': 1024, ...}

Bad input (an unknown algorithm, env id or key, a YAML that does not parse) is a
:class:`~morphenv.errors.ParameterError` naming it, with the file and line for a file's content.
Needs PyYAML (the ``sb3`` extra).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from morphenv.algorithms import BY_NAME, DEFAULT_LIBRARY, LIBRARIES, WITH_HYPERPARAMS
from morphenv.errors import ParameterError

__all__ = ["ALGOS", "HYPERPARAMS_DIR", "MORPHENV_KEYS", "NORMALIZE_KEYS", "PPO_ONLY_KEYS", "entry", "library", "load_file", "shipped_file", "split"]

#: Where the shipped files live.
HYPERPARAMS_DIR = Path(__file__).parent
#: The algorithms with a shipped file, and their SB3 class names.
ALGOS = WITH_HYPERPARAMS
#: Keys ``morphenv train`` reads itself (the rest go to the algorithm).
MORPHENV_KEYS = (
    "n_envs",
    "n_timesteps",
    "normalize",
    "policy",
    "action_noise",
    "env_kwargs",
    "library",
    "zero_init_action",
    "critic_warmup_steps",
    "privileged",
)
#: The keys of :data:`MORPHENV_KEYS` that only PPO (SB3's, torch) takes, and their defaults.
PPO_ONLY_KEYS = {"zero_init_action": False, "critic_warmup_steps": 0}
#: ``VecNormalize`` keyword arguments a ``normalize`` mapping may set.
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
#: ``policy_kwargs.activation_fn`` names and their torch modules (sbx: the flax.linen function
#: of the name itself).
ACTIVATIONS = {"relu": "ReLU", "tanh": "Tanh", "elu": "ELU", "leaky_relu": "LeakyReLU"}


def shipped_file(algo: str) -> Path:
    """The shipped YAML of ``algo``."""
    _check_algo(algo)
    return HYPERPARAMS_DIR / BY_NAME[algo].hyperparams


def _check_algo(algo: Any) -> None:
    if algo not in ALGOS:
        raise ParameterError(f"unknown algo {algo!r}: valid choices are {', '.join(ALGOS)}", name="algo", valid=", ".join(ALGOS))


def _yaml():
    try:
        import yaml
    except ImportError:
        raise ParameterError("reading hyperparameter files needs PyYAML: pip install 'morphenv[sb3]'", name="hyperparams") from None
    return yaml


def _lines(node: Any, out: dict[tuple[str, ...], int], path: tuple[str, ...] = ()) -> None:
    """The 1-based line of every mapping key, by its key path (for errors that name a line)."""
    if getattr(node, "tag", "").endswith(":map"):
        for key, value in node.value:
            here = (*path, str(key.value))
            out[here] = key.start_mark.line + 1
            _lines(value, out, here)


def load_file(path: str | Path) -> tuple[dict[str, Any], dict[tuple[str, ...], int]]:
    """``(content, lines)`` of a hyperparameter YAML: its top-level mapping (env id -> entry) and
    the line of each key path; ParameterError naming the file (and line) when it cannot be read,
    does not parse, or is not a mapping of mappings."""
    yaml = _yaml()
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(f"hyperparameter file {str(path)!r} cannot be read: {exc.strerror or exc}", name="hyperparams") from None
    try:
        content = yaml.safe_load(text)
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else str(path)
        problem = getattr(exc, "problem", None) or str(exc)
        raise ParameterError(f"hyperparameter file {where}: not valid YAML: {problem}", name="hyperparams") from None
    lines: dict[tuple[str, ...], int] = {}
    _lines(node, lines)
    if content is None:
        content = {}
    if not isinstance(content, dict):
        raise ParameterError(f"hyperparameter file {path}: expected a mapping of env ids to entries, got {type(content).__name__}", name="hyperparams")
    for env_id, value in content.items():
        if not isinstance(value, dict):
            raise ParameterError(
                f"hyperparameter file {path}:{lines.get((str(env_id),), '?')}: the entry of {env_id!r} must be a mapping, got {type(value).__name__}",
                name="hyperparams",
            )
    return content, lines


def library(entry_: Mapping[str, Any]) -> str:
    """The library an entry trains with (its ``library`` key, else :data:`DEFAULT_LIBRARY`)."""
    return entry_.get("library", DEFAULT_LIBRARY)


def _algo_params(algo: str, library_: str = DEFAULT_LIBRARY) -> set[str] | None:
    """The constructor's keyword arguments (None when the library is not installed: then
    unchecked here, the constructor refuses them)."""
    import importlib

    try:
        module = importlib.import_module(LIBRARIES[library_].module)
    except ImportError:
        return None
    params = inspect.signature(getattr(module, ALGOS[algo]).__init__).parameters
    return {p for p in params if p not in ("self", "policy", "env", "_init_setup_model")}


def check_entry(
    algo: str,
    env_id: str,
    entry_: Mapping[str, Any],
    where: str,
    lines: Mapping[tuple[str, ...], int] | None = None,
    *,
    library_: str | None = None,
) -> None:
    """Refuses a key the algorithm does not take (or a malformed ``normalize`` / ``policy`` /
    ``library``), naming it, with its file and line when ``lines`` has them. ``library_``: the
    library whose keyword arguments the keys are checked against (default the entry's own)."""
    lines = lines or {}

    def refuse(key: tuple[str, ...], message: str, valid: str | None = None) -> None:
        line = lines.get((env_id, *key))
        raise ParameterError(f"{where}{f':{line}' if line else ''}: {env_id} ({algo}): {message}", name=".".join(key), valid=valid)

    libraries = BY_NAME[algo].libraries
    if "library" in entry_ and entry_["library"] not in libraries:
        refuse(("library",), f"library {entry_['library']!r}: {algo} trains with {', '.join(libraries)}", ", ".join(libraries))
    library_ = library_ if library_ is not None else library(entry_)
    params = _algo_params(algo, library_) if library_ in libraries else None
    for key in entry_:
        if key in MORPHENV_KEYS or params is None or key in params:
            continue
        refuse(
            (key,),
            f"unknown hyperparameter {key!r}: valid keys are {', '.join(MORPHENV_KEYS)} and {LIBRARIES[library_].module}.{ALGOS[algo]}'s keyword arguments",
        )
    if entry_.get("policy", "MlpPolicy") != "MlpPolicy":
        refuse(("policy",), f"policy {entry_['policy']!r}: only MlpPolicy", "MlpPolicy")
    normalize = entry_.get("normalize", False)
    if isinstance(normalize, dict):
        for key in normalize:
            if key not in NORMALIZE_KEYS:
                refuse(("normalize", str(key)), f"unknown VecNormalize key {key!r}: valid keys are {', '.join(NORMALIZE_KEYS)}", ", ".join(NORMALIZE_KEYS))
    elif not isinstance(normalize, bool):
        refuse(("normalize",), f"normalize must be true, false or a mapping of VecNormalize kwargs, got {normalize!r}")
    if "action_noise" in entry_ and algo == "ppo":
        refuse(("action_noise",), "action_noise applies to sac and td3, not ppo")
    for key in PPO_ONLY_KEYS:
        if key in entry_ and (algo != "ppo" or library_ != DEFAULT_LIBRARY):
            refuse((key,), f"{key} applies to ppo ({DEFAULT_LIBRARY}) only")
    if "zero_init_action" in entry_ and not isinstance(entry_["zero_init_action"], bool):
        refuse(("zero_init_action",), f"zero_init_action must be true or false, got {entry_['zero_init_action']!r}", "true, false")
    if "privileged" in entry_ and not isinstance(entry_["privileged"], bool):
        refuse(("privileged",), f"privileged must be true or false, got {entry_['privileged']!r}", "true, false")
    warmup = entry_.get("critic_warmup_steps", 0)
    if isinstance(warmup, float) and warmup.is_integer():  # YAML's 1.0e+5
        warmup = int(warmup)
    if not isinstance(warmup, int) or isinstance(warmup, bool) or warmup < 0:
        refuse(("critic_warmup_steps",), f"critic_warmup_steps must be an integer >= 0, got {warmup!r}", ">= 0")
    if not isinstance(entry_.get("env_kwargs", {}), dict):
        refuse(("env_kwargs",), f"env_kwargs must be a mapping, got {entry_['env_kwargs']!r}")
    policy_kwargs = entry_.get("policy_kwargs", {})
    if not isinstance(policy_kwargs, dict):
        refuse(("policy_kwargs",), f"policy_kwargs must be a mapping, got {policy_kwargs!r}")
    activation = policy_kwargs.get("activation_fn")
    if activation is not None and activation not in ACTIVATIONS:
        refuse(("policy_kwargs", "activation_fn"), f"unknown activation_fn {activation!r}: valid names are {', '.join(ACTIVATIONS)}", ", ".join(ACTIVATIONS))


def entry(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The entry of ``env_id`` in ``path`` (default: the shipped file of ``algo``), checked;
    ``{}`` when the file has none for that env. A v3 id without an entry of its own takes its
    v2 id's (:data:`morphenv.envs.V2_OF`: the versions differ only in the observation)."""
    from morphenv.envs import ALL_ENV_IDS, V2_OF

    _check_algo(algo)
    path = Path(path) if path is not None else shipped_file(algo)
    content, lines = load_file(path)
    for key in content:
        if key not in ALL_ENV_IDS:
            raise ParameterError(
                f"hyperparameter file {path}:{lines.get((str(key),), '?')}: unknown env id {key!r}: valid ids are {', '.join(ALL_ENV_IDS)}",
                name="env_id",
                valid=", ".join(ALL_ENV_IDS),
            )
    key = env_id if env_id in content else V2_OF.get(env_id, env_id)
    found = dict(content.get(key) or {})
    check_entry(algo, env_id, found, str(path), lines)
    return found


def split(hyperparams: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(morphenv keys, algorithm kwargs)`` of a merged entry, ``activation_fn`` still a name."""
    own = {k: v for k, v in hyperparams.items() if k in MORPHENV_KEYS}
    return own, {k: v for k, v in hyperparams.items() if k not in MORPHENV_KEYS}


def with_objects(algo_kwargs: Mapping[str, Any], library_: str = DEFAULT_LIBRARY) -> dict[str, Any]:
    """``algo_kwargs`` with ``policy_kwargs.activation_fn`` as the object it names in ``library_``:
    the torch module (sb3) or the flax.linen function (sbx)."""
    out = dict(algo_kwargs)
    policy_kwargs = dict(out.get("policy_kwargs") or {})
    name = policy_kwargs.get("activation_fn")
    if isinstance(name, str):
        if library_ == "sbx":
            import flax.linen

            policy_kwargs["activation_fn"] = getattr(flax.linen, name)
        else:
            import torch

            policy_kwargs["activation_fn"] = getattr(torch.nn, ACTIVATIONS[name])
        out["policy_kwargs"] = policy_kwargs
    return out
