"""The v2 reward and action spaces: what an RL library relies on, pinned as properties.

- every step's reward is in [-1, 1], every step that does not crash earns at least 0 and a crash
  step earns exactly -crash, over random, zero and adversarial policies in every env;
- so crashing never pays: from the state before a crash, flying on (MMFAC, or anything that
  survives) earns more than the crash;
- the reward is the documented formula of the recorded errors and deflections, apart from the
  paper's indices, which stay exact in ``info``;
- discounted returns are bounded by 1 / (1 - gamma), so NormalizeReward's running variance is;
- GainTuning's spans reach the gains the tuners find.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import morphenv
from morphenv import _core
from morphenv.envs import ENV_IDS
from morphenv.errors import ParameterError
from morphenv.gains import GainSet, resolve
from morphenv.schema import defaults

TORQUE, GAIN_TUNING, RESIDUAL = ENV_IDS
W = defaults("reward_weights")
SHORT = 600  # control steps: a sixth of an episode, enough for every policy below to crash or not


def adversarial(env: gym.Env, rng: np.random.Generator):
    """Policies that try to make the reward misbehave: full authority pushing the error up
    (the sign of the observed error), bang-bang, random, and zero."""
    dim = env.action_space.shape[0]

    def push_error(obs):
        a = np.zeros(dim)
        a[: min(3, dim)] = -np.sign(obs[: min(3, dim)] + 1e-9)
        return a

    return {
        "push_error": push_error,
        "bang_bang": lambda obs: np.where(rng.random(dim) < 0.5, -1.0, 1.0),
        "random": lambda obs: rng.uniform(-1, 1, dim),
        "zero": lambda obs: np.zeros(dim),
    }


def fly(env: gym.Env, policy, seed: int) -> tuple[list[float], dict]:
    obs, _ = env.reset(seed=seed)
    rewards = []
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        rewards.append(r)
        if terminated or truncated:
            return rewards, info


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_every_reward_is_bounded_and_a_crash_is_the_worst_step(env_id):
    steps = SHORT // (10 if env_id == GAIN_TUNING else 1)
    crashes = 0
    for seed in range(4):
        env = gym.make(env_id, episode_steps=steps)
        for name, policy in adversarial(env.unwrapped, np.random.default_rng(seed)).items():
            rewards, info = fly(env, policy, seed)
            assert all(math.isfinite(r) for r in rewards), name
            crashed = info["termination"] != "none"
            crashes += crashed
            survived = rewards[:-1] if crashed else rewards
            assert min(survived, default=0.0) >= 0.0 and max(rewards) <= 1.0, (name, min(survived), max(rewards))
            if crashed:
                assert rewards[-1] == -W["crash"], (name, rewards[-1])
    if env_id == TORQUE:
        assert crashes > 0  # the adversaries do crash the vehicle, so the crash branch is exercised


def recovering(obs):
    """A crude PD on the observed error and rate: recovers the vehicle from most of what
    ``push_error`` does to it, if handed over early enough."""
    return np.clip(0.5 * obs[:3] - 0.5 * obs[3:6], -1, 1)


def test_crashing_never_pays_flying_on_from_the_state_before_it_does_better():
    # Full authority pushing the error up crashes the vehicle within a second. From the states
    # before the crash, fly on instead (zero torque, or a recovering PD) and compare with what
    # the crashing path earned from the same state. From the last state, every alternative
    # earns at least -crash (a later crash comes after steps of at least 0); every alternative
    # that survives earns more than the crash path did from where it took over.
    survived = 0
    for seed in range(4):
        env = gym.make(TORQUE, episode_steps=SHORT)
        policy = adversarial(env.unwrapped, np.random.default_rng(seed))["push_error"]
        actions, rewards = [], []
        obs, _ = env.reset(seed=seed)
        while True:
            actions.append(policy(obs))
            obs, r, terminated, truncated, _ = env.step(actions[-1])
            rewards.append(r)
            if terminated or truncated:
                break
        assert terminated, seed
        for back in (1, 5, 20, 50):
            crash_path = sum(rewards[-back:])
            for alternative in (lambda obs: np.zeros(3), recovering):
                replay = gym.make(TORQUE, episode_steps=SHORT)
                obs, _ = replay.reset(seed=seed)
                for a in actions[:-back]:
                    obs, *_ = replay.step(a)
                flown_on, done = 0.0, False
                while not done:
                    obs, r, crashed, truncated, _ = replay.step(alternative(obs))
                    flown_on += r
                    done = crashed or truncated
                if back == 1:
                    assert flown_on >= crash_path
                if not crashed:
                    assert flown_on > crash_path
                    survived += 1
    assert survived > 0


def test_reward_is_the_documented_formula_of_the_recorded_run():
    # Residual with zero action flies the paper's MMFAC: its rewards, from the trajectory's
    # columns; its indices, exact.
    traj = morphenv.simulate(case=2, controller="mmfac")
    c = traj.columns
    error = sum(np.abs(c[f"{a}_ref"] - c[a]) for a in ("gamma", "psi", "phi"))
    deflection = sum(np.abs(c[f"delta_{a}"]) for a in "xyz")
    expected = 1 - W["tracking"] * -np.expm1(-error / W["tracking_scale"]) - W["effort"] * -np.expm1(-deflection / W["effort_scale"])
    env = gym.make(RESIDUAL, scenario="paper", case=2)
    env.reset(seed=0)
    got = []
    while True:
        _, r, terminated, truncated, info = env.step(np.zeros(3))
        got.append(r)
        if terminated or truncated:
            break
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    for k in ("ase", "atae", "tec"):
        assert info[k] == traj.indices[k]
    # GainTuning: the mean of each decision's ten control steps.
    env = gym.make(GAIN_TUNING, scenario="paper", case=2)
    env.reset(seed=0)
    means = [env.step(np.zeros(15))[1] for _ in range(5)]
    np.testing.assert_allclose(means, expected[:50].reshape(5, 10).mean(axis=1), rtol=1e-12)
    # The paper's MMFAC earns about 0.86 a step (the docstring's figure).
    assert 0.8 < np.mean(expected) < 0.95


@pytest.mark.parametrize("bad", [{"tracking": 0.95, "effort": 0.1}, {"crash": 0.0}, {"crash": 2.0}, {"tracking_scale": 0.0}, {"effort": -0.1}])
def test_reward_weights_that_would_break_the_bounds_are_refused(bad):
    with pytest.raises(ParameterError, match="reward_weights|" + next(iter(bad))):
        gym.make(TORQUE, reward_weights=bad)


def test_normalize_reward_variance_stays_bounded_under_crashing_policies():
    # v1's rewards sent NormalizeReward's running variance to 3.7e13 after one divergence; with
    # rewards in [-1, 1] a discounted return is within 1 / (1 - gamma), so its variance is within
    # 1 / (1 - gamma)^2 whatever the policy.
    gamma = 0.99
    envs = gym.make_vec(TORQUE, num_envs=8, vectorization_mode="vector_entry_point", episode_steps=SHORT)
    envs = gym.wrappers.vector.NormalizeReward(envs, gamma=gamma)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3 * SHORT):
        envs.step(rng.uniform(-1, 1, (8, 3)))
    var = float(envs.return_rms.var)
    assert 0 < var <= 1 / (1 - gamma) ** 2, var


def test_gain_tuning_spans_reach_the_tuned_gains_from_the_papers():
    paper = GainSet.paper().table()["mmfac"]
    tuned = resolve("tuned-mmfac-v0").table()["mmfac"]
    for gain, span in _core.GAIN_TUNING_SPANS:
        for channel in _core.CHANNELS:
            ratio = tuned[channel][gain] / paper[channel][gain]
            assert abs(math.log(ratio)) <= math.log(span), (channel, gain, ratio, span)


def test_gain_tuning_can_be_centred_on_a_gains_file():
    # The zero action around tuned gains flies the tuned gains: the same indices as MMFAC with them.
    env = gym.make(GAIN_TUNING, scenario="paper", case=1, gains="tuned-mmfac-v0")
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(15))
        if terminated or truncated:
            break
    flown = morphenv.simulate(case=1, controller="mmfac", gains="tuned-mmfac-v0")
    assert info["atae"] == flown.indices["atae"]
    assert info["atae"] < 0.7 * morphenv.simulate(case=1, controller="mmfac").indices["atae"]
