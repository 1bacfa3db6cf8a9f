"""Scores any policy with the paper's indices, next to MMFAC and PD-MFAC: ``morphenv eval --policy``.

>>> from morphenv.evaluate import evaluate, format_report
>>> result = evaluate("runs/ppo/model.zip")             # doctest: +SKIP
>>> print(format_report(result))                         # doctest: +SKIP
>>> evaluate("mmfac")["sets"][0]["scores"]["policy"]    # doctest: +SKIP

A policy is an SB3 model ``.zip`` (or the directory ``morphenv train`` wrote), one of the baselines
``"mmfac"`` / ``"pd-mfac"`` (:mod:`morphenv.baselines`), or any object with SB3's
``predict(obs, state, episode_start, deterministic)``. It is flown on three fixed sets:

=================== =====================================================================
set                 episodes
=================== =====================================================================
``paper case 1``    the paper's scenario, no disturbance (1 episode, 36 s, seed 0)
``paper case 2``    the paper's scenario with the eq. 43 disturbance (1 episode, seed 0)
``held-out random`` :data:`HELD_OUT_EPISODES` = 20 randomised scenarios (default ranges),
                    episode ``i`` reset with seed :data:`HELD_OUT_SEED` + ``i`` = 10 000 + i
=================== =====================================================================

each through the policy's env (``Torque-v0``, ``GainTuning-v0`` or ``Residual-v0``), and MMFAC and
PD-MFAC through ``Torque-v0`` on the very same scenarios (a sub-env's scenario depends only on its
seed and episode length, not on the env kind). Every episode is the default 36 s; of the policy's
training env kwargs only those that change the vehicle, the sensors or the action's meaning
(:data:`CARRIED_KWARGS`) carry over, so every policy meets the same benchmark. Each set is flown as one
batch (one ``predict`` per step for all its episodes), so a paper case's score does not depend on
the size of the random set. ``morphenv train`` validates on seeds :data:`VALIDATION_SEED` + i (20 000 + i), disjoint from the held-out set.

Per set and controller (:func:`summarize`): the mean ASE (rad^2), ATAE (rad) and TEC (rad) over
the episodes that completed, the failure rate (the fraction of episodes that diverged, i.e.
terminated before the time limit) and the worst-decile ASE (the mean ASE of the worst
``ceil(n / 10)`` episodes, a diverged one counting as infinite), plus the per-episode records (a
diverged episode's indices run up to its divergence). In JSON (``morphenv eval --json``) NaN (no
episode completed) and infinity become ``null``.
"""

from __future__ import annotations

import json
import math
import textwrap
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from morphenv import _core
from morphenv.baselines import BASELINES, LABELS, _ControllerPolicy, make_baseline
from morphenv.envs import ENV_IDS, core_config
from morphenv.errors import ParameterError

__all__ = [
    "CARRIED_KWARGS",
    "HELD_OUT_EPISODES",
    "HELD_OUT_SEED",
    "LoadedPolicy",
    "VALIDATION_SEED",
    "evaluate",
    "format_report",
    "load_policy",
    "resolve_env_id",
    "rollout",
    "summarize",
]

#: First seed of the held-out randomised set: episode ``i`` is reset with ``HELD_OUT_SEED + i``.
HELD_OUT_SEED = 10_000
#: Number of episodes of the held-out randomised set.
HELD_OUT_EPISODES = 20
#: First seed of the validation set ``morphenv train`` evaluates on (disjoint from the held-out set).
VALIDATION_SEED = 20_000
#: Seed of the paper-scenario episodes (noise-free unless ``sensor_noise`` is set).
PAPER_SEED = 0
#: Env kwargs a policy's training config passes on to its evaluation (the rest define the episodes).
CARRIED_KWARGS = ("actuator", "decision_interval", "residual_limit", "sensor_noise", "delay_steps", "reward_weights")
#: SB3 algorithms :func:`load_policy` recognises, by the name ``morphenv train`` records.
ALGOS = {"ppo": "PPO", "sac": "SAC", "td3": "TD3", "a2c": "A2C", "ddpg": "DDPG"}

_KIND_ONLY = {"actuator": "torque", "decision_interval": "gain_tuning", "residual_limit": "residual"}


