"""The Gymnasium environments: checker, determinism, vector alignment, pickling, bad input."""

import pickle
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import morphenv
from morphenv.errors import ParameterError, StateError

IDS = ["morphenv/Torque-v2", "morphenv/GainTuning-v2", "morphenv/Residual-v2"]


def single(env_id, **kwargs):
    """The env class itself: gym.make keeps `max_episode_steps` for its TimeLimit wrapper, so the
    env's own episode length is set by constructing it (as the vector entry point does)."""
    return gym.envs.registration.load_env_creator(gym.spec(env_id).entry_point)(**kwargs)


def rollout(env, seed, steps, actions=None):
    """Observations and rewards of `steps` steps, resetting when an episode ends."""
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=seed)
    trace = [obs.copy()]
    for k in range(steps):
        a = actions[k] if actions is not None else rng.uniform(-0.3, 0.3, env.action_space.shape)
        obs, r, term, trunc, _ = env.step(a)
        trace.append(np.append(obs, [r, term, trunc]))
        if term or trunc:
            obs, _ = env.reset()
            trace.append(obs.copy())
    return np.concatenate(trace)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_checker_passes_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    assert env.spec.vector_entry_point is not None
    assert env.metadata["render_fps"] > 0


def test_module_prefixed_id_imports_the_package():
    env = gym.make("morphenv:morphenv/Torque-v2")
    assert isinstance(env.unwrapped, morphenv.envs.TorqueEnv)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_rollout_bitwise_different_seed_differs(env_id):
    kwargs = dict(max_episode_steps=60)
    a = rollout(single(env_id, **kwargs), 5, 150)
    b = rollout(single(env_id, **kwargs), 5, 150)
    c = rollout(single(env_id, **kwargs), 6, 150)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_paper_scenario_is_the_paper_for_every_seed():
    a = rollout(gym.make("morphenv/Residual-v2", scenario="paper", case=2).unwrapped, 1, 40, np.zeros((40, 3)))
    b = rollout(gym.make("morphenv/Residual-v2", scenario="paper", case=2).unwrapped, 2, 40, np.zeros((40, 3)))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", ["morphenv/Torque-v2", "morphenv/GainTuning-v2"])
def test_vector_sub_env_i_is_the_single_env_seeded_s_plus_i(env_id, mode):
    n, seed, steps, T = 5, 100, 90, 25
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, max_episode_steps=T)
    assert vec.metadata["autoreset_mode"] == mode
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (steps, n, vec.single_action_space.shape[0]))
    obs, _ = vec.reset(seed=seed)
    vec_obs, vec_rew = [obs], []
    finals = {}
    for k in range(steps):
        obs, rew, term, trunc, info = vec.step(actions[k])
        vec_obs.append(obs)
        vec_rew.append(rew)
        if mode == AutoresetMode.SAME_STEP and "final_obs" in info:
            for i in np.flatnonzero(info["_final_obs"]):
                finals[(k, i)] = info["final_obs"][i]
    vec_obs, vec_rew = np.array(vec_obs), np.array(vec_rew)
    for i in range(n):
        env = single(env_id, max_episode_steps=T)
        o, _ = env.reset(seed=seed + i)
        np.testing.assert_array_equal(vec_obs[0, i], o)
        pending_reset = False
        for k in range(steps):
            if pending_reset and mode == AutoresetMode.NEXT_STEP:
                o, _ = env.reset()
                r = 0.0
                pending_reset = False
            else:
                o, r, te, tr, _ = env.step(actions[k, i])
                if te or tr:
                    if mode == AutoresetMode.SAME_STEP:
                        np.testing.assert_array_equal(finals[(k, i)], o)
                        o, _ = env.reset()
                    else:
                        pending_reset = True
            np.testing.assert_array_equal(vec_obs[k + 1, i], o, err_msg=f"env {i} step {k}")
            assert vec_rew[k, i] == r


