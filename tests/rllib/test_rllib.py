"""RLlib as the trainer (morphenv.rllib): env creators in env-runner processes, the native
vector env, a few PPO iterations on a local Ray, the checkpoint scored by `morphenv score`.

Runs in .venv-rllib (`make test-rllib`): ray[rllib] pins gymnasium==1.2.2, so elsewhere
(the main .venv, the newest Gymnasium) this module skips itself before importing Ray.
"""

import importlib.metadata as md
import json
import os
import re
import sys

import pytest


def _stack_problem() -> str | None:
    """Why this environment is not the RLlib one (None when it is)."""
    try:
        ray_version, gym_version = md.version("ray"), md.version("gymnasium")
        md.version("torch")
    except md.PackageNotFoundError as exc:
        return f"{exc.name} is not installed"
    pins = [m.group(1) for r in md.requires("ray") or () if "rllib" in r and (m := re.match(r"gymnasium\s*==\s*([\w.]+)", r))]
    if pins and pins[0] != gym_version:
        return f"gymnasium {gym_version} here, ray[rllib] {ray_version} pins {pins[0]}"
    return None


if (_why := _stack_problem()) is not None:
    pytest.skip(f"the RLlib tests run in .venv-rllib (make test-rllib): {_why}", allow_module_level=True)

import numpy as np  # noqa: E402
import ray  # noqa: E402

from morphenv import suites  # noqa: E402
from morphenv.cli import main  # noqa: E402
from morphenv.envs import ENV_IDS, GainTuningEnv  # noqa: E402
from morphenv.errors import ParameterError  # noqa: E402
from morphenv.policies import load_policy  # noqa: E402
from morphenv.rllib import RunnerVectorEnv, _ppo_config, make_env, register_envs, train_rllib  # noqa: E402
from morphenv.vector import MorphVectorEnv  # noqa: E402

