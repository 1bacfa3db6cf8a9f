"""Flies policies over sets of episodes: :func:`rollout`, the benchmark sets, and
:func:`evaluate`, which scores a policy beside MMFAC and PD-MFAC (``morphenv score``).

>>> from morphenv.report import format_report
>>> from morphenv.rollout import evaluate
>>> result = evaluate("runs/ppo/model.zip")             # doctest: +SKIP
>>> print(format_report(result))                         # doctest: +SKIP
>>> evaluate("mmfac")["sets"][0]["scores"]["policy"]    # doctest: +SKIP

A policy is anything :func:`morphenv.policies.resolve` takes (an SB3 model ``.zip`` or the
directory ``morphenv train`` wrote, ``"mmfac"`` / ``"pd-mfac"``, a gains preset or file, an object
with SB3's ``predict``, or a kind a registered loader adds); a baseline, any controller spec
(:func:`morphenv.policies.resolve_baseline`). It is flown on three fixed sets:

=================== =====================================================================
set                 episodes
=================== =====================================================================
``paper case 1``    the paper's scenario, no disturbance (1 episode, 36 s, seed 0)
``paper case 2``    the paper's scenario with the eq. 43 disturbance (1 episode, seed 0)
``held-out random`` :data:`HELD_OUT_EPISODES` = 20 randomised scenarios (default ranges),
                    episode ``i`` reset with seed :data:`HELD_OUT_SEED` + ``i``: ``test-v0``'s
                    first seeds (the held-out test range of :data:`morphenv.suites.SEED_RANGES`)
=================== =====================================================================

each through the policy's env (``Torque-v2``, ``GainTuning-v2`` or ``Residual-v2``), and MMFAC and
PD-MFAC through ``Torque-v2`` on the very same scenarios (a sub-env's scenario depends only on its
seed and episode length, not on the env kind). Every episode is the default 36 s; of the policy's
training env kwargs only those that change the vehicle, the sensors or the action's meaning
(:data:`CARRIED_KWARGS`) carry over, so every policy meets the same benchmark. Each set is flown as one
batch (one ``predict`` per step for all its episodes), so a paper case's score does not depend on
the size of the random set. ``morphenv train`` validates on ``val-v0``'s first scenarios
(:func:`morphenv.train.validation_suite`); :data:`VALIDATION_SEED` is where it validated before
(20 000 + i, inside ``train-v0``), kept for old learning curves.

Per set and controller the scores are :func:`morphenv.statistics.summarize`'s, plus the
per-episode records (a diverged episode's indices run up to its divergence).

``morphenv score --episodes N`` no longer flies these sets: it scores the paper's cases and the
first N scenarios of ``test-v0`` through :func:`morphenv.scoring.score_suites`
(:func:`morphenv.scoring.held_out_suites`), with confidence intervals; these sets were seeded
10 000 + i, inside ``train-v0``, until they moved to the test range too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from morphenv import _core
from morphenv._checks import check_int
from morphenv.baselines import make_baseline
from morphenv.envs import ALL_ENV_IDS, core_config, env_info
from morphenv.errors import ParameterError
from morphenv.policies import ACTION_KWARGS, fly, resolve, resolve_baseline
from morphenv.statistics import summarize
from morphenv.suites import SEED_RANGES

__all__ = [
    "CARRIED_KWARGS",
    "HELD_OUT_EPISODES",
    "HELD_OUT_SEED",
    "PAPER_SEED",
    "VALIDATION_SEED",
    "eval_kwargs",
    "evaluate",
    "evaluation_sets",
    "rollout",
]

#: First seed of the held-out randomised set: episode ``i`` is reset with ``HELD_OUT_SEED + i``,
#: the first seeds of the test range (``test-v0``'s), never a training or validation seed.
HELD_OUT_SEED = SEED_RANGES["test"].start
#: Number of episodes of the held-out randomised set.
HELD_OUT_EPISODES = 20
#: First seed of the validation set ``morphenv train`` evaluated on before it moved onto ``val-v0``
#: (inside ``train-v0``); old runs' learning curves were flown there.
VALIDATION_SEED = 20_000
#: Seed of the paper-scenario episodes (noise-free unless ``sensor_noise`` is set).
PAPER_SEED = 0
#: Env kwargs a policy's training config passes on to these sets (the rest define the episodes): the
#: action kwargs every evaluator carries (:data:`morphenv.policies.ACTION_KWARGS`) and, since these
#: sets are also ``morphenv train``'s validation in the training conditions, its sensor noise and delay.
CARRIED_KWARGS = (*ACTION_KWARGS, "sensor_noise", "delay_steps")

_KIND_ONLY = {"actuator": "torque", "decision_interval": "gain_tuning", "residual_limit": "residual"}


def rollout(
    policy: Any, env_id: str, groups: Sequence[tuple[Mapping[str, Any], Sequence[int]]], deterministic: bool = True, threads: int = 0
) -> list[list[dict[str, Any]]]:
    """Flies ``policy`` (an object with ``predict``) through ``env_id`` for one episode per seed
    of each group ``(env_kwargs, seeds)``: :func:`morphenv.policies.fly`, which documents the
    batching and the episode records (``seed``, ``ase``, ``atae``, ``tec``, ``termination``,
    ``diverged``, ``length``, ``return``)."""
    return fly(policy, groups, env_id=env_id, deterministic=deterministic, threads=threads)


# --------------------------------------------------------------------------------------------
# the benchmark sets


def eval_kwargs(env_id: str, train_kwargs: Mapping[str, Any] | None = None, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The env kwargs a policy is evaluated with: :data:`CARRIED_KWARGS` of its training kwargs
    that apply to ``env_id``, then ``overrides`` (which may set anything, e.g. ``randomization``)."""
    kind = ALL_ENV_IDS[env_id]
    out = {k: v for k, v in (train_kwargs or {}).items() if k in CARRIED_KWARGS and _KIND_ONLY.get(k, kind) == kind}
    out.update(overrides or {})
    for key in ("scenario", "case"):
        if key in out:
            raise ParameterError(f"{key!r} is set by the evaluation sets (the paper's cases and the randomised held-out set); leave it out")
    core_config(env_id, **out)  # validates, the version's keywords included
    return out