class LoadedPolicy:
    """A policy ready to fly: ``policy`` (has ``predict``), its ``env_id``, a display ``label``,
    the training ``env_kwargs`` (from ``config.json``, else ``{}``) and ``source`` (path or name)."""

    def __init__(self, policy: Any, env_id: str, label: str, env_kwargs: Mapping[str, Any] | None = None, source: str | None = None, algo: str | None = None) -> None:
        self.policy = policy
        self.env_id = env_id
        self.label = label
        self.env_kwargs = dict(env_kwargs or {})
        self.source = source
        self.algo = algo

    def __repr__(self) -> str:
        return f"LoadedPolicy({self.label!r}, env_id={self.env_id!r})"


# --------------------------------------------------------------------------------------------
# loading


def _env_id_for_action_dim(dim: int) -> str | None:
    return {12: "morphenv/GainTuning-v0", 3: "morphenv/Torque-v0"}.get(int(dim))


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


def load_policy(policy: Any, env_id: str | None = None, device: str = "cpu") -> LoadedPolicy:
    """Resolves ``policy`` (a baseline name, an SB3 model path or directory, or an object with
    ``predict``) into a :class:`LoadedPolicy`.

    The env id comes from ``env_id`` if given, else from the ``config.json`` that ``morphenv train``
    wrote beside the model, else from the action space (12 values: GainTuning-v0, 3: Torque-v0; a
    Residual-v0 model without its config needs ``env_id``). The SB3 algorithm comes from the
    config, else from the zip's policy class. Needs stable-baselines3 for a model path.
    """
    if env_id is not None:
        env_id = resolve_env_id(env_id)
    if isinstance(policy, str) and policy.lower().replace("_", "-") in BASELINES:
        name = policy.lower().replace("_", "-")
        if env_id not in (None, "morphenv/Torque-v0"):
            raise ParameterError(f"the {name} baseline flies morphenv/Torque-v0, not {env_id}")
        return LoadedPolicy(make_baseline(name), "morphenv/Torque-v0", LABELS[name], source=name, algo=name)
    if isinstance(policy, (str, Path)):
        model_path, config_path = _model_files(Path(policy))
        config: dict[str, Any] = {}
        if config_path is not None:
            try:
                config = json.loads(config_path.read_text())
            except (OSError, ValueError) as exc:
                raise ParameterError(f"cannot read {config_path}: {exc}") from None
        algo = str(config.get("algo") or _zip_algo(model_path) or "")
        if algo not in ALGOS:
            raise ParameterError(f"cannot tell which SB3 algorithm saved {model_path}: give a config.json with \"algo\" (one of {', '.join(ALGOS)})")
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
        return LoadedPolicy(model, env_id, ALGOS[algo], env_kwargs=train_kwargs, source=str(model_path), algo=algo)
    if not hasattr(policy, "predict"):
        raise ParameterError(f"a policy must be a baseline name ({', '.join(BASELINES)}), an SB3 model path, or have predict(); got {policy!r}")
    if env_id is None:
        env_id = getattr(policy, "env_id", None)
        env_id = resolve_env_id(env_id) if isinstance(env_id, str) else None
    if env_id is None and getattr(policy, "action_space", None) is not None:
        env_id = _env_id_for_action_dim(policy.action_space.shape[0])
    if env_id is None:
        raise ParameterError(f"cannot tell which env {policy!r} flies: pass env_id")
    return LoadedPolicy(policy, env_id, getattr(policy, "label", None) or type(policy).__name__, source=repr(policy))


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


def _check_spaces(model: Any, env_id: str | None, path: Path) -> None:
    if env_id is None:
        raise ParameterError(f"cannot tell which env {path} was trained on (action shape {model.action_space.shape}): pass --env")
    act_dim = _core.Env(core_config(ENV_IDS[env_id][0])).act_dim
    if tuple(model.observation_space.shape) != (_core.OBS_DIM,) or tuple(model.action_space.shape) != (act_dim,):
        raise ParameterError(
            f"{path} has observation shape {model.observation_space.shape} and action shape {model.action_space.shape}; "
            f"{env_id} has ({_core.OBS_DIM},) and ({act_dim},)"
        )


# --------------------------------------------------------------------------------------------
# rolling out


