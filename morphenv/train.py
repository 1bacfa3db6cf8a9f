"""``morphenv train``: stable-baselines3 on :class:`morphenv.sb3.MorphVecEnv`, reproducibly.

>>> from morphenv.train import train
>>> config = train("morphenv/GainTuning-v2", algo="ppo", timesteps=200_000, n_envs=8, seed=0, out="runs/ppo")  # doctest: +SKIP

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

import contextlib
import copy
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

from morphenv._checks import check_float, check_int
from morphenv.errors import MorphenvError, ParameterError

__all__ = ["ALGOS", "MissingDependency", "planned_timesteps", "train"]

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


def planned_timesteps(model: Any, timesteps: int) -> int | None:
    """The env steps ``model.learn(timesteps)`` really runs from step 0.

    SB3 checks the budget only between rounds of collection: PPO collects whole rollouts of
    ``n_steps * n_envs`` steps (20,000 asked with 2048 x 8 runs 32,768) and SAC/TD3 whole rounds of
    ``train_freq * n_envs`` steps, so the budget rounds up to the next whole round. ``None`` when
    ``train_freq`` counts episodes, whose length the budget does not fix.
    """
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
    from stable_baselines3.common.type_aliases import TrainFrequencyUnit

    if isinstance(model, OnPolicyAlgorithm):
        round_steps = model.n_steps * model.n_envs
    elif model.train_freq.unit is TrainFrequencyUnit.STEP:
        round_steps = model.train_freq.frequency * model.n_envs
    else:
        return None
    return -(-int(timesteps) // round_steps) * round_steps


def _callbacks(*, out: Path, env_id: str, env_kwargs: Mapping[str, Any], eval_freq: int, eval_episodes: int, total: int, exact: bool, progress: str):
    """The callbacks of a run: the evaluation (periodic when ``eval_freq`` > 0; it also runs the
    final one) and, unless ``progress == "none"``, the progress display (``total`` steps, a
    lower bound unless ``exact``)."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    from morphenv.rollout import VALIDATION_SEED, eval_kwargs, evaluation_sets, rollout
    from morphenv.statistics import summarize

    class IndicesEvalCallback(BaseCallback):
        """Every ``eval_freq`` env steps: the paper's indices on the paper cases and the validation set."""

        def __init__(self, shown: Progress | None) -> None:
            super().__init__()
            self.shown = shown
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
                if self.shown is None:
                    self.evaluate()
                else:
                    with self.shown.phase_during("evaluating"):
                        self.evaluate()
            return True

        def evaluate(self) -> dict[str, Any]:
            t0 = time.time()
            # One batch per set, as morphenv score does (so the paper cases score identically there).
            results = [rollout(self.model, env_id, [(s["kwargs"], s["seeds"])], deterministic=True)[0] for s in self.sets]
            entry: dict[str, Any] = {"timesteps": int(self.num_timesteps), "time": time.time()}
            for s, records in zip(self.sets, results, strict=True):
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

    class Progress(BaseCallback):
        """Steps against the steps that will really run, and the phase the learner is in, so that
        a PPO update or an evaluation (no env steps for a while) shows as such, not as a stall."""

        def __init__(self, display: _Bar | _Line) -> None:
            super().__init__()
            self.display = display
            self.phase = "starting"
            self.rollouts = 0

        def _on_training_start(self) -> None:
            self.on_policy = isinstance(self.model, OnPolicyAlgorithm)
            if self.on_policy:
                self.round_steps = self.model.n_steps * self.model.n_envs
                self.rounds = -(-total // self.round_steps)
            self.display.open(total, exact)

        def set_phase(self, phase: str) -> None:
            # the model's count: the evaluator, a callback before this one, sets phases mid-step
            changed, self.phase = phase != self.phase, phase
            self.display.show(self.model.num_timesteps, phase, self.model.ep_info_buffer, force=changed)

        def _on_step(self) -> bool:
            if self.on_policy:
                self.display.show(self.model.num_timesteps, self.phase, self.model.ep_info_buffer, force=False)
            elif self.model.num_timesteps <= self.model.learning_starts:  # SB3 trains once past learning_starts
                self.set_phase(f"warm-up: random actions, no updates until step {self.model.learning_starts}")
            else:
                self.set_phase("collecting and updating")
            return True

        def _on_rollout_start(self) -> None:
            if self.on_policy:
                self.rollouts += 1
                self.set_phase(f"rollout {self.rollouts}/{self.rounds}: collecting")

        def _on_rollout_end(self) -> None:
            if self.on_policy:  # the update follows, with no env steps (and no callbacks) until it ends
                epochs = getattr(self.model, "n_epochs", None)
                self.set_phase(f"rollout {self.rollouts}/{self.rounds}: updating" + (f" ({epochs} epoch{'s' * (epochs != 1)})" if epochs else ""))

        @contextlib.contextmanager
        def phase_during(self, phase: str):
            before = self.phase
            self.set_phase(phase)
            try:
                yield
            finally:
                self.set_phase(before)

        def _on_training_end(self) -> None:
            self.set_phase("done")
            self.display.close()

    shown = None
    if progress != "none":
        shown = Progress(_Bar() if progress == "bar" else _Line())
    evaluator = IndicesEvalCallback(shown)
    callbacks: list[BaseCallback] = [evaluator] + ([shown] if shown is not None else [])
    return callbacks, evaluator


def train(
    env_id: str = "morphenv/GainTuning-v2",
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
        timesteps: total environment steps (over all envs); SB3 rounds it up to whole rounds of
            collection (:func:`planned_timesteps`, recorded as ``planned_timesteps``).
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
        progress: ``True``: a rich bar (tqdm.rich, as SB3's) if tqdm and rich are installed, else
            a stderr line; ``"print"`` forces the line; ``False`` none. Both count against the
            steps that will really run (:func:`planned_timesteps`) and name the phase: collecting,
            updating (PPO's epochs), evaluating.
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
    from morphenv.suites import SEED_RANGES

    env_id = resolve_env_id(env_id)
    if algo not in ALGOS:
        raise ParameterError(f"unknown algo {algo!r}: valid choices are {', '.join(ALGOS)}")
    if eval_freq is None and isinstance(timesteps, (int, np.integer)):
        eval_freq = max(int(timesteps) // 10, 1)
    for name, value, lo in (
        ("timesteps", timesteps, 1),
        ("n_envs", n_envs, 1),
        ("seed", seed, 0),
        ("eval_freq", eval_freq, 0),
        ("eval_episodes", eval_episodes, 0),
    ):
        check_int(name, value, lo)
    # Training's reset seeds stay in the training range, clear of the validation and test suites'
    # scenarios (morphenv.suites explains why the later episodes stay clear too).
    train_seeds = SEED_RANGES["train"]
    if int(seed) + int(n_envs) > train_seeds.stop:
        valid = f"[0, {train_seeds.stop - int(n_envs)}]"
        raise ParameterError(
            f"seed = {seed}: sub-env i is reset with seed + i, which must stay in the training seed range [0, {train_seeds.stop}); valid range is {valid}",
            name="seed",
            valid=valid,
        )
    env_kwargs = dict(env_kwargs or {})
    # A deep copy: SB3 writes into nested dicts such as policy_kwargs (use_sde), which would
    # leak into the caller's kwargs and config.json (and TD3's policy refuses use_sde).
    algo_kwargs = copy.deepcopy(dict(algo_kwargs or {}))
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
    recorded_kwargs = copy.deepcopy(algo_kwargs)
    if "action_noise" in algo_kwargs and algo == "ppo":
        raise ParameterError("action_noise applies to sac and td3, not ppo")
    if algo == "td3" or "action_noise" in algo_kwargs:
        sigma = algo_kwargs.pop("action_noise", TD3_ACTION_NOISE)
        if sigma is not None:
            from stable_baselines3.common.noise import NormalActionNoise

            check_float("action_noise", sigma, 0.0)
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
    planned = planned_timesteps(model, int(timesteps))
    callbacks, evaluator = _callbacks(
        out=out,
        env_id=env_id,
        env_kwargs=env_kwargs,
        eval_freq=int(eval_freq),
        eval_episodes=int(eval_episodes),
        total=planned or int(timesteps),
        exact=planned is not None,
        progress=progress_mode,
    )
    t0 = time.time()
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="rich is experimental")  # tqdm.rich, under the bar
            model.learn(total_timesteps=int(timesteps), callback=callbacks)  # Progress, not SB3's bar: its total is the budget asked
    except KeyboardInterrupt:
        model.save(out / "interrupted_model.zip")
        config.update(status="interrupted", planned_timesteps=planned, num_timesteps=int(model.num_timesteps), files={"model": "interrupted_model.zip"})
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
        planned_timesteps=planned,
        num_timesteps=int(model.num_timesteps),
        final_eval={k: v for k, v in final.items() if k not in ("time", "best")},
        files={
            "model": "model.zip",
            "best_model": "best_model.zip" if (out / "best_model.zip").exists() else None,
            "log": "progress.csv",
            "evaluations": "evaluations.jsonl",
        },
    )
    config_path.write_text(json.dumps(_finite(config), indent=2) + "\n")
    return config


def _mean_return(episodes: Any) -> str:
    return f", ep_rew_mean {sum(e['r'] for e in episodes) / len(episodes):.4g}" if episodes else ""


class _Bar:
    """The rich progress bar SB3 uses (tqdm.rich), the phase and mean return as its description."""

    def open(self, total: int, exact: bool) -> None:
        from tqdm.rich import tqdm

        self.bar = tqdm(total=total, unit="steps")
        self.labelled = -math.inf

    def show(self, steps: int, phase: str, episodes: Any, *, force: bool) -> None:
        now = time.time()
        if force or now - self.labelled >= 1.0:
            self.labelled = now
            self.bar.set_description_str(phase + _mean_return(episodes), refresh=False)
        self.bar.update(steps - self.bar.n)  # redraws at most every tqdm mininterval
        if force:
            self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


class _Line:
    """A plain progress line on stderr (when tqdm and rich, which the bar needs, are missing)."""

    EVERY_S = 2.0

    def open(self, total: int, exact: bool) -> None:
        self.total, self.exact = total, exact
        self.t0 = time.time()
        self.last = -math.inf
        self.width = 0

    def show(self, steps: int, phase: str, episodes: Any, *, force: bool) -> None:
        now = time.time()
        if not force and now - self.last < self.EVERY_S:
            return
        self.last = now
        total = self.total if self.exact else max(self.total, steps)
        text = (
            f"morphenv train: {steps}/{total}{'' if self.exact else '+'} steps ({100 * steps / total:.0f} %), "
            f"{steps / max(now - self.t0, 1e-9):.0f} steps/s, {phase}{_mean_return(episodes)}"
        )
        print("\r" + text.ljust(self.width), end="", file=sys.stderr, flush=True)  # pads over a longer line
        self.width = len(text)

    def close(self) -> None:
        print(file=sys.stderr)


def _finite(value: Any) -> Any:
    """NaN and inf as ``None``, so the files are strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value
