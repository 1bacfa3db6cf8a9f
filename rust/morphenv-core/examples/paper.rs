//! Runs the paper scenario (both cases, both controllers) and prints the indices and timing.
use morphenv_core::scenario::Scenario;
use morphenv_core::schema::Named;
use morphenv_core::sim::{AttitudeLaw, ControllerConfig, Simulation};

fn main() {
    let substeps: usize = std::env::args()
        .nth(1)
        .map_or(morphenv_core::scenario::DEFAULT_SUBSTEPS, |s| s.parse().unwrap());
    for case in [1, 2] {
        for law in [AttitudeLaw::PdMfac, AttitudeLaw::Mmfac] {
            let scenario = Scenario {
                substeps,
                ..Scenario::paper(case).unwrap()
            };
            let mut sim = Simulation::new(scenario, ControllerConfig::paper(law), 0).unwrap();
            let start = std::time::Instant::now();
            let traj = sim.run();
            let dt = start.elapsed();
            let i = traj.indices;
            println!(
                "case {case} {:8} ase {:.6e} atae {:.4} tec {:.5} rows {} {:?} {:.3} ms",
                law.name(),
                i.ase,
                i.atae,
                i.tec,
                traj.rows(),
                traj.termination,
                dt.as_secs_f64() * 1e3
            );
        }
    }
}
