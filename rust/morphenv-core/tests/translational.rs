//! The paper-form translational equations ((3.1)-(3.4) of `docs/model.md#3-translational-dynamics`:
//! `V, alpha, beta` and `X, Y, Z` from body-axis forces) against an independent formulation: the
//! launch-frame velocity `v_L` integrated from `dv_L/dt = C^T F_aero / m + (0, -g(h), 0)`, the
//! position from `dr/dt = v_L`, the launch-to-body DCM from `dC/dt = -[w]x C` and the body rates
//! from the vector form `J dw/dt = M - w x (J w)`. `V, alpha, beta` are recovered from
//! `v_b = C v_L = V (cos a cos b, -sin a cos b, sin b)`.
//!
//! What is shared with the plant: the aerodynamic coefficients (`Vehicle::coefficients`), the
//! atmosphere (`us76`, `gravity`) and the stage inputs. What is independent: every kinematic and
//! frame relation (no Euler angles, no wind-angle equations, no DCM formula from the plant).
//!
//! Both sides use classic RK4 at h = 1e-3 s (the plant as T = 0.01 s with 10 substeps), so each
//! carries a truncation error ~1e-13 relative; they must agree to 1e-8 relative over 1 s.

mod common;

use common::{angles, dcm, dcm_rate};
use morphenv_core::atmosphere::{gravity, us76};
use morphenv_core::dynamics::{Plant, StageInputs, State, idx};
use morphenv_core::rng::StableRng;
use morphenv_core::scenario::{MorphSegment, MorphingSchedule, RampShape, Scenario, paper_initial_state};
use nalgebra::{Matrix3, Vector3};

const T: f64 = 0.01;
const SUBSTEPS: usize = 10;
const H: f64 = T / SUBSTEPS as f64;
const STEPS: usize = 100; // 1 s
const DEFLECTIONS: [f64; 3] = [0.01, -0.02, 0.03];

/// The independent 18-element state.
#[derive(Clone, Copy)]
struct Rigid {
    v: Vector3<f64>,
    r: Vector3<f64>,
    c: Matrix3<f64>,
    w: Vector3<f64>,
}

impl Rigid {
    fn from_state(s: &State) -> Self {
        let c = dcm(s[idx::PHI], s[idx::PSI], s[idx::GAMMA]);
        let vb = body_velocity(s[idx::V], s[idx::ALPHA], s[idx::BETA]);
        Rigid {
            v: c.transpose() * vb,
            r: Vector3::new(s[idx::X], s[idx::Y], s[idx::Z]),
            c,
            w: Vector3::new(s[idx::OMEGA_X], s[idx::OMEGA_Y], s[idx::OMEGA_Z]),
        }
    }

    /// `(V, alpha, beta)` from the body-axis velocity.
    fn wind(&self) -> (f64, f64, f64) {
        let vb = self.c * self.v;
        let speed = vb.norm();
        (speed, (-vb.y).atan2(vb.x), (vb.z / speed).asin())
    }

    fn axpy(&self, a: f64, d: &Rigid) -> Rigid {
        Rigid {
            v: self.v + d.v * a,
            r: self.r + d.r * a,
            c: self.c + d.c * a,
            w: self.w + d.w * a,
        }
    }
}

fn body_velocity(speed: f64, alpha: f64, beta: f64) -> Vector3<f64> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    Vector3::new(speed * ca * cb, -speed * sa * cb, speed * sb)
}

/// Aerodynamic force and total moment in body axes.
fn loads(plant: &Plant, x: &Rigid, stage: &StageInputs, delta: [f64; 3]) -> (Vector3<f64>, Vector3<f64>) {
    let v = &plant.vehicle;
    let (speed, alpha, beta) = x.wind();
    let q = 0.5 * us76(x.r.y).density * speed * speed;
    let qs = q * v.reference_area;
    let qsl = qs * v.reference_length;
    let c = v.coefficients(alpha, beta, x.w.into(), speed, stage.span, delta);
    let force = Vector3::new(-c.axial * qs, c.normal * qs, c.lateral * qs);
    let moment = Vector3::new(c.roll * qsl, c.yaw * qsl, c.pitch * qsl) + Vector3::from(stage.disturbance);
    (force, moment)
}

