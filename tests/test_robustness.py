"""morphenv robustness: dispersion specs and their refusals, sampling as a pure function of
(seed, run), a tiny study and every file it writes, resume after a SIGKILL, the grid, and the
statistics on known counts."""

from __future__ import annotations

import csv
import importlib
import importlib.util
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("matplotlib")

from morphenv.cli import main  # noqa: E402
from morphenv.confidence import mcnemar, success_lower_bound  # noqa: E402
from morphenv.envs import ACTION_DIMS  # noqa: E402
from morphenv.errors import ParameterError  # noqa: E402
from morphenv.robustness import dispersions as disp  # noqa: E402
from morphenv.robustness import parse_grid, resolve_policy, robustness  # noqa: E402

GAIN_TUNING_DIM = ACTION_DIMS["morphenv/GainTuning-v2"]

TESTS = pathlib.Path(__file__).parent
# A short paper case with lag, noise and measurement delay dispersed (fast, and varied enough to fail some runs).
SPEC = {
    "rudder_lag": {"dist": "uniform", "low": 0.0, "high": 0.05},
    "sensor_angle_std": {"dist": "truncnormal", "sigma": 3e-4, "low": 0.0, "high": 1e-3, "mean": 0.0},
    "delay_steps": {"dist": "uniform", "low": 0, "high": 4},
}
STEPS = 300


def study(out, **kw):
    args = {
        "policies": ["mmfac", "pd-mfac"],
        "case": 2,
        "dispersions": SPEC,
        "runs": 20,
        "seed": 3,
        "out": out,
        "progress": False,
        "overrides": {"steps": STEPS},
        "n_resamples": 200,
    }
    args.update(kw)
    return robustness(**args)


def rows(path):
    with open(path, newline="") as f:
        return sorted(csv.DictReader(f), key=lambda r: (r.get("cell", ""), r["policy"], int(r["run"])))


# ---------------------------------------------------------------------------------------------
# specs


def test_default_spec_is_the_documented_one():
    d = disp.DEFAULT
    assert d.requirement.no_failure and not d.requirement.limits
    assert set(d.quantities) == {f"vehicle_scale.{k}" for k in disp.DEFAULT_BOUNDS}
    mass = d.quantities["vehicle_scale.mass"]
    assert mass.dist == "truncnormal"
    assert mass.params["sigma"] == pytest.approx(0.05 / 3) and mass.params["low"] == 0.95 and mass.params["high"] == 1.05
    assert d.quantities["vehicle_scale.C_l_delta"].params["high"] == pytest.approx(1.2)
    assert d.quantities["vehicle_scale.inertia_y"].params["low"] == pytest.approx(0.9)
    assert d.quantities["vehicle_scale.C_N"].params["low"] == pytest.approx(0.85)


def test_json_and_toml_files(tmp_path):
    j = tmp_path / "d.json"
    j.write_text(json.dumps({**SPEC, "requirement": {"atae": 30, "end_of_phase_error_deg": 1.5, "phases": ["E", "A"]}}))
    t = tmp_path / "d.toml"
    t.write_text(
        '[vehicle_scale.mass]\ndist = "normal"\nsigma = 0.01\n["sensor_bias.roll"]\ndist = "fixed"\nvalue = 0.001\n[requirement]\nno_failure = false\n'
    )
    a = disp.load(j)
    assert list(a.quantities) == ["sensor_angle_std", "delay_steps", "rudder_lag"]  # sampling order, not the file's
    assert a.requirement.limits == {"atae": 30.0} and a.requirement.phases == ("A", "E")
    b = disp.parse(str(t))
    assert b.quantities["vehicle_scale.mass"].params == {"sigma": 0.01}
    assert b.dispersed == ["vehicle_scale.mass"] and not b.requirement.no_failure


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"vehicle_scale.mas": {"dist": "normal", "sigma": 0.1}}, "unknown dispersed quantity 'vehicle_scale.mas'"),
        ({"rudder_lag": {"dist": "lognormal", "sigma": 0.1}}, "rudder_lag: unknown distribution 'lognormal'"),
        ({"vehicle_scale.mass": {"dist": "normal", "sigma": -0.1}}, r"vehicle_scale.mass.sigma = -0.1 must be >= 0"),
        ({"rudder_lag": {"dist": "uniform", "low": 0.05, "high": 0.01}}, "rudder_lag: bounds inverted"),
        ({"rudder_lag": {"dist": "truncnormal", "sigma": 0.1, "low": 0.0}}, "needs 'high'"),
        ({"rudder_lag": {"dist": "uniform", "low": 0.0, "high": 0.1, "mean": 2}}, "unknown parameter 'mean'"),
        ({"rudder_limit": {"dist": "fixed", "value": 2.0}}, r"rudder_limit.value = 2.0 is outside"),
        ({"rudder_rate_limit": {"dist": "normal", "sigma": 1.0}}, "needs a 'mean'"),
        ({"rudder_lag": {"dist": "uniform", "low": "a", "high": 1}}, "rudder_lag.low: expected a number"),
        ({"requirement": {"atea": 3}}, "requirement: unknown key 'atea'"),
        ({"requirement": {"phases": ["Z"]}}, "requirement.phases"),
    ],
)
def test_bad_specs_are_refused_naming_what(spec, match):
    with pytest.raises(ParameterError, match=match):
        disp.parse(spec)


