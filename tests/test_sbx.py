"""`library: sbx` (SB3's PPO/SAC/TD3 in JAX) end to end: `morphenv train` writes what it writes with
SB3 (model.zip, best_model.zip, checkpoints, config.json), the same seed gives the same bits, a
cut-off run resumes from its checkpoint reproducibly, and `morphenv score` / `resolve` load what it
wrote. Skipped without sbx; the missing-dependency messages are tested without it."""

import importlib.util
import json
import shutil
import sys

import numpy as np
import pytest

from morphenv.cli import main

needs_sb3 = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None, reason="stable-baselines3 is not installed")
needs_yaml = pytest.mark.skipif(importlib.util.find_spec("yaml") is None, reason="PyYAML is not installed")
needs_sbx = pytest.mark.skipif(importlib.util.find_spec("sbx") is None, reason="sbx-rl is not installed")

GAIN_TUNING = "morphenv/GainTuning-v2"
#: a few hundred steps of short episodes on a tiny net: enough to exercise every file train writes
TINY = {
    "library": "sbx",
    "learning_starts": 64,
    "buffer_size": 5000,
    "batch_size": 32,
    "gradient_steps": 2,
    "policy_kwargs": {"net_arch": [16, 16]},
}
#: PPO's: rollouts of 2 x 64 steps in minibatches of 32
TINY_PPO = {"library": "sbx", "n_steps": 64, "batch_size": 32, "n_epochs": 2, "policy_kwargs": {"net_arch": [16, 16], "ortho_init": True}}


@pytest.fixture(scope="module", autouse=True)
def compilation_cache(tmp_path_factory):
    """JAX's persistent compilation cache for this module: sbx compiles its update and action
    functions anew for every model (its flax modules are new objects), the same programs each
    time, so every train and load after the first reads them from the cache instead."""
    if importlib.util.find_spec("jax") is None:
        yield
        return
    import jax

    names = ("jax_compilation_cache_dir", "jax_persistent_cache_min_compile_time_secs")
    before = {name: getattr(jax.config, name) for name in names}
    jax.config.update("jax_compilation_cache_dir", str(tmp_path_factory.mktemp("jax-cache")))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0)
    yield
    for name, value in before.items():
        jax.config.update(name, value)


def tiny_train(out, algo="sac", timesteps=256, **kwargs):
    from morphenv.train import train

    options = {"eval_freq": 0, "eval_episodes": 0, "checkpoint_freq": 0, **kwargs}
    algo_kwargs = {**(TINY_PPO if algo == "ppo" else TINY), **options.pop("algo_kwargs", {})}
    return train(
        GAIN_TUNING,
        algo,
        timesteps=timesteps,
        n_envs=2,
        seed=5,
        out=out,
        env_kwargs={"max_episode_steps": 40},
        algo_kwargs=algo_kwargs,
        progress=False,
        **options,
    )


def parameters(path):
    """Every array of an sbx model: actor, critics, their targets, the entropy coefficient."""
    import jax
    import sbx

    model = sbx.SAC.load(path, device="cpu")
    trees = (model.policy.actor_state.params, model.policy.qf_state.params, model.policy.qf_state.target_params, model.ent_coef_state.params)
    return [np.asarray(leaf) for leaf in jax.tree_util.tree_leaves(trees)]


def assert_same_bits(a, b):
    a, b = parameters(a), parameters(b)
    assert len(a) == len(b) > 0
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def score_records(capsys, policy):
    capsys.readouterr()
    assert main(["score", "--json", "--policy", str(policy), "--episodes", "2"]) == 0
    data = json.loads(capsys.readouterr().out)
    return data, [s["scores"]["policy"]["records"] for s in data["suites"]]


