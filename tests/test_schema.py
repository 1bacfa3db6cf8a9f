"""One home for every rule: the core's schemas are the defaults, ranges and docs that Python
shows, and one channel order (body axes x, y, z: roll, yaw, pitch) holds in every public API."""

import inspect
import math
import re

import gymnasium as gym
import numpy as np
import pytest

import morphenv
from morphenv import _core, schema
from morphenv.envs import V3_DEFAULTS, V3_KWARGS, GainTuningEnv, GainTuningEnvV3, ResidualEnv, ResidualEnvV3, TorqueEnv, TorqueEnvV3
from morphenv.errors import ParameterError
from morphenv.simulation import OVERRIDES

ENV_CLASSES = [TorqueEnv, GainTuningEnv, ResidualEnv, TorqueEnvV3, GainTuningEnvV3, ResidualEnvV3]


def test_every_schema_field_has_a_meaning_a_type_and_a_valid_range():
    for config, fields in _core.SCHEMAS.items():
        for f in fields:
            assert f["doc"] and f["type"] in ("float", "int", "bool", "str", "table"), (config, f)
            assert f["valid"], (config, f)
            if f["type"] == "table":
                assert f["table"] in _core.SCHEMAS, (config, f)


@pytest.mark.parametrize("cls", ENV_CLASSES, ids=lambda c: c.__name__)
def test_env_signatures_and_docstrings_agree_with_the_schema(cls):
    fields = schema.fields("env config")
    params = inspect.signature(cls).parameters
    assert list(params)[:2] == ["scenario", "case"]
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in params.values())
    doc = inspect.getdoc(cls)
    for name, p in params.items():
        if name not in fields:
            assert name in ("sensor_noise", "render_mode"), name
            continue
        f = fields[name]
        if p.default is not None:
            # A v3 env's own defaults differ from the core's (which are v2's) where V3_DEFAULTS says.
            v3 = cls.env_id.endswith("-v3")
            assert p.default == (V3_DEFAULTS.get(name, f["default"]) if v3 else f["default"]), name
        # The docstring's argument list is rendered from the schema: its line for the field
        # names the default, the valid range and the meaning.
        entry = " ".join(schema.field_line(f).split())
        assert entry in " ".join(doc.split()), name
    for section in ("Action space", "Observation space", "Reward", "Episode end", "Arguments", "Seeding", "Version history"):
        assert f"## {section}" in doc, section
    # and the other way round: every field of the core's env config is an argument of every env
    # that takes it (the kind-only ones of their own kind, the v3-only ones of v3)
    from morphenv.envs import KIND_KWARGS

    others = {k for kind, names in KIND_KWARGS.items() if kind != cls.kind for k in names}
    if not cls.env_id.endswith("-v3"):
        others |= set(V3_KWARGS)
    missing = set(fields) - set(params) - others - {"kind"}
    assert not missing, missing


def test_simulate_overrides_are_the_run_options_schema():
    fields = schema.fields("run option")
    assert set(OVERRIDES) == set(fields) | {"sensor_noise"}
    for name, f in fields.items():
        if name != "gains":
            assert OVERRIDES[name] == schema.field_line(f), name
    # the docs a user reads show the same ranges the core enforces
    with pytest.raises(ParameterError, match="delay_steps") as info:
        morphenv.simulate(delay_steps=10**6)
    assert info.value.valid in fields["delay_steps"]["valid"]


def test_defaults_come_from_the_core():
    d = schema.defaults("run option")
    assert d["steps"] == 3600 and d["substeps"] == _core.DEFAULT_SUBSTEPS
    assert d["rudder_rate_limit"] == math.inf
    assert schema.defaults("env config")["decision_interval"] == 10
    assert morphenv.envs.RANDOMIZATION_DEFAULTS == schema.defaults("randomization")


def test_parameter_errors_carry_the_name_and_the_valid_range():
    with pytest.raises(ParameterError, match="rudder_limit") as info:
        morphenv.simulate(rudder_limit=2.0)
    assert (info.value.name, info.value.valid) == ("rudder_limit", "(0, 1]")
    with pytest.raises(ParameterError, match=re.escape("randomization.speed_min")) as info:
        gym.make("morphenv/Torque-v2", randomization={"speed_min": -1.0})
    assert info.value.name == "randomization.speed_min"