def test_malformed_files_are_refused_naming_the_file(tmp_path):
    bad_json, bad_toml = tmp_path / "bad.json", tmp_path / "bad.toml"
    bad_json.write_text("{oops")
    bad_toml.write_text("[rudder_lag\n")
    with pytest.raises(ParameterError, match="bad.json' is not valid JSON"):
        disp.load(bad_json)
    with pytest.raises(ParameterError, match="bad.toml' is not valid TOML"):
        disp.load(bad_toml)
    with pytest.raises(ParameterError, match="cannot be read"):
        disp.load(tmp_path / "missing.json")


# ---------------------------------------------------------------------------------------------
# sampling


def test_sampling_is_a_pure_function_of_seed_and_run():
    spec = disp.parse(SPEC)
    assert disp.sample(spec, 5, 17) == disp.sample(spec, 5, 17)
    assert disp.sample(spec, 5, 17) != disp.sample(spec, 5, 18)
    assert disp.sample(spec, 5, 17) != disp.sample(spec, 6, 17)
    values = [disp.sample(spec, 5, i)[1] for i in range(200)]
    assert all(v["delay_steps"] == int(v["delay_steps"]) for v in values)  # rounded
    assert {v["delay_steps"] for v in values} == {0.0, 1.0, 2.0, 3.0, 4.0}
    assert all(0.0 <= v["sensor_angle_std"] <= 1e-3 and 0 <= v["rudder_lag"] <= 0.05 for v in values)
    # a fixed quantity consumes no draw: the others keep their values
    fixed = disp.parse({**SPEC, "rudder_limit": {"dist": "fixed", "value": 0.4}})
    ep, v = disp.sample(fixed, 5, 17)
    assert v.pop("rudder_limit") == 0.4 and (ep, v) == disp.sample(spec, 5, 17)


def test_default_spec_draws_stay_inside_three_sigma():
    x = np.array([disp.sample(disp.DEFAULT, 0, i)[1]["vehicle_scale.C_m_delta"] for i in range(500)])
    assert x.min() >= 0.8 and x.max() <= 1.2
    assert 0.04 < x.std() < 0.075  # sigma = 0.2 / 3 (slightly less, truncated)


def test_a_normal_tail_outside_the_valid_range_is_refused_before_anything_flies(tmp_path):
    spec = {"vehicle_scale.mass": {"dist": "normal", "sigma": 5.0}}
    with pytest.raises(ParameterError, match="vehicle_scale.mass: run .* drew"):
        study(tmp_path / "o", dispersions=spec, runs=50)
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------------------------
# statistics on known counts


