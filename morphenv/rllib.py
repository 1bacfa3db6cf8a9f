"""RLlib (Ray's RL library, new API stack) as a distributed trainer of morphenv's envs.

>>> from morphenv.rllib import train_rllib
>>> config = train_rllib(timesteps=200_000, seed=0, out="runs/rllib")  # GainTuning, 1 env runner x 8 envs  # doctest: +SKIP

Three pieces (docs/rllib.md has the commands):

- **Env creators for env-runner processes.** RLlib builds its envs in other processes (its env
  runners, maybe on other nodes), where nothing has imported morphenv, so a plain
  ``gym.make("morphenv/...")`` there finds no such namespace. :func:`register_envs` registers,
  with ``ray.tune.register_env``, a creator per id under the plain id (``"morphenv/GainTuning-v2"``)
  that imports morphenv in the process that calls it and builds the env from RLlib's
  ``env_config`` (the env keyword arguments). With ``gym_env_vectorize_mode="VECTOR_ENTRY_POINT"``
  RLlib passes ``num_envs`` to the creator: it then gives :class:`RunnerVectorEnv`, our native
  :class:`~morphenv.vector.MorphVectorEnv` (one Rust call steps all the runner's sub-envs).
  The ``"morphenv:morphenv/..."`` form needs no registration (Gymnasium imports the module).
- :func:`train_rllib`: PPO on those env runners, writing ``out/checkpoint`` (``algo.save_to_path``)
  and ``out/config.json`` (command, versions, timings, env steps/s), seeded.
- A policy loader (``"rllib"`` in :data:`morphenv.policies.REGISTRY`): ``morphenv score --policy
  OUT`` flies the checkpoint's RLModule, its deterministic action the mean of the action
  distribution. It needs no Ray cluster (only ``ray[rllib]`` and torch installed).

Ray, RLlib and torch are imported only where used; ``pip install 'morphenv[rllib]'`` (in its
own virtualenv: RLlib pins ``gymnasium==1.2.2``; ``make setup-rllib``).
"""

from __future__ import annotations

import copy
import functools
import json
import logging
import os
import platform
import shlex
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from morphenv._checks import check_int
from morphenv.algorithms import TRAINED_BY_RLLIB
from morphenv.envs import ALL_ENV_IDS, ENV_CLASSES, env_info, resolve_env_id
from morphenv.errors import MorphenvError, ParameterError
from morphenv.vector import MorphVectorEnv

__all__ = ["ALGOS", "MissingRLlib", "RLlibPolicy", "RunnerVectorEnv", "make_env", "register_envs", "train_rllib"]

#: What ``train_rllib`` trains by default: the GainTuning env.
DEFAULT_ENV_ID = next(env_id for env_id, kind in ALL_ENV_IDS.items() if kind == "gain_tuning")
#: ``--algo`` names ``train_rllib`` takes.
ALGOS = TRAINED_BY_RLLIB
INSTALL_HINT = "pip install 'morphenv[rllib]' (in a virtualenv of its own, RLlib pins gymnasium==1.2.2: make setup-rllib)"
#: What ``train_rllib`` writes into ``out``, and what the loader reads back.
CHECKPOINT_DIR = "checkpoint"
CONFIG_FILE = "config.json"
FRAMEWORK = "rllib"
#: Where a new-stack Algorithm checkpoint keeps its (single-agent) RLModule.
_MODULE_PATH = ("learner_group", "learner", "rl_module", "default_policy")
#: Algorithm config keys ``train_rllib``'s own arguments set: refused in ``algo_kwargs``.
_OWN_KEYS = {
    "env": "env_id",
    "env_config": "env_kwargs",
    "num_env_runners": "num_env_runners (--num-env-runners)",
    "num_envs_per_env_runner": "num_envs_per_runner (--n-envs)",
    "gym_env_vectorize_mode": "(the native vector env is the point)",
    "seed": "seed (--seed)",
    "framework": "(torch)",
}


class MissingRLlib(MorphenvError, ImportError):
    """ray[rllib] (or torch) is not installed."""


