"""The stable-baselines3 adapter: SB3's env checker, MorphVecEnv's terminal observations, Monitor-style
episode infos and seeding, modelled on SB3's own tests/test_vec_envs.py."""

import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize  # noqa: E402

import morphenv  # noqa: E402
from morphenv.envs import (
    ACTION_DIMS,  # noqa: E402
    ENV_IDS,  # noqa: E402
)
from morphenv.errors import ParameterError, StateError  # noqa: E402
from morphenv.sb3 import MorphVecEnv  # noqa: E402

GAIN_TUNING_DIM = ACTION_DIMS["morphenv/GainTuning-v2"]

IDS = list(ENV_IDS)


def single(env_id, **kwargs):
    """The env class itself (its own episode length; gym.make would add a TimeLimit wrapper)."""
    return gym.envs.registration.load_env_creator(gym.spec(env_id).entry_point)(**kwargs)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_passes_without_warnings(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Gymnasium's own notice on gym.make of a v2 id now that v3 is registered; the env warns nothing.
        warnings.filterwarnings("ignore", message=r".*is out of date\. You should consider upgrading", category=DeprecationWarning)
        check_env(gym.make(env_id).unwrapped)
        check_env(gym.make(env_id))  # through gym.make's wrappers too


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_and_shapes(env_id):
    venv = MorphVecEnv(env_id, n_envs=3, seed=0, max_episode_steps=5)
    env = gym.make(env_id).unwrapped
    assert venv.observation_space == env.observation_space and venv.action_space == env.action_space
    assert venv.observation_space.dtype == np.float32 and venv.action_space.dtype == np.float32
    obs = venv.reset()
    assert obs.shape == (3, 18) and obs.dtype == np.float32
    obs, rewards, dones, infos = venv.step(np.zeros((3, *venv.action_space.shape), dtype=np.float32))
    assert obs.shape == (3, 18) and obs.dtype == np.float32
    assert rewards.shape == (3,) and rewards.dtype == np.float32
    assert dones.shape == (3,) and dones.dtype == bool
    assert isinstance(infos, list) and len(infos) == 3 and all(i == {"termination": "none"} for i in infos)  # the single env's step info


def _actions(kind, n, steps, rng):
    """Per-step actions: small random ones, and for `kind="diverge"` sub-env 0 at full yaw."""
    a = rng.uniform(-0.2, 0.2, (steps, n, 3)).astype(np.float32)
    if kind == "diverge":
        a[:, 0] = [0.0, -1.0, 0.0]  # full negative yaw torque: beta_limit after 233 steps
    return a


@pytest.mark.parametrize(
    "kind, kwargs, steps",
    [
        ("truncate", dict(max_episode_steps=20), 45),  # every episode truncates, twice and more
        ("diverge", dict(scenario="paper", max_episode_steps=250), 300),  # sub-env 0 terminates, 1-2 truncate
    ],
)
def test_vecenv_terminal_obs(kind, kwargs, steps):
    """As SB3's test_vecenv_terminal_obs: `terminal_observation` is the observation a single env
    reached on the episode's last step, and the returned obs is the next episode's first."""
    n, seed = 3, 11
    rng = np.random.default_rng(0)
    actions = _actions(kind, n, steps, rng)
    venv = MorphVecEnv("morphenv/Torque-v2", n_envs=n, seed=seed, **kwargs)
    envs = [single("morphenv/Torque-v2", **kwargs) for _ in range(n)]
    obs_b = venv.reset()
    ref = [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]
    np.testing.assert_array_equal(obs_b, np.stack(ref))
    returns, lengths = np.zeros(n), np.zeros(n, dtype=int)
    seen = {"terminated": 0, "truncated": 0}
    for k in range(steps):
        obs_b, rew_b, done_b, info_b = venv.step(actions[k])
        assert len(obs_b) == len(done_b) == len(info_b) == n
        for i, env in enumerate(envs):
            obs, r, term, trunc, info = env.step(actions[k, i])
            returns[i] += r
            lengths[i] += 1
            assert rew_b[i] == np.float32(r)
            assert done_b[i] == (term or trunc)
            if not done_b[i]:
                assert "terminal_observation" not in info_b[i] and "episode" not in info_b[i]
                np.testing.assert_array_equal(obs_b[i], obs)
                continue
            seen["terminated" if term else "truncated"] += 1
            np.testing.assert_array_equal(info_b[i]["terminal_observation"], obs)
            assert info_b[i]["terminal_observation"].dtype == np.float32
            assert info_b[i]["TimeLimit.truncated"] == (trunc and not term)
            assert info_b[i]["termination"] == info["termination"]
            assert (info["termination"] != "none") == term
            for key in ("ase", "atae", "tec"):
                assert info_b[i][key] == info[key]
            episode = info_b[i]["episode"]
            assert set(episode) == {"r", "l", "t"}
            assert episode["l"] == lengths[i]
            assert episode["r"] == pytest.approx(returns[i], rel=1e-12)
            assert episode["t"] >= 0
            returns[i], lengths[i] = 0.0, 0
            first, _ = env.reset()  # same-step autoreset: the next episode's first observation
            np.testing.assert_array_equal(obs_b[i], first)
            assert first[17] == 1.0  # time_left
    if kind == "truncate":
        assert seen == {"terminated": 0, "truncated": 6}
    else:
        assert seen["terminated"] == 1 and seen["truncated"] == 2


def test_terminal_observation_survives_the_next_step():
    """Each step's infos are new objects: a stored terminal observation is not overwritten."""
    venv = MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=0, max_episode_steps=2)
    venv.reset()
    zero = np.zeros((2, 3), dtype=np.float32)
    venv.step(zero)
    _, _, dones, infos = venv.step(zero)
    assert dones.all()
    kept = infos[0]["terminal_observation"].copy()
    _, _, _, infos2 = venv.step(zero)
    venv.step(zero)
    np.testing.assert_array_equal(infos[0]["terminal_observation"], kept)
    assert infos2 is not infos and infos2[0] is not infos[0]


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_sub_env_i_is_the_single_env_seeded_s_plus_i(env_id):
    s, n, steps = 123, 4, 30
    kwargs = dict(max_episode_steps=12)
    rng = np.random.default_rng(1)
    act_dim = gym.make(env_id).action_space.shape[0]
    actions = rng.uniform(-0.5, 0.5, (steps, n, act_dim)).astype(np.float32)

    def vec_trace(venv):
        trace = [venv.reset()]
        for k in range(steps):
            obs, r, d, infos = venv.step(actions[k])
            trace += [obs, r[:, None], d[:, None]]
        return np.concatenate([np.asarray(t, dtype=np.float64).reshape(n, -1) for t in trace], axis=1)

    by_constructor = vec_trace(MorphVecEnv(env_id, n_envs=n, seed=s, **kwargs))
    venv = MorphVecEnv(env_id, n_envs=n, **kwargs)
    assert venv.seed(s) == [s + i for i in range(n)]  # SB3 2.x: applied at the next reset
    by_seed_call = vec_trace(venv)
    np.testing.assert_array_equal(by_constructor, by_seed_call)
    for i in range(n):
        env = single(env_id, **kwargs)
        row = [env.reset(seed=s + i)[0]]
        for k in range(steps):
            obs, r, term, trunc, _ = env.step(actions[k, i])
            if term or trunc:
                obs, _ = env.reset()
            row += [obs, [np.float32(r)], [term or trunc]]
        np.testing.assert_array_equal(by_constructor[i], np.concatenate([np.asarray(x, dtype=np.float64) for x in row]))