def test_clopper_pearson_lower_bound_and_mcnemar():
    assert success_lower_bound(299, 299) == pytest.approx(0.05 ** (1 / 299))  # 99 % at 95 %
    assert success_lower_bound(230, 230, 0.90) == pytest.approx(0.1 ** (1 / 230))  # 99 % at 90 %
    assert success_lower_bound(230, 230, 0.90) > 0.99 > success_lower_bound(229, 229, 0.90)
    assert success_lower_bound(0, 10) == 0.0
    # the exact bound is the beta quantile B(1 - C; k, n - k + 1)
    from scipy.stats import beta

    assert success_lower_bound(95, 100) == pytest.approx(beta.ppf(0.05, 95, 6), rel=1e-9)
    a = np.array([1] * 10 + [0] * 2 + [1] * 80 + [0] * 8, dtype=bool)
    b = np.array([0] * 10 + [1] * 2 + [1] * 80 + [0] * 8, dtype=bool)
    m = mcnemar(a, b)
    assert (m["a_only"], m["b_only"], m["n"]) == (10, 2, 100)
    assert m["p"] == pytest.approx(2 * sum(math.comb(12, k) for k in range(3)) / 2**12)  # exact binomial, 0.0386
    assert mcnemar(a, a)["p"] == 1.0


# ---------------------------------------------------------------------------------------------
# the study


def test_tiny_study_writes_every_file(tmp_path):
    out = tmp_path / "o"
    s = study(out, policies=["mmfac", "pd-mfac", "tuned-mmfac-v0"])
    for name in ("runs.csv", "summary.json", "provenance.json", "study.json", "envelope.png", "histograms.png", "sensitivity.png", "sensitivity.csv"):
        assert (out / name).stat().st_size > 0, name
    r = rows(out / "runs.csv")
    assert len(r) == 60 and {(x["policy"], int(x["run"])) for x in r} == {(p, i) for p in ("mmfac", "pd-mfac", "tuned-mmfac-v0") for i in range(20)}
    # every policy flew the same draws
    by_run = {}
    for x in r:
        by_run.setdefault(x["run"], set()).add((x["episode_seed"], x["rudder_lag"], x["sensor_angle_std"], x["delay_steps"]))
    assert all(len(v) == 1 for v in by_run.values())
    # a run is the simulate call with its sampled values
    import morphenv

    x = next(x for x in r if x["policy"] == "pd-mfac" and x["run"] == "7")
    traj = morphenv.simulate(
        "paper",
        2,
        "pd-mfac",
        seed=int(x["episode_seed"]),
        steps=STEPS,
        rudder_lag=float(x["rudder_lag"]),
        sensor_angle_std=float(x["sensor_angle_std"]),
        delay_steps=int(x["delay_steps"]),
    )
    assert float(x["atae"]) == traj.indices["atae"] and x["termination"] == traj.termination
    saved = json.loads((out / "summary.json").read_text())
    assert saved["policies"]["mmfac"]["runs"] == 20 and set(saved["policies"]["mmfac"]["percentiles"]["atae"]) == {
        "0.135",
        "1",
        "5",
        "50",
        "95",
        "99",
        "99.865",
    }
    assert len(saved["pairwise"]) == 3 and "mcnemar_success" in saved["pairwise"][0]
    assert s["policies"]["pd-mfac"]["success_lower_bound"] == pytest.approx(success_lower_bound(s["policies"]["pd-mfac"]["successes"], 20))
    sens = list(csv.DictReader(open(out / "sensitivity.csv")))
    assert {r["quantity"] for r in sens} == set(SPEC) and "Spearman" in sens[0]["method"]
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["seed"] == 3 and prov["versions"]["numpy"] == np.__version__ and prov["wall_clock_s"] >= 0


def test_default_spec_flies_the_vehicle_scales_it_draws(tmp_path):
    import morphenv

    study(tmp_path / "o", dispersions="default", runs=6, policies=["mmfac"])
    x = rows(tmp_path / "o" / "runs.csv")[4]
    scales = {k.removeprefix("vehicle_scale."): float(v) for k, v in x.items() if k.startswith("vehicle_scale.")}
    assert len(scales) == 13 and all(0.8 <= v <= 1.2 for v in scales.values())
    traj = morphenv.simulate("paper", 2, "mmfac", seed=int(x["episode_seed"]), steps=STEPS, vehicle_scale=scales)
    assert float(x["atae"]) == traj.indices["atae"] and float(x["tec"]) == traj.indices["tec"]


