"""Scenario suites: pinned scenarios, disjoint splits, and the one rule that turns a seed into an
episode (envs, ``simulate(scenario="random")`` and ``evaluate_gains`` agree)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import morphenv
from morphenv import suites
from morphenv.baselines import MmfacPolicy
from morphenv.errors import ParameterError
from morphenv.rollout import rollout

# A change here means a suite's scenarios changed: ship the changed suite as a new version
# (test-v1 beside test-v0) instead of editing these.
FINGERPRINTS = {
    "paper": "c992ee867cd66fef",
    "val-v0": "dffa8fc1973d5c05",
    "test-v0": "2a34ec12250cb4f4",
    "test-noise-v0": "208ebd1c990990fd",
    "val-dispersed-v0": "8b71819275912b4e",
    "test-dispersed-v0": "825e3bce7c7ada3f",
}
TRAIN_HEAD_FINGERPRINT = "843f996f119197ae"  # train-v0's first 1000 (the whole suite takes ~1 min)
TRAIN_DISPERSED_HEAD_FINGERPRINT = "b9f5adf80fa397b4"


@pytest.mark.parametrize("name", sorted(FINGERPRINTS))
def test_suite_scenarios_are_pinned(name):
    assert suites.get(name).fingerprint() == FINGERPRINTS[name]


def test_train_suite_scenarios_are_pinned():
    assert suites.get("train-v0").head(1000).fingerprint() == TRAIN_HEAD_FINGERPRINT
    assert suites.get("train-dispersed-v0").head(1000).fingerprint() == TRAIN_DISPERSED_HEAD_FINGERPRINT


def test_dispersed_suites_are_their_twins_under_default_v0():
    for split in ("train", "val", "test"):
        dispersed, nominal = suites.get(f"{split}-dispersed-v0"), suites.get(f"{split}-v0")
        assert dispersed.options == {"dispersion": "default-v0"} and list(dispersed.seeds) == list(nominal.seeds)
        assert dispersed.nominal().name == nominal.name and dispersed.nominal().options == {}
    assert suites.get("test-dispersed-v0").nominal().fingerprint() == FINGERPRINTS["test-v0"]
    assert suites.get("test-v0").nominal() is suites.get("test-v0")


def test_a_changed_range_changes_a_dispersed_suites_fingerprint():
    from morphenv.conditions import spec

    base = suites.get("val-dispersed-v0").head(20)
    table = spec("default-v0")
    assert suites.Suite("x", "val", "", seeds=base.seeds, options={"dispersion": table}).fingerprint() == base.fingerprint()
    for key, change in (
        ("input_delay_steps", {"dist": "uniform", "low": 0, "high": 11}),
        ("effectiveness_fault", {**table["effectiveness_fault"], "probability": 0.5}),
    ):
        changed = suites.Suite("x", "val", "", seeds=base.seeds, options={"dispersion": {**table, key: change}})
        assert changed.fingerprint() != base.fingerprint(), key


def test_registered_suites():
    assert suites.names() == ["paper", "train-v0", "val-v0", "test-v0", "test-noise-v0", "train-dispersed-v0", "val-dispersed-v0", "test-dispersed-v0"]
    assert len(suites.get("test-v0")) >= 200 and len(suites.get("val-v0")) == 100
    assert [r.label for r in suites.get("paper")] == ["paper case 1", "paper case 2"]
    assert suites.get("test-noise-v0").options == {"sensor_noise": (1e-4, 1e-3), "delay_steps": 2}


def test_splits_are_disjoint():
    ranges = list(suites.SEED_RANGES.values())
    for i, a in enumerate(ranges):
        for b in ranges[i + 1 :]:
            assert a.stop <= b.start or b.stop <= a.start
    for suite in suites.SUITES.values():
        if suite.split in suites.SEED_RANGES:
            allowed = suites.SEED_RANGES[suite.split]
            assert suite.seeds[0] in allowed and suite.seeds[-1] in allowed
    # morphenv.rollout's VALIDATION_SEED (20000 + i, where morphenv train validated before it moved to
    # val-v0: tests/test_heldout.py) is a training-range seed
    from morphenv.rollout import VALIDATION_SEED

    assert VALIDATION_SEED in suites.SEED_RANGES["train"]
    with pytest.raises(ParameterError, match="seeds must lie in"):
        suites.Suite("bad", "test", "a test suite on training seeds", seeds=range(5))


def test_sub_suites():
    train = suites.get("train-v0")
    assert [r.seed for r in train.head(3)] == [0, 1, 2]
    a, b = train.sample(8, seed=3), train.sample(8, seed=3)
    assert a.refs == b.refs and a.refs != train.sample(8, seed=4).refs
    assert len({r.seed for r in a}) == 8
    with pytest.raises(ParameterError, match="scenarios"):
        train.head(0)


def test_unknown_suite_and_test_suite_guard():
    with pytest.raises(ParameterError, match="unknown suite 'test-v9'") as e:
        suites.get("test-v9")
    assert e.value.name == "suite"
    with pytest.raises(ParameterError, match="held-out test suite") as e:
        suites.check_tunable("test-v0")
    assert e.value.name == "suite"
    assert suites.check_tunable("test-v0", allow_test_suite=True).name == "test-v0"
    assert suites.check_tunable("train-v0").name == "train-v0"


def test_random_simulate_is_the_env_reset_scenario():
    """simulate(scenario="random", seed=s) flies what Torque-v2 reset with s draws: MMFAC through
    the env (from float32 observations) and in Rust agree to float32 rounding."""
    seeds = [2_000_000_000 + i for i in range(4)]
    (records,) = rollout(MmfacPolicy(), "morphenv/Torque-v2", [({"scenario": "random"}, seeds)])
    for rec, seed in zip(records, seeds, strict=True):
        ref = morphenv.simulate(scenario="random", seed=seed).indices
        assert rec["termination"] == "none"
        for k in ("ase", "atae", "tec"):
            assert rec[k] == pytest.approx(ref[k], rel=1e-5)
    env = gym.make("morphenv/Torque-v2", scenario="random")
    obs, _ = env.reset(seed=seeds[0])
    traj = morphenv.simulate(scenario="random", seed=seeds[0], steps=1)
    # the first observation's error is the scenario's reference at step 1 minus its initial attitude
    error = np.array([traj.columns[f"{a}_ref"][0] - traj.columns[a][0] for a in ("gamma", "psi", "phi")])
    np.testing.assert_allclose(obs[:3], np.clip(error / 0.1, -10, 10), rtol=1e-6, atol=1e-6)


def test_random_simulate_refuses_a_case():
    with pytest.raises(ParameterError, match="case applies only") as e:
        morphenv.simulate(scenario="random", case=2, seed=0)
    assert e.value.name == "case"


def test_evaluate_gains_is_simulate_bit_for_bit():
    suite = suites.Suite("mixed", "paper", "paper cases and random seeds", cases=(1, 2), seeds=(5, 2_000_000_001))
    tuned = {"mmfac": {"roll": {"rho1": 0.016}, "pitch": {"eta": 0.02}}}
    for controller, gain_sets in (("mmfac", ["paper", tuned]), ("pd-mfac", [None])):
        res = morphenv.evaluate_gains(controller, gain_sets, suite, steps=400, sensor_noise=(1e-4, 1e-3))
        for g, gains in enumerate(gain_sets):
            for s, ref in enumerate(suite):
                traj = morphenv.simulate(**ref.simulate_kwargs(), controller=controller, gains=gains, steps=400, sensor_noise=(1e-4, 1e-3))
                got = {k: res.index(k)[g, s] for k in ("ase", "atae", "tec")}
                assert got == traj.indices
                assert res.termination[g, s] == traj.termination
                assert res.steps[g, s] == len(traj.columns["t"])


def test_evaluate_gains_is_independent_of_threads():
    suite = suites.get("val-v0").head(12)
    gain_sets = [None, {"mmfac": {"yaw": {"rho2": 0.4}}}, {"mmfac": {"roll": {"eta": 0.3}}}]
    one = morphenv.evaluate_gains("mmfac", gain_sets, suite, threads=1, steps=500)
    for threads in (2, 5):
        other = morphenv.evaluate_gains("mmfac", gain_sets, suite, threads=threads, steps=500)
        for k in ("ase", "atae", "tec"):
            np.testing.assert_array_equal(one.index(k), other.index(k))
        np.testing.assert_array_equal(one.termination, other.termination)
    assert one.atae.shape == (3, 12) and one.episodes == 36
    assert one.records(1)[0]["seed"] == suite[0].seed


def test_evaluate_gains_refusals_name_the_parameter():
    with pytest.raises(ParameterError, match="unknown controller") as e:
        morphenv.evaluate_gains("lqr", [None], "paper")
    assert e.value.name == "controller"
    with pytest.raises(ParameterError, match="unknown suite") as e:
        morphenv.evaluate_gains("mmfac", [None], "nope")
    assert e.value.name == "suite"
    with pytest.raises(ParameterError, match="rho1") as e:
        morphenv.evaluate_gains("mmfac", [None, {"mmfac": {"roll": {"rho1": 2.0}}}], "paper")
    assert e.value.name == "gain_sets[1].mmfac.roll.rho1"
    with pytest.raises(ParameterError, match="sequence of gain sets") as e:
        morphenv.evaluate_gains("mmfac", "paper", "paper")
    with pytest.raises(ParameterError, match="steps") as e:
        morphenv.evaluate_gains("mmfac", [None], "paper", steps=0)
    assert e.value.name == "steps"
    with pytest.raises(ParameterError, match="threads") as e:
        morphenv.evaluate_gains("mmfac", [None], "paper", threads=5000)
    assert e.value.name == "threads"
    with pytest.raises(ParameterError, match="gains") as e:
        morphenv.evaluate_gains("mmfac", [{"pd-mfac": {"roll": {"rho": 0.5}}}], "paper")
    assert e.value.name.startswith("gain_sets[0]")


def test_evaluate_gains_stops_on_ctrl_c():
    """A SIGINT while the episodes run raises KeyboardInterrupt, between episodes."""
    import signal
    import threading
    import time

    suite = suites.get("train-v0").head(2000)
    # Python's own Ctrl-C handler, as an interactive session has it: a process started in the
    # background by a non-interactive shell (nohup, `cmd &`) inherits SIGINT ignored, and then a
    # SIGINT never reaches Python at all
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        timer = threading.Timer(0.3, lambda: signal.raise_signal(signal.SIGINT))
        start = time.perf_counter()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            morphenv.evaluate_gains("mmfac", [None], suite, threads=1)
        assert time.perf_counter() - start < 1.5  # 2000 episodes take ~3 s on one thread
    finally:
        signal.signal(signal.SIGINT, previous)
