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
  evaluation) and ``best_model.zip`` (the model of the best periodic evaluation by mean return);
- ``vecnormalize.pkl`` (and ``best_model_vecnormalize.pkl``) when the hyperparameters ask for
  ``normalize``: SB3's ``VecNormalize`` statistics, which :func:`morphenv.policies.load_policy`
  applies to the observations (so ``morphenv score`` and ``robustness`` do);
- while it runs, ``checkpoint.json`` naming ``checkpoints/step-N/`` (``model.zip``,
  ``replay_buffer.pkl`` off-policy, ``vecnormalize.pkl``, ``state.pkl``: RNG states, step count,
  the evaluator's state), removed once the run finishes. ``resume=True`` (``--resume``) continues
  a cut-off run from it and ends on the same step count; not bit for bit the uninterrupted run:
  the episodes in flight at the checkpoint are not saved, so the resumed envs start new ones
  (reset seeds derived from the step count). A resumed run's earlier ``progress.csv`` is kept as
  ``progress-before-step-N.csv``.

The hyperparameters are the shipped entry of ``(algo, env_id)`` (:mod:`morphenv.hyperparams`,
the RL Zoo's YAML format) unless ``hyperparams`` names another file; ``algo_kwargs`` overrides
their keys; ``config.json`` records the entry, the overrides and where they came from. PPO's
``zero_init_action`` and ``critic_warmup_steps`` (morphenv's own keys) change only how a model
starts and learns: the saved model loads, flies and scores as any other.

The periodic evaluation (every ``eval_freq`` environment steps, counted over all envs) flies the
deterministic policy on the paper's two cases and the first ``eval_episodes`` scenarios of the
validation suite :data:`VALIDATION_SUITE` (``val-v0``: reset seeds 1 000 000 000 + i, held out
from every seed training resets its envs with, and from the test suites), in the training env's
conditions (:func:`morphenv.rollout.eval_kwargs`), 36 s each, and logs ``eval/ase``,
``eval/atae``, ``eval/tec``, ``eval/failure_rate`` and ``eval/mean_reward`` (the validation set)
and ``eval/paper_case{1,2}_{ase,atae,tec}``; ``best_model.zip`` is the model of the best
validation mean return (the validation set is for choosing a model, never for reporting one).

PPO, SAC and TD3 train with stable-baselines3 (torch) unless the hyperparameters say ``library: sbx``:
sbx, the same algorithms with SB3's interface in JAX, their gradient steps JIT-compiled
(:data:`morphenv.algorithms.LIBRARIES`); ``config.json`` records the library, and everything
above (checkpoints, ``--resume``, the evaluations, ``morphenv score``) works alike for both.

stable-baselines3 and torch (and sbx with JAX, for ``library: sbx``) are imported only inside
:func:`train`; without them it raises :class:`MissingDependency` naming the extra to install
(``pip install 'morphenv[sb3]'``, ``'morphenv[sbx]'``).
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import pickle
import platform
import shlex
import sys
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from morphenv._checks import check_float, check_int
from morphenv._files import write_atomic
from morphenv.algorithms import DEFAULT_LIBRARY, LIBRARIES, TRAINED_BY_SB3
from morphenv.envs import ALL_ENV_IDS
from morphenv.errors import MorphenvError, ParameterError
from morphenv.hyperparams import PPO_ONLY_KEYS

__all__ = ["ALGOS", "DEFAULT_ENV_ID", "MissingDependency", "planned_timesteps", "train"]

#: ``--algo`` names and their SB3 classes.
ALGOS = TRAINED_BY_SB3
#: torch threads by default: one (see ``train``'s ``torch_threads``; measured, not assumed).
DEFAULT_TORCH_THREADS = 1
#: Default exploration noise of TD3 (SB3 has none by default): Gaussian, std as a fraction of the action range.
TD3_ACTION_NOISE = 0.1

INSTALL_HINT = "pip install 'morphenv[sb3]'"


class MissingDependency(MorphenvError, ImportError):
    """stable-baselines3 (or torch), or the library the hyperparameters name, is not installed."""


def _require_sb3():
    try:
        import stable_baselines3
        import torch  # noqa: F401
    except ImportError as exc:
        raise MissingDependency(f"morphenv train needs stable-baselines3 ({exc.name or exc} is not installed): {INSTALL_HINT}") from None
    return stable_baselines3


def _require_library(name: str):
    """The module of library ``name`` (:data:`~morphenv.algorithms.LIBRARIES`), or
    MissingDependency naming the extra that installs it."""
    import importlib

    library = LIBRARIES[name]
    try:
        module = importlib.import_module(library.module)
    except ImportError as exc:
        raise MissingDependency(
            f"library: {name} needs {library.distribution} ({exc.name or exc} is not installed): pip install 'morphenv[{library.extra}]'"
        ) from None
    if name == "sbx":
        _persist_jax_compilations()
    return module


def _trainer_class(library: str, sb3_class: str) -> type:
    """The class that trains ``sb3_class`` with ``library`` (:meth:`Library.trainer`)."""
    import importlib

    module, _, name = LIBRARIES[library].trainer(sb3_class).partition(":")
    return getattr(importlib.import_module(module), name)


#: Where JAX keeps its compiled updates between models and processes unless the user set
#: ``JAX_COMPILATION_CACHE_DIR`` (or jax's ``jax_compilation_cache_dir``) already.
JAX_CACHE_DIR = Path.home() / ".cache" / "morphenv" / "jax"


def _persist_jax_compilations() -> None:
    """sbx compiles its updates afresh for every model (its jitted functions are keyed on the
    model object): 13 of a 28-second SAC run on GainTuning-v2 went to compiling. JAX's
    persistent cache, keyed on the computation, serves every later model of the same shapes,
    the next seed of a benchmark or the next run; compiled code changes no result. JAX keeps
    only programs that took a second or more to compile; most of sbx's take less (two of
    Torque-v2's PPO programs, 0.85 s together, were compiled again for every model), so with our
    cache it keeps them all."""
    import jax

    if not jax.config.jax_compilation_cache_dir:
        jax.config.update("jax_compilation_cache_dir", str(JAX_CACHE_DIR))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)


def _has(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


def versions(library: str = DEFAULT_LIBRARY) -> dict[str, str]:
    """Versions of everything a run depends on, for ``config.json`` (and those of ``library``
    beyond SB3's: sbx-rl, jax, ...)."""
    import importlib.metadata as md

    out = {"python": platform.python_version(), "platform": platform.platform()}
    extra = () if library == DEFAULT_LIBRARY else (LIBRARIES[library].distribution, *LIBRARIES[library].deps)
    for dist in ("morphenv", "stable-baselines3", "torch", "gymnasium", "numpy", *extra):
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


def _callbacks(
    *,
    out: Path,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    eval_freq: int,
    eval_episodes: int,
    total: int,
    exact: bool,
    progress: str,
    normalizer: Any = None,
    checkpoint_freq: int = 0,
    resumed: Mapping[str, Any] | None = None,
    wall_s: Callable[[], float] = lambda: 0.0,
    critic_warmup_steps: int = 0,
    privileged: Any = None,
):
    """The callbacks of a run: the evaluation (periodic when ``eval_freq`` > 0; it also runs the
    final one), the checkpoints (every ``checkpoint_freq`` steps, 0: none), and, unless
    ``progress == "none"``, the progress display (``total`` steps, a lower bound unless ``exact``).
    ``normalizer``: the run's ``VecNormalize``, whose statistics the evaluated policy sees its
    observations through; ``resumed``: the checkpoint's state, which the callbacks continue from;
    ``wall_s``: the run's training wall clock so far (a checkpoint records it);
    ``critic_warmup_steps``: the critic warm-up (:class:`CriticWarmup`; 0: none);
    ``privileged``: the training dispersion of a privileged run (the evaluated policy observes
    its episodes' conditions, :class:`morphenv.privileged.PrivilegedPolicy`), else None."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    from morphenv.policies import NormalizedObservations, normalization_file
    from morphenv.policies.sb3 import fast_predictor
    from morphenv.rollout import eval_kwargs, evaluation_sets, rollout
    from morphenv.statistics import summarize

    class IndicesEvalCallback(BaseCallback):
        """Every ``eval_freq`` env steps: the paper's indices on the paper cases and the validation set."""

        def __init__(self, shown: Progress | None) -> None:
            super().__init__()
            self.shown = shown
            self.kwargs = eval_kwargs(env_id, env_kwargs)
            # the validation episodes: reset seeds validation_suite(eval_episodes).seeds, consecutive
            first = validation_suite(eval_episodes).seeds[0] if eval_episodes else 0
            self.sets = evaluation_sets(self.kwargs, episodes=eval_episodes, seed=first)
            self.next_eval = eval_freq if eval_freq > 0 else float("inf")  # 0: only the final evaluation
            self.best = -float("inf")
            self.seconds = 0.0  # time spent evaluating
            self.history: list[dict[str, Any]] = []
            if resumed is not None:
                self.next_eval, self.best, self.seconds = resumed["next_eval"], resumed["best"], resumed["eval_s"]
                self.history = list(resumed["history"])

        def state(self) -> dict[str, Any]:
            return {"next_eval": self.next_eval, "best": self.best, "eval_s": self.seconds, "history": self.history}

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
            policy = fast_predictor(self.model)
            policy = policy if normalizer is None else NormalizedObservations(policy, normalizer)
            if privileged is not None:
                from morphenv.privileged import PrivilegedPolicy

                policy = PrivilegedPolicy(policy, privileged)
            results = [rollout(policy, env_id, [(s["kwargs"], s["seeds"])], deterministic=True)[0] for s in self.sets]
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
                if normalizer is not None:
                    write_atomic(normalization_file(out / "best_model.zip"), pickle.dumps(normalizer))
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
                self.rollouts = self.model.num_timesteps // self.round_steps  # a resumed run's earlier rollouts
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

    class Checkpoints(BaseCallback):
        """Every ``checkpoint_freq`` steps, between rounds of collection (after the update of the
        round before, so a resumed run collects the very rounds the cut-off one would have and
        ends on the same step count): a checkpoint (:func:`_write_checkpoint`)."""

        def __init__(self) -> None:
            super().__init__()
            self.next_at = checkpoint_freq if resumed is None else resumed["next_checkpoint"]

        def _on_rollout_start(self) -> None:
            steps = self.model.num_timesteps
            if checkpoint_freq > 0 and steps >= self.next_at and steps < total:
                while self.next_at <= steps:
                    self.next_at += checkpoint_freq
                _write_checkpoint(out, self.model, normalizer, {**evaluator.state(), "next_checkpoint": self.next_at, "wall_s": wall_s()})

        def _on_step(self) -> bool:
            return True

    class CriticWarmup(BaseCallback):
        """``critic_warmup_steps``: every update whose rollout ended at or before that step
        trains the value function only. A gradient hook zeroes the actor's gradients then, so
        Adam leaves the actor exactly where it was (its moments stay 0); the hooks go once
        training ends (they are not part of the saved model)."""

        def _on_training_start(self) -> None:
            self.handles = [p.register_hook(self._gate) for p in actor_parameters(self.model)]

        def _gate(self, grad: Any) -> Any:
            return grad.mul(0.0) if self.model.num_timesteps <= critic_warmup_steps else grad

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            for handle in self.handles:
                handle.remove()

    shown = None
    if progress != "none":
        shown = Progress(_Bar() if progress == "bar" else _Line())
    evaluator = IndicesEvalCallback(shown)
    callbacks: list[BaseCallback] = [evaluator, Checkpoints()] + ([shown] if shown is not None else [])
    if critic_warmup_steps > 0:
        callbacks.append(CriticWarmup())
    return callbacks, evaluator


def actor_parameters(model: Any) -> list[Any]:
    """The parameters of a PPO model's actor: its own network (``mlp_extractor.policy_net``, which
    SB3 builds apart from the critic's; MlpPolicy's features extractor has no parameters),
    ``action_net`` and ``log_std``."""
    policy = model.policy
    std = [policy.log_std] if hasattr(policy, "log_std") else []
    return [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters(), *std]


def zero_init_action(model: Any) -> None:
    """``zero_init_action``: the policy's last action layer (``action_net``, weight and bias)
    set to zero, so the initial mean action is exactly 0 whatever the observation."""
    import torch

    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()


#: The env ``morphenv train`` trains on when none is named: the gain tuner.
DEFAULT_ENV_ID = next(env_id for env_id, kind in ALL_ENV_IDS.items() if kind == "gain_tuning")
#: Defaults where neither the arguments nor the hyperparameters say.
DEFAULT_TIMESTEPS = 100_000
DEFAULT_N_ENVS = 8
#: The files of a checkpoint (inside ``out/checkpoints/step-N/``) and its pointer.
CHECKPOINT_POINTER = "checkpoint.json"
CHECKPOINT_DIR = "checkpoints"
#: What a resumed run must share with the run it continues (``config.json``'s keys).
RUN_KEYS = (
    "algo",
    "library",
    "env_id",
    "env_kwargs",
    "algo_kwargs",
    "normalize",
    "timesteps",
    "n_envs",
    "seed",
    "eval_freq",
    "eval_episodes",
    "validation_suite",
    "checkpoint_freq",
    "zero_init_action",
    "critic_warmup_steps",
    "privileged",
)
#: A ``RUN_KEYS`` key a run's ``config.json`` may lack (written before the key was), and its value then.
RUN_KEY_DEFAULTS = {"library": DEFAULT_LIBRARY, **PPO_ONLY_KEYS, "privileged": False}
#: The suite the periodic evaluation validates on (its first ``eval_episodes`` scenarios), and
#: ``best_model.zip`` is chosen on: validation scenarios, outside the training seed range.
VALIDATION_SUITE = "val-v0"


def validation_suite(eval_episodes: int) -> Any:
    """The periodic evaluation's random episodes: the first ``eval_episodes`` (>= 1) scenarios of
    :data:`VALIDATION_SUITE`, as a :class:`~morphenv.suites.Suite`."""
    from morphenv import suites

    whole = suites.get(VALIDATION_SUITE)
    eval_episodes = check_int("eval_episodes", eval_episodes, 1, len(whole))
    return whole.head(eval_episodes)


def _hyperparams(algo: str, env_id: str, hyperparams: Any, overrides: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(merged entry, provenance)``: the entry of ``(algo, env_id)`` in ``hyperparams`` (None:
    the shipped file; a path: that YAML; a mapping: the entry itself), its keys overridden by
    ``overrides`` (``--algo-kwargs``). Every key checked (ParameterError naming it)."""
    from morphenv import hyperparams as hp

    if isinstance(hyperparams, Mapping):
        found, source = copy.deepcopy(dict(hyperparams)), "given"
        hp.check_entry(algo, env_id, found, "hyperparams")
    else:
        path = hp.shipped_file(algo) if hyperparams is None else Path(hyperparams)
        found, source = hp.entry(algo, env_id, path), ("shipped" if hyperparams is None else str(path))
    for key in ("n_envs", "n_timesteps", "env_kwargs"):
        if key in overrides:
            flag = {"n_envs": "n_envs (--n-envs)", "n_timesteps": "timesteps (--timesteps)", "env_kwargs": "env_kwargs (--env-kwargs)"}[key]
            raise ParameterError(f"algo_kwargs: {key!r} is set with {flag}, not in the algorithm kwargs", name=f"algo_kwargs.{key}")
    # the overrides' keys are those of the library the merged entry trains with
    library = hp.library({**found, **overrides})
    hp.check_entry(algo, env_id, overrides, "algo_kwargs", library_=library)
    if "library" in overrides:  # the entry's keys were checked against its own library
        hp.check_entry(algo, env_id, {k: v for k, v in found.items() if k not in overrides}, source, library_=library)
    provenance = {"source": source, "file": f"morphenv/hyperparams/{algo}.yml" if source == "shipped" else None, "entry": copy.deepcopy(found)}
    provenance["overrides"] = copy.deepcopy(dict(overrides))
    return {**found, **copy.deepcopy(dict(overrides))}, provenance


def _normalize_kwargs(value: Any, algo_kwargs: Mapping[str, Any]) -> dict[str, Any] | None:
    """The ``VecNormalize`` kwargs an entry's ``normalize`` asks for (None: no normalisation);
    the discount of the reward normalisation is the algorithm's unless given."""
    if value is False or value is None:
        return None
    kwargs = {} if value is True else dict(value)
    kwargs.setdefault("gamma", algo_kwargs.get("gamma", 0.99))
    return kwargs


def _rng_state(model: Any) -> dict[str, Any]:
    import random

    import numpy as np
    import torch

    state = {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        "action_space": model.action_space.np_random.bit_generator.state,
    }
    if _is_jax(model):
        # sbx's update key lives on the model, and its load reseeds it (PRNGKey(seed)); the
        # policy's exploration keys are saved with the policy in model.zip
        state["jax_key"] = np.asarray(model.key)
    return state


def _is_jax(model: Any) -> bool:
    from morphenv.algorithms import library_of_module

    return library_of_module(type(model).__module__) == "sbx"


def _set_rng_state(model: Any, state: Mapping[str, Any]) -> None:
    import random

    import numpy as np
    import torch

    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    model.action_space.np_random.bit_generator.state = state["action_space"]
    if "jax_key" in state:
        import jax.numpy as jnp

        model.key = jnp.asarray(state["jax_key"])


def _write_checkpoint(out: Path, model: Any, normalizer: Any, callbacks: Mapping[str, Any]) -> Path:
    """A checkpoint of the run so far in ``out/checkpoints/step-N/``: the model, the replay buffer
    (off-policy), the ``VecNormalize`` statistics, the RNG states, ``num_timesteps`` and the
    callbacks' state. Written into a hidden folder, renamed into place once complete, and only
    then named by ``out/checkpoint.json`` (atomically): a run killed at any point leaves the
    previous checkpoint in force. Older checkpoints are deleted once the new one is."""
    import io
    import shutil
    import tempfile

    steps = int(model.num_timesteps)
    root = out / CHECKPOINT_DIR
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=root, prefix=f".step-{steps}."))
    buffer = io.BytesIO()
    model.save(buffer)
    write_atomic(tmp / "model.zip", buffer.getvalue())
    if getattr(model, "replay_buffer", None) is not None:
        write_atomic(tmp / "replay_buffer.pkl", pickle.dumps(model.replay_buffer, protocol=pickle.HIGHEST_PROTOCOL))
    if normalizer is not None:
        write_atomic(tmp / "vecnormalize.pkl", pickle.dumps(normalizer))
    write_atomic(tmp / "state.pkl", pickle.dumps({"num_timesteps": steps, "rng": _rng_state(model), "callbacks": dict(callbacks)}))
    final = root / f"step-{steps}"
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    write_atomic(out / CHECKPOINT_POINTER, json.dumps({"dir": f"{CHECKPOINT_DIR}/{final.name}", "num_timesteps": steps}) + "\n")
    for other in root.iterdir():
        if other != final:
            shutil.rmtree(other, ignore_errors=True)
    return final


def _read_checkpoint(out: Path) -> Path | None:
    """The checkpoint ``out/checkpoint.json`` names, or None when there is none."""
    pointer = out / CHECKPOINT_POINTER
    if not pointer.is_file():
        return None
    try:
        where = out / json.loads(pointer.read_text())["dir"]
    except (OSError, ValueError, KeyError) as exc:
        raise ParameterError(f"cannot read the checkpoint pointer {pointer}: {exc}") from None
    if not (where / "state.pkl").is_file():
        raise ParameterError(f"{pointer} names {where}, which holds no complete checkpoint")
    return where


def _clear_run(out: Path) -> None:
    """Removes what an earlier run in ``out`` left (its evaluations, checkpoints, best model)."""
    import shutil

    from morphenv.policies import normalization_file

    for stale in ("evaluations.jsonl", "best_model.zip", normalization_file(out / "best_model.zip").name, CHECKPOINT_POINTER, "vecnormalize.pkl"):
        (out / stale).unlink(missing_ok=True)
    shutil.rmtree(out / CHECKPOINT_DIR, ignore_errors=True)


def _resume_seed(seed: int, n_envs: int, steps: int) -> int:
    """The base reset seed of a resumed run's envs: derived from the checkpoint's step count, so
    the continuation does not replay the first episodes' scenarios, and inside the training range."""
    from morphenv.suites import SEED_RANGES

    return (int(seed) + int(steps)) % (SEED_RANGES["train"].stop - int(n_envs) + 1)


def train(
    env_id: str = DEFAULT_ENV_ID,
    algo: str = "ppo",
    timesteps: int | None = None,
    n_envs: int | None = None,
    seed: int = 0,
    out: str | Path = "runs/morphenv",
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    algo_kwargs: Mapping[str, Any] | None = None,
    hyperparams: str | Path | Mapping[str, Any] | None = None,
    eval_freq: int | None = None,
    eval_episodes: int = 5,
    checkpoint_freq: int | None = None,
    resume: bool = False,
    device: str = "cpu",
    torch_threads: int | None = None,
    progress: bool | str = True,
    verbose: int = 0,
    overwrite: bool = False,
    command: list[str] | None = None,
) -> dict[str, Any]:
    """Trains ``algo`` on ``n_envs`` copies of ``env_id`` (one :class:`~morphenv.sb3.MorphVecEnv`,
    in SB3's ``VecNormalize`` when the hyperparameters ask for it) and writes ``out/model.zip`` and
    ``out/config.json`` (see the module docs).

    Args:
        env_id: a registered morphenv id.
        algo: ``"ppo"``, ``"sac"`` or ``"td3"`` (``MlpPolicy``; TD3 gets Gaussian action noise of
            std :data:`TD3_ACTION_NOISE` unless the hyperparameters set ``action_noise`` to a
            number, the std, or ``None``).
        timesteps: total environment steps (over all envs; default the entry's ``n_timesteps``,
            else 100 000); SB3 rounds it up to whole rounds of collection
            (:func:`planned_timesteps`, recorded as ``planned_timesteps``).
        n_envs: sub-environments, stepped together in Rust (default the entry's, else 8).
        seed: seeds SB3 (torch, numpy) and the envs (sub-env ``i`` gets ``seed + i``).
        env_kwargs: keyword arguments of the env (:class:`morphenv.envs.MorphEnv`).
        algo_kwargs: overrides of the hyperparameters' keys (JSON-able: e.g. ``{"n_steps": 256,
            "policy_kwargs": {"net_arch": [64, 64]}, "normalize": false}``).
        hyperparams: None: the shipped entry of ``(algo, env_id)`` (:mod:`morphenv.hyperparams`);
            a path: that YAML file's entry; a mapping: the entry itself (``{}``: SB3's defaults).
        eval_freq: evaluate every this many env steps (default ``timesteps // 10``; 0: only the
            final evaluation, which always runs).
        eval_episodes: validation episodes per evaluation, the first that many scenarios of
            :data:`VALIDATION_SUITE` (at most its 100; 0: the paper cases only).
        checkpoint_freq: write a checkpoint (model, replay buffer, normalisation, RNG states,
            step count) every this many env steps, between rounds of collection (default
            ``timesteps // 10``; 0: none).
        resume: continue the run in ``out``: from its checkpoint if it has one (same settings,
            else ParameterError), from the start if it has none; a finished run is returned as it is.
        device: torch device (``"cpu"`` default: SB3's MLPs run faster there; ``"auto"`` picks CUDA).
        torch_threads: ``torch.set_num_threads`` (default :data:`DEFAULT_TORCH_THREADS`, 1: on
            this 2-core machine a second thread gained PPO 1.2x when the machine was quiet and
            lost 10x beside other work, fighting the env's Rust threads: 6,000-7,000 steps/s with
            1 and 400-600 with 2; docs/rl.md).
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
        ParameterError: a bad argument (unknown env id, algorithm, hyperparameter, ...).
    """
    sb3 = _require_sb3()
    import numpy as np
    import torch
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    from morphenv import hyperparams as hp
    from morphenv import suites
    from morphenv.policies import normalization_file
    from morphenv.rollout import HELD_OUT_SEED
    from morphenv.sb3 import MorphVecEnv, resolve_env_id
    from morphenv.suites import SEED_RANGES

    env_id = resolve_env_id(env_id)
    if algo not in ALGOS:
        raise ParameterError(f"unknown algo {algo!r}: valid choices are {', '.join(ALGOS)}", name="algo", valid=", ".join(ALGOS))
    if not isinstance(algo_kwargs, (Mapping, type(None))):
        raise ParameterError(f"algo_kwargs must be a mapping, got {type(algo_kwargs).__name__}", name="algo_kwargs")
    merged, provenance = _hyperparams(algo, env_id, hyperparams, algo_kwargs or {})
    own, algo_kwargs = hp.split(merged)
    library = hp.library(own)
    lib = sb3 if library == DEFAULT_LIBRARY else _require_library(library)
    if timesteps is None:
        timesteps = own.get("n_timesteps", DEFAULT_TIMESTEPS)
        timesteps = int(timesteps) if isinstance(timesteps, float) and timesteps.is_integer() else timesteps  # YAML's 1e6
    if n_envs is None:
        n_envs = own.get("n_envs", DEFAULT_N_ENVS)
    if eval_freq is None and isinstance(timesteps, (int, np.integer)):
        eval_freq = max(int(timesteps) // 10, 1)
    if checkpoint_freq is None and isinstance(timesteps, (int, np.integer)):
        checkpoint_freq = max(int(timesteps) // 10, 1)
    for name, value, lo in (
        ("timesteps", timesteps, 1),
        ("n_envs", n_envs, 1),
        ("seed", seed, 0),
        ("eval_freq", eval_freq, 0),
        ("checkpoint_freq", checkpoint_freq, 0),
    ):
        check_int(name, value, lo)
    check_int("eval_episodes", eval_episodes, 0, len(suites.get(VALIDATION_SUITE)))  # the validation suite's size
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
    env_kwargs = {**(own.get("env_kwargs") or {}), **(env_kwargs or {})}
    normalize = _normalize_kwargs(own.get("normalize", False), algo_kwargs)
    # A deep copy: SB3 writes into nested dicts such as policy_kwargs (use_sde), which would
    # leak into the caller's kwargs and config.json (and TD3's policy refuses use_sde).
    algo_kwargs = copy.deepcopy(algo_kwargs)
    recorded_kwargs = copy.deepcopy(algo_kwargs)
    if algo == "td3" or "action_noise" in own:
        sigma = own.get("action_noise", TD3_ACTION_NOISE)
        if sigma is not None:
            check_float("action_noise", sigma, 0.0)
        recorded_kwargs["action_noise"] = sigma
    out = Path(out)
    run = {
        "algo": algo,
        "library": library,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "algo_kwargs": recorded_kwargs,
        "normalize": normalize,
        "timesteps": int(timesteps),
        "n_envs": int(n_envs),
        "seed": int(seed),
        "eval_freq": int(eval_freq),
        "eval_episodes": int(eval_episodes),
        # a run validated elsewhere (before this key: seeds 20 000 + i, training seeds) is not resumed
        "validation_suite": VALIDATION_SUITE,
        "checkpoint_freq": int(checkpoint_freq),
        "zero_init_action": bool(own.get("zero_init_action", RUN_KEY_DEFAULTS["zero_init_action"])),
        "critic_warmup_steps": int(own.get("critic_warmup_steps", RUN_KEY_DEFAULTS["critic_warmup_steps"])),
        "privileged": bool(own.get("privileged", RUN_KEY_DEFAULTS["privileged"])),
    }
    config_path = out / "config.json"
    previous = _previous_run(config_path) if resume else None
    if previous is not None:
        # JSON round trip: what config.json holds (tuples as lists)
        before = {k: previous.get(k, RUN_KEY_DEFAULTS.get(k)) for k in RUN_KEYS}
        mismatched = [k for k in RUN_KEYS if json.loads(json.dumps(run[k])) != before[k]]
        if mismatched:
            k = mismatched[0]
            raise ParameterError(
                f"cannot resume {out}: its run has {k} = {json.dumps(before[k])}, this one {json.dumps(run[k])} (choose another --out, or --overwrite)",
                name=k,
            )
        if previous.get("status") == "finished" and (out / "model.zip").is_file():
            return previous
    checkpoint = _read_checkpoint(out) if previous is not None else None
    if (out / "model.zip").exists() and not overwrite and previous is None:
        raise ParameterError(f"{out / 'model.zip'} exists: choose another --out, pass --overwrite, or --resume a cut-off run")

    venv = MorphVecEnv(env_id, n_envs=int(n_envs), seed=int(seed), **env_kwargs)  # validates env_kwargs
    if run["privileged"]:
        from morphenv.privileged import PrivilegedObservations

        venv = PrivilegedObservations(venv, env_kwargs.get("dispersion"))
    out.mkdir(parents=True, exist_ok=True)
    if checkpoint is None:
        _clear_run(out)

    if torch_threads is None:
        torch_threads = DEFAULT_TORCH_THREADS
    check_int("torch_threads", torch_threads, 1)
    torch.set_num_threads(int(torch_threads))
    if recorded_kwargs.get("action_noise") is not None:
        from stable_baselines3.common.noise import NormalActionNoise

        act_dim = venv.action_space.shape[0]
        algo_kwargs["action_noise"] = NormalActionNoise(np.zeros(act_dim), float(recorded_kwargs["action_noise"]) * np.ones(act_dim))
    algo_kwargs = hp.with_objects(algo_kwargs, library)

    tensorboard = _has("tensorboard")
    formats = ["csv"] + (["tensorboard"] if tensorboard else []) + (["stdout"] if verbose else [])
    bar = progress is True and _has("tqdm") and _has("rich")
    progress_mode = "bar" if bar else ("print" if progress in (True, "print") else "none")

    config: dict[str, Any] = {
        "command": shlex.join(command) if command else None,
        **run,
        "policy": "MlpPolicy",
        "hyperparams": provenance,
        "device": device,
        "torch_threads": torch_threads,
        "validation_seed": suites.get(VALIDATION_SUITE).seeds[0],
        "held_out_seed": HELD_OUT_SEED,
        "versions": versions(library),
        "logging": {"formats": formats, "progress": progress_mode},
        "status": "running",
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    Algo = _trainer_class(library, ALGOS[algo])
    resumed = None
    if checkpoint is not None:
        state = pickle.loads((checkpoint / "state.pkl").read_bytes())
        resumed = state["callbacks"]
        config["started"] = previous.get("started", config["started"])
        config["resumed"] = [*previous.get("resumed", []), {"from_timesteps": state["num_timesteps"], "at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}]
        env = VecNormalize.load(str(checkpoint / "vecnormalize.pkl"), venv) if normalize is not None else venv
        model = Algo.load(str(checkpoint / "model.zip"), env=env, device=device)
        if (checkpoint / "replay_buffer.pkl").is_file():
            model.load_replay_buffer(checkpoint / "replay_buffer.pkl")
        _set_rng_state(model, state["rng"])
        venv.seed(_resume_seed(int(seed), int(n_envs), state["num_timesteps"]))
        model._last_obs = None  # the envs' episodes in flight were lost: learn() resets them
        _keep_evaluations(out / "evaluations.jsonl", state["num_timesteps"])
        if (out / "progress.csv").exists():  # SB3's CSV logger truncates its file
            os.replace(out / "progress.csv", out / f"progress-before-step-{state['num_timesteps']}.csv")
    else:
        env = VecNormalize(venv, **normalize) if normalize is not None else venv
        try:
            model = Algo("MlpPolicy", env, seed=int(seed), device=device, verbose=verbose, **algo_kwargs)
        except (TypeError, ValueError, AssertionError) as exc:
            raise ParameterError(f"bad algo kwargs for {lib.__name__}.{ALGOS[algo]}: {exc}") from None
        if run["zero_init_action"]:
            zero_init_action(model)
    write_atomic(config_path, json.dumps(_finite(config), indent=2) + "\n")
    normalizer = env if normalize is not None else None
    wall_before = float(resumed.get("wall_s", 0.0)) if resumed else 0.0  # the cut-off run's time up to its checkpoint
    learning_since = time.time()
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
        normalizer=normalizer,
        checkpoint_freq=int(checkpoint_freq),
        resumed=resumed,
        wall_s=lambda: wall_before + time.time() - learning_since,
        critic_warmup_steps=int(run["critic_warmup_steps"]),
        privileged=env_kwargs.get("dispersion") if run["privileged"] else None,
    )
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="rich is experimental")  # tqdm.rich, under the bar
            # Progress, not SB3's bar: its total is the budget asked
            model.learn(total_timesteps=int(timesteps) - int(model.num_timesteps), callback=callbacks, reset_num_timesteps=checkpoint is None)
    except KeyboardInterrupt:
        model.save(out / "interrupted_model.zip")
        config.update(status="interrupted", planned_timesteps=planned, num_timesteps=int(model.num_timesteps), files={"model": "interrupted_model.zip"})
        write_atomic(config_path, json.dumps(_finite(config), indent=2) + "\n")
        raise
    wall = wall_before + time.time() - learning_since
    eval_s = evaluator.seconds  # evaluations inside learn()
    model.save(out / "model.zip")
    if normalizer is not None:
        write_atomic(normalization_file(out / "model.zip"), pickle.dumps(normalizer))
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
            "normalization": "vecnormalize.pkl" if normalizer is not None else None,
            "best_model": "best_model.zip" if (out / "best_model.zip").exists() else None,
            "log": "progress.csv",
            "evaluations": "evaluations.jsonl",
        },
    )
    write_atomic(config_path, json.dumps(_finite(config), indent=2) + "\n")
    _remove_checkpoints(out)
    return config


def _previous_run(config_path: Path) -> dict[str, Any] | None:
    """The ``config.json`` of the run in ``out`` (None when there is none to resume)."""
    if not config_path.is_file():
        return None
    try:
        return json.loads(config_path.read_text())
    except (OSError, ValueError):
        return None  # written atomically, so unreadable means not ours: start afresh


def _keep_evaluations(path: Path, steps: int) -> None:
    """Drops the evaluations a cut-off run logged after its checkpoint (the resumed run redoes them)."""
    if not path.is_file():
        return
    lines = [line for line in path.read_text().splitlines() if line.strip() and json.loads(line)["timesteps"] <= steps]
    write_atomic(path, "".join(line + "\n" for line in lines))


def _remove_checkpoints(out: Path) -> None:
    """A finished run needs no checkpoint (a replay buffer can be hundreds of MB)."""
    import shutil

    (out / CHECKPOINT_POINTER).unlink(missing_ok=True)
    shutil.rmtree(out / CHECKPOINT_DIR, ignore_errors=True)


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
