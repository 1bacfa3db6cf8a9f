"""Vehicle uncertainty, input delay and sensor bias: the inputs a dispersion study varies. Each is
a simulate override and an env argument with one meaning; nominal values change nothing."""

from __future__ import annotations

import numpy as np
import pytest

import morphenv
from morphenv import suites
from morphenv.envs import ACTION_DIMS
from morphenv.errors import ParameterError
from morphenv.evaluation import evaluate_runs
from morphenv.rollout import rollout
from morphenv.vehicle import PARAMETERS

DISPERSED = {
    "vehicle_scale": {"mass": 1.03, "inertia_y": 0.9, "C_m": 1.1, "C_n_delta": 0.85},
    "input_delay_steps": 2,
    "sensor_bias": {"roll": 0.002, "pitch": -0.001},
    "sensor_noise": (1e-4, 1e-3),
    "rudder_lag": 0.01,
}


def test_the_parameters_are_the_cores():
    assert list(PARAMETERS) == [
        "mass", "inertia_x", "inertia_y", "inertia_z", "C_A", "C_N", "C_Z", "C_m", "C_n", "C_l", "C_m_delta", "C_n_delta", "C_l_delta",
    ]  # fmt: skip
    assert all(PARAMETERS.values())


def test_nominal_values_change_nothing_bit_for_bit():
    nominal = {"vehicle_scale": dict.fromkeys(PARAMETERS, 1.0), "input_delay_steps": 0, "sensor_bias": {"roll": 0.0, "yaw": 0.0, "pitch": 0.0}}
    for case in (1, 2):
        a = morphenv.simulate(case=case)
        b = morphenv.simulate(case=case, **nominal)
        assert a.indices == b.indices
        for name in morphenv.COLUMNS:
            np.testing.assert_array_equal(a.columns[name], b.columns[name])


@pytest.mark.parametrize("name", list(PARAMETERS))
def test_every_scale_changes_the_flight(name):
    """A scale reaches the plant (the core's tests check it scales exactly its own terms)."""
    base = morphenv.simulate(case=2, steps=600).indices
    scaled = morphenv.simulate(case=2, steps=600, vehicle_scale={name: 1.3}).indices
    assert scaled != base


def test_evaluate_runs_is_simulate_bit_for_bit():
    refs = [suites.get("paper")[1], suites.get("test-v0")[0]]
    runs = [(ref, {**DISPERSED, "steps": 500}) for ref in refs] + [(refs[0], {"steps": 500, "gains": "tuned-mmfac-v0"})]
    res = evaluate_runs("mmfac", runs, threads=2, record_every=25)
    assert res.errors.shape == (3, 20, 3) and res.times[1] == pytest.approx(0.25)
    for r, (ref, overrides) in enumerate(runs):
        traj = morphenv.simulate(**ref.simulate_kwargs(), **overrides)
        assert {k: res.index(k)[r] for k in ("ase", "atae", "tec")} == traj.indices
        error = np.stack([traj.columns[f"{a}_ref"] - traj.columns[a] for a in ("gamma", "psi", "phi")], axis=1)
        np.testing.assert_array_equal(res.errors[r], error[::25].astype(np.float32))
        np.testing.assert_array_equal(res.peak_error[r], np.abs(error).max(axis=0))
    again = evaluate_runs("mmfac", runs, threads=1, record_every=25)
    np.testing.assert_array_equal(again.atae, res.atae)


def test_the_env_flies_the_same_dispersed_scenario():
    """GainTuning-v2 at action 0 is MMFAC in Rust: with the same dispersion it equals simulate."""

    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=False):
            return np.zeros((len(obs), ACTION_DIMS["morphenv/GainTuning-v2"]), dtype=np.float32), None

    dispersed = {k: v for k, v in DISPERSED.items() if k not in ("rudder_lag", "sensor_noise")}
    seeds = [2_000_000_005, 2_000_000_006]
    ((a, b),) = rollout(Zero(), "morphenv/GainTuning-v2", [({"scenario": "random", **dispersed}, seeds)])
    for rec, seed in zip((a, b), seeds, strict=True):
        ref = morphenv.simulate(scenario="random", seed=seed, **dispersed).indices
        for k in ("ase", "atae", "tec"):
            assert rec[k] == ref[k]


@pytest.mark.parametrize(
    ("overrides", "name"),
    [
        ({"vehicle_scale": {"wingspan": 1.1}}, "vehicle_scale.wingspan"),
        ({"vehicle_scale": {"mass": 0.0}}, "vehicle_scale.mass"),
        ({"vehicle_scale": {"C_l_delta": 11.0}}, "vehicle_scale.C_l_delta"),
        ({"sensor_bias": {"yaw": 0.5}}, "sensor_bias.yaw"),
        ({"input_delay_steps": 101}, "input_delay_steps"),
        ({"input_delay_steps": -1}, "input_delay_steps"),
    ],
)
def test_bad_uncertainty_is_refused_naming_it(overrides, name):
    with pytest.raises(ParameterError, match=name.split(".")[-1]) as e:
        morphenv.simulate(case=1, **overrides)
    assert e.value.name in (name, name.split(".")[-1])
    with pytest.raises(ParameterError, match=name.split(".")[-1]):
        evaluate_runs("mmfac", [(suites.get("paper")[0], overrides)])
