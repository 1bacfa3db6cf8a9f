"""Independent pure-NumPy reference of the morphing-vehicle 6-DOF simulation.

This module is a second, deliberately plain implementation of
``docs/model.md`` (equations of motion, controllers, indices) with the
``paper-surrogate`` vehicle of ``docs/vehicle.md``.  It exists so the Rust
implementation can be checked against something written separately from the
same equations.  It depends on ``numpy`` and ``math`` only and can be imported
standalone by path, e.g.::

    import importlib.util
    spec = importlib.util.spec_from_file_location("numpy_reference", path)
    ref = importlib.util.module_from_spec(spec); spec.loader.exec_module(ref)

The vehicle numbers are a calibrated surrogate (the paper publishes no mass,
inertia or aerodynamic data): our assumption, not the paper's data.

Conventions
-----------
* State vector (SI, radians), in the order of ``STATE_NAMES``:
  ``V, alpha, beta, X, Y, Z, omega_x, omega_y, omega_z, gamma, psi, phi``.
  ``X, Y, Z`` are launch-frame position, ``Y`` up (altitude ``h = Y``).
* Euler angles: pitch ``phi`` (about z), yaw ``psi`` (about new y), roll
  ``gamma`` (about x1), z-y-x order from launch to body.
* Rudder deflections ``delta = (delta_x, delta_y, delta_z)`` in rad; moments
  ``(M_x, M_y, M_z)`` in N m.  Channels: pitch -> (phi, M_z, delta_z),
  yaw -> (psi, M_y, delta_y), roll -> (gamma, M_x, delta_x).

Inner loops use ``math`` on Python floats (much faster than per-element NumPy
for 12-element vectors); public functions return NumPy arrays.
"""

import math

import numpy as np

# --------------------------------------------------------------------------
# Constants
# --------------------------------------------------------------------------

# Aligned as a table: each value's unit in one column.
# fmt: off
STATE_NAMES = ("V", "alpha", "beta", "X", "Y", "Z",
               "omega_x", "omega_y", "omega_z", "gamma", "psi", "phi")
T_STEP = 0.01
N_STEPS = 3600

DEG = math.pi / 180.0

# US Standard Atmosphere 1976
R_STAR = 8.31432          # J / (mol K)
M0 = 28.9644e-3           # kg / mol
G0 = 9.80665              # m / s^2
R0 = 6356766.0            # m, effective earth radius for geopotential height
GAMMA_AIR = 1.4
P_SEA = 101325.0          # Pa
T_SEA = 288.15            # K

# paper-surrogate vehicle (docs/vehicle.md)
MASS = 1000.0             # kg
S_REF = 6.0               # m^2
L_REF = 3.0               # m
KAPPA = 200.0             # N m, torque limit of the attitude controllers
DELTA_MAX = 0.52          # rad, rudder deflection limit
# fmt: on


# --------------------------------------------------------------------------
# Atmosphere and gravity
# --------------------------------------------------------------------------

# Aligned as a table: each value's unit in one column.
# fmt: off
_LAYER_H = (0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0)   # geopotential m
_LAYER_L = (-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3)          # K / m
_GMR = G0 * M0 / R_STAR                                                   # K / m
# fmt: on


def _build_layers():
    """Base temperature and pressure of each layer, integrated from sea level."""
    tb, pb = [T_SEA], [P_SEA]
    for i in range(len(_LAYER_H) - 1):
        dh = _LAYER_H[i + 1] - _LAYER_H[i]
        lapse = _LAYER_L[i]
        t_top = tb[i] + lapse * dh
        if lapse == 0.0:
            p_top = pb[i] * math.exp(-_GMR * dh / tb[i])
        else:
            p_top = pb[i] * (tb[i] / t_top) ** (_GMR / lapse)
        tb.append(t_top)
        pb.append(p_top)
    return tuple(tb), tuple(pb)


_LAYER_T, _LAYER_P = _build_layers()


