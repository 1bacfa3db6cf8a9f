"""Every set used for reporting or for choosing a model is held out from training.

The training suites are ``train-v0`` and what ``morphenv train`` flies: sub-env ``i`` reset with
``seed + i`` (kept in the training seed range, a resumed run's base seed too), then each sub-env's
episode stream (a fresh 64-bit episode seed per episode, same-step autoreset). The sets checked:
``train``'s periodic validation (which chooses ``best_model.zip``), the benchmark's scored suite
and its learning-curve validation set, ``score``'s default suites and the ``test-v0`` /
``test-noise-v0`` / ``val-v0`` suites, robustness's default runs (a paper case), and rl_study's
objective set. A scenario is compared by its reset seed and, where two could still coincide, by
the episode seed it is flown with (two episodes with one episode seed are the same scenario).
"""

from __future__ import annotations

import importlib.util
import inspect

import gymnasium as gym
import numpy as np
import pytest

import morphenv  # noqa: F401  (registers the envs)
from morphenv import suites
from morphenv.suites import SEED_RANGES

TRAIN_RANGE = SEED_RANGES["train"]
ENV_ID = "morphenv/GainTuning-v2"
needs_sb3 = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None, reason="stable-baselines3 is not installed")


def _random_seeds(suite) -> set[int]:
    return {int(r.seed) for r in suite if r.kind == "random"}


def _episode_seeds(reset_seeds, follow: int = 0) -> set[int]:
    """The episode seeds an env flies after ``reset(seed=s)`` for each ``s``, and ``follow`` more
    episodes of its stream (what a training sub-env's later episodes are)."""
    env = gym.make(ENV_ID)
    out = set()
    for s in reset_seeds:
        _, info = env.reset(seed=int(s))
        out.add(int(info["episode_seed"]))
        for _ in range(follow):
            _, info = env.reset()
            out.add(int(info["episode_seed"]))
    return out


def _assert_held_out(name: str, suite) -> None:
    """No random scenario of ``suite`` is a ``train-v0`` scenario, nor in the training seed range."""
    seeds = _random_seeds(suite)
    assert not seeds & _random_seeds(suites.get("train-v0")), f"{name} shares scenarios with train-v0"
    assert not any(s in TRAIN_RANGE for s in seeds), f"{name} has reset seeds in the training range"


@pytest.mark.parametrize("name", ["val-v0", "test-v0", "test-noise-v0", "paper"])
def test_validation_and_test_suites_are_disjoint_from_training(name):
    suite = suites.get(name)
    assert suite.split in ("val", "test", "paper")
    _assert_held_out(name, suite)
    if name == "paper":
        assert all(r.kind == "paper" for r in suite)  # train-v0 holds random scenarios only


def test_score_defaults_and_the_benchmarks_scored_suite_are_test_suites():
    from morphenv.benchmark import benchmark
    from morphenv.scoring import DEFAULT_SUITES

    for name in DEFAULT_SUITES:
        assert suites.get(name).split in ("paper", "test")
        _assert_held_out(name, suites.get(name))
    scored = suites.get(inspect.signature(benchmark).parameters["suite"].default)
    assert scored.split == "test"
    _assert_held_out("benchmark's suite", scored)
    # score --episodes N: the first N of test-v0
    _assert_held_out("test-v0.head(20)", suites.get("test-v0").head(20))


def test_train_validates_on_val_v0():
    from morphenv.train import VALIDATION_SUITE, validation_suite

    assert VALIDATION_SUITE == "val-v0"
    for n in (1, 5, 100):
        v = validation_suite(n)
        assert v.split == "val" and list(v.seeds) == list(suites.get("val-v0").seeds)[:n]
        _assert_held_out(f"train's validation ({n})", v)
    with pytest.raises(morphenv.ParameterError, match="eval_episodes"):
        validation_suite(101)


def test_every_reset_seed_train_uses_is_in_the_training_range():
    from morphenv.train import _resume_seed

    last = TRAIN_RANGE.stop
    for seed, n_envs in ((0, 1), (0, 8), (last - 8, 8), (last - 1, 1), (12_345, 16)):
        assert all(seed + i in TRAIN_RANGE for i in range(n_envs))
        for steps in (0, 1, 2048, 10**9 - 1, 10**12 + 7):  # a resumed run's base seed
            base = _resume_seed(seed, n_envs, steps)
            assert all(base + i in TRAIN_RANGE for i in range(n_envs))


def test_trainings_episode_streams_miss_the_held_out_scenarios():
    # the benchmark's seeds k * n_envs (k < 5, n_envs 8) and train's default seed, 50 episodes each
    trained = _episode_seeds(range(0, 5 * 8), follow=50)
    held_out = _episode_seeds(set().union(*(_random_seeds(suites.get(n)) for n in ("val-v0", "test-v0"))))
    assert len(held_out) == 400 and len(trained) == 40 * 51
    assert not trained & held_out


