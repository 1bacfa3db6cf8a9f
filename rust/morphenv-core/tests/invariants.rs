//! Conservation laws of the rotational dynamics (`docs/model.md#4-rotational-dynamics`).
//!
//! With aerodynamics, gravity and disturbances off the moment is zero, so Euler's equations
//! `J dw/dt = -w x (J w)` (constant `J`) conserve the rotational kinetic energy
//! `E = 1/2 sum J_i w_i^2` and the magnitude of the body-axis angular momentum `H = J w`.
//!
//! With a time-varying inertia the physical law is `d(J w)/dt + w x (J w) = M` in body axes, i.e.
//! `J dw/dt = M - w x (J w) - (dJ/dt) w`: the `-dJ/dt w` term is `PlantOptions::inertia_rate_term`.
//! With it on and `M = 0`, `dH/dt = -w x H`, so `|H|` is conserved, while
//! `dE/dt = w.(J dw/dt) + 1/2 w^T (dJ/dt) w = -1/2 w^T (dJ/dt) w` (the morphing mechanism does work).
//! With it off (the paper's model), `J dw/dt = -w x H`, so `dH/dt = (dJ/dt) w - w x H`, hence
//! `d|H|^2/dt = 2 sum J_i (dJ_i/dt) w_i^2` and `dE/dt = +1/2 w^T (dJ/dt) w`.
//!
//! Integration: control step T = 0.01 s with 10 RK4 substeps (h = 1e-3 s). At |w| <= 1 rad/s
//! the RK4 drift of E and |H| over 10 s is then ~1e-14 relative (measured; one substep gives
//! ~3e-11), so the 1e-9 asserted leaves room for roundoff while a wrong gyroscopic or dJ/dt sign
//! (an O(1) relative drift) fails at once.
//!
//! The attitude and the wind angles are not needed here and, with the body tumbling at up to
//! 1 rad/s, would run into the Euler-angle singularity at psi = 90 deg (or beta = 90 deg). With
//! aerodynamics and gravity off the body-rate equations do not depend on them, so they are reset
//! to their initial values after every control step; only `omega` carries over.

mod common;

use common::rel_err;
use morphenv_core::dynamics::{Plant, PlantOptions, StageInputs, State, idx};
use morphenv_core::rng::StableRng;
use morphenv_core::scenario::{MorphSegment, MorphingSchedule, RampShape};
use morphenv_core::vehicle::Vehicle;

const T: f64 = 0.01;
const SUBSTEPS: usize = 10;
const DURATION: f64 = 10.0;
const STEPS: usize = 1000; // DURATION / T
const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

fn free_plant(inertia_rate_term: bool) -> Plant {
    Plant {
        vehicle: Vehicle::paper_surrogate(),
        options: PlantOptions {
            aerodynamics: false,
            gravity: false,
            inertia_rate_term,
        },
    }
}

/// A state tumbling at `|w|` in [0.5, 1] rad/s, every component at least 0.1 |w| in magnitude.
fn tumbling_state(rng: &mut StableRng) -> State {
    let w = loop {
        let d = [rng.standard_normal(), rng.standard_normal(), rng.standard_normal()];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if d.iter().all(|x| x.abs() > 0.1 * n) {
            let m = rng.uniform_in(0.5, 1.0);
            break d.map(|x| m * x / n);
        }
    };
    let mut s = [0.0; 12];
    s[idx::V] = 3000.0;
    s[idx::Y] = 45_000.0;
    s[idx::OMEGA_X] = w[0];
    s[idx::OMEGA_Y] = w[1];
    s[idx::OMEGA_Z] = w[2];
    s
}

fn omega(s: &State) -> [f64; 3] {
    [s[idx::OMEGA_X], s[idx::OMEGA_Y], s[idx::OMEGA_Z]]
}

fn energy(j: [f64; 3], w: [f64; 3]) -> f64 {
    0.5 * (0..3).map(|i| j[i] * w[i] * w[i]).sum::<f64>()
}

fn momentum(j: [f64; 3], w: [f64; 3]) -> f64 {
    (0..3).map(|i| (j[i] * w[i]).powi(2)).sum::<f64>().sqrt()
}

