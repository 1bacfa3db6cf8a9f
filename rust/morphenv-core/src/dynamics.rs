//! The 12-state 6-DOF equations of motion (`docs/model.md` sections 1-7, from
//! `docs/model.md#1-conventions-frames-state-channels` on) and their fixed-step RK4 integration
//! (`docs/model.md#9-integration`). Equation numbers `(n.m)` in the comments are that file's.
//!
//! State order: `V, alpha, beta, X, Y, Z, omega_x, omega_y, omega_z, gamma, psi, phi`
//! (m/s, rad, rad, m, m, m, rad/s x3, rad x3). `X, Y, Z` are launch-frame coordinates with `Y` up,
//! so the altitude is `Y`. Euler angles follow the z-y-x order pitch `phi`, yaw `psi`, roll `gamma`.

use crate::atmosphere::{Air, LocalAtmosphere, us76};
use crate::trig::{shifted_lanes, sin_cos, sin_cos_lanes};
use crate::vehicle::{AeroCoefficients, SpanTerms, Vehicle};

/// The 12-element state vector; see the module docs for the order and units.
pub type State = [f64; 12];

/// Indices into [`State`].
pub mod idx {
    pub const V: usize = 0;
    pub const ALPHA: usize = 1;
    pub const BETA: usize = 2;
    pub const X: usize = 3;
    pub const Y: usize = 4;
    pub const Z: usize = 5;
    pub const OMEGA_X: usize = 6;
    pub const OMEGA_Y: usize = 7;
    pub const OMEGA_Z: usize = 8;
    pub const GAMMA: usize = 9;
    pub const PSI: usize = 10;
    pub const PHI: usize = 11;
}

/// Names of the state elements, in order (the trajectory's column names).
pub const STATE_NAMES: [&str; 12] = [
    "V", "alpha", "beta", "x", "y", "z", "omega_x", "omega_y", "omega_z", "gamma", "psi", "phi",
];

/// Which physical effects the plant includes. The paper scenario uses the defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOptions {
    /// Aerodynamic forces and moments. Default `true`; `false` leaves only gravity and disturbances.
    pub aerodynamics: bool,
    /// Gravity. Default `true`.
    pub gravity: bool,
    /// The `-dJ/dt omega` term of a body whose inertia changes, which the paper's model omits.
    /// Default `false` (off in the paper scenario).
    pub inertia_rate_term: bool,
}

impl Default for PlantOptions {
    fn default() -> Self {
        PlantOptions {
            aerodynamics: true,
            gravity: true,
            inertia_rate_term: false,
        }
    }
}

/// What varies with time inside a control step; evaluated at every integrator stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageInputs {
    /// Span ratio `xi` (1 = State I).
    pub span: f64,
    /// `d xi / dt`, 1/s.
    pub span_rate: f64,
    /// Disturbance torques `(d_Mx, d_My, d_Mz)`, N m.
    pub disturbance: [f64; 3],
}

/// Where an integrator gets the time-varying inputs of one RK4 step.
pub trait StageSource {
    /// The inputs at `t0`, `t0 + h/2` and `t0 + h`.
    fn substep(&self, t0: f64, h: f64) -> [StageInputs; 3];
}

/// Any function of time is a stage source.
impl<F: Fn(f64) -> StageInputs> StageSource for F {
    #[inline]
    fn substep(&self, t0: f64, h: f64) -> [StageInputs; 3] {
        [self(t0), self(t0 + 0.5 * h), self(t0 + h)]
    }
}

/// Everything one evaluation of the right-hand side yields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// `d state / dt`.
    pub derivative: State,
    /// Total moment acting on the body (aerodynamic plus disturbance), `(M_x, M_y, M_z)`, N m.
    pub moment: [f64; 3],
    /// Principal inertias, kg m^2.
    pub inertia: [f64; 3],
    /// Dynamic pressure, Pa.
    pub dynamic_pressure: f64,
    /// Mach number.
    pub mach: f64,
}

/// The vehicle plus the effects switched on.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plant {
    pub vehicle: Vehicle,
    pub options: PlantOptions,
}