def _atmosphere(h):
    """(T, p, rho, a) at geometric altitude h [m]; float-only fast path.

    Below 0 m the first layer's law is extended downward; above 86 km the
    last layer's law is extended upward (the scenario stays within 45-55 km).
    """
    hg = R0 * h / (R0 + h)  # geopotential altitude
    i = 6
    while i > 0 and hg < _LAYER_H[i]:
        i -= 1
    lapse = _LAYER_L[i]
    dh = hg - _LAYER_H[i]
    tb = _LAYER_T[i]
    if lapse == 0.0:
        temp = tb
        p = _LAYER_P[i] * math.exp(-_GMR * dh / tb)
    else:
        temp = tb + lapse * dh
        p = _LAYER_P[i] * (tb / temp) ** (_GMR / lapse)
    rho = p * M0 / (R_STAR * temp)
    a = math.sqrt(GAMMA_AIR * R_STAR * temp / M0)
    return temp, p, rho, a


def us76(h):
    """(temperature K, pressure Pa, density kg/m^3, speed of sound m/s) at
    geometric altitude h [m], US Standard Atmosphere 1976, 0..86 km."""
    temp, p, rho, a = _atmosphere(float(h))
    return float(temp), float(p), float(rho), float(a)


def gravity(h):
    """Gravitational acceleration [m/s^2] at geometric altitude h [m]."""
    r = R0 / (R0 + float(h))
    return G0 * r * r


# --------------------------------------------------------------------------
# Scenario schedules
# --------------------------------------------------------------------------


def _smoothstep(x):
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


def span_ratio(t, case=1):
    """Span ratio xi = b/b0 of the paper scenario (same schedule both cases)."""
    t = float(t)
    if t < 10.0:
        return 1.0
    if t <= 13.0:
        return 1.0 + 0.5 * _smoothstep((t - 10.0) / 3.0)
    if t < 23.0:
        return 1.5
    if t <= 26.0:
        return 1.5 - 0.5 * _smoothstep((t - 23.0) / 3.0)
    return 1.0


def disturbance(t, case):
    """(d_Mx, d_My, d_Mz) [N m]: zero in case 1, paper eq. 43 in case 2."""
    if int(case) != 2:
        return 0.0, 0.0, 0.0
    f = 1.0 + math.sin(math.pi * float(t) / 2.0)
    return 1.5 * f, 10.0 * f, 10.0 * f


_REF_A = (10.0 * DEG, 0.0, 0.0)
_REF_C = (15.0 * DEG, 2.0 * DEG, 2.0 * DEG)


def desired_attitude(t):
    """(phi_ref, psi_ref, gamma_ref) [rad]: phase C (13-23 s) is (15, 2, 2) deg,
    all other phases (10, 0, 0) deg.  Onsets compare with a 1e-9 s tolerance."""
    t = float(t)
    if (t >= 13.0 - 1e-9) and (t < 23.0 - 1e-9):
        return _REF_C
    return _REF_A


# --------------------------------------------------------------------------
# Vehicle: inertia and aerodynamics
# --------------------------------------------------------------------------


def inertia(xi):
    """(J_x, J_y, J_z) [kg m^2] for span ratio xi."""
    xi2 = float(xi) * float(xi)
    return 30.0 + 20.0 * xi2, 1030.0 + 20.0 * xi2, 1000.0


def _moment_coeffs(V, alpha, beta, wx, wy, wz, xi, dx, dy, dz):
    """(C_l, C_n, C_m) of docs/vehicle.md (docs/model.md (7.5)-(7.7))."""
    e = (xi - 1.0) / 0.5
    k = L_REF / (2.0 * V)  # rate non-dimensionalisation
    c_m = -0.0006 * e + (-0.013 + 0.002 * e) * alpha - 0.3 * (1.0 + 0.3 * e) * wz * k - 0.0159 * dz
    c_n = (-0.0020 - 0.0006 * e) * beta - 0.3 * wy * k - 0.00487 * dy
    c_l = (-0.0010 - 0.0005 * e) * beta - 0.05 * xi * xi * wx * k - 0.0041 * dx
    return c_l, c_n, c_m