/// Integrates `steps` control steps, resetting everything but `omega` after each one, and returns
/// `omega` at every step boundary (`steps + 1` samples).
fn rates_history(plant: &Plant, s0: &State, steps: usize, inputs: impl Fn(f64) -> StageInputs) -> Vec<[f64; 3]> {
    let mut s = *s0;
    let mut out = vec![omega(&s)];
    for k in 0..steps {
        let next = plant.rk4_step(&s, k as f64 * T, T, SUBSTEPS, [0.0; 3], &inputs);
        s = *s0;
        s[idx::OMEGA_X] = next[idx::OMEGA_X];
        s[idx::OMEGA_Y] = next[idx::OMEGA_Y];
        s[idx::OMEGA_Z] = next[idx::OMEGA_Z];
        out.push(omega(&s));
    }
    out
}

/// Composite Simpson's rule over equally spaced samples (an even number of intervals).
fn simpson(f: &[f64], h: f64) -> f64 {
    let n = f.len() - 1;
    assert!(n.is_multiple_of(2), "Simpson needs an even number of intervals");
    let mut sum = f[0] + f[n];
    for (i, v) in f.iter().enumerate().take(n).skip(1) {
        sum += if i % 2 == 1 { 4.0 * v } else { 2.0 * v };
    }
    sum * h / 3.0
}

#[test]
fn torque_free_rotation_conserves_energy_and_angular_momentum() {
    let plant = free_plant(false);
    for seed in SEEDS {
        let mut rng = StableRng::seed_from_u64(seed);
        let s0 = tumbling_state(&mut rng);
        let span = rng.uniform_in(1.0, 1.5);
        let j = plant.vehicle.inertia(span);
        let inputs = |_t: f64| StageInputs {
            span,
            span_rate: 0.0,
            disturbance: [0.0; 3],
        };
        let e0 = energy(j, omega(&s0));
        let h0 = momentum(j, omega(&s0));
        let history = rates_history(&plant, &s0, STEPS, inputs);
        let (mut worst_e, mut worst_h) = (0.0f64, 0.0f64);
        for w in &history {
            worst_e = worst_e.max(rel_err(energy(j, *w), e0, 0.0));
            worst_h = worst_h.max(rel_err(momentum(j, *w), h0, 0.0));
        }
        assert!(
            worst_e < 1e-9,
            "seed {seed}: kinetic energy drifts by {worst_e:e} relative over {DURATION} s"
        );
        assert!(worst_h < 1e-9, "seed {seed}: |H| drifts by {worst_h:e} relative over {DURATION} s");
        // The motion is a genuine tumble, not a spin about a principal axis.
        let w_end = history.last().unwrap();
        let turned = (0..3).map(|i| (w_end[i] - s0[idx::OMEGA_X + i]).abs()).fold(0.0, f64::max);
        assert!(turned > 1e-2, "seed {seed}: body rates barely changed ({turned:e})");
    }
}

/// Span 1 -> 1.5 over 1-4 s and 1.5 -> 1.1 over 6-8 s, smoothstep (continuous rate, so RK4 keeps
/// its order; ramp ends fall on step boundaries).
fn morphing() -> MorphingSchedule {
    MorphingSchedule {
        initial: 1.0,
        segments: vec![
            MorphSegment {
                onset: 1.0,
                duration: 3.0,
                target: 1.5,
                shape: RampShape::Smoothstep,
            },
            MorphSegment {
                onset: 6.0,
                duration: 2.0,
                target: 1.1,
                shape: RampShape::Smoothstep,
            },
        ],
    }
}

struct MorphingRun {
    /// `(J, dJ/dt, w)` at each step boundary.
    samples: Vec<([f64; 3], [f64; 3], [f64; 3])>,
}

fn morphing_run(plant: &Plant, s0: &State) -> MorphingRun {
    let schedule = morphing();
    let inputs = |t: f64| {
        let (span, span_rate) = schedule.at(t);
        StageInputs {
            span,
            span_rate,
            disturbance: [0.0; 3],
        }
    };
    let history = rates_history(plant, s0, STEPS, inputs);
    let samples = history
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let (span, rate) = schedule.at(k as f64 * T);
            (plant.vehicle.inertia(span), plant.vehicle.inertia_rate(span, rate), *w)
        })
        .collect();
    MorphingRun { samples }
}

