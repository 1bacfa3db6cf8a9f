"""Smoke tests of `morphenv train` (PPO on GainTuning-v2, SAC on Torque-v2, tiny nets, a few
thousand steps on CPU) and of `morphenv score --policy` on what it wrote. Skipped without SB3."""

import csv
import importlib.util
import json
import shutil
import sys

import pytest

from morphenv.cli import main
from morphenv.envs import ALL_ENV_IDS, ENV_IDS
from morphenv.policies.sb3 import _zip_algo

needs_sb3 = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None, reason="stable-baselines3 is not installed")

TINY = {"policy_kwargs": {"net_arch": [16]}}


def train_argv(out, env, algo, timesteps, n_envs, env_kwargs, algo_kwargs, *extra):
    return [
        "train",
        "--env",
        env,
        "--algo",
        algo,
        "--timesteps",
        str(timesteps),
        "--n-envs",
        str(n_envs),
        "--seed",
        "3",
        "--out",
        str(out),
        "--env-kwargs",
        json.dumps(env_kwargs),
        "--algo-kwargs",
        json.dumps({**TINY, **algo_kwargs}),
        "--torch-threads",
        "1",
        *extra,
    ]


def score_json(capsys, *args):
    capsys.readouterr()
    assert main(["score", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


@needs_sb3
def test_train_ppo_gain_tuning_then_eval(tmp_path, capsys):
    out = tmp_path / "ppo"
    argv = train_argv(
        out,
        "morphenv/GainTuning-v2",
        "ppo",
        2048,
        4,
        {"max_episode_steps": 20},
        {"n_steps": 64, "batch_size": 64, "n_epochs": 2},
        "--eval-freq",
        "1024",
        "--eval-episodes",
        "2",
    )
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "morphenv score --policy" in captured.out and "paper case 1" in captured.out
    if importlib.util.find_spec("tqdm") is None or importlib.util.find_spec("rich") is None:
        assert "morphenv train: 2048/2048 steps (100 %)" in captured.err  # the plain progress line
    assert {p.name for p in out.iterdir()} >= {"model.zip", "config.json", "progress.csv", "evaluations.jsonl", "best_model.zip"}

    config = json.loads((out / "config.json").read_text())
    assert config["status"] == "finished" and config["num_timesteps"] == 2048
    assert config["command"].startswith("morphenv train --env morphenv/GainTuning-v2")
    assert (config["algo"], config["env_id"], config["seed"], config["n_envs"], config["timesteps"]) == ("ppo", "morphenv/GainTuning-v2", 3, 4, 2048)
    # The shipped entry's env kwargs (GainTuning centred on the tuned gains), then the flag's.
    assert config["env_kwargs"] == {"gains": "tuned-mmfac-v0", "max_episode_steps": 20}
    assert config["algo_kwargs"]["n_steps"] == 64
    assert {"stable-baselines3", "torch", "gymnasium", "numpy", "morphenv"} <= set(config["versions"])
    assert config["final_eval"]["paper_case1"]["failures"] == 0

    evals = [json.loads(line) for line in (out / "evaluations.jsonl").read_text().splitlines()]
    assert [e["timesteps"] for e in evals] == [1024, 2048]
    with open(out / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    columns = set(rows[0])
    assert {"eval/ase", "eval/atae", "eval/tec", "eval/paper_case1_ase", "rollout/ep_rew_mean"} <= columns
    assert any(r["rollout/ep_rew_mean"] not in ("", None) for r in rows)

    # the same output directory is refused without --overwrite
    assert main(argv) == 2
    assert "--overwrite" in capsys.readouterr().err

    data = score_json(capsys, "--policy", str(out / "model.zip"), "--episodes", "2")
    assert data["env_id"] == "morphenv/GainTuning-v2" and data["policy"] == "PPO" and data["algo"] == "ppo"
    # gains (the centre of the action) is carried; max_episode_steps is not: the benchmark is 36 s episodes
    assert data["env_kwargs"] == {"gains": "tuned-mmfac-v0"}
    assert [s["name"] for s in data["suites"]] == ["paper", "test-v0[:2]"]
    for s in data["suites"]:
        assert set(s["scores"]) == {"policy", "mmfac", "pd-mfac"}
        # the (barely trained) gain tuner stays close to MMFAC, whose gains its zero action means
        assert s["scores"]["policy"]["ase"]["mean"] < 2 * s["scores"]["mmfac"]["ase"]["mean"]
    # without its config.json, the algorithm and env come from the zip (PPO, 15 actions: GainTuning)
    shutil.copy(out / "model.zip", tmp_path / "bare.zip")
    bare = score_json(capsys, "--policy", str(tmp_path / "bare.zip"), "--episodes", "0")
    assert (bare["algo"], bare["env_id"]) == ("ppo", "morphenv/GainTuning-v2")
    # a train directory works as well as its model.zip
    assert (
        score_json(capsys, "--policy", str(out), "--episodes", "0")["suites"][0]["scores"]["policy"]["records"]
        == data["suites"][0]["scores"]["policy"]["records"]
    )


@needs_sb3
def test_train_sac_torque_then_eval(tmp_path, capsys):
    out = tmp_path / "sac"
    argv = train_argv(
        out,
        "morphenv/Torque-v2",
        "sac",
        1500,
        2,
        {"max_episode_steps": 50},
        {"buffer_size": 2000, "batch_size": 32, "learning_starts": 200},
        "--eval-freq",
        "0",
        "--eval-episodes",
        "1",
    )
    assert main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["status"] == "finished" and config["algo"] == "sac"
    assert set(config["final_eval"]) >= {"paper_case1", "paper_case2", "random"}
    assert not (out / "best_model.zip").exists()  # no periodic evaluation

    assert _zip_algo(out / "model.zip") == "sac"
    data = score_json(capsys, "--policy", str(out / "model.zip"), "--episodes", "2")
    assert data["env_id"] == "morphenv/Torque-v2" and data["policy"] == "SAC"
    random = data["suites"][1]["scores"]
    assert len(random["policy"]["records"]) == 2 and random["mmfac"]["failures"]["failures"] == 0
    assert 0 <= random["policy"]["failures"]["rate"] <= 1


@needs_sb3
def test_same_seed_same_model(tmp_path):
    import numpy as np
    from stable_baselines3 import PPO

    params = []
    for name in ("a", "b"):
        argv = train_argv(
            tmp_path / name,
            "morphenv/Torque-v2",
            "ppo",
            256,
            2,
            {"max_episode_steps": 30},
            # SB3's torch PPO (the shipped Torque-v2 entry trains with sbx: tests/test_sbx.py)
            {"library": "sb3", "n_steps": 64, "batch_size": 64, "n_epochs": 1},
            "--eval-episodes",
            "0",
            "--eval-freq",
            "0",
            "--no-progress",
        )
        assert main(argv) == 0
        params.append(PPO.load(tmp_path / name / "model.zip", device="cpu").get_parameters()["policy"])
    for key in params[0]:
        np.testing.assert_array_equal(params[0][key].numpy(), params[1][key].numpy())


@needs_sb3
def test_plain_progress_line_and_library_api(tmp_path, capsys):
    from morphenv.train import train

    config = train(
        "morphenv/Torque-v2",
        algo="td3",
        timesteps=300,
        n_envs=2,
        seed=0,
        out=tmp_path / "td3",
        env_kwargs={"max_episode_steps": 40},
        eval_freq=0,
        eval_episodes=0,
        torch_threads=1,
        algo_kwargs={**TINY, "learning_starts": 100, "buffer_size": 500, "batch_size": 16},
        progress="print",
    )
    assert "morphenv train: 300/300 steps (100 %)" in capsys.readouterr().err
    assert config["algo_kwargs"]["action_noise"] == 0.1  # TD3's default exploration noise, recorded
    assert config["command"] is None and set(config["final_eval"]) == {"timesteps", "paper_case1", "paper_case2"}


def tiny(**algo_kwargs):
    """TINY plus ``algo_kwargs``, copied: SB3 writes into ``policy_kwargs`` (SAC adds ``use_sde``,
    which TD3's policy refuses)."""
    return {**json.loads(json.dumps(TINY)), **algo_kwargs}


class RecordingBar:
    """Stands in for tqdm.rich's bar: records its total and what each forced redraw showed."""

    bars: list["RecordingBar"] = []

    def __init__(self, total, unit):
        self.total, self.n, self.desc, self.drawn, self.closed = total, 0, "", [], False
        RecordingBar.bars.append(self)

    def set_description_str(self, desc, refresh=True):
        self.desc = desc

    def update(self, n):
        self.n += n

    def refresh(self):
        phase, _, reward = self.desc.partition(", ep_rew_mean ")
        self.drawn.append((self.n, phase))
        self.rewards = getattr(self, "rewards", []) + ([float(reward)] if reward else [])

    def close(self):
        self.closed = True


@pytest.fixture
def recording_bar(monkeypatch):
    import tqdm.rich

    RecordingBar.bars = []
    monkeypatch.setattr(tqdm.rich, "tqdm", RecordingBar)
    return RecordingBar.bars


@needs_sb3
@pytest.mark.skipif(importlib.util.find_spec("tqdm") is None or importlib.util.find_spec("rich") is None, reason="the bar needs tqdm and rich")
def test_ppo_bar_counts_whole_rollouts_and_shows_the_update_and_evaluation(tmp_path, recording_bar, monkeypatch):
    from stable_baselines3 import PPO

    import morphenv.rollout
    from morphenv.train import train

    # 300 steps asked, rollouts of n_steps 64 x 2 envs = 128 steps: SB3 stops after the third, at 384
    during_update, during_eval = [], []
    real_update, real_rollout = PPO.train, morphenv.rollout.rollout

    def update(self):
        during_update.append(recording_bar[0].drawn[-1])
        return real_update(self)

    def evaluation(*args, **kwargs):
        during_eval.append(recording_bar[0].drawn[-1] if recording_bar and not recording_bar[0].closed else None)
        return real_rollout(*args, **kwargs)

    monkeypatch.setattr(PPO, "train", update)
    monkeypatch.setattr(morphenv.rollout, "rollout", evaluation)
    config = train(
        "morphenv/Torque-v2",
        algo="ppo",
        timesteps=300,
        n_envs=2,
        seed=0,
        out=tmp_path / "ppo",
        env_kwargs={"max_episode_steps": 30},
        eval_freq=200,
        eval_episodes=0,
        torch_threads=1,
        algo_kwargs=tiny(library="sb3", n_steps=64, batch_size=64, n_epochs=1),  # SB3's PPO.train, patched above
    )
    (bar,) = recording_bar
    assert bar.total == config["planned_timesteps"] == config["num_timesteps"] == bar.n == 384
    assert config["timesteps"] == 300 and bar.closed
    # each update happens under its own label, after the rollout it learns from
    assert during_update == [(128, "rollout 1/3: updating (1 epoch)"), (256, "rollout 2/3: updating (1 epoch)"), (384, "rollout 3/3: updating (1 epoch)")]
    # the periodic evaluation at step 200 (one rollout per set: the two paper cases) too; the final
    # one, after the bar closed, is not periodic
    assert during_eval == [(200, "evaluating")] * 2 + [None] * 2 and bar.drawn[-1] == (384, "done")
    assert (128, "rollout 2/3: collecting") in bar.drawn and bar.rewards  # the mean return once episodes ended


@needs_sb3
def test_ppo_progress_line_counts_whole_rollouts_and_names_the_update(tmp_path, capsys, monkeypatch):
    from stable_baselines3 import PPO

    from morphenv.train import train

    shown = []  # stderr up to each update
    real_update = PPO.train

    def update(self):
        shown.append(capsys.readouterr().err)
        return real_update(self)

    monkeypatch.setattr(PPO, "train", update)
    config = train(
        "morphenv/Torque-v2",
        algo="ppo",
        timesteps=200,
        n_envs=3,
        seed=0,
        out=tmp_path / "ppo",
        env_kwargs={"max_episode_steps": 30},
        eval_freq=0,
        eval_episodes=0,
        torch_threads=1,
        algo_kwargs=tiny(library="sb3", n_steps=32, batch_size=48, n_epochs=1),  # SB3's PPO.train, patched above
        progress="print",
    )
    shown.append(capsys.readouterr().err)
    assert config["num_timesteps"] == config["planned_timesteps"] == 288  # 3 rollouts of 32 x 3
    for k, text in enumerate(shown[:3], start=1):  # the line the learner leaves on screen while it trains
        last = text.rsplit("\r", 1)[-1]
        assert last.startswith(f"morphenv train: {96 * k}/288 steps") and f"rollout {k}/3: updating (1 epoch)" in last
    assert "rollout 2/3: collecting" in shown[1] and "288/288 steps (100 %)" in shown[-1] and ", done" in shown[-1]


@needs_sb3
@pytest.mark.parametrize("algo, train_freq, planned", [("sac", 5, 340), ("td3", 1, 334)])
@pytest.mark.skipif(importlib.util.find_spec("tqdm") is None or importlib.util.find_spec("rich") is None, reason="the bar needs tqdm and rich")
def test_off_policy_bar_counts_whole_train_freq_rounds(tmp_path, recording_bar, algo, train_freq, planned):
    from morphenv.train import train

    # 333 steps asked, rounds of train_freq x 2 envs: SB3 stops at the next whole round
    config = train(
        "morphenv/Torque-v2",
        algo=algo,
        timesteps=333,
        n_envs=2,
        seed=0,
        out=tmp_path / algo,
        env_kwargs={"max_episode_steps": 30},
        eval_freq=0,
        eval_episodes=0,
        torch_threads=1,
        algo_kwargs=tiny(learning_starts=100, buffer_size=500, batch_size=16, train_freq=train_freq),
    )
    (bar,) = recording_bar
    assert bar.total == config["planned_timesteps"] == config["num_timesteps"] == bar.n == planned
    phases = [desc for _, desc in bar.drawn]
    assert phases == ["warm-up: random actions, no updates until step 100", "collecting and updating", "done"]
    assert [n for n, _ in bar.drawn][1] > 100  # SB3 updates only past learning_starts


@needs_sb3
def test_planned_timesteps_is_unknown_when_train_freq_counts_episodes():
    from stable_baselines3 import SAC

    from morphenv.sb3 import MorphVecEnv
    from morphenv.train import planned_timesteps

    venv = MorphVecEnv("morphenv/Torque-v2", n_envs=2, seed=0)
    assert planned_timesteps(SAC("MlpPolicy", venv, **tiny(train_freq=(3, "step"))), 1) == 6
    assert planned_timesteps(SAC("MlpPolicy", venv, **tiny(train_freq=(1, "episode"))), 100) is None
    venv.close()


def test_train_without_sb3_says_how_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # makes `import stable_baselines3` fail
    assert main(["train", "--out", str(tmp_path / "x"), "--timesteps", "10"]) == 1
    assert "pip install 'morphenv[sb3]'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--env-kwargs", "[1]"], "must be a JSON object"),
        (["--env-kwargs", '{"bogus": 1}'], "bogus"),
        (["--algo", "dqn"], "invalid choice"),
        (["--timesteps", "0"], "timesteps"),
        # sub-env 7 would be reset with 10**9: the validation suites' first seed
        (["--seed", str(10**9 - 7), "--n-envs", "8"], "training seed range"),
    ],
)
@needs_sb3
def test_train_bad_input(tmp_path, capsys, extra, message):
    assert main(["train", "--out", str(tmp_path / "x"), *extra]) == 2
    assert message in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# shipped hyperparameters

