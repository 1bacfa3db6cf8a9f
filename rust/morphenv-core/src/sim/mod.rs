//! The closed loop: measure, attitude controller per channel, rudder loop, integrate; and the
//! trajectory it records.
//!
//! Per control step `k` (time `t_k = k T`):
//! 1. the measurement of step `k` (sensor noise and delay applied) gives each channel's angle
//!    `x1` and Euler-angle rate `x2` (from the measured body rates, docs/model.md section 5);
//! 2. MMFAC or PD-MFAC per channel, against the reference at `t_{k+1}`, gives the torque command;
//! 3. the rudder loop turns the command into a deflection from the moment measured at `t_k` with
//!    the previous deflection still applied;
//! 4. the actuator responds and its deflection is held while the plant is integrated to `t_{k+1}`.
//!
//! Channel arrays are in body-axis order: `[roll (x), yaw (y), pitch (z)]`.
//!
//! Files: `config` (which controllers fly and their gains), `options` (a paper run's options), `trajectory` (the recorded rows),
//! `closed_loop` (the [`Simulation`] itself, and open-loop integration).

mod closed_loop;
mod config;
mod options;
mod trajectory;

pub use closed_loop::{Measurement, Simulation, TorqueInput, integrate_open_loop};
pub use config::{Actuation, AttitudeLaw, ControllerConfig};
pub use options::RunOptions;
pub use trajectory::{COLUMNS, Row, Trajectory};