def rollout(policy: Any, env_id: str, groups: Sequence[tuple[Mapping[str, Any], Sequence[int]]], deterministic: bool = True, threads: int = 0) -> list[list[dict[str, Any]]]:
    """Flies ``policy`` for one episode per seed of each group ``(env_kwargs, seeds)``.

    All groups step together (one ``predict`` on every group's observations at once, so a
    stateful policy sees a fixed batch), each group in one Rust ``EnvBatch`` whose sub-env ``i``
    is reset with ``seeds[i]``. Returns per group a list of episode records: ``seed``, ``ase``,
    ``atae``, ``tec``, ``termination`` (``"none"`` at the time limit), ``diverged``, ``length``
    (env steps) and ``return``.
    """
    kind = ENV_IDS[env_id][0]
    batches = []
    for kwargs, seeds in groups:
        batch = _core.EnvBatch(core_config(kind, **kwargs), num_envs=len(seeds), threads=threads, autoreset="same_step")
        batches.append((batch, batch.reset_each([int(s) for s in seeds])))
    sizes = [len(s) for _, s in groups]
    bounds = np.cumsum([0, *sizes])
    total = int(bounds[-1])
    obs = np.concatenate([o for _, o in batches])
    starts = np.ones(total, dtype=bool)
    lengths = np.zeros(total, dtype=np.int64)
    done = np.zeros(total, dtype=bool)
    records: list[dict[str, Any] | None] = [None] * total
    if isinstance(policy, _ControllerPolicy):
        policy.reset()  # (episode_start resets it too; this also frees a previous batch)
    while not done.all():
        actions, _ = policy.predict(obs, episode_start=starts, deterministic=deterministic)
        actions = np.asarray(actions, dtype=np.float32).reshape(total, -1)
        new_obs = []
        ended_now = np.zeros(total, dtype=bool)
        for g, (batch, _) in enumerate(batches):
            lo, hi = bounds[g], bounds[g + 1]
            o, _, term, trunc = batch.step(actions[lo:hi])
            new_obs.append(o)
            ended = term | trunc
            lengths[lo:hi] += ~done[lo:hi]
            first = np.flatnonzero(ended & ~done[lo:hi])
            if first.size:
                indices, returns = batch.episode_indices(), batch.episode_returns()
                reasons = dict(zip(np.flatnonzero(ended).tolist(), batch.terminations()))
                for i in first.tolist():
                    ase, atae, tec = (float(v) for v in indices[i])
                    records[lo + i] = {
                        "seed": int(groups[g][1][i]),
                        "ase": ase,
                        "atae": atae,
                        "tec": tec,
                        "termination": reasons[i],
                        "diverged": bool(term[i]),
                        "length": int(lengths[lo + i]),
                        "return": float(returns[i]),
                    }
            ended_now[lo:hi] = ended
        done |= ended_now
        starts = ended_now
        obs = np.concatenate(new_obs)
    return [records[bounds[g] : bounds[g + 1]] for g in range(len(groups))]  # type: ignore[misc]


