//! Paper Case 2 MMFAC episodes through `Simulation::step`, for instruction counts:
//! `valgrind --tool=callgrind target/release/examples/profile_episode 10` (`run10` for the
//! recorded path: `Simulation::run` and the column-major hand-over `morphenv.simulate` makes;
//! `evaluate10` for the same episodes through `evaluate_gains` on one thread, what tuners call).
//!
//! `profile_episode check` instead runs one MMFAC and one PD-MFAC episode and prints a digest of
//! every row, so a speed-up can be checked to leave the results bit-identical.

use morphenv_core::schema::Named;
use std::hint::black_box;

use morphenv_core::scenario::Scenario;
use morphenv_core::sim::{AttitudeLaw, ControllerConfig, Simulation, TorqueInput};

fn simulation(law: AttitudeLaw) -> Simulation {
    Simulation::new(Scenario::paper(2).unwrap(), ControllerConfig::paper(law), 0).unwrap()
}

fn main() {
    let arg = std::env::args().nth(1).unwrap_or_default();
    if arg == "check" {
        for law in [AttitudeLaw::Mmfac, AttitudeLaw::PdMfac] {
            let mut sim = simulation(law);
            let mut digest = 0u64;
            while !sim.is_done() {
                for v in sim.step(TorqueInput::Controller).unwrap().values() {
                    digest = digest.rotate_left(5) ^ v.to_bits();
                }
            }
            println!("{}: {} steps, digest {digest:016x}", law.name(), sim.step_index());
        }
        return;
    }
    if let Some(n) = arg.strip_prefix("run") {
        // `run N`: the recorded path (`Simulation::run`, what `morphenv.simulate` calls).
        let mut sim = simulation(AttitudeLaw::Mmfac);
        for _ in 0..n.trim().parse().unwrap_or(10) {
            sim.reset(0);
            black_box(sim.run().into_column_major());
        }
        return;
    }
    if let Some(n) = arg.strip_prefix("evaluate") {
        // `evaluate N`: N copies of the episode in one `evaluate_gains` call, one thread.
        use morphenv_core::evaluate::{ScenarioRef, evaluate_gains};
        use morphenv_core::gains::GainSet;
        use morphenv_core::sim::RunOptions;
        let gains = vec![GainSet::paper(); n.trim().parse().unwrap_or(10)];
        let never = std::sync::atomic::AtomicBool::new(false);
        let paper = [ScenarioRef::Paper { case: 2, seed: 0 }];
        black_box(evaluate_gains(AttitudeLaw::Mmfac, &RunOptions::default(), &gains, &paper, 1, &never).unwrap());
        return;
    }
    let episodes: usize = arg.parse().unwrap_or(10);
    let mut sim = simulation(AttitudeLaw::Mmfac);
    for _ in 0..episodes {
        sim.reset(0);
        while !sim.is_done() {
            black_box(sim.step(TorqueInput::Controller).unwrap());
        }
    }
}