impl Plant {
    /// The right-hand side at state `s` with deflections `delta` (rad) held.
    #[inline]
    pub fn evaluate(&self, s: &State, stage: &StageInputs, delta: [f64; 3]) -> Evaluation {
        self.rhs(
            s,
            &AngleTrig::of(s),
            Air::at(s[idx::Y]),
            &self.vehicle.span_terms(stage.span),
            stage,
            delta,
        )
    }

    /// The right-hand side given the angles' sines and cosines, the air at `s` and the vehicle's
    /// terms at the stage's span ratio. Equation numbers are those of `docs/model.md`; `sa, ca`
    /// are the sine and cosine of `alpha`, `sb, cb` of `beta`, `sg, cg` of `gamma`, `sp, cp` of
    /// `psi`, `sf, cf` of `phi`.
    #[inline(always)]
    fn rhs(&self, s: &State, trig: &AngleTrig, air: Air, span: &SpanTerms, stage: &StageInputs, delta: [f64; 3]) -> Evaluation {
        let Air {
            density,
            speed_of_sound,
            gravity,
        } = air;
        let v = &self.vehicle;
        let speed = s[idx::V];
        let AngleTrig {
            sin: [sa, sb, sg, sp, sf],
            cos: [ca, cb, cg, cp, cf],
        } = *trig;
        let omega = [s[idx::OMEGA_X], s[idx::OMEGA_Y], s[idx::OMEGA_Z]];
        let [wx, wy, wz] = omega;

        // Launch-to-body direction cosines: rows are the body axes in launch components (1.2).
        // x1 = (cphi cpsi, sphi cpsi, -spsi)
        let x1 = [cf * cp, sf * cp, -sp];
        let (cf_sp, sf_sp) = (cf * sp, sf * sp);
        // y1 = (cphi spsi sgam - sphi cgam, sphi spsi sgam + cphi cgam, cpsi sgam)
        let y1 = [cf_sp.mul_add(sg, -(sf * cg)), sf_sp.mul_add(sg, cf * cg), cp * sg];
        // z1 = (cphi spsi cgam + sphi sgam, sphi spsi cgam - cphi sgam, cpsi cgam)
        let z1 = [cf_sp.mul_add(cg, sf * sg), sf_sp.mul_add(cg, -(cf * sg)), cp * cg];

        // Reciprocals once: a division costs several multiplications, and each is used twice or more.
        let inv_speed = 1.0 / speed;
        let inv_mass = 1.0 / v.mass;
        // Ma = V / a (2.1); q (2.1), the coefficients (7.2)-(7.7) and the moment (7.8) come from
        // `loads`, which the moment sensor shares.
        let mach = speed / speed_of_sound;
        let Loads {
            dynamic_pressure: q,
            coefficients,
            moment,
        } = self.loads(s, span, stage.disturbance, delta, density);
        let qs = q * v.reference_area;

        let mut force = [0.0; 3];
        if let Some(c) = coefficients {
            // F_aero = q S (-C_A, C_N, C_Z) (2.2)
            force = [-c.axial * qs, c.normal * qs, c.lateral * qs];
        }
        if self.options.gravity {
            // Weight (0, -m g, 0) in body axes: minus m g times the launch-y column of the DCM,
            // F_grav = -m g (sphi cpsi, sphi spsi sgam + cphi cgam, sphi spsi cgam - cphi sgam) (2.3);
            // F = F_aero + F_grav (2.4).
            let w = v.mass * gravity;
            force[0] = (-w).mul_add(x1[1], force[0]);
            force[1] = (-w).mul_add(y1[1], force[1]);
            force[2] = (-w).mul_add(z1[1], force[2]);
        }
        let [fx, fy, fz] = force;
        let inv_cb = 1.0 / cb;
        let inv_mass_speed = inv_mass * inv_speed;

        let mut d = [0.0; 12];
        // The force along the wind axes' x, in the body's symmetry plane: F_x ca - F_y sa.
        let f_plane = fx.mul_add(ca, -(fy * sa));
        // dV/dt = (F_x ca cb - F_y sa cb + F_z sb) / m (3.1)
        d[idx::V] = fz.mul_add(sb, f_plane * cb) * inv_mass;
        // dalpha/dt = w_z + tan b (w_y sa - w_x ca) - (F_y ca + F_x sa) / (m V cb) (3.2)
        d[idx::ALPHA] = (sb * inv_cb).mul_add(wy.mul_add(sa, -(wx * ca)), wz) - fy.mul_add(ca, fx * sa) * (inv_mass_speed * inv_cb);
        // dbeta/dt = w_x sa + w_y ca + (F_z cb - sb (F_x ca - F_y sa)) / (m V) (3.3)
        d[idx::BETA] = wx.mul_add(sa, wy * ca) + fz.mul_add(cb, -(sb * f_plane)) * inv_mass_speed;

        // Launch-frame velocity = DCM^T V_b with V_b = V (ca cb, -sa cb, sb) (1.3):
        // d(X, Y, Z)/dt = V (ca cb x1 - sa cb y1 + sb z1) (3.4).
        let vb = [speed * ca * cb, -speed * sa * cb, speed * sb];
        for i in 0..3 {
            d[idx::X + i] = z1[i].mul_add(vb[2], x1[i].mul_add(vb[0], y1[i] * vb[1]));
        }

        // J_x, J_y, J_z at the stage's span (6.2).
        let [jx, jy, jz] = span.inertia;
        // Euler's equations (4.1): J_x dw_x/dt = M_x - (J_z - J_y) w_y w_z, and cyclically.
        let mut torque = [
            (-(jz - jy) * wz).mul_add(wy, moment[0]),
            (-(jx - jz) * wx).mul_add(wz, moment[1]),
            (-(jy - jx) * wx).mul_add(wy, moment[2]),
        ];
        if self.options.inertia_rate_term {
            // - (dJ_i/dt) w_i (4.2), with dJ/dt from (6.3).
            let jd = v.inertia_rate(stage.span, stage.span_rate);
            for i in 0..3 {
                torque[i] -= jd[i] * omega[i];
            }
        }
        d[idx::OMEGA_X] = torque[0] / jx;
        d[idx::OMEGA_Y] = torque[1] / jy;
        d[idx::OMEGA_Z] = torque[2] / jz;

        // Euler-angle rates (5.1)-(5.3).
        let [phi_dot, psi_dot, gamma_dot] = euler_rates_trig(sg, cg, sp, cp, omega);
        d[idx::GAMMA] = gamma_dot;
        d[idx::PSI] = psi_dot;
        d[idx::PHI] = phi_dot;

        Evaluation {
            derivative: d,
            moment,
            inertia: [jx, jy, jz],
            dynamic_pressure: q,
            mach,
        }
    }