#[test]
fn morphing_with_inertia_rate_term_conserves_angular_momentum_magnitude() {
    let plant = free_plant(true);
    for seed in SEEDS {
        let s0 = tumbling_state(&mut StableRng::seed_from_u64(100 + seed));
        let run = morphing_run(&plant, &s0);
        let (j0, _, w0) = run.samples[0];
        let h0 = momentum(j0, w0);
        let worst = run
            .samples
            .iter()
            .map(|(j, _, w)| rel_err(momentum(*j, *w), h0, 0.0))
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-9,
            "seed {seed}: |J w| drifts by {worst:e} relative with the -dJ/dt w term on"
        );
    }
}

#[test]
fn morphing_with_inertia_rate_term_energy_changes_by_minus_half_wt_jdot_w() {
    let plant = free_plant(true);
    for seed in SEEDS {
        let s0 = tumbling_state(&mut StableRng::seed_from_u64(100 + seed));
        let run = morphing_run(&plant, &s0);
        let power: Vec<f64> = run
            .samples
            .iter()
            .map(|(_, jd, w)| -0.5 * (0..3).map(|i| jd[i] * w[i] * w[i]).sum::<f64>())
            .collect();
        let (j0, _, w0) = run.samples[0];
        let (j1, _, w1) = *run.samples.last().unwrap();
        let e0 = energy(j0, w0);
        let change = energy(j1, w1) - e0;
        let predicted = simpson(&power, T);
        assert!(predicted.abs() > 1e-3 * e0, "seed {seed}: morphing should do work on the body");
        assert!(
            (change - predicted).abs() < 1e-8 * e0,
            "seed {seed}: energy change {change} vs -1/2 int w^T Jdot w = {predicted}"
        );
    }
}

#[test]
fn morphing_without_inertia_rate_term_drifts_angular_momentum_as_predicted() {
    let plant = free_plant(false);
    for seed in SEEDS {
        let s0 = tumbling_state(&mut StableRng::seed_from_u64(100 + seed));
        let run = morphing_run(&plant, &s0);
        // d|H|^2/dt = 2 sum J_i Jdot_i w_i^2 when the -dJ/dt w term is missing.
        let rate: Vec<f64> = run
            .samples
            .iter()
            .map(|(j, jd, w)| 2.0 * (0..3).map(|i| j[i] * jd[i] * w[i] * w[i]).sum::<f64>())
            .collect();
        let (j0, _, w0) = run.samples[0];
        let (j1, _, w1) = *run.samples.last().unwrap();
        let h0 = momentum(j0, w0);
        let h1 = momentum(j1, w1);
        // The largest excursion of |H| during the morphing.
        let excursion = run
            .samples
            .iter()
            .map(|(j, _, w)| rel_err(momentum(*j, *w), h0, 0.0))
            .fold(0.0, f64::max);
        assert!(
            excursion > 1e-3,
            "seed {seed}: |J w| should drift without the -dJ/dt w term, moved only {excursion:e}"
        );
        let predicted = simpson(&rate, T);
        assert!(
            (h1 * h1 - h0 * h0 - predicted).abs() < 1e-8 * h0 * h0,
            "seed {seed}: |H|^2 change {} vs 2 int sum J Jdot w^2 = {predicted}",
            h1 * h1 - h0 * h0
        );
        // And the energy now grows by +1/2 int w^T Jdot w.
        let power: Vec<f64> = run
            .samples
            .iter()
            .map(|(_, jd, w)| 0.5 * (0..3).map(|i| jd[i] * w[i] * w[i]).sum::<f64>())
            .collect();
        let e0 = energy(j0, w0);
        let change = energy(j1, w1) - e0;
        let predicted = simpson(&power, T);
        assert!(
            (change - predicted).abs() < 1e-8 * e0,
            "seed {seed}: energy change {change} vs +1/2 int w^T Jdot w = {predicted}"
        );
    }
}
