"""Smoke tests of `morphenv train` (PPO on GainTuning-v2, SAC on Torque-v2, tiny nets, a few
thousand steps on CPU) and of `morphenv score --policy` on what it wrote. Skipped without SB3."""

import csv
import importlib.util
import json
import shutil
import sys

import pytest

from morphenv.cli import main
from morphenv.policies import _zip_algo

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
    assert config["env_kwargs"] == {"max_episode_steps": 20}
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
    assert data["env_kwargs"] == {}  # max_episode_steps is not carried: the benchmark is 36 s episodes
    assert [s["key"] for s in data["sets"]] == ["paper_case1", "paper_case2", "random"]
    for s in data["sets"]:
        assert set(s["scores"]) == {"policy", "mmfac", "pd-mfac"}
        # the (barely trained) gain tuner stays close to MMFAC, whose gains its zero action means
        assert s["scores"]["policy"]["ase"] < 2 * s["scores"]["mmfac"]["ase"]
    # without its config.json, the algorithm and env come from the zip (PPO, 15 actions: GainTuning)
    shutil.copy(out / "model.zip", tmp_path / "bare.zip")
    bare = score_json(capsys, "--policy", str(tmp_path / "bare.zip"), "--episodes", "0")
    assert (bare["algo"], bare["env_id"]) == ("ppo", "morphenv/GainTuning-v2")
    # a train directory works as well as its model.zip
    assert (
        score_json(capsys, "--policy", str(out), "--episodes", "0")["sets"][0]["scores"]["policy"]["records"] == data["sets"][0]["scores"]["policy"]["records"]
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
    random = data["sets"][2]["scores"]
    assert len(random["policy"]["records"]) == 2 and random["mmfac"]["failures"] == 0
    assert 0 <= random["policy"]["failure_rate"] <= 1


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
            {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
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
        algo_kwargs=tiny(n_steps=64, batch_size=64, n_epochs=1),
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
        algo_kwargs=tiny(n_steps=32, batch_size=48, n_epochs=1),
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
