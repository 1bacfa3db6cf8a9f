//! morphenv-core: a morphing vehicle's 6-DOF attitude dynamics, the paper's MFAC controller
//! family, its scenarios and performance indices. Pure Rust; the Python binding lives in
//! `rust/morphenv-python`.
//!
//! Modules, bottom up: [`channel`] (roll, yaw, pitch and a value per channel), [`atmosphere`]
//! (US76), [`vehicle`] (mass, inertia, coefficients),
//! [`dynamics`] (equations of motion, RK4), [`scenario`] (schedules, disturbances, sensors,
//! actuators, presets), `schedule` (those schedules a chunk of steps at a time), [`control`] (CFDL-MFAC, PD-MFAC, MMFAC, rudder loop), [`sim`] (the closed
//! loop and its trajectory), [`indices`] (ASE, ATAE, TEC), [`rng`] (a version-stable stream).

// Every public item says what it means (unit, valid range): CI denies this through clippy -D warnings.
#![warn(missing_docs)]
// Every `unsafe` block says, in a `// SAFETY:` comment, why it is sound.
#![deny(clippy::undocumented_unsafe_blocks)]

#[macro_use]
mod cpu;

pub mod atmosphere;
pub mod batch;
pub mod channel;
pub mod conditions;
pub mod control;
pub mod dynamics;
pub mod env;
pub mod error;
pub mod evaluate;
mod fingerprint;
pub mod gains;
pub mod indices;
mod pool;
pub mod randomize;
pub mod rng;
pub mod scenario;
mod schedule;
pub mod schema;
pub mod sim;
pub(crate) mod trig;
pub mod vehicle;

pub use error::{Error, Result};