def _moments(s, xi, dx, dy, dz, dmx, dmy, dmz):
    V, alpha, beta = s[0], s[1], s[2]
    rho = _atmosphere(s[4])[2]
    qsl = 0.5 * rho * V * V * S_REF * L_REF
    c_l, c_n, c_m = _moment_coeffs(V, alpha, beta, s[6], s[7], s[8], xi, dx, dy, dz)
    return c_l * qsl + dmx, c_n * qsl + dmy, c_m * qsl + dmz


def aero_moments(state, xi, delta, dist):
    """Total body moments (M_x, M_y, M_z) [N m] including the disturbance."""
    s = [float(v) for v in state]
    mx, my, mz = _moments(s, float(xi), float(delta[0]), float(delta[1]), float(delta[2]), float(dist[0]), float(dist[1]), float(dist[2]))
    return float(mx), float(my), float(mz)


# --------------------------------------------------------------------------
# Equations of motion (docs/model.md sections 2-5, from docs/model.md#2-forces on)
# --------------------------------------------------------------------------


def _deriv(s, t, dx, dy, dz, case):
    """State derivative as a list of floats (fast path)."""
    V, al, be, _X, Y, _Z, wx, wy, wz, gam, psi, phi = s

    xi = span_ratio(t)
    e = (xi - 1.0) / 0.5
    xi2 = xi * xi
    jx = 30.0 + 20.0 * xi2
    jy = 1030.0 + 20.0 * xi2
    jz = 1000.0
    if case == 2:
        f = 1.0 + math.sin(math.pi * t / 2.0)
        dmx, dmy, dmz = 1.5 * f, 10.0 * f, 10.0 * f
    else:
        dmx = dmy = dmz = 0.0

    rho = _atmosphere(Y)[2]
    r = R0 / (R0 + Y)
    g = G0 * r * r
    q = 0.5 * rho * V * V
    qs = q * S_REF

    ca, sa = math.cos(al), math.sin(al)
    cb, sb = math.cos(be), math.sin(be)
    cphi, sphi = math.cos(phi), math.sin(phi)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    cgam, sgam = math.cos(gam), math.sin(gam)

    # forces in body axes (aerodynamic + gravity), section 2
    c_a = 0.035 + 0.15 * al * al + 0.01 * e
    c_n = 1.2 * (1.0 + 0.2 * e) * al
    c_z = -0.6 * be
    mg = MASS * g
    fx = -c_a * qs - mg * sphi * cpsi
    fy = c_n * qs - mg * (cphi * cgam + sphi * spsi * sgam)
    fz = c_z * qs - mg * (sphi * spsi * cgam - cphi * sgam)

    # translational dynamics, section 3
    dV = (fx * ca * cb - fy * sa * cb + fz * sb) / MASS
    dal = wz + math.tan(be) * (wy * sa - wx * ca) - (fy * ca + fx * sa) / (MASS * V * cb)
    dbe = wx * sa + wy * ca + (fz * cb - sb * (fx * ca - fy * sa)) / (MASS * V)

    # position: launch-frame velocity = DCM^T * V_b (equivalent to the
    # theta/sigma form of section 3)
    vx1 = V * ca * cb
    vy1 = -V * sa * cb
    vz1 = V * sb
    dX = cphi * cpsi * vx1 + (cphi * spsi * sgam - sphi * cgam) * vy1 + (cphi * spsi * cgam + sphi * sgam) * vz1
    dY = sphi * cpsi * vx1 + (sphi * spsi * sgam + cphi * cgam) * vy1 + (sphi * spsi * cgam - cphi * sgam) * vz1
    dZ = -spsi * vx1 + cpsi * sgam * vy1 + cpsi * cgam * vz1

    # rotational dynamics, section 4 (no dJ/dt term); moments (7.8)
    qsl = qs * L_REF
    c_l, c_nn, c_m = _moment_coeffs(V, al, be, wx, wy, wz, xi, dx, dy, dz)
    mx = c_l * qsl + dmx
    my = c_nn * qsl + dmy
    mz = c_m * qsl + dmz
    dwx = (mx - (jz - jy) * wz * wy) / jx
    dwy = (my - (jx - jz) * wx * wz) / jy
    dwz = (mz - (jy - jx) * wx * wy) / jz

    # attitude kinematics
    a_ = wy * sgam + wz * cgam
    dgam = wx + math.tan(psi) * a_
    dpsi = wy * cgam - wz * sgam
    dphi = a_ / cpsi

    return [dV, dal, dbe, dX, dY, dZ, dwx, dwy, dwz, dgam, dpsi, dphi]


