"""The privileged observation (morphenv.privileged): the episode's hidden conditions appended."""

import importlib.util
import json

import numpy as np
import pytest

from morphenv import conditions
from morphenv.cli import main
from morphenv.errors import ParameterError, StateError

pytest.importorskip("stable_baselines3")

from morphenv import privileged  # noqa: E402  (imports stable-baselines3)

GAIN_TUNING_V3 = "morphenv/GainTuning-v3"
DISPERSED = {"dispersion": "default-v0", "history": 2}


def test_names_follow_the_spec_and_the_vector_is_normalised_to_its_ranges():
    import gymnasium as gym

    spec = conditions.spec("default-v0")
    names = privileged.names("default-v0")
    dispersed = [k for k, v in spec.items() if k not in privileged.FAULTS and v["dist"] != "fixed"]
    assert names[: len(dispersed)] == dispersed  # the spec's order
    assert names[len(dispersed) :] == [
        "effectiveness_fault.present",
        "effectiveness_fault.channel.roll",
        "effectiveness_fault.channel.yaw",
        "effectiveness_fault.channel.pitch",
        "effectiveness_fault.fraction",
        "effectiveness_fault.onset",
        "disturbance_fault.present",
        "disturbance_fault.onset",
        "disturbance_fault.torque.roll",
        "disturbance_fault.torque.yaw",
        "disturbance_fault.torque.pitch",
        "disturbance_fault.scale",
    ]
    plan = privileged.layout("default-v0")
    env = gym.make(GAIN_TUNING_V3, dispersion="default-v0").unwrapped
    seen_faults = set()
    for seed in range(12):
        _, info = env.reset(seed=seed)
        drawn = info["conditions"]
        v = privileged.vector(plan, drawn)
        assert v.dtype == np.float32 and v.shape == (len(names),)
        assert np.all(np.abs(v) <= 1.0 + 1e-6)  # every default-v0 distribution is bounded
        at = dict(zip(names, v.tolist(), strict=True))
        low, high = spec["vehicle_scale.mass"]["low"], spec["vehicle_scale.mass"]["high"]
        assert at["vehicle_scale.mass"] == pytest.approx(2 * (drawn["vehicle_scale.mass"] - low) / (high - low) - 1, abs=1e-6)
        for fault in privileged.FAULTS:
            assert at[f"{fault}.present"] == (1.0 if fault in drawn else 0.0)
            if fault in drawn:
                seen_faults.add(fault)
            else:
                assert all(value == 0.0 for name, value in at.items() if name.startswith(f"{fault}."))
        if "effectiveness_fault" in drawn:
            assert at[f"effectiveness_fault.channel.{drawn['effectiveness_fault']['channel']}"] == 1.0
            assert sum(at[f"effectiveness_fault.channel.{c}"] for c in ("roll", "yaw", "pitch")) == 1.0
    assert seen_faults == set(privileged.FAULTS)  # the seeds above draw both
    # no conditions (a nominal episode): the nominal vehicle, no fault
    nominal = dict(zip(names, privileged.vector(plan, None).tolist(), strict=True))
    assert nominal["vehicle_scale.mass"] == 0.0 and nominal["input_delay_steps"] == -1.0
    assert nominal["effectiveness_fault.present"] == 0.0 and nominal["disturbance_fault.present"] == 0.0


def test_the_wrapper_appends_each_episodes_vector_and_changes_nothing_else():
    from morphenv.sb3 import MorphVecEnv

    kwargs = {**DISPERSED, "max_episode_steps": 5}
    plain = MorphVecEnv(GAIN_TUNING_V3, n_envs=3, seed=7, **kwargs)
    wrapped = privileged.PrivilegedObservations(MorphVecEnv(GAIN_TUNING_V3, n_envs=3, seed=7, **kwargs), "default-v0")
    plan, k = privileged.layout("default-v0"), len(privileged.names("default-v0"))
    dim = plain.observation_space.shape[0]
    assert wrapped.observation_space.shape == (dim + k,)
    a, b = plain.reset(), wrapped.reset()
    assert b.shape == (3, dim + k) and np.array_equal(a, b[:, :dim])
    first = np.stack([privileged.vector(plan, info["conditions"]) for info in plain.reset_infos])
    assert np.array_equal(b[:, dim:], first)
    action = np.zeros((3, plain.action_space.shape[0]), dtype=np.float32)
    for _ in range(5):
        plain.step_async(action)
        wrapped.step_async(action)
        (oa, ra, da, ia), (ob, rb, db, ib) = plain.step_wait(), wrapped.step_wait()
        assert np.array_equal(oa, ob[:, :dim]) and np.array_equal(ra, rb) and np.array_equal(da, db)
    assert db.all()  # the time limit: every sub-env reset in the same step
    for i in range(3):  # the ended episode's vector on its last observation, the next one's on the row
        assert np.array_equal(ib[i]["terminal_observation"], np.concatenate([ia[i]["terminal_observation"], first[i]]))
        assert np.array_equal(ob[i, dim:], privileged.vector(plan, plain.reset_infos[i]["conditions"]))
    assert not np.array_equal(ob[:, dim:], first)