def test_seeds_apply_once_and_unseeded_resets_continue_the_stream():
    kwargs = dict(max_episode_steps=5)
    venv = MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=7, **kwargs)
    first = venv.reset()
    assert venv._seeds == [None, None]  # used once, as DummyVecEnv does
    second = venv.reset()  # continues each sub-env's episode stream
    env = single("morphenv/Torque-v2", **kwargs)
    np.testing.assert_array_equal(first[1], env.reset(seed=8)[0])
    np.testing.assert_array_equal(second[1], env.reset()[0])
    assert venv.reset_infos[1] == {"episode_seed": env.unwrapped._core.episode_seed}
    venv.seed(7)
    np.testing.assert_array_equal(venv.reset(), first)


def test_unseeded_vec_envs_differ():
    a = MorphVecEnv("morphenv/Torque-v2", n_envs=2).reset()
    b = MorphVecEnv("morphenv/Torque-v2", n_envs=2).reset()
    assert not np.array_equal(a, b)
    assert not np.array_equal(a[0], a[1])


def test_attributes_methods_and_wrappers():
    venv = MorphVecEnv("morphenv/GainTuning-v2", n_envs=3, seed=0, max_episode_steps=4)
    assert venv.render_mode is None
    assert venv.get_attr("render_mode") == [None, None, None]
    assert venv.get_attr("env_id", indices=[0, 2]) == ["morphenv/GainTuning-v2"] * 2
    assert venv.get_attr("spec")[0].id == "morphenv/GainTuning-v2"
    assert venv.get_attr("max_episode_steps") == [4, 4, 4]
    assert venv.has_attr("action_names") and not venv.has_attr("no_such_thing")
    with pytest.raises(AttributeError, match="no_such_thing"):
        venv.get_attr("no_such_thing")
    venv.set_attr("flag", 5, indices=1)
    assert venv.get_attr("flag", indices=[1]) == [5]
    assert venv.env_method("get_wrapper_attr", "kind") == ["gain_tuning"] * 3
    assert venv.env_method("render") == [None] * 3
    with pytest.raises(AttributeError, match="no_such_method"):
        venv.env_method("no_such_method")
    assert venv.env_is_wrapped(Monitor) == [True] * 3  # its episode infos are Monitor's
    assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [False] * 3
    venv.reset()
    assert venv.get_attr("episode_seed") == [int(s) for s in venv.episode_seeds()]
    # SB3's own wrappers stack on it
    wrapped = VecNormalize(venv)
    wrapped.reset()
    obs, _, _, _ = wrapped.step(np.zeros((3, GAIN_TUNING_DIM), dtype=np.float32))
    assert obs.shape == (3, 18)
    with pytest.warns(UserWarning, match="Monitor"):
        monitored = VecMonitor(MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=0, max_episode_steps=3))
    monitored.reset()
    for _ in range(3):
        _, rewards, dones, infos = monitored.step(np.zeros((2, 3), dtype=np.float32))
    assert dones.all() and infos[0]["episode"]["l"] == 3


