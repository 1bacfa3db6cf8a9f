"""The best-constant-action floor (morphenv.constant_action): its batch returns are the single
env's, its search is reproducible, and its file is a policy `morphenv score` flies."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("cmaes")

from morphenv.constant_action import ConstantAction, episode_returns, search  # noqa: E402
from morphenv.envs import ACTION_DIMS  # noqa: E402
from morphenv.errors import ParameterError  # noqa: E402
from morphenv.policies import load_policy  # noqa: E402

GAIN_TUNING = "morphenv/GainTuning-v2"
SHORT = {"episode_steps": 30}


def single_env_return(action, seed, **kwargs):
    env = gym.make(GAIN_TUNING, **kwargs)
    env.reset(seed=seed)
    total = 0.0
    while True:
        _, r, terminated, truncated, _ = env.step(action)
        total += r
        if terminated or truncated:
            return total


def test_batch_returns_are_the_single_envs():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (3, ACTION_DIMS[GAIN_TUNING])).astype(np.float32)  # what the batch takes
    seeds = [5, 17]
    got = episode_returns(GAIN_TUNING, SHORT, actions, seeds)
    for c, a in enumerate(actions):
        for s, seed in enumerate(seeds):
            assert got[c, s] == pytest.approx(single_env_return(a, seed, **SHORT), rel=1e-12)


def test_search_is_reproducible_and_writes_a_policy_file(tmp_path):
    kwargs = {**SHORT, "gains": "tuned-mmfac-v0"}
    a = search(GAIN_TUNING, kwargs, seed=3, generations=2, population=4, scenarios=2, out=tmp_path / "a.json")
    b = search(GAIN_TUNING, kwargs, seed=3, generations=2, population=4, scenarios=2)
    assert a["constant_action"] == b["constant_action"] and len(a["history"]) == 2
    loaded = load_policy(str(tmp_path / "a.json"))
    assert loaded.env_id == GAIN_TUNING and loaded.env_kwargs["gains"] == "tuned-mmfac-v0" and loaded.algo == "constant"
    actions, _ = loaded.policy.predict(np.zeros((4, 18), dtype=np.float32))
    assert actions.shape == (4, ACTION_DIMS[GAIN_TUNING])
    np.testing.assert_allclose(actions[0], a["constant_action"], rtol=1e-6)
    assert json.loads((tmp_path / "a.json").read_text())["search"]["seed"] == 3


def test_a_bad_constant_action_is_refused_by_name():
    with pytest.raises(ParameterError, match="constant_action"):
        ConstantAction([0.0, 1.0], GAIN_TUNING)
    with pytest.raises(ParameterError, match="constant_action"):
        ConstantAction([float("nan")] * ACTION_DIMS[GAIN_TUNING], GAIN_TUNING)
    with pytest.raises(ParameterError, match="generations"):
        search(GAIN_TUNING, SHORT, generations=0)