def _require_rllib():
    try:
        import ray
        import torch  # noqa: F401
        from ray.rllib.algorithms.ppo import PPOConfig  # noqa: F401
    except ImportError as exc:
        raise MissingRLlib(f"RLlib training needs ray[rllib] and torch ({exc.name or exc} is not installed): {INSTALL_HINT}") from None
    return ray


# --------------------------------------------------------------------------------------------
# env creators (run in RLlib's env-runner processes)


class RunnerVectorEnv(MorphVectorEnv):
    """:class:`~morphenv.vector.MorphVectorEnv` as an RLlib env runner's vector env.

    RLlib resets runner ``w`` with seed ``S + w`` (``S`` the algorithm's seed); a plain
    MorphVectorEnv would then reset sub-env ``i`` with ``S + w + i``, so runner 1's sub-env 1
    would fly runner 2's sub-env 0's scenarios, episode for episode. Here an int seed ``s``
    seeds sub-env ``i`` with ``s * num_envs + i``: every runner's sub-envs fly disjoint streams.
    """

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seed = [int(seed) * self.num_envs + i for i in range(self.num_envs)]
        return super().reset(seed=seed, options=options)


def make_env(env_id: str, env_config: Mapping[str, Any] | None = None) -> Any:
    """The env RLlib's creator for ``env_id`` gives: ``env_config`` is the env keyword arguments
    (RLlib's ``EnvContext``, a dict), plus ``num_envs`` in the vector-entry-point mode, which
    makes a :class:`RunnerVectorEnv` of that many sub-envs; without it a single env
    (``gym.make``)."""
    import gymnasium as gym

    import morphenv  # noqa: F401  (registers the ids in this process)

    env_id = resolve_env_id(env_id)
    kwargs = dict(env_config or {})  # an EnvContext's worker_index etc. are attributes, not items
    num_envs = kwargs.pop("num_envs", None)
    if num_envs is None:
        return gym.make(env_id, **kwargs)
    return RunnerVectorEnv(ENV_CLASSES[env_id], num_envs=num_envs, **kwargs)


def register_envs(ids: Any = None) -> list[str]:
    """Registers with ``ray.tune.register_env`` a creator (:func:`make_env`) under each plain id
    (default: every morphenv id), so ``config.environment("morphenv/GainTuning-v2")`` works in
    env-runner processes. Ray keeps registrations in its cluster's store: call it in the driver,
    before or after ``ray.init``. Returns the ids registered."""
    _require_rllib()
    from ray.tune.registry import register_env

    names = [resolve_env_id(i) for i in (ALL_ENV_IDS if ids is None else ([ids] if isinstance(ids, str) else ids))]
    for env_id in names:
        # functools.partial of a module-level function: pickled by reference, imported by the runner
        register_env(env_id, functools.partial(make_env, env_id))
    return names


# --------------------------------------------------------------------------------------------
# training


def versions() -> dict[str, str]:
    """Versions of everything an RLlib run depends on, for ``config.json``."""
    import importlib.metadata as md

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("morphenv", "ray", "torch", "gymnasium", "numpy"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _ppo_config(env_id: str, env_kwargs: Mapping[str, Any], seed: int, num_env_runners: int, num_envs_per_runner: int, algo_kwargs: Mapping[str, Any]):
    """RLlib's PPOConfig for the run: RLlib's defaults, the native vector env on each runner,
    then ``algo_kwargs`` (AlgorithmConfig attributes; ``model_config`` the RLModule's)."""
    import gymnasium as gym
    from ray.rllib.algorithms.ppo import PPOConfig

    config = (
        PPOConfig()
        .environment(env_id, env_config=dict(env_kwargs))
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=num_envs_per_runner,
            gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT,
        )
        .framework("torch")
        .debugging(seed=seed, log_level="WARN")
    )
    known = set(config.to_dict()) | {"train_batch_size_per_learner", "model_config"}
    kwargs = dict(algo_kwargs)
    for key in kwargs:
        if key in _OWN_KEYS:
            raise ParameterError(f"algo_kwargs key {key!r} is set by train_rllib itself: use {_OWN_KEYS[key]}", name="algo_kwargs")
        if key not in known or key.startswith("_"):
            raise ParameterError(
                f"unknown algo_kwargs key {key!r} for RLlib PPO: give attributes of ray.rllib.algorithms.ppo.PPOConfig "
                "(e.g. lr, train_batch_size_per_learner, minibatch_size, num_epochs, model_config)",
                name="algo_kwargs",
            )
    model_config = kwargs.pop("model_config", None)
    try:
        if model_config is not None:
            if not isinstance(model_config, Mapping):
                raise ParameterError(f"algo_kwargs model_config must be a dict (DefaultModelConfig fields), got {model_config!r}", name="algo_kwargs")
            config.rl_module(model_config=dict(model_config))
        config.update_from_dict(kwargs)
        config.validate()
    except ParameterError:
        raise
    except (TypeError, ValueError, AttributeError) as exc:
        raise ParameterError(f"bad algo_kwargs for RLlib PPO: {exc}", name="algo_kwargs") from None
    return config


