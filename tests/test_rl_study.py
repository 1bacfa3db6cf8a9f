"""The Optuna study behind the shipped hyperparameters (morphenv rl-study), the constant-action
floor as a benchmark algorithm, and the hyperparameter entries' env kwargs."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("optuna")

from morphenv.cli import main  # noqa: E402
from morphenv.errors import ParameterError  # noqa: E402
from morphenv.hyperparams import entry  # noqa: E402
from morphenv.rl_study import objective_value, run_study  # noqa: E402

GAIN_TUNING = "morphenv/GainTuning-v2"


def test_a_study_goes_on_in_its_journal(tmp_path):
    journal = tmp_path / "study.journal"
    kwargs = {"timesteps": 256, "val_scenarios": 2, "storage": journal, "out": tmp_path / "runs"}
    first = run_study(GAIN_TUNING, "ppo", trials=1, **kwargs)
    assert first["trials"] == 1 and journal.is_file()
    second = run_study(GAIN_TUNING, "ppo", trials=1, **kwargs)
    assert second["trials"] == 2  # the second session added to the same study
    best = second["best"]
    assert set(best["ratios"]) == {"ase", "atae", "tec"} and best["value"] == pytest.approx(objective_value(best["ratios"], best["failures"]))
    # Each trial trained from the shipped entry: the centre of GainTuning carried into its run.
    config = json.loads((tmp_path / "runs" / "ppo-gaintuning-v2" / "trial-0" / "config.json").read_text())
    assert config["env_kwargs"]["gains"] == entry("ppo", GAIN_TUNING)["env_kwargs"]["gains"]


def test_objective_penalises_tec_above_the_limit_and_failures():
    assert objective_value({"atae": 0.7, "tec": 1.0}, 0) == pytest.approx(0.7)
    assert objective_value({"atae": 0.7, "tec": 1.07}, 0) == pytest.approx(0.9)
    assert objective_value({"atae": 0.7, "tec": 1.0}, 2) == pytest.approx(2.7)


def test_bad_study_arguments_are_refused_by_name(tmp_path):
    with pytest.raises(ParameterError, match="algo"):
        run_study(GAIN_TUNING, "a2c", trials=1, storage=tmp_path / "j")
    with pytest.raises(ParameterError, match="trials"):
        run_study(GAIN_TUNING, "ppo", trials=0, storage=tmp_path / "j")


def test_the_constant_action_floor_is_a_benchmark_algorithm(tmp_path, capsys):
    pytest.importorskip("cmaes")
    args = ["benchmark", "--env", GAIN_TUNING, "--algo", "constant", "--seeds", "2", "--scenarios", "3", "--out", str(tmp_path)]
    assert main([*args, "--env-kwargs", json.dumps({"gains": "tuned-mmfac-v0", "episode_steps": 10})]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["algo"] == "constant" and len(results["per_seed"]) == 2
    assert (tmp_path / "seed-0" / "constant_action.json").is_file()
    assert all(row["failures"] == 0 for row in results["per_seed"])
    assert "CONSTANT" in capsys.readouterr().out


def test_an_entry_carries_env_kwargs_and_algo_kwargs_cannot_override_them(tmp_path):
    from morphenv.train import train

    assert entry("ppo", GAIN_TUNING)["env_kwargs"] == {"gains": "tuned-mmfac-v0"}
    bad = tmp_path / "bad.yml"
    bad.write_text("morphenv/GainTuning-v2:\n  env_kwargs: [1, 2]\n")
    with pytest.raises(ParameterError, match="bad.yml:2.*env_kwargs"):
        entry("ppo", GAIN_TUNING, bad)
    with pytest.raises(ParameterError, match="env-kwargs"):
        train(GAIN_TUNING, "ppo", timesteps=64, out=tmp_path / "r", algo_kwargs={"env_kwargs": {}})