    with_x86_64_v3! {
        /// One control step of length `dt` as `substeps` classic RK4 steps, deflections held.
        /// `inputs` gives the time-varying inputs at each stage time. Runs compiled for
        /// x86-64-v3 where the CPU has it (see [`crate::cpu`]).
        #[inline]
        pub fn rk4_step(&self, s: &State, t: f64, dt: f64, substeps: usize, delta: [f64; 3], inputs: impl StageSource) -> State
            => Plant::rk4_step_body;
    }

    #[inline(always)]
    fn rk4_step_body(&self, s: &State, t: f64, dt: f64, substeps: usize, delta: [f64; 3], inputs: impl StageSource) -> State {
        let first = inputs.substep(t, dt / substeps as f64);
        let spans = first.map(|stage| self.vehicle.span_terms(stage.span));
        let base = us76(s[idx::Y]);
        let local = LocalAtmosphere::new(&base);
        self.rk4_step_with_trig(
            s,
            t,
            dt,
            substeps,
            delta,
            &first,
            [&spans[0], &spans[1], &spans[2]],
            &local,
            Air::from_us76(&base, s[idx::Y]),
            &AngleTrig::of(s),
            inputs,
        )
        .0
    }

    /// [`Plant::rk4_step`] for a step whose first substep's inputs, atmosphere and angle
    /// trigonometry the caller already has (the closed loop needs them to measure the moment and
    /// the Euler rates): the vehicle's terms at the first substep's three stage spans, `local`
    /// near the start, and `start_air` the air at the start itself. Also returns the evaluation
    /// at the start, which the trajectory records.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rk4_step_with_trig(
        &self,
        s: &State,
        t: f64,
        dt: f64,
        substeps: usize,
        delta: [f64; 3],
        first_inputs: &[StageInputs; 3],
        first_spans: [&SpanTerms; 3],
        local: &LocalAtmosphere,
        start_air: Air,
        trig: &AngleTrig,
        inputs: impl StageSource,
    ) -> (State, Evaluation) {
        let h = dt / substeps as f64;
        let mut x = *s;
        let first = self.rk4_substep(&mut x, h, delta, first_inputs, first_spans, local, start_air, *trig);
        if substeps > 1 {
            self.later_substeps(&mut x, t, h, substeps, delta, inputs);
        }
        (x, first)
    }

    with_x86_64_v3! {
        /// Substeps `1..substeps` of a control step, in place (compiled for x86-64-v3 where the
        /// CPU has it).
        // Out of line: the default is one substep, and a second copy of the RK4 stages inlined in
        // the hot function doubled its code.
        #[inline(never)]
        fn later_substeps(&self, x: &mut State, t: f64, h: f64, substeps: usize, delta: [f64; 3], inputs: impl StageSource) -> ()
            => Plant::later_substeps_body;
    }

    #[inline(always)]
    fn later_substeps_body(&self, x: &mut State, t: f64, h: f64, substeps: usize, delta: [f64; 3], inputs: impl StageSource) {
        for j in 1..substeps {
            let t0 = t + j as f64 * h;
            let trig = AngleTrig::of(x);
            let base = us76(x[idx::Y]);
            let air = Air::from_us76(&base, x[idx::Y]);
            let stages = inputs.substep(t0, h);
            let spans = stages.map(|stage| self.vehicle.span_terms(stage.span));
            let spans = [&spans[0], &spans[1], &spans[2]];
            self.rk4_substep(x, h, delta, &stages, spans, &LocalAtmosphere::new(&base), air, trig);
        }
    }

    /// One classic RK4 step of length `h`, in place, given the stage inputs, the air near the
    /// start and at it. The later stages reuse the start's
    /// trigonometry and air (angle addition and a density series, exact to rounding), which is
    /// most of a step's cost.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn rk4_substep(
        &self,
        x: &mut State,
        h: f64,
        delta: [f64; 3],
        inputs: &[StageInputs; 3],
        [start_span, mid_span, end_span]: [&SpanTerms; 3],
        local: &LocalAtmosphere,
        start_air: Air,
        trig1: AngleTrig,
    ) -> Evaluation {
        let [start, mid, end] = inputs;
        // k1 = f(x, t) (9.1)
        let e1 = self.rhs(x, &trig1, start_air, start_span, start, delta);
        let k1 = e1.derivative;
        // k2 = f(x + h/2 k1, t + h/2), k3 = f(x + h/2 k2, t + h/2), k4 = f(x + h k3, t + h) (9.1)
        let k2 = self.later_stage(x, &trig1, local, 0.5 * h, &k1, mid_span, mid, delta);
        let k3 = self.later_stage(x, &trig1, local, 0.5 * h, &k2, mid_span, mid, delta);
        let k4 = self.later_stage(x, &trig1, local, h, &k3, end_span, end, delta);
        // x(t + h) = x + h/6 (k1 + 2 k2 + 2 k3 + k4) (9.1)
        for i in 0..12 {
            x[i] = (h / 6.0).mul_add(2.0f64.mul_add(k2[i] + k3[i], k1[i]) + k4[i], x[i]);
        }
        e1
    }

    /// The derivative at `x + a k`, reusing the trigonometry and air at `x`.
    // Always inlined into the three stages: as a call it returned its state through memory.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn later_stage(
        &self,
        x: &State,
        trig: &AngleTrig,
        local: &LocalAtmosphere,
        a: f64,
        k: &State,
        span: &SpanTerms,
        inputs: &StageInputs,
        delta: [f64; 3],
    ) -> State {
        // The stage's state x + a k, its angles' sines and cosines by angle addition, and
        // rho (8.4) and g (8.6) at its altitude as series about the step's start.
        let xs = axpy(x, a, k);
        let trig = trig.advanced(&xs, a, k);
        let (density, gravity) = local.near(xs[idx::Y]);
        // The speed of sound only sets the Mach number, which the later stages do not report.
        let air = Air {
            density,
            speed_of_sound: f64::NAN,
            gravity,
        };
        self.rhs(&xs, &trig, air, span, inputs, delta).derivative
    }

    /// The total moment `(M_x, M_y, M_z)` at `s` with deflections `delta`: what a moment sensor reads
    /// (`docs/model.md` (7.8)).
    #[inline]
    pub fn moment(&self, s: &State, stage: &StageInputs, delta: [f64; 3]) -> [f64; 3] {
        self.moment_in(s, stage, delta, us76(s[idx::Y]).density)
    }

    /// [`Plant::moment`] with the air density at `s` given.
    #[inline(always)]
    pub fn moment_in(&self, s: &State, stage: &StageInputs, delta: [f64; 3], density: f64) -> [f64; 3] {
        self.moment_with(s, &self.vehicle.span_terms(stage.span), stage, delta, density)
    }

    /// [`Plant::moment_in`] with the vehicle's terms at the stage's span ratio given.
    #[inline(always)]
    pub(crate) fn moment_with(&self, s: &State, span: &SpanTerms, stage: &StageInputs, delta: [f64; 3], density: f64) -> [f64; 3] {
        self.loads(s, span, stage.disturbance, delta, density).moment
    }

    /// The dynamic pressure, the aerodynamic coefficients and the total moment at `s` with
    /// deflections `delta` held, air density `density` and disturbance torque `disturbance`.
    // The one computation of the moment: the integrator's stages, the recorded `M_*` columns and
    // the rudder loop's measured moment all come from here, so they agree to the last bit (two
    // copies once rounded differently).
    #[inline(always)]
    fn loads(&self, s: &State, span: &SpanTerms, disturbance: [f64; 3], delta: [f64; 3], density: f64) -> Loads {
        let v = &self.vehicle;
        let speed = s[idx::V];
        // q = rho V^2 / 2 (2.1)
        let q = 0.5 * density * speed * speed;
        let mut moment = disturbance;
        let mut coefficients = None;
        if self.options.aerodynamics {
            let qsl = q * v.reference_area * v.reference_length;
            // L / (2V), which makes the body rates non-dimensional (7.1)
            let rate_scale = 0.5 * v.reference_length * (1.0 / speed);
            let omega = [s[idx::OMEGA_X], s[idx::OMEGA_Y], s[idx::OMEGA_Z]];
            // C_A, C_N, C_Z, C_l, C_n, C_m (7.2)-(7.7)
            let c = v.coefficients_with(span, s[idx::ALPHA], s[idx::BETA], omega, rate_scale, delta);
            // M = q S L (C_l, C_n, C_m) + d (7.8)
            moment[0] = c.roll.mul_add(qsl, moment[0]);
            moment[1] = c.yaw.mul_add(qsl, moment[1]);
            moment[2] = c.pitch.mul_add(qsl, moment[2]);
            coefficients = Some(c);
        }
        Loads {
            dynamic_pressure: q,
            coefficients,
            moment,
        }
    }
}

