"""The baseline policies (MMFAC, PD-MFAC flying Torque-v2 from its observations) and the policy
scoring harness (morphenv.rollout, morphenv.statistics, morphenv.report, `morphenv score`). None
of this needs SB3."""

import json
import re
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import morphenv
from morphenv.baselines import MmfacPolicy, PdMfacPolicy, make_baseline
from morphenv.cli import main
from morphenv.envs import ACTION_DIMS
from morphenv.errors import ParameterError
from morphenv.report import format_report
from morphenv.rollout import HELD_OUT_SEED, evaluate, rollout
from morphenv.statistics import summarize

GAIN_TUNING_DIM = ACTION_DIMS["morphenv/GainTuning-v2"]

INDICES = ("ase", "atae", "tec")


def fly_paper(policy, case):
    """One paper-scenario episode of Torque-v2 flown by `policy`; the end-of-episode info."""
    env = gym.make("morphenv/Torque-v2", scenario="paper", case=case).unwrapped
    obs, _ = env.reset(seed=0)
    start = True
    while True:
        action, state = policy.predict(obs, episode_start=start)
        assert state is None and action.shape == (3,) and action.dtype == np.float32
        start = False
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            return info


@pytest.mark.parametrize("case", [1, 2])
def test_mmfac_policy_reproduces_simulate(case):
    """MMFAC sees exactly its inputs in the observation (x1_ref_next - x1 and x2), so the only
    difference from morphenv.simulate is the float32 rounding of the observation (relative 6e-8
    per value) and of the action; the stable closed loop does not amplify it: measured 2e-9."""
    info = fly_paper(MmfacPolicy(), case)
    ref = morphenv.simulate(case=case, controller="mmfac").indices
    assert info["termination"] == "none"
    for k in INDICES:
        assert info[k] == pytest.approx(ref[k], rel=1e-7)


@pytest.mark.parametrize("case", [1, 2])
def test_pd_mfac_policy_reproduces_simulate_to_rounding_amplification(case):
    """PD-MFAC amplifies rounding-level differences on this plant (README: 1e-15 moves its ATAE by
    ~1e-3); from float32 observations and a reconstructed angle increment it agrees to 0.14 %
    (measured; 0.13 % with the exact reference). 1 % leaves margin yet catches a wrong
    reconstruction (feeding y = -e is 18 % off in ATAE)."""
    info = fly_paper(PdMfacPolicy(), case)
    ref = morphenv.simulate(case=case, controller="pd-mfac").indices
    assert info["termination"] == "none"
    for k in INDICES:
        assert info[k] == pytest.approx(ref[k], rel=1e-2)


def test_mmfac_policy_equals_rust_mmfac_on_random_scenarios():
    """On randomised scenarios: MmfacPolicy through Torque-v2 vs the all-zero GainTuning action
    (MMFAC with the paper's gains, inside Rust), same seeds: same scenarios, same flight up to
    float32 observation rounding (measured 3e-7)."""
    seeds = [HELD_OUT_SEED + i for i in range(6)]
    (ours,) = rollout(MmfacPolicy(), "morphenv/Torque-v2", [({"max_episode_steps": 3600}, seeds)])

    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=False):
            return np.zeros((len(obs), GAIN_TUNING_DIM), dtype=np.float32), None

    (rust,) = rollout(Zero(), "morphenv/GainTuning-v2", [({}, seeds)])
    for a, b in zip(ours, rust, strict=True):
        assert a["seed"] == b["seed"] and a["termination"] == b["termination"] == "none"
        assert a["length"] == 3600 and b["length"] == 360
        for k in INDICES:
            assert a[k] == pytest.approx(b[k], rel=1e-5)


