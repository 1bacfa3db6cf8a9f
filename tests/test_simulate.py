"""morphenv.simulate: the paper reproduction, the trajectory's shape, bad input, determinism."""

import math

import numpy as np
import pytest

import morphenv
from morphenv.errors import ParameterError

# The paper's Table 6: (ASE, ATAE, TEC).
TABLE6 = {
    (1, "pd-mfac"): (0.0012, 25.3916, 0.1740),
    (1, "mmfac"): (0.0010, 19.1274, 0.1709),
    (2, "pd-mfac"): (0.0012, 27.4523, 0.1899),
    (2, "mmfac"): (0.0010, 21.2048, 0.1868),
}
PHASE_ENDS = {"A": 10.0, "C": 23.0, "E": 36.0}


@pytest.fixture(scope="module")
def runs():
    return {key: morphenv.simulate(scenario="paper", case=key[0], controller=key[1]) for key in TABLE6}


def test_every_run_completes(runs):
    for traj in runs.values():
        assert traj.termination == "none" and len(traj) == 3600


@pytest.mark.parametrize("case", [1, 2])
def test_mmfac_beats_pd_mfac_on_ase_and_atae(runs, case):
    mm, pd = runs[(case, "mmfac")].indices, runs[(case, "pd-mfac")].indices
    assert mm["ase"] < pd["ase"]
    assert mm["atae"] < pd["atae"]


@pytest.mark.parametrize("key", list(TABLE6))
def test_every_index_within_factor_3_of_table6(runs, key):
    ours = runs[key].indices
    for name, paper in zip(("ase", "atae", "tec"), TABLE6[key]):
        assert paper / 3 <= ours[name] <= paper * 3, (key, name, ours[name], paper)


@pytest.mark.parametrize("controller", ["mmfac", "pd-mfac"])
def test_disturbance_raises_tec_by_the_rudder_cancelling_it(runs, controller):
    step = runs[(2, controller)].indices["tec"] - runs[(1, controller)].indices["tec"]
    assert 0.008 <= step <= 0.03, step


@pytest.mark.parametrize("case", [1, 2])
def test_mmfac_settles_by_the_end_of_phases_a_c_e(runs, case):
    c = runs[(case, "mmfac")].columns
    for phase, end in PHASE_ENDS.items():
        k = int(round(end / 0.01)) - 1  # last row of the phase
        for angle in ("phi", "psi", "gamma"):
            err = math.degrees(abs(c[f"{angle}_ref"][k] - c[angle][k]))
            assert err < 0.1, (case, phase, angle, err)


def test_columns_are_documented_equal_length_float_arrays(runs):
    traj = runs[(1, "mmfac")]
    assert list(traj.columns) == list(morphenv.COLUMNS)
    assert set(traj.columns) == set(morphenv.trajectory.COLUMN_DOCS)
    for name, col in traj.columns.items():
        assert col.dtype == np.float64 and col.shape == (3600,), name
        assert np.all(np.isfinite(col)), name
    assert traj["t"][1] == 0.01 and traj["t"][-1] == pytest.approx(35.99)
    assert traj["V"][0] == 3320.0 and traj["y"][0] == 45_000.0


@pytest.mark.parametrize("key", list(TABLE6))
def test_indices_are_recomputable_from_columns(runs, key):
    c, i = runs[key].columns, runs[key].indices
    err = np.stack([c["phi_ref"] - c["phi"], c["psi_ref"] - c["psi"], c["gamma_ref"] - c["gamma"]])
    defl = np.stack([c["delta_x"], c["delta_y"], c["delta_z"]])
    step = np.arange(1, err.shape[1] + 1)
    assert i["ase"] == pytest.approx(np.mean(np.sum(err**2, axis=0)), rel=1e-12)
    assert i["atae"] == pytest.approx(np.mean(step * np.sum(np.abs(err), axis=0)), rel=1e-12)
    assert i["tec"] == pytest.approx(np.mean(np.sum(np.abs(defl), axis=0)), rel=1e-12)


