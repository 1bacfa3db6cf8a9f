//! The Euler-angle kinematics (5.1)-(5.3) of `docs/model.md#5-attitude-kinematics` (`dgamma/dt`,
//! `dpsi/dt`, `dphi/dt` as `Plant::evaluate` returns them) against an independent attitude
//! representation: the launch-to-body DCM `C` (rows = body axes in launch components, (1.2) of
//! `docs/model.md#1-conventions-frames-state-channels`), built from elementary rotations and
//! propagated with `dC/dt = -[w]x C` under a prescribed body-rate history `w(t)`.
//!
//! Both are integrated with classic RK4 at h = 1e-3 s over 5 s, so each carries a truncation
//! error ~1e-13 rad; the angles extracted from `C` must match the integrated Euler angles to
//! 1e-8 rad. Separately, 4th-order central differences (step 1e-3 s, truncation ~1e-12 rad/s)
//! of the DCM-extracted angles must match the kinematic rates to 1e-8 rad/s.

mod common;

use std::f64::consts::{PI, TAU};

use common::{angles, dcm, dcm_rate};
use morphenv_core::dynamics::{Plant, StageInputs, State, euler_rates, idx};
use morphenv_core::rng::StableRng;
use nalgebra::{Matrix3, Vector3};

const H: f64 = 1e-3;
const STEPS: usize = 5000;
const SEEDS: [u64; 6] = [11, 12, 13, 15, 16, 17];

/// A smooth prescribed body-rate history: `w_i(t) = b_i + a_i sin(f_i t + p_i)`, rad/s.
struct RateHistory {
    bias: [f64; 3],
    amplitude: [f64; 3],
    frequency: [f64; 3],
    phase: [f64; 3],
}

impl RateHistory {
    fn random(rng: &mut StableRng) -> Self {
        let mut r = |lo: f64, hi: f64| [0; 3].map(|_| rng.uniform_in(lo, hi));
        RateHistory {
            bias: r(-0.05, 0.05),
            amplitude: r(0.1, 0.4),
            frequency: r(0.5, 2.5),
            phase: r(0.0, TAU),
        }
    }

    fn at(&self, t: f64) -> [f64; 3] {
        [0, 1, 2].map(|i| self.bias[i] + self.amplitude[i] * (self.frequency[i] * t + self.phase[i]).sin())
    }
}

/// `(dphi, dpsi, dgamma)/dt` as the plant's right-hand side gives them at attitude
/// `(phi, psi, gamma)` and body rates `w`. The other state elements are an arbitrary flight
/// condition; they do not enter the kinematics.
fn plant_rates(plant: &Plant, att: [f64; 3], w: [f64; 3]) -> [f64; 3] {
    let mut s: State = [0.0; 12];
    s[idx::V] = 3000.0;
    s[idx::ALPHA] = 0.03;
    s[idx::BETA] = -0.01;
    s[idx::Y] = 45_000.0;
    s[idx::OMEGA_X] = w[0];
    s[idx::OMEGA_Y] = w[1];
    s[idx::OMEGA_Z] = w[2];
    s[idx::PHI] = att[0];
    s[idx::PSI] = att[1];
    s[idx::GAMMA] = att[2];
    let stage = StageInputs {
        span: 1.0,
        span_rate: 0.0,
        disturbance: [0.0; 3],
    };
    let d = plant.evaluate(&s, &stage, [0.0; 3]).derivative;
    [d[idx::PHI], d[idx::PSI], d[idx::GAMMA]]
}

/// Angle difference wrapped to (-pi, pi].
fn wrapped(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    if d > PI { d - TAU } else { d }
}

struct Run {
    /// DCM at every step boundary.
    dcm: Vec<Matrix3<f64>>,
    /// `(phi, psi, gamma)` integrated from the plant's kinematics at every step boundary.
    euler: Vec<[f64; 3]>,
}

fn run(plant: &Plant, history: &RateHistory, att0: [f64; 3]) -> Run {
    let rate_vec = |t: f64| Vector3::from(history.at(t));
    let mut c = dcm(att0[0], att0[1], att0[2]);
    let mut e = att0;
    let mut out = Run {
        dcm: vec![c],
        euler: vec![e],
    };
    let add = |x: [f64; 3], a: f64, d: [f64; 3]| [0, 1, 2].map(|i| x[i] + a * d[i]);
    for k in 0..STEPS {
        let t = k as f64 * H;
        let (w0, wm, w1) = (rate_vec(t), rate_vec(t + 0.5 * H), rate_vec(t + H));
        let k1 = dcm_rate(&c, &w0);
        let k2 = dcm_rate(&(c + k1 * (0.5 * H)), &wm);
        let k3 = dcm_rate(&(c + k2 * (0.5 * H)), &wm);
        let k4 = dcm_rate(&(c + k3 * H), &w1);
        c += (k1 + (k2 + k3) * 2.0 + k4) * (H / 6.0);

        let (w0, wm, w1) = (history.at(t), history.at(t + 0.5 * H), history.at(t + H));
        let k1 = plant_rates(plant, e, w0);
        let k2 = plant_rates(plant, add(e, 0.5 * H, k1), wm);
        let k3 = plant_rates(plant, add(e, 0.5 * H, k2), wm);
        let k4 = plant_rates(plant, add(e, H, k3), w1);
        e = [0, 1, 2].map(|i| e[i] + H / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]));

        out.dcm.push(c);
        out.euler.push(e);
    }
    out
}