/// What [`Plant::loads`] yields.
struct Loads {
    /// Pa.
    dynamic_pressure: f64,
    /// `None` when the aerodynamics are switched off.
    coefficients: Option<AeroCoefficients>,
    /// Total moment `(M_x, M_y, M_z)`, N m.
    moment: [f64; 3],
}

/// Sines and cosines of `alpha, beta, gamma, psi, phi`, lane by lane (the layout lets the
/// five evaluations share SIMD registers).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AngleTrig {
    sin: [f64; 5],
    cos: [f64; 5],
}

const ANGLES: [usize; 5] = [idx::ALPHA, idx::BETA, idx::GAMMA, idx::PSI, idx::PHI];

#[inline(always)]
fn angles(s: &State) -> [f64; 5] {
    let [a, b, c, d, e] = ANGLES;
    [s[a], s[b], s[c], s[d], s[e]]
}

impl AngleTrig {
    #[inline(always)]
    pub(crate) fn of(s: &State) -> Self {
        let (sin, cos) = sin_cos_lanes(angles(s));
        AngleTrig { sin, cos }
    }

    /// [`euler_rates`] at the state these are of, with body rates `omega`: the same values
    /// without the two `sin_cos`.
    #[inline(always)]
    pub(crate) fn euler_rates(&self, omega: [f64; 3]) -> [f64; 3] {
        euler_rates_trig(self.sin[2], self.cos[2], self.sin[3], self.cos[3], omega)
    }