needs_yaml = pytest.mark.skipif(importlib.util.find_spec("yaml") is None, reason="PyYAML is not installed")
#: The torque env's id, from the registry (the one place the tests below name it).
TORQUE = next(env_id for env_id, kind in ENV_IDS.items() if kind == "torque")


@needs_sb3
@needs_yaml
def test_every_shipped_hyperparameter_file_loads_and_names_registered_envs():
    from morphenv import hyperparams as hp
    from morphenv.train import ALGOS

    assert set(hp.ALGOS) == set(ALGOS)  # a file per algorithm train offers, and no other
    assert {p.stem for p in hp.HYPERPARAMS_DIR.glob("*.yml")} == set(ALGOS)
    for algo in ALGOS:
        content, _ = hp.load_file(hp.shipped_file(algo))
        # every key a registered env, every v2 env an entry (a v3 id without one takes its v2 id's)
        assert set(ENV_IDS) <= set(content) <= set(ALL_ENV_IDS), algo
        for env_id in content:
            entry = hp.entry(algo, env_id)  # every key checked against the algorithm's constructor
            assert entry["n_envs"] >= 1 and "normalize" in entry
    # each entry says where its values came from
    for algo in ALGOS:
        lines = hp.shipped_file(algo).read_text().splitlines()
        for i, line in enumerate(lines):
            if line.rstrip(":") in ALL_ENV_IDS:
                assert lines[i + 1].lstrip().startswith("#"), f"{algo}.yml: {line} says nothing of where its values came from"