def test_the_policy_appends_the_vectors_fly_hands_it():
    class Recorder:
        def predict(self, observation, state=None, episode_start=None, deterministic=False):
            self.seen = observation
            return np.zeros((len(observation), 3), np.float32), None

    policy = privileged.PrivilegedPolicy(Recorder(), "default-v0")
    obs = np.ones((2, 4), np.float32)
    with pytest.raises(StateError, match="conditions at reset"):
        policy.predict(obs)
    drawn = {"vehicle_scale.mass": 1.05, "effectiveness_fault": {"channel": "yaw", "fraction": 0.3, "onset": 30.0}}
    policy.observe_conditions([None, drawn])
    policy.predict(obs)
    plan = privileged.layout("default-v0")
    assert np.array_equal(policy.model.seen, np.concatenate([obs, np.stack([privileged.vector(plan, None), privileged.vector(plan, drawn)])], axis=1))


@pytest.mark.skipif(importlib.util.find_spec("yaml") is None, reason="PyYAML is not installed")
def test_train_records_it_and_score_flies_the_model_with_it(tmp_path, capsys):
    from stable_baselines3 import PPO

    from morphenv import suites
    from morphenv.envs import env_info
    from morphenv.scoring import score_suites

    common = ["--env", GAIN_TUNING_V3, "--algo", "ppo", "--timesteps", "256", "--n-envs", "4", "--seed", "3", "--torch-threads", "1"]
    common += ["--env-kwargs", json.dumps({**DISPERSED, "max_episode_steps": 40}), "--eval-episodes", "0"]
    tiny = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "policy_kwargs": {"net_arch": [8]}}
    dim = env_info(GAIN_TUNING_V3, history=2)["obs_dim"]
    # off (the default): nothing appended
    assert main(["train", *common, "--out", str(tmp_path / "off"), "--algo-kwargs", json.dumps(tiny)]) == 0
    assert json.loads((tmp_path / "off" / "config.json").read_text())["privileged"] is False
    assert PPO.load(tmp_path / "off" / "model.zip", device="cpu").observation_space.shape == (dim,)
    # on: the vector appended, recorded, and flown where it is scored
    assert main(["train", *common, "--out", str(tmp_path / "on"), "--algo-kwargs", json.dumps({**tiny, "privileged": True})]) == 0
    assert json.loads((tmp_path / "on" / "config.json").read_text())["privileged"] is True
    assert PPO.load(tmp_path / "on" / "model.zip", device="cpu").observation_space.shape == (dim + len(privileged.names("default-v0")),)
    scored = score_suites(str(tmp_path / "on"), [suites.get("val-dispersed-v0").head(2)], baselines=(), threads=1)
    (records,) = (s["scores"]["policy"]["records"] for s in scored["suites"])
    assert len(records) == 2

    # what fly flies is what the training env showed: one single env per seed, its observation
    # and the vector of its reset's conditions, through the saved normalisation
    import gymnasium as gym

    from morphenv.policies import resolve
    from morphenv.rollout import rollout

    policy = resolve(str(tmp_path / "on"))
    env_kwargs = json.loads((tmp_path / "on" / "config.json").read_text())["env_kwargs"]
    seeds = [11, 12]
    (flown,) = rollout(policy, GAIN_TUNING_V3, [(env_kwargs, seeds)])
    plan, normalized = privileged.layout("default-v0"), policy.policy.model
    env = gym.make(GAIN_TUNING_V3, **env_kwargs)
    for seed, record in zip(seeds, flown, strict=True):
        obs, info = env.reset(seed=seed)
        extra, total, done = privileged.vector(plan, info["conditions"]), 0.0, False
        while not done:
            action, _ = normalized.predict(np.concatenate([obs, extra])[None, :], deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action[0])
            total, done = total + reward, terminated or truncated
        assert record["return"] == pytest.approx(total, rel=1e-9)


@pytest.mark.parametrize(
    "entry, env_kwargs, message",
    [
        ({"privileged": 1}, DISPERSED, "privileged must be true or false"),
        ({"privileged": "yes"}, DISPERSED, "privileged must be true or false"),
        ({"privileged": True}, {"history": 2}, "privileged: true needs a dispersion"),
        ({"privileged": True}, {"dispersion": "none"}, "privileged: true needs a dispersion"),
    ],
)
def test_bad_privileged_is_refused_by_name(tmp_path, entry, env_kwargs, message):
    from morphenv.train import train

    with pytest.raises(ParameterError, match=message) as info:
        train(GAIN_TUNING_V3, "ppo", timesteps=64, n_envs=2, out=tmp_path / "bad", env_kwargs=env_kwargs, hyperparams=entry, eval_episodes=0)
    assert info.value.name == "privileged"
