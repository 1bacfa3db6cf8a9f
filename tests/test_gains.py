"""Gain sets and gains files: one format that flies anywhere (simulate, every env, the baseline
policies, morphenv score), validated by the core, with base and in-force gains kept apart."""

import json

import gymnasium as gym
import numpy as np
import pytest

import morphenv
from morphenv import gains
from morphenv.baselines import MmfacPolicy, PdMfacPolicy
from morphenv.envs import ACTION_DIMS
from morphenv.errors import ParameterError
from morphenv.gains import GainSet

GAIN_TUNING_DIM = ACTION_DIMS["morphenv/GainTuning-v2"]

TUNED = {"mmfac": {"roll": {"rho1": 0.012}, "pitch": {"eta": 0.02}}, "rudder": {"yaw": {"rho": 0.6}}}


def test_a_gains_file_round_trips_through_json(tmp_path):
    g = GainSet.from_overrides(TUNED, controller="mmfac")
    path = g.save(tmp_path / "sub" / "gains.json")
    again = gains.load(path)
    assert again == g and again.controller == "mmfac"
    assert again.overrides() == TUNED
    content = json.loads(path.read_text())
    assert set(content) == {"controller", "gains"} and set(content["gains"]) == set(gains.LOOPS)
    assert list(content["gains"]["mmfac"]) == ["roll", "yaw", "pitch"], "channels in body-axis order"
    assert gains.from_content(content) == g
    assert [p.name for p in path.parent.iterdir()] == ["gains.json"], "no temporary file is left"


def test_the_paper_preset_is_no_override_at_all():
    assert GainSet.paper().overrides() == {}
    assert gains.resolve("paper") == gains.resolve(None) == GainSet.paper()
    a = morphenv.simulate(case=2, gains="paper")
    b = morphenv.simulate(case=2)
    assert all(np.array_equal(a[c].view(np.uint64), b[c].view(np.uint64)) for c in morphenv.COLUMNS)


def test_every_form_of_gains_flies_the_same_run(tmp_path):
    path = GainSet.from_overrides(TUNED, controller="mmfac").save(tmp_path / "g.json")
    forms = [TUNED, {"controller": "mmfac", "gains": TUNED}, GainSet(TUNED), str(path), path]
    runs = [morphenv.simulate(case=1, gains=f).indices for f in forms]
    assert all(r == runs[0] for r in runs)
    assert runs[0] != morphenv.simulate(case=1).indices


@pytest.mark.parametrize(
    "bad,named",
    [
        ({"mmfac": {"roll": {"rho1": 2.0}}}, "mmfac.roll.rho1"),
        ({"mmfac": {"roll": {"u_max": 100.0}}}, "u_max"),
        ({"mmfac": {"sideways": {"eta": 0.1}}}, "sideways"),
        ({"pd_mfac": {"roll": {"eta": 0.1}}}, "pd_mfac"),
        ({"mmfac": {"roll": {"eta": "fast"}}}, "mmfac.roll.eta"),
        ({"mmfac": {"roll": {"eta": True}}}, "mmfac.roll.eta"),
        ({"mmfac": {"roll": {"eta": float("nan")}}}, "mmfac.roll.eta"),
        ({"controller": "lqr", "gains": {}}, "controller"),
        ({"controller": "mmfac", "gains": {}, "comment": "x"}, "comment"),
    ],
)
def test_a_bad_gains_file_is_a_parameter_error_naming_the_gain(tmp_path, bad, named):
    with pytest.raises(ParameterError, match=named) as info:
        gains.resolve(bad)
    assert info.value.name is not None
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad if "gains" in bad else {"gains": bad}))
    with pytest.raises(ParameterError, match=named):
        gains.load(path)


