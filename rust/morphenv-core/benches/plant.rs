//! Criterion benches: one plant step; one closed-loop paper episode (3600 steps, MMFAC plus the
//! rudder loop), with and without recording the trajectory; and the same episode through
//! `evaluate_gains` on one thread beside it (its per-episode cost against the raw episode's),
//! and a batch of 64 episodes on one and on two threads.
//!
//! `cargo bench -p morphenv-core --bench plant`

use morphenv_core::schema::Named;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use morphenv_core::scenario::Scenario;
use morphenv_core::sim::{AttitudeLaw, ControllerConfig, Simulation, TorqueInput};

fn plant_step(c: &mut Criterion) {
    let scenario = Scenario::paper(2).unwrap();
    let s0 = scenario.initial_state;
    let mut g = c.benchmark_group("plant");
    g.throughput(Throughput::Elements(1));
    g.bench_function("rk4_control_step", |b| {
        b.iter(|| scenario.advance(black_box(&s0), black_box(11.5), black_box([0.01, -0.02, 0.03])))
    });
    g.finish();
}

fn episode(c: &mut Criterion) {
    let mut g = c.benchmark_group("episode");
    g.throughput(Throughput::Elements(3600));
    g.sample_size(30);
    for law in [AttitudeLaw::Mmfac, AttitudeLaw::PdMfac] {
        let mut sim = Simulation::new(Scenario::paper(2).unwrap(), ControllerConfig::paper(law), 0).unwrap();
        g.bench_function(format!("paper_case2_{}_steps", law.name()), |b| {
            b.iter(|| {
                sim.reset(0);
                while !sim.is_done() {
                    black_box(sim.step(TorqueInput::Controller).unwrap());
                }
            })
        });
        g.bench_function(format!("paper_case2_{}_recorded", law.name()), |b| {
            b.iter(|| {
                sim.reset(0);
                black_box(sim.run().into_column_major())
            })
        });
    }
    g.finish();
}

/// `evaluate_gains` against the raw episode it runs: the same Case 2 MMFAC episode, one thread;
/// then 64 random episodes (32 scenarios x 2 gain sets) on one and on two threads.
fn evaluate(c: &mut Criterion) {
    use morphenv_core::evaluate::{ScenarioRef, evaluate_gains};
    use morphenv_core::gains::GainSet;
    use morphenv_core::sim::RunOptions;
    use std::sync::atomic::AtomicBool;

    let never = AtomicBool::new(false);
    let options = RunOptions::default();
    let mut g = c.benchmark_group("evaluate");
    g.sample_size(30);
    g.throughput(Throughput::Elements(3600));
    let mut sim = Simulation::new(Scenario::paper(2).unwrap(), ControllerConfig::paper(AttitudeLaw::Mmfac), 0).unwrap();
    g.bench_function("raw_episode_paper_case2_mmfac", |b| {
        b.iter(|| {
            sim.reset(0);
            while !sim.is_done() {
                black_box(sim.step(TorqueInput::Controller).unwrap());
            }
        })
    });
    let paper = [ScenarioRef::Paper { case: 2, seed: 0 }];
    g.bench_function("evaluate_gains_paper_case2_mmfac_1_thread", |b| {
        b.iter(|| black_box(evaluate_gains(AttitudeLaw::Mmfac, &options, &[GainSet::paper()], &paper, 1, &never).unwrap()))
    });
    let random: Vec<_> = (0..32).map(|i| ScenarioRef::Random { seed: 2_000_000_000 + i }).collect();
    let mut tuned = GainSet::paper();
    tuned.mmfac.roll.rho1 *= 2.0;
    g.throughput(Throughput::Elements(64));
    for threads in [1, 2] {
        g.bench_function(format!("evaluate_gains_64_random_episodes_{threads}_threads"), |b| {
            b.iter(|| {
                black_box(evaluate_gains(AttitudeLaw::Mmfac, &options, &[GainSet::paper(), tuned], &random, threads, &never).unwrap())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, plant_step, episode, evaluate);
criterion_main!(benches);
