"""`morphenv benchmark`: the across-seed statistics against scipy, a tiny benchmark (2 seeds, a
few thousand steps, 10 scenarios) and its rerun, which skips the finished seeds."""

import csv
import importlib.util
import inspect
import json
import pathlib

import numpy as np
import pytest

from morphenv.benchmark import BASELINES, INDICES, iqm, iqm_ci, probability_of_improvement
from morphenv.cli import main
from morphenv.envs import ENV_IDS

needs_sb3 = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None, reason="stable-baselines3 is not installed")
needs_scipy = pytest.mark.skipif(importlib.util.find_spec("scipy") is None, reason="scipy is not installed")
needs_yaml = pytest.mark.skipif(importlib.util.find_spec("yaml") is None, reason="PyYAML is not installed")

#: The env of the tiny benchmark: the gain tuner, whose barely trained policy stays near MMFAC.
GAIN_TUNING = next(env_id for env_id, kind in ENV_IDS.items() if kind == "gain_tuning")
SAMPLE = np.array([0.91, 0.85, 1.02, 0.88, 0.95, 0.79, 1.10, 0.97, 0.83])


@needs_scipy
def test_iqm_is_scipys_trim_mean():
    from scipy import stats

    for n in range(1, 10):
        assert iqm(SAMPLE[:n]) == pytest.approx(stats.trim_mean(SAMPLE[:n], 0.25), rel=1e-15)


@needs_scipy
@pytest.mark.parametrize("n, seed", [(9, 0), (5, 3), (2, 1)])
def test_iqm_ci_is_scipys_percentile_bootstrap(n, seed):
    from scipy import stats

    x = SAMPLE[:n]
    # the same generator and draws: scipy's bounds exactly
    key = "rng" if "rng" in inspect.signature(stats.bootstrap).parameters else "random_state"
    ref = stats.bootstrap(
        (x,),
        lambda s, axis=-1: stats.trim_mean(s, 0.25, axis=axis),
        n_resamples=5000,
        method="percentile",
        confidence_level=0.95,
        vectorized=True,
        **{key: np.random.default_rng(seed)},
    ).confidence_interval
    ours = iqm_ci(x, confidence=0.95, n_resamples=5000, seed=seed)
    assert (ours["low"], ours["high"]) == pytest.approx((ref.low, ref.high), rel=1e-12)
    assert ours["low"] <= ours["iqm"] <= ours["high"] and ours["n"] == n


def test_probability_of_improvement_counts_ratios_below_one_ties_half():
    p = probability_of_improvement([0.9, 1.0, 1.1, 0.8], n_resamples=2000)
    assert p["p"] == 0.625 and 0.0 <= p["low"] <= p["p"] <= p["high"] <= 1.0
    assert probability_of_improvement([0.5, 0.6], n_resamples=200)["low"] == 1.0
    # a seed that diverged everywhere (infinite ratio) is no improvement, and keeps the CI defined
    inf = iqm_ci([0.9, np.inf, 0.95, 1.0, np.inf], n_resamples=500)
    assert inf["iqm"] == np.inf and inf["high"] == np.inf and inf["low"] is not None


def test_one_seed_has_no_interval():
    assert iqm_ci([0.9])["low"] is None and iqm_ci([0.9])["iqm"] == 0.9


def bench_argv(out, *extra):
    return [
        "benchmark",
        "--env",
        GAIN_TUNING,
        "--algo",
        "ppo",
        "--seeds",
        "2",
        "--timesteps",
        "1024",
        "--n-envs",
        "2",
        "--out",
        str(out),
        "--scenarios",
        "10",
        "--algo-kwargs",
        json.dumps({"n_steps": 64, "batch_size": 64, "n_epochs": 2, "policy_kwargs": {"net_arch": [16]}}),
        "--env-kwargs",
        json.dumps({"max_episode_steps": 20}),
        "--eval-freq",
        "512",
        "--eval-episodes",
        "2",
        "--torch-threads",
        "1",
        "--n-resamples",
        "1000",
        "--no-progress",
        *extra,
    ]