@pytest.mark.parametrize("value", [True, "3", 2.5, [3]])
def test_one_rule_for_wrong_types(value):
    """bool is never a number, a string never a number, a float never an integer."""
    with pytest.raises(ParameterError, match="delay_steps"):
        gym.make("morphenv/Torque-v2", delay_steps=value)
    with pytest.raises(ParameterError, match="delay_steps"):
        morphenv.simulate(delay_steps=value)


def test_stepping_before_reset_is_a_state_error_not_a_parameter_error():
    env = TorqueEnv()
    with pytest.raises(morphenv.errors.StateError, match="reset"):
        env.step(np.zeros(3))
    assert not issubclass(morphenv.errors.StateError, ValueError)


# ---------------------------------------------------------------------------------------------
# one channel order


def test_names_are_in_body_axis_order_everywhere():
    order = ["roll", "yaw", "pitch"]
    assert list(_core.CHANNELS) == order
    obs = list(_core.OBS_NAMES)
    for prefix in ("error", "rate", "ref_rate", "torque", "deflection"):
        assert [n for n in obs if n.startswith(prefix + "_") and n.count("_") == prefix.count("_") + 1] == [f"{prefix}_{c}" for c in order], prefix
    assert TorqueEnv().action_names == [f"torque_{c}" for c in order]
    assert ResidualEnv().action_names == [f"residual_{c}" for c in order]
    per_channel = len(_core.GAIN_TUNING_SPANS)
    assert [n.split("_")[0] for n in GainTuningEnv().action_names[::per_channel]] == order
    columns = list(morphenv.COLUMNS)
    for group in (["gamma", "psi", "phi"], ["gamma_ref", "psi_ref", "phi_ref"], ["delta_x", "delta_y", "delta_z"], ["M_cmd_x", "M_cmd_y", "M_cmd_z"]):
        idx = [columns.index(c) for c in group]
        assert idx == sorted(idx) and idx[-1] - idx[0] == 2, group
    assert list(morphenv.gains.GainSet.paper()["mmfac"]) == order


def test_an_action_on_one_channel_shows_up_in_that_channel_of_the_observation():
    """Regression: Torque-v0's action[0] (roll) showed up in obs[13], the observation's roll slot."""
    for c, name in enumerate(("roll", "yaw", "pitch")):
        env = TorqueEnv(scenario="paper", actuator="ideal")
        env.reset(seed=0)
        action = np.zeros(3)
        action[c] = 1.0
        obs, *_ = env.step(action)
        torque = obs[11:14]
        assert np.argmax(np.abs(torque)) == c and torque[c] == 1.0, (name, torque)
        assert morphenv.envs.OBS_NAMES[11 + c] == f"torque_{name}"


def test_references_and_errors_are_in_the_same_order_as_the_attitude():
    traj = morphenv.simulate(case=1, steps=2)
    env = TorqueEnv(scenario="paper")
    obs, _ = env.reset(seed=0)
    for c, (angle, ref) in enumerate([("gamma", "gamma_ref"), ("psi", "psi_ref"), ("phi", "phi_ref")]):
        # the first observation's error is the next reference minus the angle, channel by channel
        assert obs[c] == pytest.approx((traj[ref][1] - traj[angle][0]) / 0.1, rel=1e-6), angle


def test_the_vehicles_nominal_data_is_a_schema_too():
    vehicle = schema.fields("vehicle")
    assert vehicle["mass"]["default"] == 1000.0 and vehicle["mass"]["unit"] == "kg"
    assert vehicle["span_max"]["valid"] == "(1, inf)"
    assert all(f["doc"] and f["unit"] for f in vehicle.values())


def test_a_parameter_error_pickles_with_its_name_and_range():
    """A refusal raised on a worker process (Ray, multiprocessing) keeps what it names."""
    import pickle

    from morphenv.errors import UnknownArgumentError

    for cls in (ParameterError, UnknownArgumentError):
        e = pickle.loads(pickle.dumps(cls("eta = 2 is out of range", name="eta", valid="(0, 1]")))
        assert type(e) is cls and str(e) == "eta = 2 is out of range" and (e.name, e.valid) == ("eta", "(0, 1]")