@needs_sbx
@needs_yaml
def test_train_with_sbx_writes_a_run_that_score_loads(tmp_path, capsys):
    from morphenv.policies import resolve
    from morphenv.policies.sb3 import _zip_algo, _zip_library

    out = tmp_path / "sbx"
    config = tiny_train(out, eval_freq=256, eval_episodes=1)  # one evaluation: it writes best_model.zip
    assert config["library"] == "sbx" and config["algo"] == "sac" and config["status"] == "finished"
    assert config["num_timesteps"] == 256 and {"sbx-rl", "jax", "jaxlib", "flax"} <= set(config["versions"])
    assert config["files"]["best_model"] == "best_model.zip" and (out / "best_model.zip").is_file()
    assert (_zip_algo(out / "model.zip"), _zip_library(out / "model.zip")) == ("sac", "sbx")

    policy = resolve(out)
    # sbx's model, flown through fast_predictor's wrapper (its actions sbx's bit for bit: below)
    assert type(policy.policy).__name__ == "DeterministicJaxActions" and type(policy.policy.model).__module__.startswith("sbx.")
    assert policy.env_id == GAIN_TUNING and policy.algo == "sac"
    obs = np.random.default_rng(0).uniform(-1, 1, (3, 18)).astype(np.float32)
    first, _ = policy.predict(obs, deterministic=True)
    again, _ = policy.predict(obs, deterministic=True)
    np.testing.assert_array_equal(first, again)

    data, records = score_records(capsys, out)
    assert data["env_id"] == GAIN_TUNING and data["policy"] == "SAC"
    assert score_records(capsys, out)[1] == records  # the deterministic policy flies the same episodes
    # a bare model.zip, with no config.json beside it, is told sbx by its policy class's module
    # (and GainTuning by its action size; it flies without the run's env kwargs, so other episodes)
    bare = tmp_path / "bare" / "model.zip"
    bare.parent.mkdir()
    shutil.copy(out / "model.zip", bare)
    alone = resolve(bare)
    assert alone.env_id == GAIN_TUNING and alone.env_kwargs == {}
    np.testing.assert_array_equal(alone.predict(obs, deterministic=True)[0], first)
    best = resolve(out / "best_model.zip")
    assert best.env_id == GAIN_TUNING and best.predict(obs, deterministic=True)[0].shape == first.shape


@needs_sbx
@needs_yaml
def test_same_seed_same_bits(tmp_path):
    for name in ("a", "b"):
        tiny_train(tmp_path / name)
    assert_same_bits(tmp_path / "a" / "model.zip", tmp_path / "b" / "model.zip")


@needs_sbx
@needs_yaml
def test_a_cut_off_sbx_run_resumes_from_its_checkpoint_the_same_way_twice(tmp_path, monkeypatch):
    import pickle

    import morphenv.train
    from morphenv.errors import ParameterError

    real = morphenv.train._write_checkpoint

    def cut_off(*args, **kwargs):
        real(*args, **kwargs)
        raise KeyboardInterrupt  # the run stops here, its checkpoint in place

    out = tmp_path / "cut"
    run = {"algo_kwargs": {"normalize": True}, "checkpoint_freq": 128}
    monkeypatch.setattr(morphenv.train, "_write_checkpoint", cut_off)
    with pytest.raises(KeyboardInterrupt):
        tiny_train(out, **run)
    monkeypatch.setattr(morphenv.train, "_write_checkpoint", real)
    checkpoint = out / json.loads((out / "checkpoint.json").read_text())["dir"]
    state = pickle.loads((checkpoint / "state.pkl").read_bytes())
    assert state["num_timesteps"] == 128 and state["rng"]["jax_key"].shape == (2,)
    assert (checkpoint / "replay_buffer.pkl").is_file() and (checkpoint / "vecnormalize.pkl").is_file()
    # sbx's load reseeds the model's update key; resuming puts the run's back
    import sbx

    model = sbx.SAC.load(checkpoint / "model.zip", device="cpu")
    assert not np.array_equal(np.asarray(model.key), state["rng"]["jax_key"])
    morphenv.train._set_rng_state(model, state["rng"])
    np.testing.assert_array_equal(np.asarray(model.key), state["rng"]["jax_key"])

    shutil.copytree(out, tmp_path / "twin")
    for where in (out, tmp_path / "twin"):
        config = tiny_train(where, resume=True, **run)
        assert config["status"] == "finished" and config["num_timesteps"] == 256 and config["resumed"][0]["from_timesteps"] == 128
        assert (where / "vecnormalize.pkl").is_file() and not (where / "checkpoints").exists()
    assert_same_bits(out / "model.zip", tmp_path / "twin" / "model.zip")
    # resuming with the other library is refused by name
    with pytest.raises(ParameterError, match="library"):
        tiny_train(tmp_path / "twin", resume=True, **{**run, "algo_kwargs": {"normalize": True, "library": "sb3", "gradient_steps": 2}})


@needs_sbx
@needs_yaml
def test_td3_trains_with_sbx_too(tmp_path, capsys):
    from morphenv.train import TD3_ACTION_NOISE

    config = tiny_train(tmp_path / "td3", algo="td3", timesteps=128)
    assert config["library"] == "sbx" and config["algo_kwargs"]["action_noise"] == TD3_ACTION_NOISE
    data, _ = score_records(capsys, tmp_path / "td3")
    assert data["policy"] == "TD3"


def ppo_parameters(path):
    """Every array of an sbx PPO model: actor (its log_std included) and value function."""
    import jax
    import sbx

    model = sbx.PPO.load(path, device="cpu")
    trees = (model.policy.actor_state.params, model.policy.vf_state.params)
    return [np.asarray(leaf) for leaf in jax.tree_util.tree_leaves(trees)]