#: The env the tests train on (the one place its id is written).
ENV_ID = next(i for i, kind in ENV_IDS.items() if kind == "gain_tuning")
#: Episodes of 20 env steps, so a tiny batch holds finished episodes.
ENV_KWARGS = {"episode_steps": 20}
#: PPO small enough for 2 cores: ~256 steps an iteration, 2 epochs of 4 minibatches.
TINY = {"train_batch_size_per_learner": 256, "minibatch_size": 64, "num_epochs": 2, "model_config": {"fcnet_hiddens": [32, 32]}}


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray instance for the module (train_rllib uses one it finds, and leaves it up)."""
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING")
    register_envs()
    yield
    ray.shutdown()


def _runner_view(env_id, vectorize_mode, num_envs=3):
    """From inside the (remote) env runner: its pid, its env's class and sub-env count, and the
    steps of one sample."""
    config = _ppo_config(env_id, ENV_KWARGS, 0, 1, num_envs, TINY)
    config.env_runners(gym_env_vectorize_mode=vectorize_mode)
    algo = config.build_algo()
    try:

        def look(runner):
            env = runner.env.unwrapped
            sub = type(env.envs[0].unwrapped).__name__ if hasattr(env, "envs") else None
            steps = sum(len(e) for e in runner.sample(num_timesteps=4 * num_envs, random_actions=True))
            return os.getpid(), type(env).__name__, isinstance(env, MorphVectorEnv), env.num_envs, sub, steps

        return algo.env_runner_group.foreach_env_runner(look, local_env_runner=False)
    finally:
        algo.stop()


def test_plain_id_builds_in_an_env_runner_process(local_ray):
    [(pid, vector_class, native, num_envs, sub_env, steps)] = _runner_view(ENV_ID, "sync")
    assert pid != os.getpid()  # a separate process, where nothing imported morphenv before
    assert (vector_class, native, num_envs, sub_env) == ("SyncVectorEnv", False, 3, GainTuningEnv.__name__)
    assert steps >= 12


@pytest.mark.parametrize("env_id", [ENV_ID, f"morphenv:{ENV_ID}"], ids=["plain", "module-prefixed"])
def test_vector_entry_point_mode_gives_the_native_vector_env(local_ray, env_id):
    [(pid, vector_class, native, num_envs, _, steps)] = _runner_view(env_id, "vector_entry_point")
    assert pid != os.getpid()
    assert native and num_envs == 3 and steps >= 12
    # the registered creator gives the runner's reseeding subclass; the "morphenv:" form, which
    # Gymnasium resolves itself, the plain vector entry point
    assert vector_class == ("RunnerVectorEnv" if env_id == ENV_ID else "MorphVectorEnv")


def test_creator_takes_num_envs_and_seeds_runners_apart():
    vec = make_env(ENV_ID, {**ENV_KWARGS, "num_envs": 3})
    assert isinstance(vec, RunnerVectorEnv) and vec.num_envs == 3
    obs, info = vec.reset(seed=5)  # what RLlib passes runner w = 5 - S
    single = make_env(ENV_ID, ENV_KWARGS)
    assert single.spec.id == ENV_ID
    for i, reset_seed in enumerate((15, 16, 17)):  # sub-env i: 5 * 3 + i
        single_obs, single_info = single.reset(seed=reset_seed)
        assert single_info["episode_seed"] == info["episode_seed"][i] and np.array_equal(single_obs, obs[i])
    with pytest.raises(ParameterError, match="bogus"):
        make_env(ENV_ID, {"bogus": 1, "num_envs": 2})


def test_train_cli_then_score_the_checkpoint(local_ray, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--framework", "rllib", "--env", ENV_ID, "--iterations", "2", "--n-envs", "4", "--num-env-runners", "1"]
    args += ["--torch-threads", "1", "--seed", "3", "--out", str(out), "--no-progress"]
    args += ["--env-kwargs", json.dumps(ENV_KWARGS), "--algo-kwargs", json.dumps(TINY)]
    assert main(args) == 0
    assert "steps/s" in capsys.readouterr().out
    config = json.loads((out / "config.json").read_text())
    assert config["framework"] == "rllib" and config["status"] == "finished" and config["command"].startswith("morphenv train --framework rllib")
    assert config["env_id"] == ENV_ID and config["env_kwargs"] == ENV_KWARGS and config["algo_kwargs"] == TINY
    assert config["versions"]["ray"] == md.version("ray") and config["versions"]["gymnasium"] == md.version("gymnasium")
    assert config["torch_threads"] == 1 and config["num_iterations"] == 2 and config["num_timesteps"] >= 2 * 256 and config["steps_per_s"] > 0
    assert (out / "checkpoint" / "rllib_checkpoint.json").is_file()
    assert len((out / "progress.jsonl").read_text().splitlines()) == 2

    # the loader: the deterministic action is the distribution's mean (clipped to the box)
    loaded = load_policy(str(out))
    assert (loaded.env_id, loaded.label, loaded.env_kwargs) == (ENV_ID, "RLlib PPO", ENV_KWARGS)
    assert load_policy(str(out / "checkpoint")).env_id == ENV_ID
    obs = np.random.default_rng(0).uniform(-1, 1, size=(5, 18)).astype(np.float32)
    actions, _ = loaded.policy.predict(obs, deterministic=True)
    import torch

    with torch.no_grad():
        logits = loaded.policy.module.forward_inference({"obs": torch.from_numpy(obs)})["action_dist_inputs"].numpy()
    act_dim = actions.shape[1]
    np.testing.assert_allclose(actions, np.clip(logits[:, :act_dim], -1, 1), atol=1e-6)
    np.testing.assert_allclose(loaded.policy.predict(obs[0])[0], actions[0], atol=1e-6)  # one observation (torch rounds by batch size)

    # `morphenv score` on a tiny suite: the policy and the baselines on the same two scenarios
    tiny = suites.get("val-v0").head(2)
    if tiny.name not in suites.names():
        suites.register(tiny)
    capsys.readouterr()
    assert main(["score", "--policy", str(out), "--suite", tiny.name, "--baselines", "mmfac", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    scores = result["suites"][0]["scores"]["policy"]
    assert result["env_id"] == ENV_ID and result["suites"][0]["episodes"] == 2
    assert np.isfinite(scores["atae"]["mean"]) or scores["failures"] == 2


def test_same_seed_same_first_iterations(local_ray, tmp_path):
    """RLlib's seed (torch, numpy, each runner's) plus the envs' reset seeds fix a run: the
    same seed gives the same losses and returns, iteration for iteration."""
    rows = []
    for name, seed in (("a", 7), ("b", 7), ("other", 8)):
        out = tmp_path / name
        train_rllib(ENV_ID, iterations=2, seed=seed, out=out, num_env_runners=1, num_envs_per_runner=4, env_kwargs=ENV_KWARGS, algo_kwargs=TINY, progress=False)
        rows.append([json.loads(line) for line in (out / "progress.jsonl").read_text().splitlines()])
    keys = ("num_env_steps_sampled_lifetime", "episode_return_mean", "vf_loss", "policy_loss", "entropy")
    a, b, other = ([[r[k] for k in keys] for r in run] for run in rows)
    assert all(value is not None for row in a for value in row)  # episodes ended, losses computed
    assert a == b
    assert a != other


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"algo": "sac"}, "unknown algo 'sac'"),
        ({"algo_kwargs": {"bogus": 1}}, "unknown algo_kwargs key 'bogus'"),
        ({"algo_kwargs": {"num_env_runners": 3}}, "num_env_runners"),
        ({"env_kwargs": {"bogus": 1}}, "bogus"),
        ({"timesteps": 10, "iterations": 1}, "not both"),
        ({"num_envs_per_runner": 0}, "num_envs_per_runner"),
        ({"torch_threads": 0}, "torch_threads"),
        ({"seed": 10**9 // 8 - 1}, "training seed range"),
    ],
)
def test_train_rllib_refuses_bad_input_before_writing(tmp_path, kwargs, message):
    out = tmp_path / "x"
    with pytest.raises(ParameterError, match=re.escape(message)):
        train_rllib(ENV_ID, out=out, **{"iterations": 1, **kwargs} if "timesteps" not in kwargs else kwargs)
    assert not out.exists()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--framework", "rllib", "--algo", "td3"], "unknown algo 'td3'"),
        (["--framework", "rllib", "--eval-freq", "5"], "--eval-freq is for --framework sb3"),
        (["--address", "auto"], "--address is for --framework rllib"),
        (["--framework", "rllib", "--timesteps", "10", "--iterations", "1"], "give one"),
    ],
)
def test_train_cli_refuses_the_other_frameworks_flags(tmp_path, capsys, extra, message):
    assert main(["train", "--out", str(tmp_path / "x"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_loader_without_rllib_says_how_to_install(tmp_path, monkeypatch):
    (tmp_path / "run" / "checkpoint").joinpath("learner_group", "learner", "rl_module", "default_policy").mkdir(parents=True)
    (tmp_path / "run" / "config.json").write_text(json.dumps({"framework": "rllib", "env_id": ENV_ID, "files": {"checkpoint": "checkpoint"}}))
    monkeypatch.setitem(sys.modules, "ray.rllib.core.rl_module.rl_module", None)  # makes the import fail
    with pytest.raises(ParameterError, match=re.escape("pip install 'morphenv[rllib]'")):
        load_policy(str(tmp_path / "run"))