def test_predict_batches_and_episode_start():
    env = gym.make("morphenv/Torque-v2", scenario="paper").unwrapped
    obs, _ = env.reset(seed=0)
    for cls in (MmfacPolicy, PdMfacPolicy):
        p = cls()
        single, _ = p.predict(obs, episode_start=True)
        batch, _ = p.predict(np.stack([obs, obs, obs]), episode_start=np.ones(3, bool))
        assert batch.shape == (3, 3) and batch.dtype == np.float32
        np.testing.assert_array_equal(batch, np.stack([single] * 3))
        assert p.n_envs == 3
        # history: the same observation again gives another action; episode_start forgets it
        again, _ = p.predict(np.stack([obs, obs, obs]), episode_start=np.array([True, False, False]))
        np.testing.assert_array_equal(again[0], single)
        assert np.all(np.abs(batch) <= 1)
        with pytest.raises(ParameterError, match=re.escape("observation must have shape (18,) or (n, 18), got (17,)")):
            p.predict(np.zeros(17))
        with pytest.raises(ParameterError, match="observation must be finite"):
            p.predict(np.full(18, np.nan))
    assert isinstance(make_baseline("pd-mfac"), PdMfacPolicy)
    with pytest.raises(ParameterError, match="pd-mfac"):
        make_baseline("PD_MFAC")  # one spelling of every controller name
    with pytest.raises(ParameterError, match="unknown baseline 'lqr': valid choices are 'mmfac', 'pd-mfac'"):
        make_baseline("lqr")


def test_summarize_counts_failures_and_the_worst_decile():
    recs = [dict(ase=0.001 * (i + 1), atae=1.0, tec=0.1, diverged=False, **{"return": -1.0}) for i in range(19)]
    s = summarize(recs + [dict(ase=0.5, atae=9.0, tec=0.9, diverged=False, **{"return": -9.0})])
    assert s["failures"] == 0 and s["episodes"] == 20
    assert s["worst_decile_ase"] == pytest.approx((0.5 + 0.019) / 2)
    s = summarize(recs + [dict(ase=1e5, atae=1e6, tec=0.9, diverged=True, **{"return": -1e6})])
    assert s["failure_rate"] == 0.05 and s["worst_decile_ase"] == np.inf
    assert s["ase"] == pytest.approx(np.mean([r["ase"] for r in recs]))  # diverged episodes excluded


def test_evaluate_baseline_structure_and_report():
    result = evaluate("mmfac", episodes=3)
    assert result["env_id"] == "morphenv/Torque-v2" and result["controllers"] == ["pd-mfac", "mmfac", "policy"]
    names = [s["name"] for s in result["sets"]]
    assert names == ["paper case 1", "paper case 2", "held-out random"]
    assert result["sets"][2]["seeds"] == [HELD_OUT_SEED, HELD_OUT_SEED + 1, HELD_OUT_SEED + 2]
    for s in result["sets"]:
        pol, mm = s["scores"]["policy"], s["scores"]["mmfac"]
        assert pol["records"] == mm["records"]  # the same policy on the same scenarios
        assert pol["failures"] == 0
    paper1 = result["sets"][0]["scores"]["mmfac"]
    assert paper1["ase"] == pytest.approx(morphenv.simulate(case=1, controller="mmfac").indices["ase"], rel=1e-7)
    text = format_report(result)
    for label in ("PD-MFAC", "MMFAC *", "paper case 2", "held-out random (3)", "ASE (rad^2)", "worst-10% ASE", f"seed {HELD_OUT_SEED} + i"):
        assert label in text


def test_cli_score_json_without_sb3_imports():
    code = (
        "import sys, json; from morphenv.cli import main; rc = main(['score', '--policy', 'pd-mfac', '--episodes', '2', '--json']);"
        "assert rc == 0 and 'torch' not in sys.modules and 'stable_baselines3' not in sys.modules"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["policy"] == "PD-MFAC" and [s["name"] for s in data["suites"]] == ["paper", "test-v0[:2]"]
    assert data["suites"][0]["scores"]["policy"]["records"][0]["termination"] == "none"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["eval", "--policy", "mmfac", "--case", "1"], "--case applies to the paper reproduction"),
        (["eval", "--episodes", "3"], "--episodes applies only with --policy"),
        (["score", "--policy", "/no/such/model.zip"], "no such policy file"),
        (["score", "--policy", "mmfac", "--env", "morphenv/GainTuning-v2"], "flies morphenv/Torque-v2"),
        (["score", "--policy", "mmfac", "--env-kwargs", "{bad"], "not valid JSON"),
        (["score", "--policy", "mmfac", "--env-kwargs", '{"case": 2}'], "set by the evaluation sets"),
        (["score", "--policy", "mmfac", "--env-kwargs", '{"bogus": 2}'], "bogus"),
    ],
)
def test_cli_score_bad_input(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err