@needs_sb3
@needs_scipy
@needs_yaml
def test_tiny_benchmark_writes_results_and_a_rerun_skips_finished_seeds(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(bench_argv(out)) == 0
    printed = capsys.readouterr().out
    assert printed.count("verdict vs ") == len(BASELINES) and "no verdict (2 seeds" in printed

    results = json.loads((out / "results.json").read_text())
    assert results["command"].startswith("morphenv benchmark --env")
    assert (results["env_id"], results["algo"], results["seeds"], results["n_envs"]) == (GAIN_TUNING, "ppo", 2, 2)
    assert results["suite"]["name"] == "test-v0[:10]" and results["suite"]["episodes"] == 10
    assert {"stable-baselines3", "torch", "scipy", "morphenv"} <= set(results["versions"])
    assert set(results["baselines"]) == set(BASELINES) == set(results["aggregate"]) == set(results["verdicts"])
    assert results["baselines"]["mmfac"]["ratio_to_mmfac"] == {k: 1.0 for k in INDICES}
    seeds = results["per_seed"]
    assert [s["seed"] for s in seeds] == [0, 1] and [s["train_seed"] for s in seeds] == [0, 2]  # disjoint reset seeds
    for s in seeds:
        assert s["status"] == "trained" and s["num_timesteps"] == 1024 and s["train_wall_s"] > 0 and s["score_s"] >= 0
        assert s["failures"] == 0 and s["episodes"] == 10
        # the gain tuner's (barely trained) policy flies close to its zero action, the tuned gains
        # the shipped entry centres it on
        assert all(0.9 < s["ratios"]["tuned-mmfac-v0"][k] < 1.1 for k in INDICES)
        score = json.loads((out / s["dir"] / "score.json").read_text())
        change = score["result"]["suites"][0]["comparisons"]["mmfac"]["atae"]["relative"]["change"]
        assert s["ratios"]["mmfac"]["atae"] == pytest.approx(1.0 + change)
    for b in BASELINES:
        for k in INDICES:
            agg = results["aggregate"][b][k]
            ratios = [s["ratios"][b][k] for s in seeds]
            assert agg["iqm"] == pytest.approx(np.mean(ratios)) and agg["low"] <= agg["iqm"] <= agg["high"] and agg["n"] == 2
            assert 0.0 <= agg["improvement"]["p"] <= 1.0
        assert results["verdicts"][b]["beats"] is None  # 2 seeds: the numbers, no verdict
    assert results["failures"]["policy_per_seed"] == [0, 0] and results["failures"]["mmfac"] == 0

    curves = results["learning_curves"]
    assert [r["timesteps"] for r in curves["rows"]] == [512, 1024] and all(r["seeds"] == [0, 1] for r in curves["rows"])
    assert set(curves["baselines"]) == set(BASELINES)
    with open(out / "curves.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["timesteps"]) for r in rows] == [512, 1024] and float(rows[0]["atae_low"]) <= float(rows[0]["atae_iqm"]) <= float(rows[0]["atae_high"])
    assert (out / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # a rerun skips both finished seeds: nothing retrained, nothing rescored, the same aggregate
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("seed-*/*") if p.name in ("model.zip", "score.json")}
    assert main(bench_argv(out)) == 0
    again = json.loads((out / "results.json").read_text())
    assert [s["status"] for s in again["per_seed"]] == ["done earlier"] * 2
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert again["aggregate"] == results["aggregate"]


@needs_sb3
@needs_scipy
@needs_yaml
def test_a_cut_off_seed_is_resumed(tmp_path, capsys, monkeypatch):
    import morphenv.train

    real = morphenv.train._write_checkpoint
    cut = []

    def cut_off_after_first_checkpoint(*args, **kwargs):
        written = real(*args, **kwargs)
        if not cut:
            cut.append(json.loads((written.parent.parent / "checkpoint.json").read_text())["num_timesteps"])
            raise KeyboardInterrupt  # the run stops here, its checkpoint in place
        return written

    out = tmp_path / "bench"
    argv = bench_argv(out, "--checkpoint-freq", "256")
    monkeypatch.setattr(morphenv.train, "_write_checkpoint", cut_off_after_first_checkpoint)
    assert main(argv) == 130
    assert "rerun the same command to resume" in capsys.readouterr().err
    assert cut == [256] and not (out / "seed-0" / "model.zip").exists() and not (out / "seed-1").exists()

    assert main(argv) == 0
    results = json.loads((out / "results.json").read_text())
    assert [s["status"] for s in results["per_seed"]] == ["resumed", "trained"]
    assert [s["num_timesteps"] for s in results["per_seed"]] == [1024, 1024]
    config = json.loads((out / "seed-0" / "config.json").read_text())
    assert [r["from_timesteps"] for r in config["resumed"]] == [256]
    steps = [json.loads(line)["timesteps"] for line in (out / "seed-0" / "evaluations.jsonl").read_text().splitlines()]
    assert steps == [512, 1024]


def test_benchmark_bad_input_is_refused_by_name(tmp_path, capsys):
    assert main(["benchmark", "--out", str(tmp_path / "b"), "--algo", "dqn"]) == 2
    assert "invalid choice: 'dqn'" in capsys.readouterr().err


@needs_sb3
@needs_scipy
@needs_yaml
@pytest.mark.parametrize(
    "extra, message",
    [
        (["--suite", "nope-v0"], "unknown suite 'nope-v0'"),
        (["--seeds", "0"], "seeds"),
        (["--scenarios", "301"], "scenarios"),
        (["--hyperparams", "{missing}"], "cannot be read"),
    ],
)
def test_benchmark_bad_options_are_refused_before_training(tmp_path, capsys, extra, message):
    extra = [e.replace("{missing}", str(tmp_path / "missing.yml")) for e in extra]
    assert main(["benchmark", "--out", str(tmp_path / "b"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


RESULTS = pathlib.Path(__file__).resolve().parents[1] / "docs" / "results"


@needs_scipy
@pytest.mark.parametrize("name", sorted(p.name for p in RESULTS.iterdir() if p.is_dir()))
def test_the_reference_results_are_scored_against_todays_baselines(name):
    """Re-scoring the committed results against the baselines as the core flies them today
    changes no number (for results whose policies never diverged; the others are refused by
    name and must be re-run on their models, which `morphenv benchmark` does)."""
    from morphenv.benchmark import rescore_baselines
    from morphenv.errors import ParameterError

    results = json.loads((RESULTS / name / "results.json").read_text())
    if any(row["failures"] for row in results["per_seed"]):
        with pytest.raises(ParameterError, match="re-run morphenv benchmark on the models"):
            rescore_baselines(results)
        return
    again = rescore_baselines(results)
    assert again["baselines"] == results["baselines"]
    assert [r["ratios"] for r in again["per_seed"]] == [r["ratios"] for r in results["per_seed"]]
    assert again["aggregate"] == results["aggregate"]
    assert again["verdicts"] == results["verdicts"]
    assert again["learning_curves"]["baselines"] == results["learning_curves"]["baselines"]
