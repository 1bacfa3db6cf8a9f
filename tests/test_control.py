"""The controller classes: API shape, agreement with the NumPy reference, bad input."""

import math
import re

import numpy as np
import pytest

from morphenv import control
from morphenv.errors import MorphenvError, ParameterError

CHANNELS = ("pitch", "yaw", "roll")

MMFAC_OK = dict(eta=0.01, mu=1.0, rho1=0.01, rho2=0.8, lam=8e-11, phi_init=1e-5)
PD_OK = dict(eta=0.5, mu=1.0, rho=0.4, lam=2e-7, k_y=5e4, k_dy=6.5e3, xi_init=3.5e-4)
CFDL_OK = dict(eta=0.5, mu=1.0, rho=0.5, lam=1.0, phi_init=2.0)
RUDDER_OK = dict(eta=0.5, mu=1.0, rho=0.75, lam=1.0, phi_init=3.1e3)


def test_api_shape():
    c = control.Mmfac(**MMFAC_OK, u_max=200.0, dt=0.01, eps=1e-10)
    u = c.step(0.1, 0.0, 0.2, 0.0)
    assert isinstance(u, float) and abs(u) <= 200.0
    assert c.phi_hat == 1e-5
    c.reset()
    p = control.PdMfac(**PD_OK, u_max=200.0, dt=0.01, eps=1e-4)
    assert isinstance(p.step(0.1, 0.2), float)
    f = control.CfdlMfac(**CFDL_OK, eps=1e-10, u_max=None)
    assert isinstance(f.step(0.1, 0.2), float)
    r = control.RudderMfac(**RUDDER_OK, eps=1e-10, delta_max=None)
    assert isinstance(r.step(10.0, 20.0), float)
    for ch in CHANNELS:
        control.Mmfac.paper(ch), control.PdMfac.paper(ch), control.RudderMfac.paper(ch)
    assert control.Mmfac.paper("yaw").params["lam"] == 2e-11
    assert control.PdMfac.paper("roll").params["eps"] == 1e-4


def _drive(ours, theirs, inputs):
    for args in inputs:
        a, b = ours.step(*args), theirs.step(*args)
        assert a == pytest.approx(b, rel=1e-12, abs=1e-300), args


@pytest.mark.parametrize("channel", CHANNELS)
def test_controllers_match_numpy_reference(ref, channel):
    rng = np.random.default_rng(3)
    angles = rng.normal(0.0, 0.05, size=(300, 4))
    _drive(control.Mmfac.paper(channel), ref.Mmfac(**ref.MMFAC_PARAMS[channel]), angles.tolist())
    _drive(control.PdMfac.paper(channel), ref.PdMfac(**ref.PDMFAC_PARAMS[channel]), angles[:, :2].tolist())
    torques = rng.normal(0.0, 50.0, size=(300, 2))
    _drive(control.RudderMfac.paper(channel), ref.RudderMfac(**ref.RUDDER_PARAMS[channel]), torques.tolist())
    p = ref.RUDDER_PARAMS[channel]
    _drive(
        control.CfdlMfac(eta=p["eta2"], mu=p["mu2"], rho=p["rho3"], lam=p["lam2"], phi_init=p["phi_c_init"]),
        ref.CfdlMfac(p["eta2"], p["mu2"], p["rho3"], p["lam2"], p["phi_c_init"]),
        torques.tolist(),
    )


def test_startup_rule_first_step_has_no_update():
    c = control.Mmfac.paper("pitch")
    c.step(0.0, 1.0, 0.0, 0.0)
    assert c.phi_hat == 1e-5  # no history at k = 1: no estimate update
    c.step(0.0, 0.9, 0.0, 0.0)  # u(1) = -200 N m slowed the rate: the estimate moves, stays positive
    assert c.phi_hat != 1e-5 and c.phi_hat > 0


def test_reset_returns_to_startup():
    c = control.PdMfac.paper("yaw")
    first = [c.step(0.01 * i, 0.2) for i in range(20)]
    c.reset()
    again = [c.step(0.01 * i, 0.2) for i in range(20)]
    assert first == again