    /// The trigonometry of `xs = x + a k`, from that of `x`.
    #[inline(always)]
    fn advanced(&self, xs: &State, a: f64, k: &State) -> Self {
        let step = angles(k).map(|ki| a * ki);
        let (sin, cos) = shifted_lanes(&self.sin, &self.cos, &angles(xs), &step);
        AngleTrig { sin, cos }
    }
}

#[inline(always)]
fn axpy(x: &State, a: f64, d: &State) -> State {
    let mut out = *x;
    for i in 0..12 {
        out[i] = a.mul_add(d[i], out[i]);
    }
    out
}

/// Euler-angle rates `(dphi/dt, dpsi/dt, dgamma/dt)` from body rates `omega` and the roll and yaw
/// angles: the kinematics (5.1)-(5.3) of `docs/model.md#5-attitude-kinematics`, which the
/// controllers use as `x2`.
#[inline(always)]
pub fn euler_rates(gamma: f64, psi: f64, omega: [f64; 3]) -> [f64; 3] {
    let (sg, cg) = sin_cos(gamma);
    let (sp, cp) = sin_cos(psi);
    euler_rates_trig(sg, cg, sp, cp, omega)
}

#[inline(always)]
fn euler_rates_trig(sg: f64, cg: f64, sp: f64, cp: f64, omega: [f64; 3]) -> [f64; 3] {
    let [wx, wy, wz] = omega;
    // w_y sgam + w_z cgam, shared by (5.1) and (5.3).
    let lateral = wy.mul_add(sg, wz * cg);
    let inv_cp = 1.0 / cp;
    // dphi/dt = (w_y sgam + w_z cgam) / cpsi (5.3), dpsi/dt = w_y cgam - w_z sgam (5.2),
    // dgamma/dt = w_x + tan psi (w_y sgam + w_z cgam) (5.1)
    [lateral * inv_cp, wy.mul_add(cg, -(wz * sg)), (sp * inv_cp).mul_add(lateral, wx)]
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::rng::StableRng;

    #[test]
    fn the_moment_sensor_reads_the_moment_the_integrator_applies_bit_for_bit() {
        let mut rng = StableRng::seed_from_u64(9);
        for aerodynamics in [true, false] {
            let plant = Plant {
                options: PlantOptions {
                    aerodynamics,
                    ..PlantOptions::default()
                },
                ..Plant::default()
            };
            for _ in 0..200 {
                let mut s = crate::scenario::paper_initial_state();
                s[idx::V] = rng.uniform_in(500.0, 4000.0);
                s[idx::Y] = rng.uniform_in(0.0, 80_000.0);
                for i in [idx::ALPHA, idx::BETA, idx::GAMMA, idx::PSI, idx::PHI] {
                    s[i] = rng.uniform_in(-0.6, 0.6);
                }
                for i in [idx::OMEGA_X, idx::OMEGA_Y, idx::OMEGA_Z] {
                    s[i] = rng.uniform_in(-2.0, 2.0);
                }
                let stage = StageInputs {
                    span: rng.uniform_in(1.0, 1.5),
                    span_rate: 0.0,
                    disturbance: [0; 3].map(|_| rng.uniform_in(-20.0, 20.0)),
                };
                let delta = [0; 3].map(|_| rng.uniform_in(-0.5, 0.5));
                let sensed = plant.moment(&s, &stage, delta);
                let applied = plant.evaluate(&s, &stage, delta).moment;
                assert_eq!(sensed.map(f64::to_bits), applied.map(f64::to_bits), "{s:?}");
            }
        }
    }
}