def derivatives(state, t, delta, case=1):
    """d(state)/dt at time t with rudder deflections delta held."""
    s = [float(v) for v in state]
    return np.array(_deriv(s, float(t), float(delta[0]), float(delta[1]), float(delta[2]), int(case)))


def _rk4(s, t, dx, dy, dz, case, substeps):
    """Advance T_STEP with `substeps` classic RK4 substeps (list of floats)."""
    h = T_STEP / substeps
    n = len(s)
    for j in range(substeps):
        tj = t + j * h
        k1 = _deriv(s, tj, dx, dy, dz, case)
        s2 = [s[i] + 0.5 * h * k1[i] for i in range(n)]
        k2 = _deriv(s2, tj + 0.5 * h, dx, dy, dz, case)
        s3 = [s[i] + 0.5 * h * k2[i] for i in range(n)]
        k3 = _deriv(s3, tj + 0.5 * h, dx, dy, dz, case)
        s4 = [s[i] + h * k3[i] for i in range(n)]
        k4 = _deriv(s4, tj + h, dx, dy, dz, case)
        s = [s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(n)]
    return s


def rk4_step(state, t, delta, case=1, substeps=1):
    """State after T_STEP from time t, delta held, `substeps` RK4 substeps."""
    s = [float(v) for v in state]
    return np.array(_rk4(s, float(t), float(delta[0]), float(delta[1]), float(delta[2]), int(case), int(substeps)))


def initial_state():
    """Paper Table 2: V=3320 m/s, Y=45 km, alpha=2 deg, phi=psi=gamma=5 deg."""
    s = np.zeros(12)
    s[0] = 3320.0
    s[1] = 2.0 * DEG
    s[4] = 45000.0
    s[9] = s[10] = s[11] = 5.0 * DEG
    return s


def integrate_open_loop(deflections, case=1, substeps=1, state0=None):
    """Integrate with deflections[k] = (delta_x, delta_y, delta_z) held over
    [kT, (k+1)T].  Returns the (N+1, 12) state history, row 0 = state0."""
    d = np.asarray(deflections, dtype=float).reshape(-1, 3)
    s = [float(v) for v in (initial_state() if state0 is None else state0)]
    out = np.empty((d.shape[0] + 1, 12))
    out[0] = s
    case, substeps = int(case), int(substeps)
    for k in range(d.shape[0]):
        s = _rk4(s, k * T_STEP, float(d[k, 0]), float(d[k, 1]), float(d[k, 2]), case, substeps)
        out[k + 1] = s
    return out


def _euler_rates(s):
    wx, wy, wz, gam, psi = s[6], s[7], s[8], s[9], s[10]
    cg, sg = math.cos(gam), math.sin(gam)
    a_ = wy * sg + wz * cg
    return a_ / math.cos(psi), wy * cg - wz * sg, wx + math.tan(psi) * a_


def euler_rates(state):
    """(dphi/dt, dpsi/dt, dgamma/dt) from the body rates (section 5)."""
    r = _euler_rates([float(v) for v in state])
    return float(r[0]), float(r[1]), float(r[2])


# --------------------------------------------------------------------------
# Controllers (docs/model.md#11-controllers)
# --------------------------------------------------------------------------