@needs_sb3
def test_train_flies_its_validation_on_val_v0_and_trains_on_its_own_seeds(tmp_path, monkeypatch):
    import morphenv.rollout as rollout_module
    import morphenv.sb3 as sb3_module
    from morphenv.train import train

    flown, trained_on = [], []
    real_rollout, real_venv = rollout_module.rollout, sb3_module.MorphVecEnv

    def recording_rollout(policy, env_id, batches, **kw):
        flown.extend((dict(kwargs), list(seeds)) for kwargs, seeds in batches)
        return real_rollout(policy, env_id, batches, **kw)

    def recording_venv(env_id, n_envs=1, seed=None, **kw):
        trained_on.extend(seed + i for i in range(n_envs))
        return real_venv(env_id, n_envs=n_envs, seed=seed, **kw)

    monkeypatch.setattr(rollout_module, "rollout", recording_rollout)
    monkeypatch.setattr(sb3_module, "MorphVecEnv", recording_venv)
    run = {
        "algo": "ppo",
        "timesteps": 64,
        "n_envs": 2,
        "seed": 3,
        "out": tmp_path / "run",
        "env_kwargs": {"max_episode_steps": 8},
        "algo_kwargs": {"n_steps": 32, "batch_size": 32, "n_epochs": 1},
        "eval_freq": 0,
        "eval_episodes": 3,
        "torch_threads": 1,
        "progress": False,
    }
    config = train(ENV_ID, **run)
    assert trained_on == [3, 4] and config["validation_suite"] == "val-v0"
    random = [seeds for kwargs, seeds in flown if kwargs.get("scenario") == "random"]
    assert random == [list(suites.get("val-v0").seeds)[:3]]
    assert not set(random[0]) & set(trained_on)
    assert not _episode_seeds(random[0]) & _episode_seeds(trained_on, follow=20)

    # a run validated the old way (seeds 20000 + i, before config.json had validation_suite) is
    # not resumed: its learning curve and best model would mix two validation sets
    import json

    from morphenv.errors import ParameterError

    path = tmp_path / "run" / "config.json"
    old = json.loads(path.read_text())
    del old["validation_suite"]
    old["status"] = "running"
    path.write_text(json.dumps(old))
    with pytest.raises(ParameterError, match="validation_suite") as e:
        train(ENV_ID, **run, resume=True)
    assert e.value.name == "validation_suite"


def test_the_benchmarks_learning_curve_baselines_fly_trains_validation(monkeypatch):
    import morphenv.evaluation as evaluation
    from morphenv.benchmark import _validation_baselines
    from morphenv.train import validation_suite

    seen = []

    class Stop(Exception):
        pass

    def capture(controller, gain_sets, suite, *a, **kw):
        seen.append(suite)
        raise Stop

    monkeypatch.setattr(evaluation, "evaluate_gains", capture)
    with pytest.raises(Stop):
        _validation_baselines(ENV_ID, {}, 5)
    (suite,) = seen
    assert suite.split == "val" and suite.refs == validation_suite(5).refs
    _assert_held_out("the learning curves' validation", suite)


def test_rl_studys_objective_is_scored_on_val_v0(tmp_path, monkeypatch):
    pytest.importorskip("optuna")
    import morphenv.rl_study as rl_study
    import morphenv.train as train_module

    trained, scored = [], []
    monkeypatch.setattr(train_module, "train", lambda env_id, algo, *, seed, **kw: trained.append(seed))

    def fake_score(run_dir, suite):
        scored.append(suite)
        return {"atae": 1.0, "ase": 1.0, "tec": 1.0}, 0

    monkeypatch.setattr(rl_study, "_score", fake_score)
    rl_study.run_study("morphenv/GainTuning-v2", "ppo", trials=2, timesteps=64, val_scenarios=30, storage=tmp_path / "s.journal", out=tmp_path / "runs")
    assert trained == [0, 1] and len(scored) == 2
    for suite in scored:
        assert suite.split == "val" and suite.refs == suites.get("val-v0").head(30).refs
        _assert_held_out("rl_study's objective set", suite)


def test_robustness_runs_by_default_on_a_paper_case():
    from morphenv.robustness import robustness

    params = inspect.signature(robustness).parameters
    assert params["suite"].default is None and params["scenario"].default in (None, "paper")
    # (a paper case is in no training suite: train-v0 holds random scenarios only)
    assert all(r.kind == "random" for r in suites.get("train-v0").head(1000))


def test_a_val_v0_episode_is_never_one_of_the_first_reset_episodes_of_training():
    # the first episodes of train-v0's first 2000 reset seeds (what tuners and train's low seeds fly)
    held_out = _episode_seeds(_random_seeds(suites.get("val-v0")))
    first = _episode_seeds(np.arange(0, 2000))
    assert not first & held_out


def test_rollout_evaluates_held_out_set_lies_in_the_test_range():
    """``morphenv.rollout.evaluate``'s randomised set (its default seeds) is held out too."""
    from morphenv.rollout import HELD_OUT_EPISODES, HELD_OUT_SEED, evaluation_sets
    from morphenv.suites import Suite

    (random_set,) = [s for s in evaluation_sets({}) if s["key"] == "random"]
    assert random_set["seeds"] == list(range(HELD_OUT_SEED, HELD_OUT_SEED + HELD_OUT_EPISODES))
    assert all(s in suites.SEED_RANGES["test"] for s in random_set["seeds"])
    _assert_held_out("rollout.evaluate's held-out set", Suite("held-out", "test", "rollout.evaluate's randomised set", seeds=random_set["seeds"]))