def test_vector_result_does_not_depend_on_thread_count():
    runs = []
    for threads in (1, 2, 0):
        vec = morphenv.vector.MorphVectorEnv(morphenv.envs.TorqueEnv, num_envs=70, threads=threads, max_episode_steps=40)
        obs, _ = vec.reset(seed=9)
        trace = [obs]
        rng = np.random.default_rng(2)
        for _ in range(60):
            obs, rew, term, trunc, _ = vec.step(rng.uniform(-1, 1, (70, 3)))
            trace += [obs, rew[:, None], term[:, None], trunc[:, None]]
        runs.append(np.concatenate([np.asarray(t, dtype=np.float64).reshape(70, -1) for t in trace], axis=1))
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])


def test_vector_infos_report_ended_episodes():
    vec = gym.make_vec("morphenv/Torque-v2", num_envs=3, vectorization_mode="vector_entry_point", max_episode_steps=10)
    vec.reset(seed=0)
    for _ in range(9):
        *_, info = vec.step(np.zeros((3, 3)))
        assert "ase" not in info
    _, _, term, trunc, info = vec.step(np.zeros((3, 3)))
    assert trunc.all() and not term.any()
    assert info["_ase"].all() and np.all(info["ase"] > 0) and list(info["termination"]) == ["none"] * 3


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trips_mid_episode_and_continues_identically(env_id):
    env = single(env_id, max_episode_steps=30, sensor_noise=(1e-4, 1e-3))
    env.reset(seed=3)
    rng = np.random.default_rng(4)
    for _ in range(40):  # crosses one reset: the episode is defined by the continued stream
        *_, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        if term or trunc:
            env.reset()
    clone = pickle.loads(pickle.dumps(env))
    actions = rng.uniform(-1, 1, (50, *env.action_space.shape))
    for a in actions:
        out_a, out_b = env.step(a), clone.step(a)
        np.testing.assert_array_equal(out_a[0], out_b[0])
        assert out_a[1:4] == out_b[1:4]
        if out_a[2] or out_a[3]:
            np.testing.assert_array_equal(env.reset()[0], clone.reset()[0])


def test_async_vector_env_over_gym_make_works():
    vec = gym.make_vec("morphenv/Torque-v2", num_envs=2, vectorization_mode="async", max_episode_steps=20)
    try:
        obs, _ = vec.reset(seed=0)
        for _ in range(25):
            obs, *_ = vec.step(vec.action_space.sample())
        assert obs.shape == (2, 18) and np.isfinite(obs).all()
        single_env = single("morphenv/Torque-v2", max_episode_steps=20)
        np.testing.assert_array_equal(vec.reset(seed=7)[0][1], single_env.reset(seed=8)[0])
    finally:
        vec.close()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_and_leaves_the_env_untouched(bad):
    a, b = gym.make("morphenv/Torque-v2").unwrapped, gym.make("morphenv/Torque-v2").unwrapped
    a.reset(seed=1), b.reset(seed=1)
    a.step([0.1, 0.2, 0.3]), b.step([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"^action\[1\] = -?(NaN|inf) is not finite"):
        a.step([0.1, bad, 0.3])
    with pytest.raises(ValueError, match=re.escape("action: must have shape (3,), got (2,)")):
        a.step([0.1, 0.2])
    with pytest.raises(ValueError, match=re.escape("action: must have shape (3,), got (2, 3)")):
        a.step(np.zeros((2, 3)))
    np.testing.assert_array_equal(a.step([0.0, 0.1, -0.1])[0], b.step([0.0, 0.1, -0.1])[0])


def test_vector_env_refuses_a_nan_anywhere_and_changes_nothing():
    vec = morphenv.vector.MorphVectorEnv(num_envs=4)
    twin = morphenv.vector.MorphVectorEnv(num_envs=4)
    vec.reset(seed=0), twin.reset(seed=0)
    bad = np.zeros((4, 3))
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match=re.escape("actions[3][2] = NaN is not finite")):
        vec.step(bad)
    with pytest.raises(ValueError, match=re.escape("actions: must have shape (4, 3), got (3, 3)")):
        vec.step(np.zeros((3, 3)))
    np.testing.assert_array_equal(vec.step(np.ones((4, 3)) * 0.1)[0], twin.step(np.ones((4, 3)) * 0.1)[0])


