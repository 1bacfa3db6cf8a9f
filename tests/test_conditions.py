"""Hidden conditions (``dispersion=``): drawn in the core from the scenario's seed, the same in
``simulate``, ``evaluate_gains`` and the envs, reported in ``info`` and refused by name when bad."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import morphenv
from morphenv import _core, conditions
from morphenv.errors import ParameterError

SEED = 2_000_000_003


def _fault(**fault):
    return {"effectiveness_fault": {"probability": 1.0, **fault}}


def test_the_quantities_and_their_ranges_are_the_run_options():
    run = morphenv.schema.fields("run option")
    for name in ("input_delay_steps", "delay_steps", "sensor_angle_std", "sensor_rate_std"):
        assert conditions.QUANTITIES[name]["valid"] in run[name]["valid"]
    bias = morphenv.schema.fields("sensor_bias")["roll"]
    assert conditions.QUANTITIES["sensor_bias.roll"]["valid"] == bias["valid"]
    assert conditions.QUANTITIES["input_delay_steps"]["integer"] and conditions.QUANTITIES["input_delay_steps"]["valid"] == f"[0, {_core.MAX_DELAY_STEPS}]"
    assert set(conditions.NAMES) == {"none", "default-v0"}


def test_none_changes_nothing_bit_for_bit():
    a = morphenv.simulate(scenario="random", seed=SEED)
    b = morphenv.simulate(scenario="random", seed=SEED, dispersion="none")
    assert a.indices == b.indices
    assert all(np.array_equal(a.columns[k], b.columns[k]) for k in a.columns)


def test_name_dict_and_files_fly_the_same(tmp_path):
    table = conditions.spec("default-v0")
    (tmp_path / "d.json").write_text(json.dumps(table))
    ref = morphenv.simulate(scenario="random", seed=SEED, dispersion="default-v0").indices
    assert ref != morphenv.simulate(scenario="random", seed=SEED).indices
    assert morphenv.simulate(scenario="random", seed=SEED, dispersion=table).indices == ref
    assert morphenv.simulate(scenario="random", seed=SEED, dispersion=tmp_path / "d.json").indices == ref
    (tmp_path / "d.toml").write_text('input_delay_steps = 4\n[effectiveness_fault]\nprobability = 1.0\nchannel = "pitch"\nfraction = 0.5\nonset = 10.0\n')
    toml = morphenv.simulate(scenario="random", seed=SEED, dispersion=str(tmp_path / "d.toml")).indices
    spec = {"input_delay_steps": 4, **_fault(channel="pitch", fraction=0.5, onset=10.0)}
    assert toml == morphenv.simulate(scenario="random", seed=SEED, dispersion=spec).indices


def test_draws_are_a_pure_function_of_the_seed():
    c = [_core.scenario_conditions(("random", 0, SEED + i), {"dispersion": "default-v0"}) for i in range(3)]
    assert c[0] == _core.scenario_conditions(("random", 0, SEED), {"dispersion": "default-v0"})
    assert c[0] != c[1] != c[2]
    assert _core.scenario_conditions(("random", 0, SEED), None) is None
    # a paper case draws from its noise seed
    assert _core.scenario_conditions(("paper", 2, 5), {"dispersion": "default-v0"}) != _core.scenario_conditions(("paper", 2, 6), {"dispersion": "default-v0"})


def test_the_env_flies_simulate_and_reports_the_conditions_in_info_only():
    env = gym.make("morphenv/Residual-v2", scenario="random", dispersion="default-v0")
    obs, info = env.reset(seed=SEED)
    assert info["conditions"] == _core.scenario_conditions(("random", 0, SEED), {"dispersion": "default-v0"})
    assert obs.shape == env.observation_space.shape
    done = False
    while not done:
        _, _, terminated, truncated, step_info = env.step(np.zeros(3, dtype=np.float32))
        done = terminated or truncated
    ref = morphenv.simulate(scenario="random", seed=SEED, dispersion="default-v0").indices
    for k in ("ase", "atae", "tec"):
        assert step_info[k] == ref[k], k
    # the next episode draws its own conditions, from its episode's seed
    _, info2 = env.reset()
    assert info2["conditions"] != info["conditions"]
    _, plain = gym.make("morphenv/Torque-v2").reset(seed=SEED)
    assert "conditions" not in plain


def test_vector_envs_report_the_conditions():
    from morphenv.envs import TorqueEnv
    from morphenv.sb3 import MorphVecEnv
    from morphenv.vector import MorphVectorEnv

    envs = MorphVectorEnv(TorqueEnv, num_envs=2, dispersion="default-v0")
    _, info = envs.reset(seed=SEED)
    assert info["_conditions"].all()
    assert info["conditions"][1] == _core.scenario_conditions(("random", 0, SEED + 1), {"dispersion": "default-v0"})
    venv = MorphVecEnv("morphenv/Torque-v2", n_envs=2, dispersion="default-v0")
    venv.seed(SEED)
    venv.reset()
    assert venv.reset_infos[0]["conditions"] == info["conditions"][0]


def test_a_fault_changes_nothing_before_its_onset():
    for actuator in ("mfac", "ideal"):
        plain = morphenv.simulate(scenario="random", seed=SEED, actuator=actuator)
        faulted = morphenv.simulate(scenario="random", seed=SEED, actuator=actuator, dispersion=_fault(channel="pitch", fraction=0.3, onset=12.0))
        k = 1200
        for col in plain.columns:
            assert np.array_equal(plain.columns[col][:k], faulted.columns[col][:k]), col
        assert not np.array_equal(plain.columns["phi"][k + 1 :], faulted.columns["phi"][k + 1 :])
    disturbed = morphenv.simulate(
        scenario="random", seed=SEED, dispersion={"disturbance_fault": {"probability": 1.0, "onset": 12.0, "torque": {"pitch": 5.0}, "scale": 2.0}}
    )
    base = morphenv.simulate(scenario="random", seed=SEED)
    assert np.array_equal(base.columns["d_z"][:1200], disturbed.columns["d_z"][:1200])
    after = disturbed.columns["d_z"][1200:]
    assert np.allclose(after, 2.0 * base.columns["d_z"][1200:] + 5.0, rtol=1e-12, atol=1e-9)


def test_an_env_episode_after_a_fault_starts_unfaulted():
    env = gym.make("morphenv/Residual-v2", scenario="paper", case=2, dispersion=_fault(channel="roll", fraction=0.3, onset=1.0))
    returns = []
    for _ in range(2):
        env.reset(seed=3)
        done, total = False, 0.0
        while not done:
            _, r, terminated, truncated, _ = env.step(np.zeros(3, dtype=np.float32))
            total += r
            done = terminated or truncated
        returns.append(total)
    assert returns[0] == returns[1]


@pytest.mark.parametrize(
    ("dispersion", "name"),
    [
        ({"wind_gust": 1.0}, "dispersion"),
        ("wild-v0", "dispersion"),
        ({"input_delay_steps": _core.MAX_DELAY_STEPS + 1}, "input_delay_steps"),
        ({"input_delay_steps": {"dist": "uniform", "low": 0, "high": _core.MAX_DELAY_STEPS + 1}}, "input_delay_steps.high"),
        ({"vehicle_scale.mass": {"dist": "normal", "sigma": 0.1}}, "vehicle_scale.mass.dist"),
        ({"sensor_angle_std": {"dist": "normal", "sigma": 0.1}}, "sensor_angle_std.dist"),
        (_fault(fraction=1.5, onset=1.0), "effectiveness_fault.fraction"),
        (_fault(fraction=0.0, onset=1.0), "effectiveness_fault.fraction"),
        (_fault(fraction=0.5, onset=1.0, channel="sideways"), "effectiveness_fault.channel"),
        (_fault(fraction=0.5, onset=40.0), "dispersion.effectiveness_fault.onset"),
        ({"disturbance_fault": {"probability": 1.0, "onset": 37.0}}, "dispersion.disturbance_fault.onset"),
    ],
)
def test_bad_dispersions_are_refused_by_name(dispersion, name):
    with pytest.raises(ParameterError, match=name.rsplit(".", 1)[-1]) as e:
        morphenv.simulate(scenario="random", seed=1, dispersion=dispersion)
    assert e.value.name == name, str(e.value)
    with pytest.raises(ParameterError, match=name.rsplit(".", 1)[-1]) as e:
        gym.make("morphenv/Torque-v2", dispersion=dispersion)
    assert e.value.name == name, str(e.value)


def test_an_onset_is_checked_against_the_episodes_length():
    with pytest.raises(ParameterError, match="onset") as e:
        morphenv.simulate(scenario="random", seed=1, steps=1000, dispersion="default-v0")
    assert e.value.name == "dispersion.effectiveness_fault.onset" and "[0, 10]" in str(e.value)
    with pytest.raises(ParameterError, match="onset") as e:
        gym.make("morphenv/Torque-v2", episode_steps=1000, dispersion="default-v0")
    assert e.value.name == "dispersion.effectiveness_fault.onset"


def test_randomized_vehicle_scales_are_deprecated():
    with pytest.warns(DeprecationWarning, match="dispersion="):
        gym.make("morphenv/Torque-v2", randomization={"vehicle_scale_min": {"mass": 0.9}, "vehicle_scale_max": {"mass": 1.1}})


def test_fault_gains_switch_at_the_first_onset_and_change_nothing_without_a_fault():
    fault = _fault(channel="pitch", fraction=0.5, onset=10.0)
    second = {"mmfac": {"pitch": {"rho1": 0.02}}}
    one = morphenv.simulate(scenario="random", seed=SEED, dispersion=fault)
    two = morphenv.simulate(scenario="random", seed=SEED, dispersion=fault, fault_gains=second)
    k = 1000  # the onset's step
    assert all(np.array_equal(one.columns[c][:k], two.columns[c][:k]) for c in one.columns)
    assert not np.array_equal(one.columns["M_cmd_z"][k : k + 1], two.columns["M_cmd_z"][k : k + 1])
    assert one.indices != two.indices
    # the same gains as a second piece, or any on a scenario without a fault: the same bits
    same = morphenv.simulate(scenario="random", seed=SEED, dispersion=fault, fault_gains="paper")
    assert all(np.array_equal(one.columns[c], same.columns[c]) for c in one.columns)
    plain = morphenv.simulate(scenario="random", seed=SEED)
    ignored = morphenv.simulate(scenario="random", seed=SEED, fault_gains=second)
    assert all(np.array_equal(plain.columns[c], ignored.columns[c]) for c in plain.columns)
    assert morphenv.simulate(scenario="random", seed=SEED, fault_gains=None).indices == plain.indices
    # evaluate_runs flies it per run, as simulate does
    ref = morphenv.suites.ScenarioRef("random", SEED)
    runs = morphenv.evaluation.evaluate_runs("mmfac", [(ref, {"dispersion": fault}), (ref, {"dispersion": fault, "fault_gains": second})])
    assert [runs.atae[0], runs.atae[1]] == [one.indices["atae"], two.indices["atae"]]


@pytest.mark.parametrize(
    ("fault_gains", "name"),
    [
        ({"mmfac": {"pitch": {"rho1": -1.0}}}, "fault_gains.mmfac.pitch.rho1"),
        ({"pd-mfac": {"pitch": {"k_y": 1.0}}}, "fault_gains.pd-mfac"),
        ("no-such-gains", "fault_gains"),
    ],
)
def test_bad_fault_gains_are_refused_by_name(fault_gains, name):
    with pytest.raises(ParameterError, match="fault_gains") as e:
        morphenv.simulate(scenario="random", seed=SEED, steps=10, fault_gains=fault_gains)
    assert e.value.name == name and str(e.value).startswith("fault_gains")