def summarize(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Scores of a set of episode records (see the module docs).

    ``ase``, ``atae``, ``tec``: means over the episodes that did not diverge (NaN when all did: a
    diverged episode's indices are those of a vehicle tumbling out of its envelope, not a score);
    ``failures`` and ``failure_rate``: diverged episodes; ``worst_decile_ase``: the mean ASE of the
    worst ``ceil(n / 10)`` episodes, a diverged episode counting as infinitely bad (so it is
    ``inf`` once 10 % of the episodes diverge); ``mean_return`` over all episodes.
    """
    n = len(records)
    if n == 0:
        raise ParameterError("no episodes to summarize")
    ok = [r for r in records if not r["diverged"]]
    mean = (lambda key: float(np.mean([r[key] for r in ok]))) if ok else (lambda key: math.nan)
    ase = np.array([math.inf if r["diverged"] else r["ase"] for r in records], dtype=np.float64)
    worst = int(math.ceil(n / 10))
    return {
        "episodes": n,
        "ase": mean("ase"),
        "atae": mean("atae"),
        "tec": mean("tec"),
        "failures": n - len(ok),
        "failure_rate": (n - len(ok)) / n,
        "worst_decile_ase": float(np.sort(ase)[::-1][:worst].mean()),
        "mean_return": float(np.mean([r["return"] for r in records])),
    }


# --------------------------------------------------------------------------------------------
# the evaluation


def eval_kwargs(env_id: str, train_kwargs: Mapping[str, Any] | None = None, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The env kwargs a policy is evaluated with: :data:`CARRIED_KWARGS` of its training kwargs
    that apply to ``env_id``, then ``overrides`` (which may set anything, e.g. ``randomization``)."""
    kind = ENV_IDS[env_id][0]
    out = {k: v for k, v in (train_kwargs or {}).items() if k in CARRIED_KWARGS and _KIND_ONLY.get(k, kind) == kind}
    out.update(overrides or {})
    for key in ("scenario", "case"):
        if key in out:
            raise ParameterError(f"{key!r} is set by the evaluation sets (the paper's cases and the randomised held-out set); leave it out")
    core_config(kind, **out)  # validates
    return out


def _torque_kwargs(env_id: str, kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Torque-v0 kwargs flying the same scenarios as ``kwargs`` of ``env_id``: the common keys,
    with the episode length in control steps (a GainTuning step is ``decision_interval`` of them)."""
    kind = ENV_IDS[env_id][0]
    out = {k: v for k, v in kwargs.items() if k not in ("decision_interval", "residual_limit")}
    if kind == "gain_tuning":
        steps = core_config(kind, **kwargs)["episode_steps"]
        out["max_episode_steps"] = steps
    elif "max_episode_steps" not in out:
        out["max_episode_steps"] = ENV_IDS[env_id][1]
    return out


def evaluation_sets(kwargs: Mapping[str, Any], episodes: int = HELD_OUT_EPISODES, seed: int = HELD_OUT_SEED, paper: bool = True) -> list[dict[str, Any]]:
    """The sets of :func:`evaluate`: ``name``, ``kwargs`` (env kwargs) and ``seeds``."""
    sets = []
    if paper:
        for case in (1, 2):
            sets.append({"name": f"paper case {case}", "key": f"paper_case{case}", "kwargs": {**kwargs, "scenario": "paper", "case": case}, "seeds": [PAPER_SEED]})
    if episodes > 0:
        sets.append({"name": "held-out random", "key": "random", "kwargs": {**kwargs, "scenario": "random"}, "seeds": [seed + i for i in range(episodes)]})
    return sets


def evaluate(
    policy: Any,
    env_id: str | None = None,
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    episodes: int = HELD_OUT_EPISODES,
    seed: int = HELD_OUT_SEED,
    baselines: Sequence[str] = ("pd-mfac", "mmfac"),
    deterministic: bool = True,
    device: str = "cpu",
) -> dict[str, Any]:
    """Scores ``policy`` (see :func:`load_policy`) on the paper's two cases and the held-out
    randomised set, beside the ``baselines`` on the same scenarios.

    Args:
        policy: a baseline name, an SB3 model path or ``morphenv train`` directory, a
            :class:`LoadedPolicy`, or an object with ``predict``.
        env_id: the env the policy flies (default: detected, see :func:`load_policy`).
        env_kwargs: overrides of the evaluation env kwargs (see :func:`eval_kwargs`).
        episodes: size of the held-out randomised set (default 20; 0 skips it).
        seed: its first seed (default :data:`HELD_OUT_SEED`).
        baselines: the baselines to score beside it (``()`` for none).
        deterministic: passed to ``predict``.

    Returns:
        A JSON-serialisable dict: ``policy`` (label), ``source``, ``algo``, ``env_id``,
        ``env_kwargs`` (as evaluated), ``held_out`` (``{"seed", "episodes"}``), ``controllers``
        (row order: the baselines, then ``"policy"``), ``labels`` and ``sets``: per set ``name``,
        ``key``, ``seeds`` and ``scores`` (``{controller: summary + "records"}``, see
        :func:`summarize`).
    """
    loaded = policy if isinstance(policy, LoadedPolicy) else load_policy(policy, env_id=env_id, device=device)
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 0:
        raise ParameterError(f"episodes must be an int >= 0, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be an int >= 0, got {seed!r}")
    for b in baselines:
        if b not in BASELINES:
            raise ParameterError(f"unknown baseline {b!r}: valid baselines are {', '.join(BASELINES)}")
    kwargs = eval_kwargs(loaded.env_id, loaded.env_kwargs, env_kwargs)
    sets = evaluation_sets(kwargs, episodes=int(episodes), seed=int(seed))
    scores: list[dict[str, Any]] = [{} for _ in sets]

    runs = [("policy", loaded.policy, loaded.env_id, [(s["kwargs"], s["seeds"]) for s in sets])]
    for b in baselines:
        runs.append((b, make_baseline(b), "morphenv/Torque-v0", [(_torque_kwargs(loaded.env_id, s["kwargs"]), s["seeds"]) for s in sets]))
    for name, pol, run_env, groups in runs:
        # One batch per set: a paper case's score does not depend on the size of the random set
        # (a neural policy's float rounding can depend on its batch size, at the 1e-10 level).
        for j, group in enumerate(groups):
            (records,) = rollout(pol, run_env, [group], deterministic=deterministic)
            scores[j][name] = {**summarize(records), "records": records}

    controllers = [*baselines, "policy"]
    labels = {**{b: LABELS[b] for b in baselines}, "policy": loaded.label}
    return {
        "command": "eval",
        "policy": loaded.label,
        "source": loaded.source,
        "algo": loaded.algo,
        "env_id": loaded.env_id,
        "env_kwargs": kwargs,
        "held_out": {"seed": int(seed), "episodes": int(episodes)},
        "controllers": controllers,
        "labels": labels,
        "sets": [{"name": s["name"], "key": s["key"], "seeds": s["seeds"], "scores": scores[j]} for j, s in enumerate(sets)],
        "version": _core.__version__,
    }


# --------------------------------------------------------------------------------------------
# the report


def _fmt(v: float | None, spec: str) -> str:
    if v is None or math.isnan(v):
        return "n/a"
    return "diverged" if math.isinf(v) else format(v, spec)


def format_report(result: Mapping[str, Any]) -> str:
    """The text report of ``morphenv eval --policy``: a Table 6-shaped block per set (rows: the
    baselines, then the policy), with failure rate and worst-decile ASE."""
    lines = [
        f"morphenv eval --policy {result['source']}: {result['policy']} on {result['env_id']}"
        + (f", env kwargs {json.dumps(result['env_kwargs'], sort_keys=True)}" if result["env_kwargs"] else ""),
        "Baselines fly morphenv/Torque-v0 on the same scenarios. Vehicle: paper-surrogate (docs/vehicle.md), "
        "a calibrated surrogate, not the paper's data.",
        "",
    ]
    held = result["held_out"]
    label_w = max(12, *(len(v) for v in result["labels"].values()))
    head = (
        f"{'set':<24} {'controller':<{label_w}} | {'ASE (rad^2)':>12} {'ATAE (rad)':>11} {'TEC (rad)':>10}"
        f" | {'failed':>8} {'worst-10% ASE':>14}"
    )
    lines += [head, "-" * len(head)]
    for s in result["sets"]:
        name = s["name"]
        if s["key"] == "random":
            name = f"{name} ({len(s['seeds'])})"
        for j, c in enumerate(result["controllers"]):
            sc = s["scores"][c]
            label = result["labels"][c] + (" *" if c == "policy" else "")
            failed = f"{sc['failures']}/{sc['episodes']}"
            lines.append(
                f"{name if j == 0 else '':<24} {label:<{label_w}} | {_fmt(sc['ase'], '.6f'):>12} {_fmt(sc['atae'], '.3f'):>11}"
                f" {_fmt(sc['tec'], '.4f'):>10} | {failed:>8} {_fmt(sc['worst_decile_ase'], '.6f'):>14}"
            )
    lines.append("")
    notes = [
        "* the policy.  ASE, ATAE, TEC: means over the episodes that did not diverge (n/a: none did); failed = "
        "diverged episodes; worst-10% ASE: mean ASE of the worst ceil(n/10) episodes, 'diverged' when one of them did."
    ]
    if held["episodes"]:
        notes.append(
            f"held-out random: {held['episodes']} randomised scenarios, episode i reset with seed "
            f"{held['seed']} + i ({held['seed']}-{held['seed'] + held['episodes'] - 1}); paper cases: seed {PAPER_SEED}."
        )
    for note in notes:
        lines += textwrap.wrap(note, width=100, subsequent_indent="  ")
    return "\n".join(lines)
