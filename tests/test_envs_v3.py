"""The v3 envs: ``observation=`` (``blind`` is v2's 18 values, ``adaptive`` adds the controllers'
estimates and the last action) and ``history=K`` (frames stacked in the core). v2 is tested,
unchanged, by test_envs.py, test_golden.py and test_vector_alignment.py."""

import importlib.util
import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import morphenv  # noqa: F401
from morphenv import _core
from morphenv.envs import ALL_ENV_IDS, OBS_CLIP, OBS_DIM, V2_OF, env_info
from morphenv.errors import ParameterError, UnknownArgumentError
from morphenv.sb3 import MorphVecEnv
from morphenv.vector import MorphVectorEnv

V3 = sorted(V2_OF)


def sibling(name):
    """Another test module of this folder (pytest's importlib mode puts none on sys.path)."""
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: Frame values per kind under ``adaptive``: the 18, the rudder loop's 3 estimates, MMFAC's 3
#: (not under Torque: MMFAC does not fly) and the last action (none under Torque: its torque is
#: in the 18 already).
ADAPTIVE_FRAME = {"torque": OBS_DIM + 3, "residual": OBS_DIM + 3 + 3 + 3, "gain_tuning": OBS_DIM + 3 + 3 + 15}


def fly(env_id, steps=60, seed=5, **kwargs):
    """Observations of one seeded episode under a fixed, varied action sequence."""
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-1.2, 1.2, env.action_space.shape))
        out.append(obs)
        if terminated or truncated:
            break
    return np.array(out)


@pytest.mark.parametrize("env_id", V3)
def test_v3_spaces_names_and_defaults(env_id):
    kind = ALL_ENV_IDS[env_id]
    env = gym.make(env_id)
    assert env.unwrapped.config["observation"] == "adaptive" and env.unwrapped.config["history"] == 1
    info = env_info(env_id, history=3)
    assert info["frame_dim"] == ADAPTIVE_FRAME[kind] and info["obs_dim"] == 3 * ADAPTIVE_FRAME[kind] == len(info["obs_names"])
    assert info["obs_names"][-info["frame_dim"] :][:OBS_DIM] == list(_core.OBS_NAMES)
    assert info["obs_names"][0] == "error_roll@t-2" and len(set(info["obs_names"])) == info["obs_dim"]
    assert env.observation_space.shape == (ADAPTIVE_FRAME[kind],)
    assert gym.make(env_id, observation="blind").observation_space.shape == (OBS_DIM,)
    assert gym.make(env_id, history=4).observation_space == gym.spaces.Box(-OBS_CLIP, OBS_CLIP, (4 * ADAPTIVE_FRAME[kind],), np.float32)
    # Every value in bounds, never NaN, in every mode (a full-scale action sequence included).
    obs = fly(env_id, history=2)
    assert obs.shape[1] == 2 * ADAPTIVE_FRAME[kind] and np.isfinite(obs).all() and np.abs(obs).max() <= OBS_CLIP
    # The adaptive values start at 1 (estimates) and 0 (last action).
    first = gym.make(env_id).reset(seed=1)[0]
    assert (first[OBS_DIM : OBS_DIM + 3] == 1).all()
    if kind != "torque":
        assert (first[OBS_DIM + 3 : OBS_DIM + 6] == 1).all() and (first[OBS_DIM + 6 :] == 0).all()