def _connect(ray, address: str | None, num_env_runners: int) -> bool:
    """Starts a local Ray instance (``address`` None) or joins the cluster at ``address``, as
    :class:`morphenv.backends.ray.RayBackend` does; reuses one this process already has.
    Returns whether this call started or joined it (and so shuts it down)."""
    if ray.is_initialized():
        return False
    from morphenv.backends.ray import RayBackend

    if address is None:
        # Room for every runner even on a machine of fewer cores (the learner is this process).
        cpus = max(os.cpu_count() or 1, num_env_runners)
        ray.init(address="local", num_cpus=cpus, include_dashboard=False, logging_level=logging.WARNING)
    else:
        RayBackend(address=address).connect()
    return True


def _iteration_row(result: Mapping[str, Any], iteration: int, elapsed: float) -> dict[str, Any]:
    """What ``progress.jsonl`` keeps of one ``algo.train()`` result."""
    runners = result.get("env_runners", {})
    learner = result.get("learners", {}).get("default_policy", {})
    row = {
        "iteration": iteration,
        "time_s": round(elapsed, 3),
        "num_env_steps_sampled_lifetime": int(result.get("num_env_steps_sampled_lifetime", runners.get("num_env_steps_sampled_lifetime", 0))),
        "num_env_steps_sampled": int(runners.get("num_env_steps_sampled", 0)),
        "num_episodes_lifetime": int(runners.get("num_episodes_lifetime", 0)),
    }
    for key in ("episode_return_mean", "episode_len_mean"):
        row[key] = _number(runners.get(key))
    for key in ("vf_explained_var", "vf_loss", "policy_loss", "mean_kl_loss", "entropy"):
        row[key] = _number(learner.get(key))
    return row