def test_evaluate_policy_uses_the_episode_infos_without_a_warning():
    venv = MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=0, max_episode_steps=15)

    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=False):
            return np.zeros((len(obs), 3), dtype=np.float32), None

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rewards, lengths = evaluate_policy(Zero(), venv, n_eval_episodes=4, return_episode_rewards=True)
    assert lengths == [15] * 4
    assert all(0 < r <= 15 for r in rewards)  # every step that does not crash earns [0, 1]


def test_ppo_logs_episode_returns_from_the_infos():
    venv = MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=0, max_episode_steps=10)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    model.learn(64)
    assert len(model.ep_info_buffer) >= 4
    assert all(e["l"] == 10 and 0 < e["r"] <= 10 for e in model.ep_info_buffer)


def test_bad_input():
    with pytest.raises(ParameterError, match="unknown env id"):
        MorphVecEnv("morphenv/Nope-v0")
    with pytest.raises(ValueError, match="unknown keyword argument 'bogus'"):
        MorphVecEnv("morphenv/Torque-v2", bogus=1)
    with pytest.raises(ValueError, match=re.escape("n_envs = 0 is out of range")):
        MorphVecEnv("morphenv/Torque-v2", n_envs=0)
    with pytest.raises(ValueError, match="does not render"):
        MorphVecEnv("morphenv/Torque-v2", render_mode="rgb_array")
    venv = MorphVecEnv("morphenv:morphenv/Torque-v2", n_envs=2, seed=0)
    assert venv.env_id == "morphenv/Torque-v2"
    with pytest.raises(StateError, match="reset"):
        venv.step(np.zeros((2, 3)))
    obs = venv.reset()
    bad = np.zeros((2, 3))
    bad[1, 2] = np.nan
    with pytest.raises(ParameterError, match=re.escape("actions[1][2] = NaN is not finite")):
        venv.step(bad)
    with pytest.raises(ParameterError, match=re.escape("actions: must have shape (2, 3), got (2, 4)")):
        venv.step(np.zeros((2, 4)))
    after, _, _, _ = venv.step(np.zeros((2, 3)))  # the refused steps changed nothing
    ref = MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=0)
    np.testing.assert_array_equal(ref.reset(), obs)
    np.testing.assert_array_equal(ref.step(np.zeros((2, 3)))[0], after)


def test_import_morphenv_does_not_import_sb3():
    import subprocess
    import sys

    code = "import sys, morphenv, morphenv.cli; assert 'stable_baselines3' not in sys.modules and 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
    assert morphenv.envs is not None


def test_infos_carry_the_termination_every_step_and_the_reset_info_after_an_autoreset():
    """As DummyVecEnv over the single env: the single env's step info (``termination`` on every
    step) in ``infos``, the autoreset's info (``episode_seed``) in ``reset_infos``."""
    venv = MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=0, episode_steps=3)
    venv.reset()
    first = list(venv.reset_infos)
    for _ in range(3):
        _, _, dones, infos = venv.step(np.zeros((2, 3)))
        assert all(info["termination"] == "none" for info in infos), infos
    assert dones.all()
    single = gym.make("morphenv/Torque-v2", episode_steps=3)
    for i in range(2):
        _, info = single.reset(seed=i)
        assert first[i]["episode_seed"] == int(info["episode_seed"])
        _, info = single.reset()
        assert venv.reset_infos[i] == {"episode_seed": int(info["episode_seed"])}