@needs_sb3
@needs_yaml
@pytest.mark.parametrize(
    "text, message",
    [
        ("morphenv/Nope-v9:\n  n_envs: 2\n", r"bad\.yml:1: unknown env id 'morphenv/Nope-v9'"),
        ("{env}:\n  n_envs: 2\n  n_stepz: 64\n", r"bad\.yml:3: .*unknown hyperparameter 'n_stepz'"),
        ("{env}:\n  normalize: {{norm_obz: true}}\n", r"bad\.yml:2: .*unknown VecNormalize key 'norm_obz'"),
        ("{env}:\n  n_envs: [2\n", r"bad\.yml:3: not valid YAML"),
        ("{env}:\n  policy_kwargs: {{activation_fn: swish}}\n", r"bad\.yml:2: .*unknown activation_fn 'swish'"),
        ("- 1\n", r"bad\.yml: expected a mapping"),
    ],
)
def test_bad_hyperparameter_file_is_refused_naming_file_and_line(tmp_path, text, message):
    from morphenv import hyperparams as hp
    from morphenv.errors import ParameterError

    env_id = TORQUE
    path = tmp_path / "bad.yml"
    path.write_text(text.format(env=env_id))
    with pytest.raises(ParameterError, match=message):
        hp.entry("ppo", env_id, path)