def test_requirement_limits_and_end_of_phase_error(tmp_path):
    spec = {**SPEC, "requirement": {"atae": 14.0, "end_of_phase_error_deg": 0.5}}
    study(tmp_path / "o", dispersions=spec, overrides={"steps": 1100}, policies=["pd-mfac"])
    r = rows(tmp_path / "o" / "runs.csv")
    for x in r:
        expect = x["failed"] == "0" and float(x["atae"]) <= 14.0 and float(x["end_error_deg_A"]) <= 0.5
        assert (x["success"] == "1") == expect
        assert math.isnan(float(x["end_error_deg_C"]))  # 11 s: phase C not reached, not applicable
    assert {x["success"] for x in r} == {"0", "1"}


def test_out_is_never_overwritten_and_resume_checks_the_settings(tmp_path):
    out = tmp_path / "o"
    study(out, runs=5)
    with pytest.raises(ParameterError, match="holds a study: pass resume"):
        study(out, runs=5)
    with pytest.raises(ParameterError, match="another runs"):
        study(out, runs=6, resume=True)
    assert study(out, runs=5, resume=True)["policies"]["mmfac"]["runs"] == 5  # nothing left to fly


def test_resume_after_sigkill_flies_every_run_once_with_the_same_results(tmp_path):
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    kw = {"runs": 40, "chunk": 5, "overrides": {"steps": 600}}
    study(whole, **kw)
    spec = {
        "policies": ["mmfac", "pd-mfac"],
        "case": 2,
        "dispersions": SPEC,
        "seed": 3,
        "out": str(killed),
        "progress": False,
        "n_resamples": 200,
        "sleep": 0.15,
        **kw,
    }
    env = {**os.environ, "PYTHONPATH": str(TESTS.parent)}
    proc = subprocess.Popen([sys.executable, str(TESTS / "robustness_worker.py"), json.dumps(spec)], env=env)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            path = killed / "runs.csv"
            if path.exists() and path.read_text().count("\n") > 1 + 2 * 10:  # at least two chunks in
                break
            assert proc.poll() is None, "the worker ended before it could be killed"
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    partial = rows(killed / "runs.csv")
    assert 0 < len(partial) < 80
    s = study(killed, resume=True, **kw)
    got, want = rows(killed / "runs.csv"), rows(whole / "runs.csv")
    assert len(got) == 80 and len({(x["policy"], x["run"]) for x in got}) == 80
    assert got == want
    assert s == json.loads((whole / "summary.json").read_text()) | {"files": s["files"]}
    prov = json.loads((killed / "provenance.json").read_text())
    assert len(prov["sessions"]) >= 2


def test_grid_two_by_two(tmp_path):
    out = tmp_path / "g"
    s = study(out, grid=["sensor_noise=0,1e-3", "input_delay_steps=0,2"], runs=10)
    r = rows(out / "grid.csv")
    assert len(r) == 4 * 10 * 2
    assert (out / "grid_atae.png").stat().st_size > 0 and (out / "grid_success.png").stat().st_size > 0
    cells = s["grid"]["cells"]
    assert len(cells) == 4 and all(c["policies"]["mmfac"]["runs"] == 10 for c in cells)
    assert {float(x["sensor_angle_std"]) for x in r if x["cell"] == "3"} == {1e-3}
    # the cells fly the same draws of the other quantities
    lag = {(x["cell"], x["run"]): x["rudder_lag"] for x in r}
    assert all(lag[(c, str(i))] == lag[("0", str(i))] for c in "123" for i in range(10))
    dm = s["delay_margin"]
    assert dm["by"] == "sensor_noise" and set(dm["margins"]) == {"mmfac", "pd-mfac"}
    for per in dm["margins"].values():
        assert set(per) == {"0", "0.001"} and all(v in (None, 0, 2) for v in per.values())


def test_grid_and_policy_refusals(tmp_path):
    with pytest.raises(ParameterError, match="unknown quantity 'noise'"):
        parse_grid(["noise=0,1"])
    with pytest.raises(ParameterError, match="delay_steps = 1.5"):
        parse_grid(["delay_steps=0,1.5"])
    with pytest.raises(ParameterError, match="one or two quantities"):
        parse_grid(["delay_steps=0", "rudder_lag=0", "sensor_noise=0"])
    with pytest.raises(ParameterError, match="no such policy file") as missing:
        resolve_policy("runs/ppo/model.zip")
    assert missing.value.name == "policy"
    with pytest.raises(ParameterError, match="policy 'nope'"):
        resolve_policy("nope")
    assert resolve_policy("tuned-pd-mfac-v0").controller == "pd-mfac"
    with pytest.raises(ParameterError, match="runs"):
        study(tmp_path / "o", runs=0)
    with pytest.raises(ParameterError, match="policies: .* twice"):
        study(tmp_path / "o", policies=["mmfac", "mmfac"])