def _number(value: Any) -> float | None:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def train_rllib(
    env_id: str = DEFAULT_ENV_ID,
    *,
    timesteps: int | None = None,
    iterations: int | None = None,
    seed: int = 0,
    out: str | Path = "runs/rllib",
    num_env_runners: int = 1,
    num_envs_per_runner: int = 8,
    env_kwargs: Mapping[str, Any] | None = None,
    algo_kwargs: Mapping[str, Any] | None = None,
    address: str | None = None,
    torch_threads: int | None = None,
    algo: str = "ppo",
    progress: bool = True,
    overwrite: bool = False,
    command: list[str] | None = None,
) -> dict[str, Any]:
    """Trains RLlib PPO on ``num_env_runners`` env runners, each stepping a native vector env of
    ``num_envs_per_runner`` sub-envs, and writes ``out/checkpoint`` and ``out/config.json``.

    Args:
        env_id: a morphenv id (any form :func:`morphenv.envs.resolve_env_id` takes).
        timesteps: train until this many env steps were sampled (whole iterations: each
            samples about ``train_batch_size_per_learner`` steps, RLlib's default 4000); or
        iterations: this many ``algo.train()`` calls (give one of the two; default 100,000 steps).
        seed: the algorithm's seed (torch, numpy, each runner's); runner ``w``'s sub-env ``i``
            is reset with ``(seed + w) * num_envs_per_runner + i`` (:class:`RunnerVectorEnv`),
            which must stay in the training seed range.
        num_env_runners: RLlib env-runner processes (0: sample in this process).
        num_envs_per_runner: sub-envs of each runner's vector env.
        env_kwargs: keyword arguments of the env (:class:`morphenv.envs.MorphEnv`).
        algo_kwargs: attributes of RLlib's ``PPOConfig`` (JSON-able, e.g. ``{"lr": 3e-4,
            "train_batch_size_per_learner": 2000, "model_config": {"fcnet_hiddens": [64, 64]}}``).
        address: a Ray cluster to train on (``"auto"``, ``"HOST:PORT"``); None starts a local
            instance. A Ray instance this process already has is used as it is.
        torch_threads: ``torch.set_num_threads`` in this process, where the learner runs
            (default 1, as ``morphenv train``'s: with torch's default on a busy 2-core machine an
            iteration took 6 to 199 s, with 1 thread 6.2-6.9 s; each env runner gets Ray's, one
            per CPU it holds).
        algo: ``"ppo"`` (the only one).
        progress: a line on stderr per iteration.
        overwrite: replace an existing ``out/checkpoint`` (refused by default).
        command: the command line to record (``morphenv train`` passes its argv).

    Returns:
        The ``config.json`` contents.

    Raises:
        MissingRLlib: ray[rllib] or torch is not installed.
        ParameterError: a bad argument.
    """
    if algo not in ALGOS:
        raise ParameterError(f"unknown algo {algo!r} for RLlib: valid choices are {', '.join(ALGOS)}", name="algo", valid=", ".join(ALGOS))
    env_id = resolve_env_id(env_id)
    if timesteps is not None and iterations is not None:
        raise ParameterError("give timesteps or iterations, not both", name="timesteps")
    if timesteps is None and iterations is None:
        timesteps = 100_000
    if timesteps is not None:
        check_int("timesteps", timesteps, 1)
    if iterations is not None:
        check_int("iterations", iterations, 1)
    check_int("seed", seed, 0)
    check_int("num_env_runners", num_env_runners, 0)
    check_int("num_envs_per_runner", num_envs_per_runner, 1)
    if torch_threads is None:
        torch_threads = 1
    check_int("torch_threads", torch_threads, 1)
    from morphenv.suites import SEED_RANGES

    train_seeds = SEED_RANGES["train"]
    last_runner = max(int(num_env_runners), 0)  # runners are 1..R; the local one (R = 0) is 0
    top = (int(seed) + last_runner + 1) * int(num_envs_per_runner)
    if top > train_seeds.stop:
        valid = f"[0, {train_seeds.stop // int(num_envs_per_runner) - last_runner - 1}]"
        raise ParameterError(
            f"seed = {seed}: runner w's sub-env i is reset with (seed + w) * num_envs_per_runner + i, which must stay in the training seed "
            f"range [0, {train_seeds.stop}); valid range is {valid}",
            name="seed",
            valid=valid,
        )
    env_kwargs = dict(env_kwargs or {})
    env_info(env_id, **env_kwargs)  # refuses bad env kwargs here, not in a runner process
    algo_kwargs = copy.deepcopy(dict(algo_kwargs or {}))
    out = Path(out).resolve()  # RLlib's checkpoints take absolute paths
    if (out / CHECKPOINT_DIR).exists() and not overwrite:
        raise ParameterError(f"{out / CHECKPOINT_DIR} exists: choose another --out or pass --overwrite", name="out")

    ray = _require_rllib()
    import torch

    torch.set_num_threads(int(torch_threads))
    register_envs(env_id)
    algo_config = _ppo_config(env_id, env_kwargs, int(seed), int(num_env_runners), int(num_envs_per_runner), algo_kwargs)
    # Joined before anything is written: a bad address leaves no half-made output directory.
    started_ray = _connect(ray, address, int(num_env_runners))
    algorithm = None
    try:
        out.mkdir(parents=True, exist_ok=True)
        if overwrite:
            import shutil

            for stale in (CHECKPOINT_DIR, "interrupted_checkpoint"):
                shutil.rmtree(out / stale, ignore_errors=True)
            (out / "progress.jsonl").unlink(missing_ok=True)

        config: dict[str, Any] = {
            "command": shlex.join(command) if command else None,
            "framework": FRAMEWORK,
            "algo": algo,
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "algo_kwargs": algo_kwargs,
            "timesteps": None if timesteps is None else int(timesteps),
            "iterations": None if iterations is None else int(iterations),
            "seed": int(seed),
            "num_env_runners": int(num_env_runners),
            "num_envs_per_runner": int(num_envs_per_runner),
            "train_batch_size_per_learner": algo_config.train_batch_size_per_learner,
            "normalize_actions": bool(algo_config.normalize_actions),
            "clip_actions": bool(algo_config.clip_actions),
            "address": address,
            "torch_threads": torch_threads,
            "versions": versions(),
            "status": "running",
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        config_path = out / CONFIG_FILE
        config_path.write_text(json.dumps(config, indent=2) + "\n")

        t0 = time.time()
        algorithm = algo_config.build_algo()
        setup_s = time.time() - t0
        rows: list[dict[str, Any]] = []
        t1 = time.time()
        steps = 0
        try:
            while (iterations is not None and len(rows) < iterations) or (timesteps is not None and steps < timesteps):
                result = algorithm.train()
                row = _iteration_row(result, len(rows) + 1, time.time() - t1)
                rows.append(row)
                steps = row["num_env_steps_sampled_lifetime"]
                with open(out / "progress.jsonl", "a") as f:
                    f.write(json.dumps(row) + "\n")
                if progress:
                    goal = f"/{timesteps}" if timesteps is not None else ""
                    ret = row["episode_return_mean"]
                    print(
                        f"morphenv train (rllib): iteration {row['iteration']}{f'/{iterations}' if iterations else ''}, {steps}{goal} steps, "
                        f"{steps / max(row['time_s'], 1e-9):.0f} steps/s" + ("" if ret is None else f", episode_return_mean {ret:.4g}"),
                        file=sys.stderr,
                        flush=True,
                    )
        except KeyboardInterrupt:
            algorithm.save_to_path(str(out / "interrupted_checkpoint"))
            config.update(status="interrupted", num_timesteps=steps, files={"checkpoint": "interrupted_checkpoint"})
            config_path.write_text(json.dumps(config, indent=2) + "\n")
            raise
        train_s = time.time() - t1
        algorithm.save_to_path(str(out / CHECKPOINT_DIR))
    finally:
        if algorithm is not None:
            algorithm.stop()
        if started_ray:
            ray.shutdown()
    last = rows[-1]
    config.update(
        status="finished",
        finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        setup_s=round(setup_s, 3),
        wall_s=round(train_s, 3),
        num_iterations=len(rows),
        num_timesteps=int(steps),
        steps_per_s=round(steps / max(train_s, 1e-9), 1),
        final={k: v for k, v in last.items() if k not in ("iteration", "time_s")},
        files={"checkpoint": CHECKPOINT_DIR, "progress": "progress.jsonl"},
    )
    config_path.write_text(json.dumps(config, indent=2) + "\n")
    return config


# --------------------------------------------------------------------------------------------
# the policy loader


class RLlibPolicy:
    """An RLlib RLModule with SB3's ``predict``: the deterministic action is the mean of the
    action distribution (``to_deterministic()``), mapped to the action space as RLlib's env
    runners map it (``normalize_actions``: unsquashed from [-1, 1]; ``clip_actions``: clipped)."""

    def __init__(self, module: Any, normalize_actions: bool = True, clip_actions: bool = False, device: str = "cpu") -> None:
        self.module = module.to(device)
        self.device = device
        self.observation_space = module.observation_space
        self.action_space = module.action_space
        self.normalize_actions = normalize_actions
        self.clip_actions = clip_actions
        self._dist_cls = module.get_inference_action_dist_cls()

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        import torch
        from ray.rllib.utils.spaces.space_utils import clip_action, unsquash_action

        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = torch.from_numpy(obs.reshape(1, -1) if single else obs).to(self.device)
        with torch.no_grad():
            out = self.module.forward_inference({"obs": batch})
            dist = self._dist_cls.from_logits(out["action_dist_inputs"])
            actions = (dist.to_deterministic() if deterministic else dist).sample().cpu().numpy()
        if self.normalize_actions:
            actions = unsquash_action(actions, self.action_space)
        elif self.clip_actions:
            actions = clip_action(actions, self.action_space)
        actions = np.asarray(actions, dtype=np.float32)
        return (actions[0] if single else actions), None