fn rigid_rate(plant: &Plant, x: &Rigid, stage: &StageInputs, delta: [f64; 3]) -> Rigid {
    let m = plant.vehicle.mass;
    let (force, moment) = loads(plant, x, stage, delta);
    let j = Matrix3::from_diagonal(&Vector3::from(plant.vehicle.inertia(stage.span)));
    let h = j * x.w;
    let w_dot = j.try_inverse().unwrap() * (moment - x.w.cross(&h));
    Rigid {
        v: x.c.transpose() * force / m + Vector3::new(0.0, -gravity(x.r.y), 0.0),
        r: x.v,
        c: dcm_rate(&x.c, &x.w),
        w: w_dot,
    }
}

fn rigid_rk4(plant: &Plant, x: &Rigid, t: f64, delta: [f64; 3], inputs: &impl Fn(f64) -> StageInputs) -> Rigid {
    let k1 = rigid_rate(plant, x, &inputs(t), delta);
    let mid = inputs(t + 0.5 * H);
    let k2 = rigid_rate(plant, &x.axpy(0.5 * H, &k1), &mid, delta);
    let k3 = rigid_rate(plant, &x.axpy(0.5 * H, &k2), &mid, delta);
    let k4 = rigid_rate(plant, &x.axpy(H, &k3), &inputs(t + H), delta);
    Rigid {
        v: x.v + (k1.v + (k2.v + k3.v) * 2.0 + k4.v) * (H / 6.0),
        r: x.r + (k1.r + (k2.r + k3.r) * 2.0 + k4.r) * (H / 6.0),
        c: x.c + (k1.c + (k2.c + k3.c) * 2.0 + k4.c) * (H / 6.0),
        w: x.w + (k1.w + (k2.w + k3.w) * 2.0 + k4.w) * (H / 6.0),
    }
}

/// Runs both formulations side by side and checks them every control step.
fn compare(label: &str, scenario: &Scenario, s0: &State) {
    let plant = &scenario.plant;
    let inputs = |t: f64| scenario.stage_inputs(t);
    let mut s = *s0;
    let mut x = Rigid::from_state(s0);
    let mut moved = 0.0f64;
    for k in 0..STEPS {
        let t = k as f64 * T;
        s = plant.rk4_step(&s, t, T, SUBSTEPS, DEFLECTIONS, inputs);
        for j in 0..SUBSTEPS {
            x = rigid_rk4(plant, &x, t + j as f64 * H, DEFLECTIONS, &inputs);
        }
        let t1 = (k + 1) as f64 * T;
        let (speed, alpha, beta) = x.wind();
        let (phi, psi, gamma) = angles(&x.c);
        // Relative to the value, with a floor for quantities that pass through zero: 1e-2 rad for
        // angles, 1 rad/s for rates, the distance flown for positions.
        let distance = s0[idx::V] * t1;
        let checks = [
            ("V", s[idx::V], speed, 1.0),
            ("alpha", s[idx::ALPHA], alpha, 1e-2),
            ("beta", s[idx::BETA], beta, 1e-2),
            ("X", s[idx::X], x.r.x, distance),
            ("Y", s[idx::Y], x.r.y, distance),
            ("Z", s[idx::Z], x.r.z, distance),
            ("omega_x", s[idx::OMEGA_X], x.w.x, 1.0),
            ("omega_y", s[idx::OMEGA_Y], x.w.y, 1.0),
            ("omega_z", s[idx::OMEGA_Z], x.w.z, 1.0),
            ("phi", s[idx::PHI], phi, 1e-2),
            ("psi", s[idx::PSI], psi, 1e-2),
            ("gamma", s[idx::GAMMA], gamma, 1e-2),
        ];
        for (name, plant_value, reference, floor) in checks {
            let err = common::rel_err(plant_value, reference, floor);
            assert!(
                err < 1e-8,
                "{label}, t = {t1}: {name} = {plant_value} (plant) vs {reference} (launch-frame velocity), rel. error {err:e}"
            );
        }
        moved = moved
            .max((s[idx::ALPHA] - s0[idx::ALPHA]).abs())
            .max((s[idx::BETA] - s0[idx::BETA]).abs());
    }
    assert!(moved > 1e-4, "{label}: the wind angles barely moved ({moved:e})");
}

#[test]
fn paper_form_v_alpha_beta_match_launch_frame_velocity_from_paper_initial_state() {
    let scenario = Scenario::paper(1).unwrap();
    compare("paper case 1", &scenario, &paper_initial_state());
}