def test_ray_backend_without_its_module_is_a_clear_error(tmp_path):
    try:
        importlib.import_module("morphenv.backends.ray")
        pytest.skip("the ray backend is installed")
    except ImportError:
        pass
    with pytest.raises(ParameterError, match="backend 'ray' unavailable"):
        study(tmp_path / "o", backend="ray")


def test_cli(tmp_path, capsys):
    spec = tmp_path / "d.json"
    spec.write_text(json.dumps(SPEC))
    out = tmp_path / "o"
    argv = [
        "robustness",
        "--policy",
        "mmfac",
        "--policy",
        "pd-mfac",
        "--dispersions",
        str(spec),
        "--runs",
        "8",
        "--steps",
        "200",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "success 8/8" in text or "success" in text and "McNemar" in text
    assert main([*argv[:-3], "--out", str(tmp_path / "j"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["policies"]["mmfac"]["runs"] == 8
    (tmp_path / "bad.json").write_text(json.dumps({"rudder_lag": {"dist": "normal", "sigma": -1}}))
    assert main(["robustness", "--policy", "mmfac", "--dispersions", str(tmp_path / "bad.json"), "--out", str(tmp_path / "b")]) == 2
    assert "rudder_lag.sigma" in capsys.readouterr().err


def test_dispersed_evaluate_flies_the_draw_of_each_scenario_not_of_its_position():
    import morphenv
    from morphenv import suites
    from morphenv.robustness.tuning import dispersed_evaluate, scenario_key

    suite = suites.get("val-v0").head(3)
    evaluate = dispersed_evaluate(SPEC, seed=4)
    res = evaluate("mmfac", [None, "tuned-mmfac-v0"], suite, steps=STEPS)
    assert res.atae.shape == (2, 3)
    assert scenario_key(suite[2]) == (0, suite[2].seed)
    values = disp.sample(disp.parse(SPEC), 4, scenario_key(suite[2]))[1]
    traj = morphenv.simulate(**suite[2].simulate_kwargs(), controller="mmfac", gains="tuned-mmfac-v0", steps=STEPS, **disp.overrides(values))
    assert res.atae[1, 2] == traj.indices["atae"]
    nominal = morphenv.evaluate_gains("mmfac", [None], suite, steps=STEPS)
    assert not np.array_equal(res.atae[0], nominal.atae[0])
    # the same scenario at another position of another set meets the same draw
    shifted = suites.Suite("shifted", "val", "val-v0's third scenario first", seeds=(suite[2].seed, suite[0].seed))
    again = evaluate("mmfac", ["tuned-mmfac-v0"], shifted, steps=STEPS)
    assert again.atae[0, 0] == res.atae[1, 2] and again.atae[0, 1] == res.atae[1, 0]
    # position s of the validation and test sets (and a paper case) draw apart
    spec = disp.parse(SPEC)
    keys = [scenario_key(suites.get(name)[0]) for name in ("val-v0", "test-v0", "paper")]
    draws = [disp.sample(spec, 4, k)[1] for k in keys]
    assert draws[0] != draws[1] and draws[0] != draws[2] and draws[1] != draws[2]
    assert scenario_key(suites.get("paper")[0]) == (1, 1, 0)


def test_tune_with_dispersions(tmp_path):
    pytest.importorskip("cmaes")
    from morphenv.tuning.run import tune

    spec = tmp_path / "d.json"
    spec.write_text(json.dumps(SPEC))
    kw = {
        "controller": "mmfac",
        "optimizer": "cmaes",
        "suite": "train-v0",
        "scenarios": 3,
        "budget": 18,
        "seed": 1,
        "params": "mmfac.roll.rho1",
        "progress": False,
    }
    kw |= {"val_suite": suites_head("val-v0", 2), "test_suite": None, "overrides": {"steps": STEPS}, "finalists": 1}
    robust = tune(out=tmp_path / "r", dispersions=str(spec), **kw)
    nominal = tune(out=tmp_path / "n", **kw)
    assert robust["dispersions"] == disp.parse(SPEC).to_dict() and nominal["dispersions"] is None
    assert robust["val"] != nominal["val"]  # the dispersed scenarios score differently
    # the relative TEC limit of the dispersed run refers to the undispersed paper gains
    assert robust["constraint_reference"]["undispersed"] and not nominal["constraint_reference"]["undispersed"]
    assert "nominal twin" in robust["constraint_reference"]["text"] and "same scenarios" in nominal["constraint_reference"]["text"]
    with pytest.raises(ParameterError, match="unknown dispersed quantity"):
        tune(out=tmp_path / "x", dispersions={"nope": {"dist": "fixed", "value": 1}}, **kw)


def suites_head(name, k):
    from morphenv import suites

    return suites.get(name).head(k)


# Vehicle dispersion and a bias, no sensor noise or delay: MMFAC through the env sees float32
# observations, MMFAC in Rust the exact state, so the two agree to float32 rounding, not bit for bit.
VEHICLE_SPEC = {
    "vehicle_scale.mass": {"dist": "uniform", "low": 0.9, "high": 1.1},
    "vehicle_scale.C_m_delta": {"dist": "uniform", "low": 0.8, "high": 1.2},
    "sensor_bias.pitch": {"dist": "uniform", "low": -0.002, "high": 0.002},
}


def test_a_policy_flown_through_its_env_agrees_with_the_same_controller_in_rust(tmp_path):
    from morphenv.baselines import MmfacPolicy

    model = MmfacPolicy()
    assert model.env_id == "morphenv/Torque-v2"
    summary = study(tmp_path / "o", policies=["mmfac", model], dispersions=VEHICLE_SPEC)
    assert set(summary["policies"]) == {"mmfac", "MmfacPolicy"}
    by = {(r["policy"], int(r["run"])): r for r in rows(tmp_path / "o" / "runs.csv")}
    for i in range(20):
        rust, env = by[("mmfac", i)], by[("MmfacPolicy", i)]
        assert env["sensor_bias.pitch"] == rust["sensor_bias.pitch"] and env["vehicle_scale.mass"] == rust["vehicle_scale.mass"]
        assert (env["steps"], env["termination"], env["success"]) == (rust["steps"], rust["termination"], rust["success"]) == (str(STEPS), "none", "1")
        for k in ("ase", "atae", "tec"):
            assert float(env[k]) == pytest.approx(float(rust[k]), rel=1e-6), (i, k)
        for ch in ("roll", "yaw", "pitch"):
            assert float(env[f"peak_error_{ch}"]) == pytest.approx(float(rust[f"peak_error_{ch}"]), rel=1e-6, abs=1e-9)
    with np.load(next((tmp_path / "o" / "errors").glob("p0_*.npz"))) as rust, np.load(next((tmp_path / "o" / "errors").glob("p1_*.npz"))) as env:
        assert env["errors"].shape == rust["errors"].shape == (20, STEPS // 10, 3)
        np.testing.assert_array_equal(env["times"], rust["times"])
        np.testing.assert_allclose(env["errors"], rust["errors"], rtol=1e-5, atol=1e-7)
    described = json.loads((tmp_path / "o" / "study.json").read_text())["policies"][1]
    assert (described["controller"], described["env_id"]) == ("env", "morphenv/Torque-v2")


def test_a_policy_flown_through_its_env_refuses_what_its_env_does_not_take(tmp_path):
    from morphenv.baselines import MmfacPolicy

    with pytest.raises(ParameterError, match="'rudder_lag'") as refused:
        study(tmp_path / "o", policies=[MmfacPolicy()])  # SPEC disperses the rudder lag
    assert refused.value.name == "rudder_lag"
    assert not (tmp_path / "o").exists()
    with pytest.raises(ParameterError, match="not a suite"):
        study(tmp_path / "s", policies=[MmfacPolicy()], case=None, suite="test-v0", dispersions=VEHICLE_SPEC, overrides=None)


def test_cli_a_missing_model_is_a_policy_error(tmp_path, capsys):
    missing = tmp_path / "nope.zip"
    assert main(["robustness", "--policy", str(missing), "--runs", "2", "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"policy {str(missing)!r}" in err and "no such policy file" in err and "Traceback" not in err


class _BaseGains:
    """GainTuning's all-zero action: MMFAC with the base gains, so MMFAC in Rust, every env step."""

    env_id = "morphenv/GainTuning-v2"

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), GAIN_TUNING_DIM), dtype=np.float32), None


def test_a_gain_tuning_policy_is_seen_at_its_env_steps(tmp_path):
    from morphenv.policies import LoadedPolicy

    summary = study(tmp_path / "o", policies=["mmfac", _BaseGains()], dispersions=VEHICLE_SPEC)
    assert summary["policies"]["_BaseGains"]["runs"] == 20
    by = {(r["policy"], int(r["run"])): r for r in rows(tmp_path / "o" / "runs.csv")}
    for i in range(20):
        rust, env = by[("mmfac", i)], by[("_BaseGains", i)]
        assert env["steps"] == rust["steps"] == str(STEPS)
        assert float(env["atae"]) == pytest.approx(float(rust["atae"]), rel=1e-9)
        for ch in ("roll", "yaw", "pitch"):  # the peak over env steps only: never above every step's
            assert float(env[f"peak_error_{ch}"]) <= float(rust[f"peak_error_{ch}"]) * (1 + 1e-9)
    with np.load(next((tmp_path / "o" / "errors").glob("p0_*.npz"))) as rust, np.load(next((tmp_path / "o" / "errors").glob("p1_*.npz"))) as env:
        np.testing.assert_allclose(env["errors"], rust["errors"], rtol=1e-6, atol=1e-9)

    def tuning(interval):
        return LoadedPolicy(_BaseGains(), "morphenv/GainTuning-v2", f"every {interval}", env_kwargs={"decision_interval": interval, "scenario": "random"})

    with pytest.raises(ParameterError, match="must divide 10") as refused:
        study(tmp_path / "d", policies=[tuning(4)], dispersions=VEHICLE_SPEC)
    assert refused.value.name == "decision_interval" and not (tmp_path / "d").exists()
    with pytest.raises(ParameterError, match="multiple of 5") as refused:
        study(tmp_path / "s", policies=[tuning(5)], dispersions=VEHICLE_SPEC, overrides={"steps": 302})
    assert refused.value.name == "steps"


@pytest.mark.parametrize(("kw", "name"), [({"runs": 0}, "runs"), ({"policies": ["lqr"]}, "policy"), ({"case": 3}, "case")])
def test_bad_study_arguments_are_refused_naming_them_and_write_nothing(tmp_path, kw, name):
    with pytest.raises(ParameterError, match=name) as e:
        study(tmp_path / "o", **kw)
    assert e.value.name == name
    assert not (tmp_path / "o" / "runs.csv").exists()


def test_recorded_errors_of_chunks_that_diverged_early_are_padded_not_truncated(tmp_path):
    """A chunk whose runs all diverged records fewer samples: its runs are NaN past their end,
    and the envelope draws (a chunk of a model diverging before the others crashed the figure)."""
    from morphenv.robustness import figures
    from morphenv.robustness.study import _load_errors

    (tmp_path / "errors").mkdir()
    short, long_ = np.ones((2, 4, 3), dtype=np.float32), np.full((2, 9, 3), 2.0, dtype=np.float32)
    np.savez(tmp_path / "errors" / "p0_0000.npz", runs=np.array([0, 1]), errors=short, times=np.arange(4) * 0.1)
    np.savez(tmp_path / "errors" / "p0_0002.npz", runs=np.array([2, 3]), errors=long_, times=np.arange(9) * 0.1)
    times, per = _load_errors(tmp_path, ["mmfac"], 4)
    assert len(times) == 9 and per["mmfac"].shape == (4, 9, 3)
    assert np.all(per["mmfac"][:2, :4] == 1.0) and np.isnan(per["mmfac"][:2, 4:]).all() and np.all(per["mmfac"][2:] == 2.0)
    assert figures.envelope(times, per, 4)[:4] == b"\x89PNG"
