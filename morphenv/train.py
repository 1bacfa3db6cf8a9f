"""``morphenv train``: stable-baselines3 on :class:`morphenv.sb3.MorphVecEnv`, reproducibly.

>>> from morphenv.train import train
>>> config = train("morphenv/GainTuning-v1", algo="ppo", timesteps=200_000, n_envs=8, seed=0, out="runs/ppo")  # doctest: +SKIP

writes into ``out``:

- ``model.zip``: the final model (``PPO.load`` / ``SAC.load`` / ``TD3.load`` it, or
  ``morphenv score --policy out/model.zip``);
- ``config.json``: everything needed to rerun it (the command line, algorithm, env id, env and
  algorithm kwargs, timesteps, seed, n_envs, evaluation settings, package versions) plus the
  final evaluation and timing; written before training starts, completed at the end;
- ``progress.csv`` (SB3's logger: ``rollout/ep_rew_mean``, losses, ``eval/*``), TensorBoard
  event files when ``tensorboard`` is installed, ``evaluations.jsonl`` (one line per periodic
  evaluation) and ``best_model.zip`` (the model of the best periodic evaluation by mean return).

The periodic evaluation (every ``eval_freq`` environment steps, counted over all envs) flies the
deterministic policy on the paper's two cases and ``eval_episodes`` randomised validation
episodes (seeds :data:`morphenv.rollout.VALIDATION_SEED` + i, disjoint from ``morphenv score``'s
held-out set), 36 s each, and logs ``eval/ase``, ``eval/atae``, ``eval/tec``,
``eval/failure_rate`` and ``eval/mean_reward`` (the validation set) and ``eval/paper_case{1,2}_{ase,atae,tec}``.

stable-baselines3 and torch are imported only inside :func:`train`; without them it raises
:class:`MissingDependency` (``pip install 'morphenv[sb3]'``).
"""

from __future__ import annotations

import json
import math
import platform
import shlex
import sys
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from morphenv.errors import MorphenvError, ParameterError

__all__ = ["ALGOS", "MissingDependency", "train"]

#: ``--algo`` names and their SB3 classes.
ALGOS = {"ppo": "PPO", "sac": "SAC", "td3": "TD3"}
#: Default exploration noise of TD3 (SB3 has none by default): Gaussian, std as a fraction of the action range.
TD3_ACTION_NOISE = 0.1

INSTALL_HINT = "pip install 'morphenv[sb3]'"


class MissingDependency(MorphenvError, ImportError):
    """stable-baselines3 (or torch) is not installed."""


def _require_sb3():
    try:
        import stable_baselines3
        import torch  # noqa: F401
    except ImportError as exc:
        raise MissingDependency(f"morphenv train needs stable-baselines3 ({exc.name or exc} is not installed): {INSTALL_HINT}") from None
    return stable_baselines3