fn random_case(seed: u64) -> (RateHistory, [f64; 3]) {
    let mut rng = StableRng::seed_from_u64(seed);
    let history = RateHistory::random(&mut rng);
    let att0 = [rng.uniform_in(-0.6, 0.6), rng.uniform_in(-0.5, 0.5), rng.uniform_in(-0.6, 0.6)];
    (history, att0)
}

#[test]
fn elementary_rotation_dcm_matches_the_table_of_the_docs() {
    // Guards the test's own reference: R_x(gamma) R_y(psi) R_z(phi) is the table (1.2) of docs/model.md.
    for seed in SEEDS {
        let mut rng = StableRng::seed_from_u64(seed);
        let [phi, psi, gam] = [0; 3].map(|_| rng.uniform_in(-1.2, 1.2));
        let (sf, cf) = phi.sin_cos();
        let (sp, cp) = psi.sin_cos();
        let (sg, cg) = gam.sin_cos();
        let table = Matrix3::new(
            cf * cp,
            sf * cp,
            -sp,
            cf * sp * sg - sf * cg,
            sf * sp * sg + cf * cg,
            cp * sg,
            cf * sp * cg + sf * sg,
            sf * sp * cg - cf * sg,
            cp * cg,
        );
        let c = dcm(phi, psi, gam);
        assert!((c - table).abs().max() < 1e-15, "seed {seed}");
        let (p, s, g) = angles(&c);
        assert!((p - phi).abs() < 1e-14 && (s - psi).abs() < 1e-14 && (g - gam).abs() < 1e-14);
    }
}

#[test]
fn euler_angle_kinematics_track_independently_propagated_dcm() {
    let plant = Plant::default();
    for seed in SEEDS {
        let (history, att0) = random_case(seed);
        let r = run(&plant, &history, att0);
        let mut max_psi = 0.0f64;
        let mut travel = 0.0f64;
        for (k, (c, e)) in r.dcm.iter().zip(&r.euler).enumerate() {
            let orth = (c.transpose() * c - Matrix3::identity()).abs().max();
            assert!(orth < 1e-12, "seed {seed}: reference DCM lost orthonormality ({orth:e})");
            let (phi, psi, gam) = angles(c);
            max_psi = max_psi.max(psi.abs());
            let err = [wrapped(e[0], phi), wrapped(e[1], psi), wrapped(e[2], gam)]
                .map(f64::abs)
                .into_iter()
                .fold(0.0, f64::max);
            travel = travel.max((e[0] - att0[0]).abs().max((e[2] - att0[2]).abs()));
            assert!(
                err < 1e-8,
                "seed {seed}, t = {}: Euler kinematics off the DCM by {err:e} rad",
                k as f64 * H
            );
        }
        assert!(max_psi < 1.3, "seed {seed}: test case too close to psi = 90 deg");
        assert!(travel > 0.1, "seed {seed}: attitude barely moved ({travel})");
    }
}

#[test]
fn kinematic_rates_match_central_differences_of_dcm_angles() {
    let plant = Plant::default();
    for seed in SEEDS {
        let (history, att0) = random_case(seed);
        let r = run(&plant, &history, att0);
        let ang = |k: usize| {
            let (p, s, g) = angles(&r.dcm[k]);
            [p, s, g]
        };
        for k in (250..=STEPS - 250).step_by(250) {
            let (m2, m1, p1, p2) = (ang(k - 2), ang(k - 1), ang(k + 1), ang(k + 2));
            let fd = [0, 1, 2].map(|i| (-wrapped(p2[i], m2[i]) + 8.0 * wrapped(p1[i], m1[i])) / (12.0 * H));
            let att = ang(k);
            let w = history.at(k as f64 * H);
            let rates = plant_rates(&plant, att, w);
            let public = euler_rates(att[2], att[1], w);
            for i in 0..3 {
                assert!(
                    (rates[i] - fd[i]).abs() < 1e-8,
                    "seed {seed}, t = {}, angle {i}: kinematic rate {} vs DCM finite difference {}",
                    k as f64 * H,
                    rates[i],
                    fd[i]
                );
                assert!(
                    (public[i] - rates[i]).abs() < 1e-14,
                    "dynamics::euler_rates disagrees with Plant::evaluate"
                );
            }
        }
    }
}