def _clamp(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


def _sign(v):
    return (v > 0.0) - (v < 0.0)


class Mmfac:
    """MMFAC attitude controller of one channel (eqs. 16, 22-24).

    step(x1, x2, x1_ref_next, x2_ref_next) -> saturated torque u(k).
    """

    def __init__(self, eta, mu, rho1, rho2, lam, phi_init, eps=1e-10, kappa=KAPPA):
        self.eta, self.mu, self.rho1, self.rho2, self.lam = eta, mu, rho1, rho2, lam
        self.phi_init, self.eps, self.kappa = phi_init, eps, kappa
        self.phi_hat = phi_init
        self.u_prev = 0.0
        self.x2_prev = 0.0
        self.first = True

    def step(self, x1, x2, x1_ref_next, x2_ref_next=0.0):
        if self.first:
            self.first = False  # k = 1: no estimate update
        else:
            up = self.u_prev
            self.phi_hat += self.eta * up * (x2 - self.x2_prev - self.phi_hat * up) / (self.mu + up * up)
            if self.phi_hat <= self.eps:
                self.phi_hat = self.phi_init
        ph = self.phi_hat
        x2d = (x1_ref_next - x1) / T_STEP  # external loop
        u = ph * (self.rho1 * (x2d - x2) + self.rho2 * (x2_ref_next - x2)) / (self.lam + ph * ph)
        u = _clamp(u, -self.kappa, self.kappa)
        self.u_prev = u
        self.x2_prev = x2
        return u


class PdMfac:
    """PD-MFAC baseline of one channel (eqs. 9-10).

    step(y, y_ref_next) -> saturated torque u(k).
    """

    def __init__(self, eta1, mu1, rho, lam1, k_y, k_dy, xi_init, eps=1e-4, kappa=KAPPA):
        self.eta1, self.mu1, self.rho, self.lam1 = eta1, mu1, rho, lam1
        self.k_y, self.k_dy, self.xi_init = k_y, k_dy, xi_init
        self.eps, self.kappa = eps, kappa
        self.xi_hat = xi_init
        self.u_prev = 0.0  # u(k-1)
        self.u_prev2 = 0.0  # u(k-2)
        self.y_prev = 0.0
        self.dy_prev = 0.0
        self.first = True

    def step(self, y, y_ref_next):
        if self.first:
            self.first = False
            dy = 0.0
            self.dy_prev = 0.0
        else:
            dy = y - self.y_prev
            du1 = self.u_prev - self.u_prev2  # du(k-1) of the saturated u
            xi = self.xi_hat
            xi += self.eta1 * du1 * (dy - xi * du1) / (self.mu1 + du1 * du1)
            if abs(xi) <= self.eps or _sign(xi) != _sign(self.xi_init):
                xi = self.xi_init
            self.xi_hat = xi
        xi = self.xi_hat
        du = self.rho * xi * (y_ref_next - y) / (self.lam1 + xi * xi) - _sign(xi) * (self.k_y * dy + self.k_dy * (dy - self.dy_prev) / T_STEP)
        u = _clamp(self.u_prev + du, -self.kappa, self.kappa)
        self.u_prev2 = self.u_prev
        self.u_prev = u
        self.y_prev = y
        self.dy_prev = dy
        return u


class CfdlMfac:
    """Plain CFDL-MFAC (eqs. 5-7) with an optional clamp on u.

    step(y, y_ref_next) -> u(k).  du(k-1) is the change of the applied
    (clamped) input.
    """

    def __init__(self, eta, mu, rho, lam, phi_init, eps=1e-10, u_min=-math.inf, u_max=math.inf):
        self.eta, self.mu, self.rho, self.lam = eta, mu, rho, lam
        self.phi_init, self.eps = phi_init, eps
        self.u_min, self.u_max = u_min, u_max
        self.phi_hat = phi_init
        self.u_prev = 0.0
        self.u_prev2 = 0.0
        self.y_prev = 0.0
        self.first = True

    def step(self, y, y_ref_next):
        if self.first:
            self.first = False
        else:
            du1 = self.u_prev - self.u_prev2
            ph = self.phi_hat
            ph += self.eta * du1 * (y - self.y_prev - ph * du1) / (self.mu + du1 * du1)
            if abs(ph) <= self.eps or _sign(ph) != _sign(self.phi_init):
                ph = self.phi_init
            self.phi_hat = ph
        ph = self.phi_hat
        u = self.u_prev + self.rho * ph * (y_ref_next - y) / (self.lam + ph * ph)
        u = _clamp(u, self.u_min, self.u_max)
        self.u_prev2 = self.u_prev
        self.u_prev = u
        self.y_prev = y
        return u


class RudderMfac:
    """Rudder actuator loop of one channel (eqs. 25-28): a CFDL-MFAC on the
    torque error e_M = M_cmd - M_measured with reference 0, clamped deflection.

    step(M_measured, M_cmd) -> delta(k).
    """

    def __init__(self, eta2, mu2, rho3, lam2, phi_c_init, eps=1e-10, delta_max=DELTA_MAX):
        self._cfdl = CfdlMfac(eta2, mu2, rho3, lam2, phi_c_init, eps, -delta_max, delta_max)

    @property
    def phi_c(self):
        return self._cfdl.phi_hat

    def step(self, m_measured, m_cmd):
        return self._cfdl.step(m_cmd - m_measured, 0.0)


# Table 6.5 parameters, per channel (pitch, yaw, roll)
MMFAC_PARAMS = {
    "pitch": dict(eta=0.01, mu=1.0, rho1=0.01, rho2=0.8, lam=8e-11, phi_init=1e-5),
    "yaw": dict(eta=0.05, mu=1.0, rho1=0.01, rho2=0.9, lam=2e-11, phi_init=2e-5),
    "roll": dict(eta=0.05, mu=1.0, rho1=0.008, rho2=0.9, lam=1e-8, phi_init=2e-4),
}
RUDDER_PARAMS = {
    "pitch": dict(eta2=0.5, mu2=1.0, rho3=0.75, lam2=1.0, phi_c_init=3.1e3),
    "yaw": dict(eta2=0.5, mu2=1.0, rho3=0.5, lam2=1.0, phi_c_init=9.5e2),
    "roll": dict(eta2=0.5, mu2=1.0, rho3=0.5, lam2=1.0, phi_c_init=8e2),
}
PDMFAC_PARAMS = {
    "pitch": dict(eta1=0.5, mu1=1.0, rho=0.4, lam1=2e-7, k_y=5e4, k_dy=6.5e3, xi_init=3.5e-4),
    "yaw": dict(eta1=0.1, mu1=1.0, rho=0.9, lam1=5e-7, k_y=6.5e4, k_dy=8e3, xi_init=1.8e-3),
    "roll": dict(eta1=0.1, mu1=1.0, rho=0.9, lam1=1e-5, k_y=9e3, k_dy=8e2, xi_init=1.7e-2),
}


# --------------------------------------------------------------------------
# Closed loop of the paper scenario
# --------------------------------------------------------------------------

# Grouped by what the columns record (state, references, deflections, moments, vehicle).
# fmt: off
COLUMN_NAMES = ("t", "V", "alpha", "beta", "x", "y", "z",
                "omega_x", "omega_y", "omega_z", "gamma", "psi", "phi",
                "phi_ref", "psi_ref", "gamma_ref",
                "delta_x", "delta_y", "delta_z",
                "M_cmd_x", "M_cmd_y", "M_cmd_z",
                "M_x", "M_y", "M_z",
                "d_x", "d_y", "d_z",
                "span", "J_x", "J_y", "J_z", "q", "mach")
# fmt: on


def performance_indices(columns):
    """ASE, ATAE, TEC (paper eqs. 44-46) over the rows of `columns`."""
    ep = columns["phi_ref"] - columns["phi"]
    es = columns["psi_ref"] - columns["psi"]
    eg = columns["gamma_ref"] - columns["gamma"]
    i = np.arange(1, ep.size + 1, dtype=float)
    ase = float(np.mean(ep * ep + es * es + eg * eg))
    atae = float(np.mean(i * (np.abs(ep) + np.abs(es) + np.abs(eg))))
    tec = float(np.mean(np.abs(columns["delta_x"]) + np.abs(columns["delta_y"]) + np.abs(columns["delta_z"])))
    return {"ase": ase, "atae": atae, "tec": tec}


def simulate_paper(case=1, controller="mmfac", substeps=1, n_steps=N_STEPS):
    """Closed-loop paper scenario.  Returns {"columns": {name: array(N)},
    "indices": {"ase", "atae", "tec"}}."""
    case, substeps = int(case), int(substeps)
    controller = controller.lower().replace("-", "").replace("_", "")
    channels = ("pitch", "yaw", "roll")
    if controller == "mmfac":
        att = {c: Mmfac(**MMFAC_PARAMS[c]) for c in channels}
    elif controller == "pdmfac":
        att = {c: PdMfac(**PDMFAC_PARAMS[c]) for c in channels}
    else:
        raise ValueError(f"unknown controller {controller!r}")
    rud = {c: RudderMfac(**RUDDER_PARAMS[c]) for c in channels}

    rows = np.empty((n_steps, len(COLUMN_NAMES)))
    s = [float(v) for v in initial_state()]
    dx = dy = dz = 0.0  # delta(-1) = 0
    for k in range(n_steps):
        t = k * T_STEP
        t_next = (k + 1) * T_STEP
        phi, psi, gam = s[11], s[10], s[9]
        dphi, dpsi, dgam = _euler_rates(s)
        phi_r1, psi_r1, gam_r1 = desired_attitude(t_next)

        # attitude controller -> commanded torques
        if controller == "mmfac":
            mcz = att["pitch"].step(phi, dphi, phi_r1, 0.0)
            mcy = att["yaw"].step(psi, dpsi, psi_r1, 0.0)
            mcx = att["roll"].step(gam, dgam, gam_r1, 0.0)
        else:
            mcz = att["pitch"].step(phi, phi_r1)
            mcy = att["yaw"].step(psi, psi_r1)
            mcx = att["roll"].step(gam, gam_r1)

        # measured moment with the previous deflection, then the rudder loops
        xi = span_ratio(t)
        dmx, dmy, dmz = disturbance(t, case)
        mx, my, mz = _moments(s, xi, dx, dy, dz, dmx, dmy, dmz)
        dz = rud["pitch"].step(mz, mcz)
        dy = rud["yaw"].step(my, mcy)
        dx = rud["roll"].step(mx, mcx)

        # log row k (state s_k, deflection delta(k))
        mx, my, mz = _moments(s, xi, dx, dy, dz, dmx, dmy, dmz)
        jx, jy, jz = inertia(xi)
        _temp, _p, rho, a = _atmosphere(s[4])
        phi_r, psi_r, gam_r = desired_attitude(t)
        rows[k] = (t, *s, phi_r, psi_r, gam_r, dx, dy, dz, mcx, mcy, mcz, mx, my, mz, dmx, dmy, dmz, xi, jx, jy, jz, 0.5 * rho * s[0] * s[0], s[0] / a)

        s = _rk4(s, t, dx, dy, dz, case, substeps)

    columns = {name: rows[:, j].copy() for j, name in enumerate(COLUMN_NAMES)}
    return {"columns": columns, "indices": performance_indices(columns)}


# --------------------------------------------------------------------------
# Command-line summary
# --------------------------------------------------------------------------


def _main():
    import time

    print("US76 check (geometric altitude):")
    for h_km, rho_pub in ((0, 1.2250), (11, 0.36392), (20, 0.088035), (32, 0.013225), (45, 1.96628e-3), (71, 6.4211e-5)):
        temp, p, rho, a = us76(h_km * 1000.0)
        print(f"  {h_km:3d} km  T={temp:9.4f} K  p={p:12.5f} Pa  rho={rho:.6e}  (published {rho_pub:.5e}, rel {rho / rho_pub - 1:+.1e})  a={a:8.3f}")
    print()
    print(f"{'case':>4} {'controller':>10} {'sub':>3} {'ASE':>10} {'ATAE':>9} {'TEC':>8} {'time s':>7}")
    for substeps in (1, 10):
        for case in (1, 2):
            for ctrl in ("mmfac", "pdmfac"):
                t0 = time.perf_counter()
                res = simulate_paper(case, ctrl, substeps)
                dt = time.perf_counter() - t0
                ix = res["indices"]
                print(f"{case:>4} {ctrl:>10} {substeps:>3} {ix['ase']:10.6f} {ix['atae']:9.4f} {ix['tec']:8.5f} {dt:7.2f}")


if __name__ == "__main__":
    _main()