def test_out_of_range_finite_actions_are_clipped():
    a, b = gym.make("morphenv/Torque-v2").unwrapped, gym.make("morphenv/Torque-v2").unwrapped
    a.reset(seed=2), b.reset(seed=2)
    np.testing.assert_array_equal(a.step([5.0, -7.0, 1.0])[0], b.step([1.0, -1.0, 1.0])[0])


BAD_KWARGS = [
    (dict(scenario="moon"), "scenario"),
    (dict(scenario="paper", case=3), "case"),
    (dict(case=1), "case"),
    (dict(randomization={"speed_min": -5.0}), "speed_min"),
    (dict(randomization={"gravity": 1.0}), "gravity"),
    (dict(sensor_noise=-1.0), "sensor"),
    (dict(delay_steps=1000), "delay_steps"),
    (dict(reward_weights={"ase": float("nan")}), "reward_weights.ase"),
    (dict(reward_weights={"speed": 1.0}), "reward_weights"),
    (dict(max_episode_steps=0), "max_episode_steps"),
    (dict(episode_steps=0), "episode_steps"),
    (dict(episode_steps=10**7), "episode_steps"),
    (dict(gains={"mmfac": {"roll": {"rho2": 3.0}}}), "mmfac.roll.rho2"),
    (dict(gains={"pd-mfac": {"roll": {"rho": 0.3}}}), "pd-mfac"),
    (dict(actuator="jet"), "actuator"),
    (dict(render_mode="ansi"), "render_mode"),
]


@pytest.mark.parametrize("kwargs,named", BAD_KWARGS, ids=[str(k) for k, _ in BAD_KWARGS])
def test_bad_kwargs_raise_value_error_at_make(kwargs, named):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gym.make warns about an unknown render_mode first
        with pytest.raises(ValueError, match=named) as info:
            single("morphenv/Torque-v2", **kwargs) if "max_episode_steps" in kwargs else gym.make("morphenv/Torque-v2", **kwargs)
    assert isinstance(info.value, ParameterError)


def test_unknown_keywords_are_type_errors_in_every_way_of_making_an_env():
    """An explicit signature refuses an unknown keyword with Python's TypeError; the vector
    envs, which take **kwargs, raise UnknownArgumentError: a ParameterError that is a TypeError."""
    from morphenv.errors import UnknownArgumentError
    from morphenv.vector import MorphVectorEnv

    with pytest.raises(TypeError, match="warp"):
        gym.make("morphenv/Torque-v2", warp=1)
    with pytest.raises(UnknownArgumentError, match="warp"):
        gym.make_vec("morphenv/Torque-v2", num_envs=2, vectorization_mode="vector_entry_point", warp=1)
    with pytest.raises(TypeError, match="warp"):
        MorphVectorEnv(morphenv.envs.TorqueEnv, num_envs=2, warp=1)
    assert issubclass(UnknownArgumentError, ParameterError) and issubclass(UnknownArgumentError, TypeError)


def test_kind_specific_kwargs_are_checked():
    with pytest.raises(TypeError, match="decision_interval"):
        gym.make("morphenv/Torque-v2", decision_interval=5)
    with pytest.raises(ValueError, match="decision_interval"):
        gym.make("morphenv/GainTuning-v2", decision_interval=0)
    with pytest.raises(ValueError, match="residual_limit"):
        gym.make("morphenv/Residual-v2", residual_limit=-1.0)


def test_truncation_is_observable_and_reports_indices():
    env = gym.make("morphenv/Torque-v2", episode_steps=50)
    obs, _ = env.reset(seed=0)
    assert obs[17] == 1.0
    for k in range(50):
        obs, r, term, trunc, info = env.step(np.zeros(3))
        assert trunc == (k == 49) and not term
    assert obs[17] == 0.0
    assert set(info) >= {"ase", "atae", "tec", "termination"} and info["termination"] == "none"
    with pytest.raises(StateError, match="step: the episode has ended or not started: call reset first"):
        env.unwrapped.step(np.zeros(3))
    assert not issubclass(StateError, ValueError), "stepping after the end is no parameter error"