@needs_sbx
@needs_yaml
def test_ppo_trains_with_sbx_the_same_bits_twice_and_resumes_so(tmp_path, capsys, monkeypatch):
    import morphenv.train

    for name in ("a", "b"):
        config = tiny_train(tmp_path / name, algo="ppo", algo_kwargs={})
    assert config["library"] == "sbx" and config["algo"] == "ppo" and config["num_timesteps"] == 256
    a, b = ppo_parameters(tmp_path / "a" / "model.zip"), ppo_parameters(tmp_path / "b" / "model.zip")
    assert len(a) == len(b) > 0
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    data, _ = score_records(capsys, tmp_path / "a")
    assert data["policy"] == "PPO"

    # cut off at its checkpoint after the first rollout, then resumed twice from copies: the same
    # bits (not the uninterrupted run's: the episodes in flight at the cut are lost, as with SB3)
    real = morphenv.train._write_checkpoint

    def cut_off(*args, **kwargs):
        real(*args, **kwargs)
        raise KeyboardInterrupt

    run = {"algo_kwargs": {"normalize": True}, "checkpoint_freq": 128}
    monkeypatch.setattr(morphenv.train, "_write_checkpoint", cut_off)
    with pytest.raises(KeyboardInterrupt):
        tiny_train(tmp_path / "cut", algo="ppo", **run)
    monkeypatch.setattr(morphenv.train, "_write_checkpoint", real)
    shutil.copytree(tmp_path / "cut", tmp_path / "twin")
    for where in ("cut", "twin"):
        config = tiny_train(tmp_path / where, algo="ppo", resume=True, **run)
        assert config["status"] == "finished" and config["num_timesteps"] == 256 and config["resumed"][0]["from_timesteps"] == 128
    for x, y in zip(ppo_parameters(tmp_path / "cut" / "model.zip"), ppo_parameters(tmp_path / "twin" / "model.zip"), strict=True):
        np.testing.assert_array_equal(x, y)


@needs_sbx
@needs_yaml
def test_sbx_keyword_arguments_are_checked_against_sbx(tmp_path, capsys):
    # optimize_memory_usage is SB3's SAC's, not sbx's; qf_learning_rate is sbx's only
    argv = ["train", "--env", GAIN_TUNING, "--algo", "sac", "--out", str(tmp_path / "x"), "--timesteps", "10"]
    assert main([*argv, "--algo-kwargs", json.dumps({"library": "sbx", "optimize_memory_usage": True})]) == 2
    assert "unknown hyperparameter 'optimize_memory_usage'" in capsys.readouterr().err
    assert main([*argv, "--algo-kwargs", json.dumps({"library": "sb3", "qf_learning_rate": 0.001})]) == 2
    assert "unknown hyperparameter 'qf_learning_rate'" in capsys.readouterr().err
    # PPO's own keys that reach into SB3's torch policy are refused with sbx, by name
    ppo = [*argv[:4], "ppo", *argv[5:]]
    assert main([*ppo, "--algo-kwargs", json.dumps({"library": "sbx", "zero_init_action": True})]) == 2
    assert "zero_init_action applies to ppo (sb3) only" in capsys.readouterr().err


@needs_sb3
@needs_yaml
def test_a_library_the_algorithm_has_not_is_refused_by_name(tmp_path, capsys):
    argv = ["train", "--env", GAIN_TUNING, "--out", str(tmp_path / "x"), "--timesteps", "10"]
    assert main([*argv, "--algo", "sac", "--algo-kwargs", json.dumps({"library": "jax"})]) == 2
    assert "library 'jax': sac trains with sb3, sbx" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@needs_sb3
@needs_yaml
def test_without_sbx_train_and_score_name_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "sbx", None)  # makes `import sbx` fail
    argv = ["train", "--env", GAIN_TUNING, "--algo", "sac", "--out", str(tmp_path / "x"), "--timesteps", "10"]
    assert main([*argv, "--algo-kwargs", json.dumps({"library": "sbx"})]) == 1
    assert "pip install 'morphenv[sbx]'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()

    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"algo": "sac", "library": "sbx", "env_id": GAIN_TUNING}))
    (run / "model.zip").write_bytes(b"")
    from morphenv.errors import ParameterError
    from morphenv.policies import resolve

    with pytest.raises(ParameterError, match=r"pip install 'morphenv\[sbx\]'"):
        resolve(run)