@needs_sb3
@needs_yaml
@pytest.mark.parametrize(
    "extra, message",
    [
        (["--algo-kwargs", '{"bogus_key": 1}'], "unknown hyperparameter 'bogus_key'"),
        (["--algo-kwargs", '{"n_envs": 2}'], "--n-envs"),
        (["--hyperparams", "{missing}"], "cannot be read"),
        (["--hyperparams", "{bad}"], "bad.yml:2: not valid YAML"),
    ],
)
def test_train_refuses_bad_hyperparameters(tmp_path, capsys, extra, message):
    (tmp_path / "bad.yml").write_text("a: [b\n: c\n")
    extra = [e.replace("{missing}", str(tmp_path / "missing.yml")).replace("{bad}", str(tmp_path / "bad.yml")) for e in extra]
    assert main(["train", "--env", TORQUE, "--out", str(tmp_path / "x"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_unknown_algorithm_is_refused_by_name():
    from morphenv import hyperparams as hp
    from morphenv.errors import ParameterError

    with pytest.raises(ParameterError, match="unknown algo 'dqn'"):
        hp.shipped_file("dqn")


@needs_sb3
@needs_yaml
def test_train_without_hyperparameter_flags_uses_the_shipped_entry_and_its_normalisation(tmp_path):
    import numpy as np

    from morphenv import hyperparams as hp
    from morphenv.policies import NormalizedObservations, load_policy
    from morphenv.train import train

    env_id = TORQUE
    shipped = hp.entry("ppo", env_id)
    out = tmp_path / "ppo"
    # the budget rounds up to one rollout of the shipped n_steps x n_envs
    config = train(
        env_id, algo="ppo", timesteps=1, out=out, env_kwargs={"max_episode_steps": 50}, eval_freq=0, eval_episodes=0, torch_threads=1, progress=False
    )
    assert config["n_envs"] == shipped["n_envs"] and config["num_timesteps"] == shipped["n_steps"] * shipped["n_envs"]
    assert config["hyperparams"]["source"] == "shipped" and config["hyperparams"]["entry"] == shipped
    assert {k: config["algo_kwargs"][k] for k in ("n_steps", "batch_size", "n_epochs")} == {k: shipped[k] for k in ("n_steps", "batch_size", "n_epochs")}
    assert config["normalize"]["norm_obs"] is True and config["files"]["normalization"] == "vecnormalize.pkl"

    # the statistics travel with the model: load_policy applies them, so score and robustness do
    loaded = load_policy(out)
    assert isinstance(loaded.policy, NormalizedObservations)
    stats = loaded.policy.stats
    assert stats.obs_rms.count > 1 and not stats.training
    obs = np.random.default_rng(0).normal(size=(4, 18)).astype(np.float32)
    raw = loaded.policy.model
    np.testing.assert_array_equal(loaded.policy.predict(obs, deterministic=True)[0], raw.predict(stats.normalize_obs(obs), deterministic=True)[0])
    assert not np.array_equal(stats.normalize_obs(obs), obs)

    # a model trained on normalised observations is not flown without its statistics
    (out / "vecnormalize.pkl").unlink()
    from morphenv.errors import ParameterError

    with pytest.raises(ParameterError, match="vecnormalize.pkl is missing"):
        load_policy(out)

    # --algo-kwargs overrides a key (normalize off: no statistics written)
    config = train(
        env_id,
        algo="ppo",
        timesteps=1,
        out=tmp_path / "plain",
        env_kwargs={"max_episode_steps": 50},
        algo_kwargs={"normalize": False, "n_steps": 32},
        eval_freq=0,
        eval_episodes=0,
        torch_threads=1,
        progress=False,
    )
    assert config["normalize"] is None and config["num_timesteps"] == 32 * shipped["n_envs"]
    assert config["hyperparams"]["overrides"] == {"normalize": False, "n_steps": 32}
    assert not (tmp_path / "plain" / "vecnormalize.pkl").exists()


# --------------------------------------------------------------------------------------------
# zero_init_action and critic_warmup_steps (morphenv's own PPO keys)

#: The residual env, from the registry.
RESIDUAL_V3 = next(env_id for env_id, kind in ALL_ENV_IDS.items() if kind == "residual" and env_id not in ENV_IDS)


def _ppo_model(env_id, env_kwargs, seed, algo_kwargs):
    """The model ``morphenv train`` builds before it learns (same seed: same initial weights)."""
    from stable_baselines3 import PPO

    from morphenv.sb3 import MorphVecEnv

    return PPO("MlpPolicy", MorphVecEnv(env_id, n_envs=4, seed=seed, **env_kwargs), seed=seed, device="cpu", **algo_kwargs)


@needs_sb3
def test_zero_init_action_flies_the_base_controller_and_critic_warmup_keeps_the_actor(tmp_path, capsys):
    import numpy as np
    from stable_baselines3 import PPO

    env_kwargs = {"max_episode_steps": 40, "residual_limit": 10.0}
    algo_kwargs = {"n_steps": 64, "batch_size": 64, "n_epochs": 2, "policy_kwargs": {"net_arch": [16]}}
    out = tmp_path / "warm"
    argv = train_argv(
        out, RESIDUAL_V3, "ppo", 512, 4, env_kwargs, {**algo_kwargs, "zero_init_action": True, "critic_warmup_steps": 512}, "--eval-episodes", "0"
    )
    assert main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["num_timesteps"] == 512 and config["zero_init_action"] is True and config["critic_warmup_steps"] == 512
    model = PPO.load(out / "model.zip", device="cpu")
    init = _ppo_model(RESIDUAL_V3, config["env_kwargs"], 3, config["algo_kwargs"])  # the shipped entry's, then the test's
    # every update was inside the warm-up: the actor is exactly where it started (zeroed head,
    # SB3's initial log_std), the critic has learnt
    assert not model.policy.action_net.weight.any() and not model.policy.action_net.bias.any()
    for mine, theirs in zip(model.policy.mlp_extractor.policy_net.parameters(), init.policy.mlp_extractor.policy_net.parameters(), strict=True):
        assert np.array_equal(mine.detach().numpy(), theirs.detach().numpy())
    assert np.array_equal(model.policy.log_std.detach().numpy(), init.policy.log_std.detach().numpy())
    assert any(
        not np.array_equal(a.detach().numpy(), b.detach().numpy())
        for a, b in zip(model.policy.value_net.parameters(), init.policy.value_net.parameters(), strict=True)
    )
    obs = np.random.default_rng(0).normal(size=(5, *model.observation_space.shape)).astype(np.float32)
    assert not model.predict(obs, deterministic=True)[0].any()  # the mean action is exactly 0

    # so it scores exactly as the zero residual: MMFAC with the env's gains (the shipped entry's)
    zero = tmp_path / "zero.json"
    zero.write_text(json.dumps({"constant_action": [0.0, 0.0, 0.0], "env_id": RESIDUAL_V3, "env_kwargs": config["env_kwargs"]}))
    scored = score_json(capsys, "--policy", str(out), "--episodes", "2")
    baseline = score_json(capsys, "--policy", str(zero), "--episodes", "2")
    for mine, theirs in zip(scored["suites"], baseline["suites"], strict=True):
        assert mine["scores"]["policy"]["records"] == theirs["scores"]["policy"]["records"]

    # past the warm-up the actor learns
    out = tmp_path / "after"
    argv = train_argv(
        out, RESIDUAL_V3, "ppo", 512, 4, env_kwargs, {**algo_kwargs, "zero_init_action": True, "critic_warmup_steps": 256}, "--eval-episodes", "0"
    )
    assert main(argv) == 0
    assert PPO.load(out / "model.zip", device="cpu").policy.action_net.weight.any()


@needs_sb3
@needs_yaml
@pytest.mark.parametrize(
    "algo, entry, message",
    [
        ("ppo", {"zero_init_action": 1}, "zero_init_action must be true or false"),
        ("ppo", {"zero_init_action": "yes"}, "zero_init_action must be true or false"),
        ("ppo", {"critic_warmup_steps": -1}, "critic_warmup_steps must be an integer >= 0"),
        ("ppo", {"critic_warmup_steps": 1.5}, "critic_warmup_steps must be an integer >= 0"),
        ("ppo", {"critic_warmup_steps": True}, "critic_warmup_steps must be an integer >= 0"),
        ("sac", {"zero_init_action": True}, "zero_init_action applies to ppo"),
        ("td3", {"critic_warmup_steps": 100}, "critic_warmup_steps applies to ppo"),
    ],
)
def test_bad_zero_init_and_warmup_are_refused_by_name(tmp_path, algo, entry, message):
    from morphenv import hyperparams as hp
    from morphenv.errors import ParameterError

    key = next(iter(entry))
    with pytest.raises(ParameterError, match=message) as info:
        hp.check_entry(algo, TORQUE, entry, "hyperparams")
    assert info.value.name == key
    # in a file, with its line
    path = tmp_path / "bad.yml"
    path.write_text(f"{TORQUE}:\n  n_envs: 2\n  {key}: {json.dumps(entry[key])}\n")
    with pytest.raises(ParameterError, match=rf"bad\.yml:3: .*{message}"):
        hp.entry(algo, TORQUE, path)
    assert (
        hp.entry("ppo", TORQUE, _written(tmp_path / "ok.yml", f"{TORQUE}:\n  zero_init_action: true\n  critic_warmup_steps: 100000\n"))["critic_warmup_steps"]
        == 100000
    )


def _written(path, text):
    path.write_text(text)
    return path


# --------------------------------------------------------------------------------------------
# checkpoints and --resume


@needs_sb3
@needs_yaml
@pytest.mark.parametrize(
    "algo, algo_kwargs, timesteps",
    [
        ("sac", {"buffer_size": 5000, "batch_size": 32, "learning_starts": 100, "normalize": True}, 3000),
        ("ppo", {"n_steps": 64, "batch_size": 64, "n_epochs": 4}, 8000),
    ],
)
def test_a_killed_run_resumes_from_its_checkpoint_and_finishes_all_steps(tmp_path, algo, algo_kwargs, timesteps):
    import os
    import signal
    import subprocess
    import time

    out = tmp_path / algo
    argv = train_argv(
        out,
        TORQUE,
        algo,
        timesteps,
        2,
        {"max_episode_steps": 100},
        algo_kwargs,
        "--checkpoint-freq",
        "512",
        "--eval-freq",
        "1024",
        "--eval-episodes",
        "1",
        "--no-progress",
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(p) for p in sys.path if p])}
    proc = subprocess.Popen([sys.executable, "-m", "morphenv", *argv], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 120
        while not (out / "checkpoint.json").exists():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.time() < deadline, "no checkpoint within 120 s"
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    cut = json.loads((out / "checkpoint.json").read_text())["num_timesteps"]
    assert json.loads((out / "config.json").read_text())["status"] == "running" and not (out / "model.zip").exists()
    assert 512 <= cut < timesteps

    assert main([*argv, "--resume"]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["status"] == "finished" and config["num_timesteps"] == config["planned_timesteps"] >= timesteps
    assert [r["from_timesteps"] for r in config["resumed"]] >= [cut]  # (a later checkpoint may have landed before the kill)
    assert not (out / "checkpoint.json").exists() and not (out / "checkpoints").exists()  # a finished run keeps none
    steps = [json.loads(line)["timesteps"] for line in (out / "evaluations.jsonl").read_text().splitlines()]
    assert steps == sorted(set(steps)) and steps[-1] == config["num_timesteps"]  # none lost, none twice
    assert (out / "vecnormalize.pkl").exists() == bool(algo_kwargs.get("normalize", algo == "ppo"))
    from morphenv.policies import load_policy

    assert load_policy(out).env_id == TORQUE

    # resuming a finished run changes nothing; resuming with other settings is refused
    mtime = (out / "model.zip").stat().st_mtime_ns
    assert main([*argv, "--resume"]) == 0 and (out / "model.zip").stat().st_mtime_ns == mtime
    other = [*argv, "--resume"]
    other[other.index("--timesteps") + 1] = str(timesteps + 1000)
    assert main(other) == 2


@needs_sb3
@pytest.mark.parametrize("library", ["sb3", "sbx"])
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_fast_deterministic_actions_are_the_librarys_predict_bit_for_bit(algo, library):
    # evaluations and score fly SB3 (and sbx) models through fast_predictor: it must change no action
    import numpy as np

    from morphenv.policies.sb3 import DeterministicActions, DeterministicJaxActions, fast_predictor
    from morphenv.sb3 import MorphVecEnv

    lib = pytest.importorskip("stable_baselines3" if library == "sb3" else "sbx")
    env = MorphVecEnv(TORQUE, n_envs=2, seed=0, max_episode_steps=40)
    Algo = {"ppo": lib.PPO, "sac": lib.SAC, "td3": lib.TD3}[algo]
    extra = {"n_steps": 32, "batch_size": 32} if algo == "ppo" else {"learning_starts": 8, "batch_size": 16}
    model = Algo("MlpPolicy", env, seed=0, device="cpu", policy_kwargs={"net_arch": [16, 16]}, **extra)
    model.learn(64)  # trained parameters, not the initial ones
    fast = fast_predictor(model)
    assert isinstance(fast, DeterministicActions if library == "sb3" else DeterministicJaxActions)
    rng = np.random.default_rng(1)
    for dtype in (np.float32, np.float64):  # VecNormalize hands float64 over
        obs = (3.0 * rng.standard_normal((5, 18))).astype(dtype)
        expected = model.predict(obs, deterministic=True)[0]
        got = fast.predict(obs, deterministic=True)[0]
        assert got.dtype == expected.dtype and np.array_equal(got, expected)
    # what it does not speed up is the library's own: stochastic actions, a single observation
    single = rng.standard_normal(18).astype(np.float32)
    np.testing.assert_array_equal(fast.predict(single, deterministic=True)[0], model.predict(single, deterministic=True)[0])
    assert fast.predict(obs, deterministic=False)[0].shape == expected.shape