def time_limited_rollouts(env_id, limit, seed=3):
    """(obs, rewards, terminated, truncated) over one episode of each way of making the env with
    `max_episode_steps=limit`: gym.make (Gymnasium's TimeLimit), the class itself, and make_vec in
    its sync and native modes."""
    ways = {
        "make": lambda: gym.make(env_id, max_episode_steps=limit),
        "class": lambda: single(env_id, max_episode_steps=limit),
        "sync": lambda: gym.make_vec(env_id, num_envs=1, vectorization_mode="sync", max_episode_steps=limit),
        "native": lambda: gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", max_episode_steps=limit),
    }
    out = {}
    for name, make in ways.items():
        env = make()
        obs, _ = env.reset(seed=seed)
        vector = name in ("sync", "native")
        act = np.zeros((1, env.unwrapped.single_action_space.shape[0]) if vector else env.action_space.shape)
        rows = [np.ravel(obs)]
        for _ in range(limit):
            obs, r, term, trunc, _ = env.step(act)
            rows.append(np.concatenate([np.ravel(obs), np.ravel(r), np.ravel(term), np.ravel(trunc)]))
            if np.any(term) or np.any(trunc):
                break
        out[name] = rows
    return out


@pytest.mark.parametrize("env_id", ["morphenv/Torque-v2", "morphenv/GainTuning-v2"])
def test_max_episode_steps_means_gymnasiums_time_limit_in_every_way_of_making_an_env(env_id):
    """Regression: make_vec(max_episode_steps=200) set the env's own length in vector_entry_point
    mode but only added Gymnasium's TimeLimit in sync mode, so time_left differed (0.50 vs 0.97
    at step 100). Now max_episode_steps is Gymnasium's time limit everywhere; the episode's own
    length (and time_left) is episode_steps."""
    limit = 20
    runs = time_limited_rollouts(env_id, limit)
    reference = runs["make"]
    assert len(reference) == limit + 1 and reference[-1][-1] == 1.0, "truncated at the limit"
    per_step = 10 if "GainTuning" in env_id else 1
    assert reference[-1][17] == np.float32(1 - limit * per_step / 3600), "time_left keeps the episode's own length"
    for name, rows in runs.items():
        assert len(rows) == len(reference), name
        for k, (a, b) in enumerate(zip(rows, reference, strict=True)):
            np.testing.assert_array_equal(a, b, err_msg=f"{name} step {k}")


def test_divergence_terminates_with_a_reason_and_never_nan():
    env = gym.make("morphenv/Torque-v2", scenario="paper", actuator="ideal").unwrapped
    obs, _ = env.reset(seed=0)
    for _ in range(3600):
        obs, r, term, trunc, info = env.step(np.array([0.0, 1.0, 0.0]))
        assert np.isfinite(obs).all() and np.isfinite(r)
        assert env.observation_space.contains(obs)
        if term:
            break
    assert term and info["termination"] != "none"


def test_zero_residual_on_the_paper_scenario_is_mmfac():
    for case in (1, 2):
        env = gym.make("morphenv/Residual-v2", scenario="paper", case=case).unwrapped
        env.reset(seed=0)
        ret, n = 0.0, 0
        while True:
            _, r, term, trunc, info = env.step(np.zeros(3))
            ret, n = ret + r, n + 1
            if term or trunc:
                break
        ref = morphenv.simulate(case=case, controller="mmfac").indices
        for k in ("ase", "atae", "tec"):
            assert info[k] == pytest.approx(ref[k], rel=1e-12)
        assert n == 3600 and 0 < ret <= n  # the reward's formula: tests/test_reward.py


def test_rgb_array_render():
    env = gym.make("morphenv/GainTuning-v2", render_mode="rgb_array", max_episode_steps=20)
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0
    plain = gym.make("morphenv/Torque-v2")
    plain.reset(seed=0)
    assert plain.render() is None
