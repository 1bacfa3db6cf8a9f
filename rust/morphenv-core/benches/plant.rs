//! Criterion benches: one plant step, and one closed-loop paper episode (3600 steps, MMFAC plus
//! the rudder loop), with and without recording the trajectory.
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

criterion_group!(benches, plant_step, episode);
criterion_main!(benches);