def _torque_kwargs(env_id: str, kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Torque-v2 kwargs flying the same scenarios as ``kwargs`` of ``env_id``: the common keys,
    with the episode length in control steps (a GainTuning step is ``decision_interval`` of them)."""
    kind = ALL_ENV_IDS[env_id]
    # The baselines fly Torque-v2, whose observation (blind, one frame) they never read.
    out = {k: v for k, v in kwargs.items() if k not in ("decision_interval", "residual_limit", "observation", "history")}
    if kind == "gain_tuning":
        # The core says how many control steps the episode and its time limit are.
        info = env_info(kind, **kwargs)
        per_step = info["control_steps_per_env_step"]
        out["episode_steps"] = info["episode_control_steps"]
        if out.get("max_episode_steps") is not None:
            out["max_episode_steps"] = out["max_episode_steps"] * per_step
    return out


def evaluation_sets(kwargs: Mapping[str, Any], episodes: int = HELD_OUT_EPISODES, seed: int = HELD_OUT_SEED, paper: bool = True) -> list[dict[str, Any]]:
    """The sets of :func:`evaluate`: ``name``, ``kwargs`` (env kwargs) and ``seeds``."""
    sets = []
    if paper:
        for case in (1, 2):
            sets.append(
                {"name": f"paper case {case}", "key": f"paper_case{case}", "kwargs": {**kwargs, "scenario": "paper", "case": case}, "seeds": [PAPER_SEED]}
            )
    if episodes > 0:
        sets.append({"name": "held-out random", "key": "random", "kwargs": {**kwargs, "scenario": "random"}, "seeds": [seed + i for i in range(episodes)]})
    return sets


# --------------------------------------------------------------------------------------------
# scoring a policy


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
    """Scores ``policy`` (see :func:`morphenv.policies.resolve`) on the paper's two cases and
    the held-out randomised set, beside the ``baselines`` on the same scenarios.

    Args:
        policy: anything :func:`~morphenv.policies.resolve` takes, or a
            :class:`~morphenv.policies.Policy`.
        env_id: the env the policy flies (default: the loader's choice, e.g. from the model).
        env_kwargs: overrides of the evaluation env kwargs (see :func:`eval_kwargs`).
        episodes: size of the held-out randomised set (default 20; 0 skips it).
        seed: its first seed (default :data:`HELD_OUT_SEED`).
        baselines: the baselines to score beside it: controller specs (:func:`~morphenv.policies.resolve_baseline`; ``()`` for none).
        deterministic: passed to ``predict``.
        device: the torch device an SB3 model is loaded on.

    Returns:
        A JSON-serialisable dict: ``command`` (``"score"``), ``policy`` (label), ``source``,
        ``algo``, ``env_id``, ``env_kwargs`` (as evaluated), ``held_out`` (``{"seed",
        "episodes"}``), ``controllers`` (row order: the baselines, then ``"policy"``), ``labels``,
        ``sets``: per set ``name``, ``key``, ``seeds`` and ``scores`` (``{controller: summary +
        "records"}``, see :func:`morphenv.statistics.summarize`), and ``version``.
    """
    loaded = resolve(policy, env_id=env_id, device=device)
    check_int("episodes", episodes, 0)
    check_int("seed", seed, 0, 2**64 - 1)
    specs = {b: resolve_baseline(b) for b in baselines}
    kwargs = eval_kwargs(loaded.env_id, loaded.env_kwargs, env_kwargs)
    sets = evaluation_sets(kwargs, episodes=int(episodes), seed=int(seed))
    scores: list[dict[str, Any]] = [{} for _ in sets]

    runs = [("policy", loaded.policy, loaded.env_id, [(s["kwargs"], s["seeds"]) for s in sets])]
    for b in baselines:
        runs.append(
            (
                b,
                make_baseline(specs[b].controller, specs[b].gains),
                "morphenv/Torque-v2",
                [(_torque_kwargs(loaded.env_id, s["kwargs"]), s["seeds"]) for s in sets],
            )
        )
    for name, pol, run_env, groups in runs:
        # One batch per set: a paper case's score does not depend on the size of the random set
        # (a neural policy's float rounding can depend on its batch size, at the 1e-10 level).
        for j, group in enumerate(groups):
            (records,) = fly(pol, [group], env_id=run_env, deterministic=deterministic)
            scores[j][name] = {**summarize(records), "records": records}

    controllers = [*baselines, "policy"]
    labels = {**{b: specs[b].label for b in baselines}, "policy": loaded.label}
    return {
        "command": "score",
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