BAD = [
    (control.Mmfac, MMFAC_OK, "eta", 0.0, "(0, 1]"),
    (control.Mmfac, MMFAC_OK, "eta", 1.5, "(0, 1]"),
    (control.Mmfac, MMFAC_OK, "mu", 0.0, "(0, inf)"),
    (control.Mmfac, MMFAC_OK, "lam", -1.0, "(0, inf)"),
    (control.Mmfac, MMFAC_OK, "u_max", 0.0, "(0, inf)"),
    (control.Mmfac, MMFAC_OK, "dt", 0.0, "(0, inf)"),
    (control.Mmfac, MMFAC_OK, "rho1", math.nan, "finite"),
    (control.Mmfac, MMFAC_OK, "rho2", math.inf, "finite"),
    (control.Mmfac, MMFAC_OK, "phi_init", -1e-5, "eps"),
    (control.PdMfac, PD_OK, "eta", -0.1, "(0, 1]"),
    (control.PdMfac, PD_OK, "mu", -1.0, "(0, inf)"),
    (control.PdMfac, PD_OK, "lam", 0.0, "(0, inf)"),
    (control.PdMfac, PD_OK, "u_max", -5.0, "(0, inf)"),
    (control.PdMfac, PD_OK, "dt", -0.01, "(0, inf)"),
    (control.PdMfac, PD_OK, "k_y", math.nan, "finite"),
    (control.PdMfac, PD_OK, "xi_init", 0.0, "xi_init"),
    (control.CfdlMfac, CFDL_OK, "eta", 2.0, "(0, 1]"),
    (control.CfdlMfac, CFDL_OK, "mu", 0.0, "(0, inf)"),
    (control.CfdlMfac, CFDL_OK, "lam", 0.0, "(0, inf)"),
    (control.CfdlMfac, CFDL_OK, "u_max", 0.0, "(0, inf]"),
    (control.RudderMfac, RUDDER_OK, "eta", 0.0, "(0, 1]"),
    (control.RudderMfac, RUDDER_OK, "lam", math.inf, "finite"),
    (control.RudderMfac, RUDDER_OK, "delta_max", -0.1, "(0, inf]"),
]


@pytest.mark.parametrize("cls,ok,name,value,valid", BAD, ids=[f"{b[0].__name__}-{b[2]}-{b[3]}" for b in BAD])
def test_bad_parameter_names_itself_and_its_range(cls, ok, name, value, valid):
    with pytest.raises(ValueError, match=re.escape(name)) as info:
        cls(**{**ok, name: value})
    assert isinstance(info.value, ParameterError) and isinstance(info.value, MorphenvError)
    msg = str(info.value)
    assert name in msg and valid in msg, msg


def test_unknown_channel_lists_choices():
    with pytest.raises(ValueError, match="roll, yaw, pitch"):
        control.Mmfac.paper("elevator")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_measurement_is_refused_and_state_unchanged(bad):
    twin_a, twin_b = control.Mmfac.paper("pitch"), control.Mmfac.paper("pitch")
    for c in (twin_a, twin_b):
        c.step(0.1, 0.0, 0.2, 0.0)
        c.step(0.11, 0.5, 0.2, 0.0)
    with pytest.raises(ValueError, match=r"^x2 = -?(NaN|inf) is not finite"):
        twin_a.step(0.12, bad, 0.2, 0.0)
    assert twin_a.phi_hat == twin_b.phi_hat
    assert twin_a.step(0.12, 0.7, 0.2, 0.0) == twin_b.step(0.12, 0.7, 0.2, 0.0)

    r_a, r_b = control.RudderMfac.paper("yaw"), control.RudderMfac.paper("yaw")
    for r in (r_a, r_b):
        r.step(1.0, 2.0)
    with pytest.raises(ValueError, match=r"^torque_cmd = -?(NaN|inf) is not finite"):
        r_a.step(1.0, bad)
    assert r_a.step(3.0, 5.0) == r_b.step(3.0, 5.0)

    p_a, p_b = control.PdMfac.paper("roll"), control.PdMfac.paper("roll")
    with pytest.raises(ValueError, match=r"^y = -?(NaN|inf) is not finite"):
        p_a.step(bad, 0.1)
    assert p_a.step(0.0, 0.1) == p_b.step(0.0, 0.1)


def test_wrong_types_raise_type_error_not_panic():
    with pytest.raises(TypeError, match="must be real number, not str"):
        control.Mmfac.paper("pitch").step("a", 0.0, 0.0, 0.0)