def test_an_unreadable_or_malformed_gains_file_is_a_parameter_error_naming_the_file(tmp_path):
    with pytest.raises(ParameterError, match="cannot be read"):
        gains.load(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(ParameterError, match="broken.json.*not valid JSON"):
        gains.load(broken)
    with pytest.raises(ParameterError, match="preset"):
        gains.resolve("tuned-by-nobody")


def test_gains_for_a_loop_the_controller_does_not_fly_are_refused():
    with pytest.raises(ParameterError, match="pd-mfac"):
        morphenv.simulate(case=1, controller="mmfac", gains={"pd-mfac": {"roll": {"rho": 0.5}}})
    with pytest.raises(ParameterError, match="controller"):
        morphenv.simulate(case=1, controller="mmfac", gains={"controller": "pd-mfac", "gains": {}})
    with pytest.raises(ParameterError, match="mmfac"):
        PdMfacPolicy(gains={"mmfac": {"roll": {"rho1": 0.02}}})


def fly(env, action, steps=None):
    env.reset(seed=0)
    ret, n = 0.0, 0
    while True:
        _, r, term, trunc, info = env.step(action)
        ret, n = ret + r, n + 1
        if term or trunc or (steps is not None and n == steps):
            return ret, info


@pytest.mark.parametrize("case", [1, 2])
def test_gain_tuning_and_residual_at_zero_fly_their_base_gains(case):
    """The base of GainTuning's a = 0 and of Residual's controller is the env's gains=."""
    ref = morphenv.simulate(case=case, gains=TUNED).indices
    for env_id, dim in [("morphenv/GainTuning-v2", GAIN_TUNING_DIM), ("morphenv/Residual-v2", 3)]:
        env = gym.make(env_id, scenario="paper", case=case, gains=TUNED).unwrapped
        _, info = fly(env, np.zeros(dim))
        assert {k: info[k] for k in ref} == ref, env_id


def test_gain_tuning_does_not_compound_across_steps_or_resets():
    """Every action scales the base gains by name: the same action twice is the same gains, and
    an episode after a reset is the episode before it."""
    env = gym.make("morphenv/GainTuning-v2", scenario="paper", case=1).unwrapped
    a = np.full(GAIN_TUNING_DIM, 0.5)
    first = fly(env, a)
    second = fly(env, a)
    assert first == second
    sim_gains = env._core.config["gains"]
    assert sim_gains == GainSet.paper().table(), "the config's base gains are never changed"


def test_mmfac_policy_flies_a_gains_file_like_simulate():
    # The policy flies the attitude loop's gains; the env's rudder loop flies the file's rudder gains.
    env = gym.make("morphenv/Torque-v2", scenario="paper", case=1, gains=TUNED).unwrapped
    policy = MmfacPolicy(gains=TUNED)
    obs, _ = env.reset(seed=0)
    start = True
    while True:
        action, _ = policy.predict(obs, episode_start=start)
        start = False
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    ref = morphenv.simulate(case=1, gains=TUNED).indices
    assert info["termination"] == "none"
    for k in ref:
        assert info[k] == pytest.approx(ref[k], rel=1e-6), k


def test_score_takes_a_gains_file(tmp_path):
    from morphenv.policies import load_policy

    path = GainSet.from_overrides(TUNED, controller="mmfac").save(tmp_path / "tuned.json")
    loaded = load_policy(str(path))
    assert loaded.env_id == "morphenv/Torque-v2" and "tuned" in loaded.label
    assert loaded.policy.gains == gains.load(path)


def test_a_preset_name_wins_over_a_file_of_the_same_name(tmp_path, monkeypatch):
    """A preset is never shadowed by whatever file happens to sit in the working directory."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").write_text(json.dumps({"controller": "mmfac", "gains": TUNED}))
    assert gains.resolve("paper") == GainSet.paper()
    assert gains.resolve(str(tmp_path / "paper")).overrides() == TUNED, "a path still loads the file"


TUNED_PRESETS = {"tuned-mmfac-v0": "mmfac", "tuned-pd-mfac-v0": "pd-mfac"}


@pytest.mark.parametrize("name", sorted(TUNED_PRESETS))
def test_tuned_presets_ship_with_their_provenance(name):
    preset = gains.PRESETS[name]
    assert preset.controller == TUNED_PRESETS[name]
    p = preset.provenance
    assert p is not None
    assert p["command"][:2] == ["morphenv", "tune"] and p["controller"] == TUNED_PRESETS[name]
    assert p["commit"] and not p["commit"].endswith("+dirty"), "a preset comes from a committed tree"
    assert {"morphenv", "numpy", "cmaes", "optuna"} <= set(p["versions"])
    assert p["seed"] == 0 and p["episodes"] == p["budget"]
    assert p["wall_clock_s"] <= 600, "the default run takes at most 10 minutes"
    assert morphenv.simulate(case=1, controller=TUNED_PRESETS[name], gains=name).termination == "none"


@pytest.mark.parametrize("name", sorted(TUNED_PRESETS))
def test_tuned_presets_still_score_what_their_run_measured(name):
    """The validation score recorded when the preset was tuned, flown again: the plant, the
    controllers and the suite are unchanged (if this fails after a deliberate model change, the
    presets must be tuned again and shipped as -v1)."""
    preset = gains.PRESETS[name]
    res = morphenv.evaluate_gains(TUNED_PRESETS[name], [preset], preset.provenance["val_suite"])
    for k in ("ase", "atae", "tec"):
        assert res.index(k)[0].mean() == pytest.approx(preset.provenance["val"][k], rel=1e-12)


def test_a_preset_is_a_baseline_of_the_score():
    from morphenv import suites
    from morphenv.scoring import score_suites

    fast = {"n_resamples": 200}
    head = suites.get("test-v0").head(12)
    result = score_suites("tuned-mmfac-v0", [head], baselines=("mmfac", "tuned-pd-mfac-v0"), **fast)
    assert result["compared"] == ["mmfac", "tuned-pd-mfac-v0"]
    pd = morphenv.evaluate_gains("pd-mfac", ["tuned-pd-mfac-v0"], head)
    assert result["suites"][0]["scores"]["tuned-pd-mfac-v0"]["atae"]["mean"] == pytest.approx(pd.atae.mean(), rel=1e-12)
    itself = score_suites("tuned-mmfac-v0", [head], baselines=("tuned-mmfac-v0",), **fast)
    assert itself["compared"] == []
    with pytest.raises(ParameterError, match="unknown baseline 'tuned-lqr-v0'") as e:
        score_suites("mmfac", [head], baselines=("tuned-lqr-v0",))
    assert e.value.name == "baselines"