@pytest.mark.parametrize("env_id", V3)
@pytest.mark.parametrize("kwargs", [{}, {"observation": "blind", "history": 3}, {"history": 2, "scenario": "paper", "case": 2}])
def test_gymnasium_check_env_passes_on_each_v3_env(env_id, kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        check_env(gym.make(env_id, **kwargs).unwrapped)


@pytest.mark.parametrize("env_id", V3)
def test_v3_blind_is_v2_bit_for_bit_and_adaptive_starts_with_it(env_id):
    v2 = fly(V2_OF[env_id])
    assert np.array_equal(fly(env_id, observation="blind").view(np.uint32), v2.view(np.uint32))
    adaptive = fly(env_id)
    assert np.array_equal(adaptive[:, :OBS_DIM].view(np.uint32), v2.view(np.uint32))


@pytest.mark.parametrize("env_id", V3)
def test_history_stacks_the_last_frames_oldest_first(env_id):
    k = 4
    frames = fly(env_id, history=1)
    stacked = fly(env_id, history=k)
    d = frames.shape[1]
    assert stacked.shape == (len(frames), k * d)
    for t in range(len(frames)):
        for j in range(k):
            # Frame j of the observation at step t is the frame of step t - (k - 1 - j), the
            # first frame standing in before the episode's start.
            want = frames[max(t - (k - 1 - j), 0)]
            assert np.array_equal(stacked[t, j * d : (j + 1) * d], want), (t, j)


@pytest.mark.parametrize("env_id", V3)
def test_same_seed_same_bits_and_another_seed_differs(env_id):
    a, b = fly(env_id, history=3), fly(env_id, history=3)
    assert np.array_equal(a.view(np.uint32), b.view(np.uint32))
    assert not np.array_equal(a, fly(env_id, history=3, seed=6))


def test_the_last_action_is_observed_clipped():
    env = gym.make("morphenv/GainTuning-v3")
    env.reset(seed=0)
    action = np.linspace(-1.5, 1.5, 15)
    obs, *_ = env.step(action)
    assert np.array_equal(obs[OBS_DIM + 6 :], np.clip(action, -1, 1).astype(np.float32))
    env = gym.make("morphenv/Residual-v3")
    env.reset(seed=0)
    obs, *_ = env.step([0.25, -3.0, 0.5])
    assert np.array_equal(obs[OBS_DIM + 6 :], np.float32([0.25, -1.0, 0.5]))


@pytest.mark.parametrize(("scale", "channel"), [("C_l_delta", 0), ("C_n_delta", 1), ("C_m_delta", 2)])
def test_a_loss_of_control_effectiveness_lowers_that_channels_rudder_estimate(scale, channel):
    """MMFAC flies (Residual, zero residual) the paper's scenario; the channel whose rudder
    effectiveness is halved sees its rudder-loop estimate lower over the episode's second half,
    the other channels' unchanged (they do not share the rudder)."""

    def second_half_mean(**vehicle_scale):
        env = gym.make("morphenv/Residual-v3", scenario="paper", vehicle_scale=vehicle_scale)
        env.reset(seed=0)
        values = []
        while True:
            obs, _, terminated, truncated, _ = env.step(np.zeros(3))
            values.append(obs[OBS_DIM : OBS_DIM + 3])
            assert not terminated
            if truncated:
                break
        return np.mean(values[len(values) // 2 :], axis=0)

    nominal, weakened = second_half_mean(), second_half_mean(**{scale: 0.5})
    assert weakened[channel] < nominal[channel] - 0.01, (nominal, weakened)
    others = [c for c in range(3) if c != channel]
    np.testing.assert_allclose(weakened[others], nominal[others], atol=2e-3)


@pytest.mark.parametrize("env_id", V3)
@pytest.mark.parametrize("autoreset", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_native_vector_env_matches_sync_vector_env_with_history(env_id, autoreset):
    """Envpool-style alignment of the batched core (history kept per sub-env, across autoresets)
    with Gymnasium's SyncVectorEnv over single envs: the same bits."""
    assert_runs_equal = sibling("test_vector_alignment").assert_runs_equal

    n, kwargs = 4, {"history": 3, "episode_steps": 25, "scenario": "random"}
    act_dim = env_info(env_id)["act_dim"]
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1.5, 1.5, (n, act_dim)) for _ in range(70)]
    # Sub-env 3 pushes hard enough to end early, beside the truncations.
    for a in actions:
        a[3] = 1.0

    def run(mode):
        if mode == "sync":
            env = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": autoreset}, **kwargs)
        else:
            env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=autoreset, **kwargs)
        out = [env.reset(seed=7)]
        out.extend(env.step(a) for a in actions)
        return out

    assert_runs_equal(run("sync"), run("native"))


@pytest.mark.parametrize("env_id", V3)
def test_sb3_vec_env_and_batch_threads_match_the_single_env(env_id):
    venv = MorphVecEnv(env_id, n_envs=3, seed=4, history=2, episode_steps=30)
    env = gym.make(env_id, history=2, episode_steps=30)
    act_dim = venv.action_space.shape[0]
    assert venv.observation_space == env.observation_space
    obs = venv.reset()
    rows = [[env.reset(seed=4 + i)[0]] for i in range(3)]
    assert np.array_equal(obs[1], rows[1][0])
    batches = [_core.EnvBatch(venv.config, num_envs=3, threads=t, autoreset="same_step") for t in (1, 3)]
    for b in batches:
        b.reset(4)
    for _ in range(40):
        a = np.full((3, act_dim), 0.3)
        venv.step_async(a)
        obs, *_ = venv.step_wait()
        one, two = (b.step(a)[0] for b in batches)
        assert np.array_equal(one, two) and np.array_equal(one, obs)


@pytest.mark.parametrize(
    "make",
    [
        lambda **kw: gym.make("morphenv/Torque-v3", **kw),
        lambda **kw: gym.make_vec("morphenv/Residual-v3", num_envs=2, vectorization_mode="vector_entry_point", **kw),
        lambda **kw: MorphVectorEnv(morphenv.envs.GainTuningEnvV3, num_envs=2, **kw),
        lambda **kw: MorphVecEnv("morphenv/GainTuning-v3", n_envs=2, **kw),
        lambda **kw: _core.EnvBatch({"history": kw["history"]}, num_envs=_core.MAX_NUM_ENVS),
    ],
)
@pytest.mark.parametrize("history", [0, _core.MAX_HISTORY + 1, 10**12])
def test_history_outside_its_range_is_refused_by_name_before_anything_is_built(make, history):
    with pytest.raises(ParameterError, match="history") as err:
        make(history=history)
    assert err.value.name == "history" and err.value.valid == f"an integer in [1, {_core.MAX_HISTORY}]", str(err.value)


def test_bad_observation_is_refused_and_v2_takes_neither_argument():
    with pytest.raises(ParameterError, match="seeing") as err:
        gym.make("morphenv/Torque-v3", observation="seeing")
    assert err.value.name == "observation" and "adaptive" in str(err.value) and "blind" in str(err.value)
    for key, value in (("observation", "adaptive"), ("history", 2)):
        with pytest.raises(TypeError, match=key):
            gym.make("morphenv/Torque-v2", **{key: value})
        with pytest.raises(UnknownArgumentError, match=key):
            MorphVecEnv("morphenv/Torque-v2", **{key: value})
        with pytest.raises(UnknownArgumentError, match=key):
            env_info("morphenv/GainTuning-v2", **{key: value})


def test_pickled_v3_env_continues_bit_for_bit():
    import pickle

    env = gym.make("morphenv/Residual-v3", history=3).unwrapped
    env.reset(seed=2)
    for _ in range(5):
        env.step([0.1, -0.2, 0.3])
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        a, b = env.step([0.4, 0.0, -0.1])[0], copy.step([0.4, 0.0, -0.1])[0]
        assert np.array_equal(a, b)


def test_v3_ids_take_v2s_shipped_hyperparameters_unless_they_have_their_own():
    from morphenv.hyperparams import entry, load_file, shipped_file

    for algo in ("ppo", "sac"):
        content, _ = load_file(shipped_file(algo))
        for env_id in V3:
            assert entry(algo, env_id) == (content[env_id] if env_id in content else entry(algo, V2_OF[env_id]))


@pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None, reason="stable-baselines3 is not installed")
def test_train_a_v3_env_then_score_it(tmp_path, capsys):
    """`morphenv train` with a v3 id and a history (tiny budget), then `morphenv score` flies the
    model through the same observation: ``observation`` and ``history`` carry over."""
    from morphenv.cli import main

    train = sibling("test_train")
    score_json, train_argv = train.score_json, train.train_argv

    out = tmp_path / "ppo"
    argv = train_argv(out, "morphenv/Residual-v3", "ppo", 256, 2, {"max_episode_steps": 20, "history": 2}, {"n_steps": 64, "batch_size": 64, "n_epochs": 1})
    assert main([*argv, "--eval-episodes", "1"]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["env_id"] == "morphenv/Residual-v3" and config["env_kwargs"]["history"] == 2 and config["status"] == "finished"
    data = score_json(capsys, "--policy", str(out / "model.zip"), "--episodes", "1")
    assert data["env_id"] == "morphenv/Residual-v3" and data["env_kwargs"]["history"] == 2
    assert set(data["suites"][0]["scores"]) == {"policy", "mmfac", "pd-mfac"}


def test_rllib_env_creators_take_the_v3_arguments():
    from morphenv.rllib import RunnerVectorEnv, make_env

    vector = make_env("morphenv/Residual-v3", {"num_envs": 2, "history": 2})
    assert isinstance(vector, RunnerVectorEnv) and vector.single_observation_space.shape == (2 * ADAPTIVE_FRAME["residual"],)
    assert vector.reset(seed=1)[0].shape == (2, 2 * ADAPTIVE_FRAME["residual"])
    assert make_env("morphenv/GainTuning-v3", {"observation": "blind"}).observation_space.shape == (OBS_DIM,)
    assert make_env("morphenv/Torque-v3").observation_space.shape == (ADAPTIVE_FRAME["torque"],)
