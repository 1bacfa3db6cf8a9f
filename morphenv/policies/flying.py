""":func:`fly`: the one batched rollout. Scoring (:func:`morphenv.scoring.score_suites`,
:func:`morphenv.rollout.evaluate`), the robustness study and the constant-action search fly
policies through it, so a policy meets every evaluator the same way."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from morphenv import _core
from morphenv.envs import core_config, resolve_env_id

__all__ = ["fly", "make_batch"]

#: ``(env_kwargs, reset seeds)``: one batch of sub-envs, sub-env ``i`` reset with ``seeds[i]``.
Group = tuple[Mapping[str, Any], Sequence[int]]


def make_batch(env_id: str, env_kwargs: Mapping[str, Any], num_envs: int, threads: int = 0) -> Any:
    """The Rust batch of ``num_envs`` sub-envs of ``env_id`` that :func:`fly` steps (autoreset
    ``same_step``: an ended sub-env's next observation is its next episode's first)."""
    return _core.EnvBatch(core_config(env_id, **env_kwargs), num_envs=num_envs, threads=threads, autoreset="same_step")


def fly(
    policy: Any,
    groups: Sequence[Group],
    *,
    env_id: str | None = None,
    deterministic: bool = True,
    threads: int = 0,
    before_step: Callable[[Sequence[Any], Sequence[np.ndarray]], None] | None = None,
    extra: Callable[[Any, int], Mapping[str, Any]] | None = None,
) -> list[list[dict[str, Any]]]:
    """Flies ``policy`` for one episode per seed of each group ``(env_kwargs, seeds)`` of its env.

    Every group is one Rust ``EnvBatch``; all step together, one ``predict`` per env step on
    every group's observations at once (a fixed batch, whose shape is the env's observation
    space), each batch stepped in one call. The policy's recurrent ``state`` (SB3's
    ``predict(obs, state, episode_start, deterministic) -> (actions, state)``) is threaded from
    step to step, and ``episode_start`` is True for a sub-env whose episode begins (every one
    at the first step), which is where a recurrent policy resets its state. A group whose
    episodes have all ended is no longer stepped; the rows of ended sub-envs are still predicted
    on (the batch stays fixed) and never flown. A policy (or a Policy's ``policy``) with
    ``observe_conditions`` is handed every sub-env's hidden conditions (``batch.conditions()``, in
    its rows' order) once, after the reset: :class:`morphenv.privileged.PrivilegedPolicy`.

    Args:
        policy: a :class:`~morphenv.policies.Policy`, or any object with ``predict``.
        groups: ``[(env_kwargs, seeds), ...]``.
        env_id: the env (default ``policy.env_id``).
        deterministic: passed to ``predict``.
        threads: threads of each batch (0: all cores).
        before_step: ``before_step(batches, done)``, called before every env step with the
            batches and per group the mask of its sub-envs whose episode has ended (e.g. to read
            ``batch.attitude_errors()``).
        extra: ``extra(batch, i) -> {key: value}``, merged into the record of sub-env ``i``
            of ``batch`` when its episode ends (e.g. ``batch.episode_lengths()[i]``).

    Returns:
        Per group, per seed an episode record: ``seed``, ``ase``, ``atae``, ``tec``,
        ``termination`` (``"none"`` at the time limit), ``diverged``, ``length`` (env steps),
        ``return``, and ``extra``'s keys.
    """
    env_id = resolve_env_id(env_id if env_id is not None else policy.env_id)
    batches = [make_batch(env_id, kwargs, len(seeds), threads) for kwargs, seeds in groups]
    bounds = np.cumsum([0, *(len(seeds) for _, seeds in groups)]).tolist()  # Python ints: cheaper slicing per step
    total = int(bounds[-1])
    obs = np.empty((total, *_obs_shape(batches[0])), dtype=np.float32) if batches else np.empty((0, 0), dtype=np.float32)
    for g, (batch, (_, seeds)) in enumerate(zip(batches, groups, strict=True)):
        obs[bounds[g] : bounds[g + 1]] = batch.reset_each([int(s) for s in seeds])
    # A privileged policy (morphenv.privileged) observes each episode's hidden conditions too;
    # a sub-env flies one episode here, so they are read once, at reset.
    observe = getattr(policy, "observe_conditions", None) or getattr(getattr(policy, "policy", None), "observe_conditions", None)
    if observe is not None:
        observe([c for batch in batches for c in batch.conditions()])
    act_shape = (total, *_act_shape(batches[0])) if batches else (0, 0)
    starts = np.ones(total, dtype=bool)
    done = np.zeros(total, dtype=bool)
    # Views into ``done`` (live as it changes), made once: the hot loop allocates nothing per group
    # beyond what the batch returns, which matters with hundreds of one-run groups.
    done_of = [done[bounds[g] : bounds[g + 1]] for g in range(len(batches))]
    records: list[dict[str, Any] | None] = [None] * total
    flying = list(range(len(batches)))  # groups with an episode still running
    state = None
    steps = 0
    while flying:
        if before_step is not None:
            before_step(batches, done_of)
        actions, state = policy.predict(obs, state=state, episode_start=starts, deterministic=deterministic)
        actions = np.asarray(actions, dtype=np.float32).reshape(act_shape)
        if starts.any():
            starts[:] = False
        steps += 1
        finished = []
        for g in flying:
            batch, lo, hi = batches[g], bounds[g], bounds[g + 1]
            o, _, term, trunc = batch.step(actions[lo:hi])
            obs[lo:hi] = o
            if not (np.count_nonzero(term) or np.count_nonzero(trunc)):  # (cheaper than any() on small arrays)
                continue
            ended = term | trunc
            was_done = done_of[g]
            first = np.flatnonzero(ended & ~was_done)
            if first.size:
                indices, returns = batch.episode_indices(), batch.episode_returns()
                reasons = dict(zip(np.flatnonzero(ended).tolist(), batch.terminations(), strict=True))
                for i in first.tolist():
                    ase, atae, tec = (float(v) for v in indices[i])
                    records[lo + i] = {
                        "seed": int(groups[g][1][i]),
                        "ase": ase,
                        "atae": atae,
                        "tec": tec,
                        "termination": reasons[i],
                        "diverged": bool(term[i]),
                        "length": steps,  # every sub-env started at step 0: its first end is at this step
                        "return": float(returns[i]),
                        **(extra(batch, i) if extra is not None else {}),
                    }
            starts[lo:hi] = ended
            was_done |= ended
            if was_done.all():
                finished.append(g)
        if finished:
            flying = [g for g in flying if g not in finished]
    return [records[bounds[g] : bounds[g + 1]] for g in range(len(groups))]  # type: ignore[misc]


def _obs_shape(batch: Any) -> tuple[int, ...]:
    return (int(batch.obs_dim),)


def _act_shape(batch: Any) -> tuple[int, ...]:
    return (int(batch.act_dim),)
