"""``morphenv rl-study``: the Optuna study behind the shipped hyperparameters.

Each trial trains ``algo`` on ``env_id`` for a short proxy budget from the shipped entry
(``morphenv/hyperparams/<algo>.yml``) with some keys sampled (:data:`SPACES`), seeded inside
the training seed range, and is scored on the first ``val_scenarios`` scenarios of ``val-v0``
(never a test suite): the suite-mean ATAE of its deterministic policy divided by MMFAC's with
the paper's gains on the same scenarios, plus a penalty where TEC passes +5 % or an episode
fails. Lower is better. The study lives in an Optuna journal file (default
``studies/<algo>-<env>.journal`` at the repository root, committed), so it goes on across
sessions and machines: run the command again and it adds trials to the same study; several
processes may share the file.

    morphenv rl-study --env morphenv/GainTuning-v2 --algo ppo --trials 16 --timesteps 100000

The best trial's values are then copied into the YAML by hand, with the study's name, trial
number and score beside them (the YAML says where each entry came from).
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from morphenv._checks import check_int
from morphenv.errors import ParameterError

__all__ = ["SPACES", "objective_value", "run_study"]

#: Sampled keys per algorithm: (kind, low, high) or ("choice", options).
SPACES: dict[str, dict[str, tuple[Any, ...]]] = {
    "ppo": {
        "learning_rate": ("log", 1e-5, 1e-3),
        "log_std_init": ("float", -4.0, -1.0),
        "gamma": ("float", 0.9, 0.995),
        "n_steps": ("choice", [128, 256, 512]),
        "n_epochs": ("choice", [5, 10, 20]),
        "clip_range": ("float", 0.1, 0.3),
    },
    "sac": {
        "learning_rate": ("log", 1e-5, 1e-3),
        "log_std_init": ("float", -4.0, -1.0),
        "gamma": ("float", 0.9, 0.995),
        "tau": ("log", 1e-3, 5e-2),
    },
    "td3": {
        "learning_rate": ("log", 1e-5, 1e-3),
        "gamma": ("float", 0.9, 0.995),
        "action_noise": ("log", 0.01, 0.3),
    },
}
#: Keys that belong to ``policy_kwargs`` rather than to the algorithm.
POLICY_KEYS = ("log_std_init",)
#: TEC may rise this much over MMFAC's before the penalty starts (the acceptance rule).
TEC_LIMIT = 1.05


def objective_value(ratios: Mapping[str, float], failures: int) -> float:
    """ATAE ratio, plus 10 per unit of TEC ratio above :data:`TEC_LIMIT`, plus 1 per failure."""
    return float(ratios["atae"] + 10.0 * max(0.0, ratios["tec"] - TEC_LIMIT) + failures)


def _sample(trial: Any, algo: str) -> dict[str, Any]:
    kwargs: dict[str, Any] = {}
    policy: dict[str, Any] = {}
    for name, spec in SPACES[algo].items():
        kind = spec[0]
        if kind == "choice":
            value = trial.suggest_categorical(name, spec[1])
        else:
            value = trial.suggest_float(name, spec[1], spec[2], log=kind == "log")
        (policy if name in POLICY_KEYS else kwargs)[name] = value
    if policy:
        kwargs["policy_kwargs"] = policy
    return kwargs


def _score(run_dir: Path, suite: Any) -> tuple[dict[str, float], int]:
    """The trial's ratios to MMFAC and its failures, scored exactly as ``morphenv benchmark``
    scores a seed."""
    from morphenv.benchmark import BASELINES, SCORE_RESAMPLES, seed_score
    from morphenv.scoring import score_suites

    score = seed_score(score_suites(run_dir, [suite], baselines=BASELINES, n_resamples=SCORE_RESAMPLES))
    return score["ratios"][BASELINES[0]], score["failures"]


def run_study(
    env_id: str = "morphenv/GainTuning-v2",
    algo: str = "ppo",
    *,
    trials: int = 16,
    timesteps: int = 100_000,
    val_scenarios: int = 30,
    storage: str | Path | None = None,
    study_name: str | None = None,
    out: str | Path = "runs/rl-study",
    seed: int = 0,
) -> dict[str, Any]:
    """Adds ``trials`` trials to the study (see the module docs); returns the best so far."""
    try:
        import optuna
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend
    except ImportError:
        raise ParameterError("morphenv rl-study needs optuna: pip install 'morphenv[tune]'") from None
    from morphenv import suites
    from morphenv.envs import resolve_env_id
    from morphenv.train import ALGOS, train

    env_id = resolve_env_id(env_id)
    if algo not in SPACES or algo not in ALGOS:
        raise ParameterError(f"unknown algo {algo!r}: valid choices are {', '.join(SPACES)}", name="algo", valid=", ".join(SPACES))
    for name, value, lo in (("trials", trials, 1), ("timesteps", timesteps, 1), ("val_scenarios", val_scenarios, 1), ("seed", seed, 0)):
        check_int(name, value, lo)
    short = env_id.split("/")[-1].lower()
    path = Path(storage) if storage is not None else Path("studies") / f"{algo}-{short}.journal"
    path.parent.mkdir(parents=True, exist_ok=True)
    journal = JournalStorage(JournalFileBackend(str(path)))
    name = study_name or f"{algo}-{short}"
    study = optuna.create_study(study_name=name, storage=journal, direction="minimize", load_if_exists=True)
    # A session that goes on with the study seeds its sampler past the trials already there, so
    # it does not draw the same first (random) points again.
    study.sampler = optuna.samplers.TPESampler(seed=int(seed) + len(study.trials))
    suite = suites.get("val-v0").head(int(val_scenarios))
    out = Path(out)

    def objective(trial: Any) -> float:
        kwargs = _sample(trial, algo)
        run_dir = out / name / f"trial-{trial.number}"
        t0 = time.time()
        quiet = {"eval_freq": 0, "eval_episodes": 0, "progress": False, "overwrite": True}
        train(env_id, algo, timesteps=int(timesteps), seed=trial.number, out=run_dir, algo_kwargs=kwargs, **quiet)
        ratios, failures = _score(run_dir, suite)
        trial.set_user_attr("ratios", ratios)
        trial.set_user_attr("failures", failures)
        trial.set_user_attr("seconds", round(time.time() - t0, 1))
        trial.set_user_attr("kwargs", json.loads(json.dumps(kwargs)))
        return objective_value(ratios, failures)

    study.optimize(objective, n_trials=int(trials))
    best = study.best_trial
    return {"study": name, "storage": str(path), "trials": len(study.trials), "best": {"number": best.number, "value": best.value, **best.user_attrs}}