def _has(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


def versions() -> dict[str, str]:
    """Versions of everything a run depends on, for ``config.json``."""
    import importlib.metadata as md

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("morphenv", "stable-baselines3", "torch", "gymnasium", "numpy"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _callbacks(*, out: Path, env_id: str, env_kwargs: Mapping[str, Any], eval_freq: int, eval_episodes: int, total: int, progress: str):
    """The callbacks of a run: the evaluation (periodic when ``eval_freq`` > 0; it also runs the
    final one) and, when ``progress == "print"``, a stderr progress line."""
    from stable_baselines3.common.callbacks import BaseCallback

    from morphenv.rollout import VALIDATION_SEED, eval_kwargs, evaluation_sets, rollout
    from morphenv.statistics import summarize

    class IndicesEvalCallback(BaseCallback):
        """Every ``eval_freq`` env steps: the paper's indices on the paper cases and the validation set."""

        def __init__(self) -> None:
            super().__init__()
            self.kwargs = eval_kwargs(env_id, env_kwargs)
            self.sets = evaluation_sets(self.kwargs, episodes=eval_episodes, seed=VALIDATION_SEED)
            self.next_eval = eval_freq if eval_freq > 0 else float("inf")  # 0: only the final evaluation
            self.best = -float("inf")
            self.seconds = 0.0  # time spent evaluating
            self.history: list[dict[str, Any]] = []

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                while self.next_eval <= self.num_timesteps:
                    self.next_eval += eval_freq
                self.evaluate()
            return True

        def evaluate(self) -> dict[str, Any]:
            t0 = time.time()
            # One batch per set, as morphenv score does (so the paper cases score identically there).
            results = [rollout(self.model, env_id, [(s["kwargs"], s["seeds"])], deterministic=True)[0] for s in self.sets]
            entry: dict[str, Any] = {"timesteps": int(self.num_timesteps), "time": time.time()}
            for s, records in zip(self.sets, results):
                summary = summarize(records)
                entry[s["key"]] = summary
                if s["key"] == "random":
                    for k in ("ase", "atae", "tec", "failure_rate"):
                        self.logger.record(f"eval/{k}", summary[k])
                    self.logger.record("eval/mean_reward", summary["mean_return"])
                else:
                    for k in ("ase", "atae", "tec"):
                        self.logger.record(f"eval/{s['key']}_{k}", summary[k])
            score = entry.get("random", entry.get("paper_case2", {})).get("mean_return", -float("inf"))
            if eval_freq > 0 and score > self.best:
                self.best = score
                self.model.save(out / "best_model.zip")
                entry["best"] = True
            with open(out / "evaluations.jsonl", "a") as f:
                f.write(json.dumps(_finite(entry)) + "\n")
            self.seconds += time.time() - t0
            self.logger.dump(self.num_timesteps)
            self.history.append(entry)
            return entry

    class StderrProgress(BaseCallback):
        """A plain progress line on stderr (when tqdm and rich, which SB3's bar needs, are missing)."""

        def __init__(self) -> None:
            super().__init__()
            self.t0 = time.time()
            self.last = 0.0

        def _on_step(self) -> bool:
            now = time.time()
            if now - self.last >= 2.0 or self.num_timesteps >= total:
                self.last = now
                rate = self.num_timesteps / max(now - self.t0, 1e-9)
                buf = self.model.ep_info_buffer
                rew = f", ep_rew_mean {sum(e['r'] for e in buf) / len(buf):.4g}" if buf else ""
                print(
                    f"\rmorphenv train: {self.num_timesteps}/{total} steps ({100 * self.num_timesteps / total:.0f} %), {rate:.0f} steps/s{rew}   ",
                    end="",
                    file=sys.stderr,
                    flush=True,
                )
            return True

        def _on_training_end(self) -> None:
            print(file=sys.stderr)

    evaluator = IndicesEvalCallback()
    callbacks: list[BaseCallback] = [evaluator]
    if progress == "print":
        callbacks.append(StderrProgress())
    return callbacks, evaluator


def train(
    env_id: str = "morphenv/GainTuning-v1",
    algo: str = "ppo",
    timesteps: int = 100_000,
    n_envs: int = 8,
    seed: int = 0,
    out: str | Path = "runs/morphenv",
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    algo_kwargs: Mapping[str, Any] | None = None,
    eval_freq: int | None = None,
    eval_episodes: int = 5,
    device: str = "cpu",
    torch_threads: int | None = None,
    progress: bool | str = True,
    verbose: int = 0,
    overwrite: bool = False,
    command: list[str] | None = None,
) -> dict[str, Any]:
    """Trains ``algo`` on ``n_envs`` copies of ``env_id`` (one :class:`~morphenv.sb3.MorphVecEnv`)
    and writes ``out/model.zip`` and ``out/config.json`` (see the module docs).

    Args:
        env_id: a registered morphenv id.
        algo: ``"ppo"``, ``"sac"`` or ``"td3"`` (SB3 defaults, ``MlpPolicy``; TD3 gets Gaussian
            action noise of std :data:`TD3_ACTION_NOISE` unless ``algo_kwargs`` sets ``action_noise``
            to a number, the std, or ``None``).
        timesteps: total environment steps (over all envs).
        n_envs: sub-environments, stepped together in Rust.
        seed: seeds SB3 (torch, numpy) and the envs (sub-env ``i`` gets ``seed + i``).
        env_kwargs: keyword arguments of the env (:class:`morphenv.envs.MorphEnv`).
        algo_kwargs: keyword arguments of the SB3 algorithm (JSON-able: e.g. ``{"n_steps": 256,
            "policy_kwargs": {"net_arch": [64, 64]}}``).
        eval_freq: evaluate every this many env steps (default ``timesteps // 10``; 0: only the
            final evaluation, which always runs).
        eval_episodes: validation episodes per evaluation (0: the paper cases only).
        device: torch device (``"cpu"`` default: SB3's MLPs run faster there; ``"auto"`` picks CUDA).
        torch_threads: ``torch.set_num_threads`` (default: torch's choice).
        progress: ``True``: SB3's bar if tqdm and rich are installed, else a stderr line;
            ``"print"`` forces the line; ``False`` none.
        verbose: SB3 verbosity (1 prints its log tables to stdout).
        overwrite: replace an existing ``out/model.zip`` (refused by default).
        command: the command line to record (``morphenv train`` passes its argv).

    Returns:
        The ``config.json`` contents.

    Raises:
        MissingDependency: stable-baselines3 or torch is not installed.
        ParameterError: a bad argument (unknown env id, algorithm, kwargs, ...).
    """
    sb3 = _require_sb3()
    import numpy as np
    import torch
    from stable_baselines3.common.logger import configure

    from morphenv.rollout import HELD_OUT_SEED, VALIDATION_SEED
    from morphenv.sb3 import MorphVecEnv, resolve_env_id

    env_id = resolve_env_id(env_id)
    if algo not in ALGOS:
        raise ParameterError(f"unknown algo {algo!r}: valid choices are {', '.join(ALGOS)}")
    if eval_freq is None and isinstance(timesteps, (int, np.integer)):
        eval_freq = max(int(timesteps) // 10, 1)
    for name, value, lo in (("timesteps", timesteps, 1), ("n_envs", n_envs, 1), ("seed", seed, 0), ("eval_freq", eval_freq, 0), ("eval_episodes", eval_episodes, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
            raise ParameterError(f"{name} must be an int >= {lo}, got {value!r}")
    env_kwargs = dict(env_kwargs or {})
    algo_kwargs = dict(algo_kwargs or {})
    out = Path(out)
    if (out / "model.zip").exists() and not overwrite:
        raise ParameterError(f"{out / 'model.zip'} exists: choose another --out or pass --overwrite")

    venv = MorphVecEnv(env_id, n_envs=int(n_envs), seed=int(seed), **env_kwargs)  # validates env_kwargs
    out.mkdir(parents=True, exist_ok=True)
    if overwrite:
        for stale in ("evaluations.jsonl", "best_model.zip"):
            (out / stale).unlink(missing_ok=True)

    if torch_threads is not None:
        torch.set_num_threads(int(torch_threads))
    recorded_kwargs = dict(algo_kwargs)
    if "action_noise" in algo_kwargs and algo == "ppo":
        raise ParameterError("action_noise applies to sac and td3, not ppo")
    if algo == "td3" or "action_noise" in algo_kwargs:
        sigma = algo_kwargs.pop("action_noise", TD3_ACTION_NOISE)
        if sigma is not None:
            from stable_baselines3.common.noise import NormalActionNoise

            if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or sigma < 0:
                raise ParameterError(f"action_noise must be the noise std (a number >= 0) or null, got {sigma!r}")
            act_dim = venv.action_space.shape[0]
            algo_kwargs["action_noise"] = NormalActionNoise(np.zeros(act_dim), float(sigma) * np.ones(act_dim))
        recorded_kwargs["action_noise"] = sigma

    tensorboard = _has("tensorboard")
    formats = ["csv"] + (["tensorboard"] if tensorboard else []) + (["stdout"] if verbose else [])
    bar = progress is True and _has("tqdm") and _has("rich")
    progress_mode = "bar" if bar else ("print" if progress in (True, "print") else "none")

    config: dict[str, Any] = {
        "command": shlex.join(command) if command else None,
        "algo": algo,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "algo_kwargs": recorded_kwargs,
        "policy": "MlpPolicy",
        "timesteps": int(timesteps),
        "n_envs": int(n_envs),
        "seed": int(seed),
        "device": device,
        "torch_threads": torch_threads,
        "eval_freq": int(eval_freq),
        "eval_episodes": int(eval_episodes),
        "validation_seed": VALIDATION_SEED,
        "held_out_seed": HELD_OUT_SEED,
        "versions": versions(),
        "logging": {"formats": formats, "progress": progress_mode},
        "status": "running",
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    config_path = out / "config.json"
    config_path.write_text(json.dumps(config, indent=2) + "\n")

    Algo = getattr(sb3, ALGOS[algo])
    try:
        model = Algo("MlpPolicy", venv, seed=int(seed), device=device, verbose=verbose, **algo_kwargs)
    except (TypeError, ValueError, AssertionError) as exc:
        raise ParameterError(f"bad algo kwargs for {ALGOS[algo]}: {exc}") from None
    model.set_logger(configure(str(out), formats))
    callbacks, evaluator = _callbacks(
        out=out, env_id=env_id, env_kwargs=env_kwargs, eval_freq=int(eval_freq), eval_episodes=int(eval_episodes),
        total=int(timesteps), progress=progress_mode,
    )
    t0 = time.time()
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="rich is experimental")  # tqdm.rich, under SB3's bar
            model.learn(total_timesteps=int(timesteps), callback=callbacks, progress_bar=bar)
    except KeyboardInterrupt:
        model.save(out / "interrupted_model.zip")
        config.update(status="interrupted", num_timesteps=int(model.num_timesteps), files={"model": "interrupted_model.zip"})
        config_path.write_text(json.dumps(_finite(config), indent=2) + "\n")
        raise
    wall = time.time() - t0
    eval_s = evaluator.seconds  # evaluations inside learn()
    model.save(out / "model.zip")
    done_at = evaluator.history[-1]["timesteps"] if evaluator.history else None
    final = evaluator.history[-1] if done_at == model.num_timesteps else evaluator.evaluate()
    venv.close()
    train_s = max(wall - eval_s, 1e-9)
    config.update(
        status="finished",
        finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        wall_s=round(wall, 3),
        eval_s=round(eval_s, 3),
        steps_per_s=round(model.num_timesteps / train_s, 1),
        num_timesteps=int(model.num_timesteps),
        final_eval={k: v for k, v in final.items() if k not in ("time", "best")},
        files={"model": "model.zip", "best_model": "best_model.zip" if (out / "best_model.zip").exists() else None, "log": "progress.csv", "evaluations": "evaluations.jsonl"},
    )
    config_path.write_text(json.dumps(_finite(config), indent=2) + "\n")
    return config


def _finite(value: Any) -> Any:
    """NaN and inf as ``None``, so the files are strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value