@needs_sbx
@pytest.mark.parametrize("normalize_advantage", [True, False])
def test_the_compiled_ppo_is_sbx_ppo(normalize_advantage):
    """morphenv.sbx_ppo.PPO (each rollout's epochs one compiled scan, each step's key split
    compiled) against sbx's own loop, through early terminations, time limits inside a rollout
    and a last minibatch shorter than the others (2 x 48 steps in minibatches of 40): the same
    keys, episodes and returns bit for bit, the same parameters to XLA's rounding of a sum
    inside the scan."""
    import jax
    import sbx
    from stable_baselines3.common.buffers import RolloutBuffer
    from stable_baselines3.common.vec_env import VecNormalize

    from morphenv.sb3 import MorphVecEnv
    from morphenv.sbx_ppo import PPO

    def trained(cls):
        venv = VecNormalize(MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=3, max_episode_steps=30), norm_obs=True, norm_reward=False)
        kwargs = {"n_steps": 48, "batch_size": 40, "n_epochs": 3, "learning_rate": 1e-3, "normalize_advantage": normalize_advantage}
        model = cls("MlpPolicy", venv, seed=1, device="cpu", policy_kwargs={"net_arch": [16, 16], "ortho_init": True}, **kwargs)
        model.learn(3 * 2 * 48)
        keys = [np.asarray(model.policy.key), np.asarray(model.policy.noise_key)]
        leaves = [np.asarray(leaf) for leaf in jax.tree_util.tree_leaves((model.policy.actor_state, model.policy.vf_state))]
        return keys, leaves, model.rollout_buffer.returns.copy(), [(e["r"], e["l"]) for e in model.ep_info_buffer]  # not their wall times

    ours, theirs = trained(PPO), trained(sbx.PPO)
    for x, y in zip(ours[0], theirs[0], strict=True):
        np.testing.assert_array_equal(x, y)
    # sbx's buffer.get() flattens the buffer in place (env-major); ours is left as collected
    np.testing.assert_array_equal(RolloutBuffer.swap_and_flatten(ours[2]).reshape(-1), theirs[2].reshape(-1))
    assert len(ours[3]) > 2 and ours[3] == theirs[3]  # episodes ended inside the rollouts
    assert len(ours[1]) == len(theirs[1]) > 0
    for x, y in zip(ours[1], theirs[1], strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-7)


@needs_sbx
def test_the_compiled_ppo_leaves_target_kl_to_sbx():
    """target_kl adapts the learning rate between minibatches on the host: sbx's own loop runs it."""
    from morphenv.sb3 import MorphVecEnv
    from morphenv.sbx_ppo import PPO

    model = PPO("MlpPolicy", MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=0), n_steps=32, batch_size=32, n_epochs=2, target_kl=0.01, seed=0, device="cpu")
    assert not model._fused()
    model.learn(64)
    assert model.num_timesteps == 64


@needs_sbx
def test_train_turns_on_the_persistent_cache_for_every_program_unless_the_user_chose_one(monkeypatch, tmp_path):
    import jax

    import morphenv.train

    names = ("jax_compilation_cache_dir", "jax_persistent_cache_min_compile_time_secs")
    saved = {name: getattr(jax.config, name) for name in names}
    try:
        jax.config.update("jax_compilation_cache_dir", None)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
        monkeypatch.setattr(morphenv.train, "JAX_CACHE_DIR", tmp_path / "cache")
        morphenv.train._persist_jax_compilations()
        # JAX keeps only programs that took 1 s or more to compile: most of sbx's take less
        assert jax.config.jax_compilation_cache_dir == str(tmp_path / "cache") and jax.config.jax_persistent_cache_min_compile_time_secs == 0.0
        jax.config.update("jax_compilation_cache_dir", str(tmp_path / "mine"))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
        morphenv.train._persist_jax_compilations()  # the user's choice stands
        assert jax.config.jax_compilation_cache_dir == str(tmp_path / "mine") and jax.config.jax_persistent_cache_min_compile_time_secs == 1.0
    finally:
        for name, value in saved.items():
            jax.config.update(name, value)


@needs_sbx
@needs_yaml
def test_robustness_flies_an_sbx_ppo_run(tmp_path, capsys):
    # the third of the commands that load a model (score and benchmark: above and in the reference rows)
    tiny_train(tmp_path / "run", algo="ppo", algo_kwargs={})
    argv = ["robustness", "--policy", str(tmp_path / "run"), "--policy", "mmfac", "--runs", "2", "--steps", "100", "--no-progress", "--json"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    first = json.loads(capsys.readouterr().out)["policies"]
    assert len(first) == 2 and all(p["runs"] == 2 for p in first.values())
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    assert json.loads(capsys.readouterr().out)["policies"] == first  # the same runs, the same numbers