#[test]
fn paper_form_v_alpha_beta_match_launch_frame_velocity_while_morphing_and_disturbed() {
    let mut scenario = Scenario::paper(2).unwrap();
    scenario.morphing = MorphingSchedule {
        initial: 1.0,
        segments: vec![MorphSegment {
            onset: 0.0,
            duration: 1.0,
            target: 1.5,
            shape: RampShape::Smoothstep,
        }],
    };
    compare("morphing case 2", &scenario, &paper_initial_state());
}

fn random_state(rng: &mut StableRng) -> State {
    let mut s = paper_initial_state();
    s[idx::V] = rng.uniform_in(2500.0, 3500.0);
    s[idx::ALPHA] = rng.uniform_in(-0.1, 0.15);
    s[idx::BETA] = rng.uniform_in(-0.08, 0.08);
    s[idx::X] = rng.uniform_in(-1e4, 1e4);
    s[idx::Y] = rng.uniform_in(30_000.0, 60_000.0);
    s[idx::Z] = rng.uniform_in(-1e4, 1e4);
    for i in [idx::OMEGA_X, idx::OMEGA_Y, idx::OMEGA_Z] {
        s[i] = rng.uniform_in(-0.2, 0.2);
    }
    for i in [idx::GAMMA, idx::PSI, idx::PHI] {
        s[i] = rng.uniform_in(-0.5, 0.5);
    }
    s
}

#[test]
fn paper_form_v_alpha_beta_match_launch_frame_velocity_from_random_states() {
    let scenario = Scenario::paper(2).unwrap();
    for seed in [21, 22, 23] {
        let s0 = random_state(&mut StableRng::seed_from_u64(seed));
        compare(&format!("seed {seed}"), &scenario, &s0);
    }
}

/// Instantaneous check of the right-hand side: with `u = (V, alpha, beta)` a function of `v_b`,
/// `d v_b / dt = F_b / m + C g_L - w x v_b` (body-axis derivative of the inertial velocity), and
/// `dX/dt = C^T v_b`. No integration, so the tolerance is 1e-12 relative.
#[test]
fn wind_angle_and_position_rates_match_body_velocity_derivative() {
    let scenario = Scenario::paper(2).unwrap();
    let plant = &scenario.plant;
    for seed in 30..40 {
        let mut rng = StableRng::seed_from_u64(seed);
        let s = random_state(&mut rng);
        let delta = [0; 3].map(|_| rng.uniform_in(-0.2, 0.2));
        let stage = StageInputs {
            span: rng.uniform_in(1.0, 1.5),
            span_rate: 0.0,
            disturbance: [0.0; 3],
        };
        let d = plant.evaluate(&s, &stage, delta).derivative;

        let x = Rigid::from_state(&s);
        let (force, _) = loads(plant, &x, &stage, delta);
        let g_body = x.c * Vector3::new(0.0, -gravity(s[idx::Y]), 0.0);
        let vb = x.c * x.v;
        let vb_dot = force / plant.vehicle.mass + g_body - x.w.cross(&vb);
        let speed = vb.norm();
        let speed_dot = vb.dot(&vb_dot) / speed;
        let (u, v) = (vb.x, vb.y);
        let alpha_dot = (u * -vb_dot.y + v * vb_dot.x) / (u * u + v * v);
        let beta_dot = (vb_dot.z * speed - vb.z * speed_dot) / (speed * (u * u + v * v).sqrt());
        let position_dot = x.c.transpose() * vb;

        let checks = [
            ("dV/dt", d[idx::V], speed_dot, 1.0),
            ("dalpha/dt", d[idx::ALPHA], alpha_dot, 1e-2),
            ("dbeta/dt", d[idx::BETA], beta_dot, 1e-2),
            ("dX/dt", d[idx::X], position_dot.x, speed),
            ("dY/dt", d[idx::Y], position_dot.y, speed),
            ("dZ/dt", d[idx::Z], position_dot.z, speed),
        ];
        for (name, plant_value, reference, floor) in checks {
            let err = common::rel_err(plant_value, reference, floor);
            assert!(
                err < 1e-12,
                "seed {seed}: {name} = {plant_value} (plant) vs {reference} (body velocity), rel. error {err:e}"
            );
        }
    }
}