def test_case2_disturbance_is_eq43(runs):
    c = runs[(2, "mmfac")].columns
    s = 1 + np.sin(np.pi * c["t"] / 2)
    np.testing.assert_allclose(c["d_x"], 1.5 * s, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(c["d_y"], 10 * s, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(c["d_z"], 10 * s, rtol=1e-14, atol=1e-12)
    assert not np.any(runs[(1, "mmfac")].columns["d_y"])


def test_span_and_inertia_follow_the_morphing_schedule(runs):
    c = runs[(1, "mmfac")].columns
    at = lambda t: int(round(t / 0.01))  # noqa: E731
    assert c["span"][at(5)] == 1.0 and c["span"][at(18)] == 1.5 and c["span"][at(30)] == 1.0
    assert c["span"][at(11.5)] == pytest.approx(1.25)
    np.testing.assert_allclose(c["J_x"], 30 + 20 * c["span"] ** 2)
    np.testing.assert_allclose(c["J_z"], 1000.0)


def test_export_round_trips(runs, tmp_path):
    traj = runs[(2, "pd-mfac")]
    traj.to_npz(tmp_path / "t.npz")
    back = np.load(tmp_path / "t.npz")
    for name, col in traj.columns.items():
        np.testing.assert_array_equal(back[name], col)
    assert float(back["atae"]) == traj.indices["atae"]
    traj.to_csv(tmp_path / "t.csv")
    table = np.genfromtxt(tmp_path / "t.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(table["M_cmd_z"], traj["M_cmd_z"])


def test_same_seed_same_noisy_run_bitwise_different_seed_differs():
    a = morphenv.simulate(case=1, seed=5, sensor_noise=(1e-4, 1e-4), steps=500)
    b = morphenv.simulate(case=1, seed=5, sensor_noise=(1e-4, 1e-4), steps=500)
    c = morphenv.simulate(case=1, seed=6, sensor_noise=(1e-4, 1e-4), steps=500)
    for name in morphenv.COLUMNS:
        np.testing.assert_array_equal(a[name], b[name])
    assert not np.array_equal(a["delta_z"], c["delta_z"])


def test_seed_none_is_recorded_and_repeatable():
    a = morphenv.simulate(case=1, seed=None, sensor_noise=1e-4, steps=200)
    b = morphenv.simulate(case=1, seed=a.meta["seed"], sensor_noise=1e-4, steps=200)
    np.testing.assert_array_equal(a["phi"], b["phi"])


def test_overrides_take_effect():
    base = morphenv.simulate(case=1, steps=300)
    assert len(base) == 300
    lagged = morphenv.simulate(case=1, steps=300, rudder_lag=0.05, rudder_rate_limit=2.0, delay_steps=2)
    assert not np.array_equal(base["delta_z"], lagged["delta_z"])
    assert np.max(np.abs(np.diff(lagged["delta_z"]))) <= 2.0 * 0.01 + 1e-12
    tuned = morphenv.simulate(case=1, steps=300, gains={"mmfac": {"pitch": {"rho1": 0.02}}})
    assert not np.array_equal(base["M_cmd_z"], tuned["M_cmd_z"])
    ideal = morphenv.simulate(case=1, steps=300, actuator="ideal")
    assert not np.any(ideal["delta_z"])


BAD_CALLS = [
    (dict(scenario="moon"), "scenario"),
    (dict(case=3), "case"),
    (dict(case="1"), "case"),
    (dict(controller="lqr"), "controller"),
    (dict(warp=9), "override 'warp'"),
    (dict(substeps=0), "substeps"),
    (dict(substeps=2.5), "substeps"),
    (dict(steps=-1), "steps"),
    (dict(delay_steps=1000), "delay_steps"),
    (dict(rudder_limit=0.0), "rudder_limit"),
    (dict(rudder_limit=math.nan), "rudder_limit"),
    (dict(rudder_lag=-1.0), "rudder_lag"),
    (dict(rudder_rate_limit=0.0), "rudder_rate_limit"),
    (dict(sensor_noise=-1.0), "sensor_noise"),
    (dict(sensor_noise=(0.1, math.inf)), "sensor_noise"),
    (dict(actuator="hydraulic"), "actuator"),
    (dict(seed=-1), "seed"),
    (dict(gains={"mmfac": {"pitch": {"eta": 2.0}}}), "mmfac.pitch.eta"),
    (dict(gains={"mmfac": {"pitch": {"mu": 0.0}}}), "mmfac.pitch.mu"),
    (dict(gains={"mmfac": {"pitch": {"lam": -1.0}}}), "mmfac.pitch.lam"),
    (dict(gains={"mmfac": {"pitch": {"u_max": 0.0}}}), "mmfac.pitch.u_max"),  # a limit, not a gain
    (dict(controller="pd-mfac", gains={"pd-mfac": {"yaw": {"dt": 0.0}}}), "pd-mfac.yaw.dt"),  # a constant, not a gain
    (dict(controller="pd-mfac", gains={"pd-mfac": {"yaw": {"k_y": -1.0}}}), "pd-mfac.yaw.k_y"),
    (dict(gains={"pd_mfac": {"yaw": {"eta": 0.1}}}), "pd_mfac"),  # one spelling: pd-mfac
    (dict(gains={"pd-mfac": {"yaw": {"eta": 0.2}}}), "pd-mfac"),  # gains for a loop mmfac does not fly
    (dict(gains={"controller": "pd-mfac", "gains": {}}), "controller"),
    (dict(gains={"rudder": {"roll": {"rho": math.inf}}}), "rudder.roll.rho"),
    (dict(gains={"mmfac": {"pitch": {"gain": 1.0}}}), "gain"),
    (dict(gains={"mmfac": {"elevator": {"eta": 0.1}}}), "elevator"),
    (dict(gains={"lqr": {}}), "lqr"),
]


@pytest.mark.parametrize("kwargs,named", BAD_CALLS, ids=[str(k) for k, _ in BAD_CALLS])
def test_bad_input_is_a_value_error_naming_the_parameter(kwargs, named):
    with pytest.raises(ValueError) as info:
        morphenv.simulate(**kwargs)
    assert isinstance(info.value, ParameterError)
    assert named in str(info.value), str(info.value)
    assert any(w in str(info.value) for w in ("valid", "must be", "finite")), str(info.value)
