//! The rows a run records, stored column by column.

use std::mem::MaybeUninit;

use crate::dynamics::State;
use crate::indices::Indices;
use crate::scenario::Termination;

/// One trajectory row: the state at `t` and what acted over `[t, t + T]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Row {
    /// Time, s.
    pub t: f64,
    /// The true state at `t`, [`State`] order.
    pub state: State,
    /// `[gamma_ref, psi_ref, phi_ref]` at `t` (body-axis order), rad.
    pub reference: [f64; 3],
    /// Deflections applied over `[t, t + T]`, axis order, rad.
    pub deflection: [f64; 3],
    /// Attitude controller's torque commands, axis order, N m.
    pub torque_command: [f64; 3],
    /// Total moment acting at `t` with those deflections, N m.
    pub moment: [f64; 3],
    /// Disturbance torque at `t`, N m.
    pub disturbance: [f64; 3],
    /// Span ratio `xi` at `t`.
    pub span: f64,
    /// Principal inertias at `t`, kg m^2.
    pub inertia: [f64; 3],
    /// Dynamic pressure, Pa.
    pub dynamic_pressure: f64,
    /// Mach number at `t`.
    pub mach: f64,
    /// This step's contributions to the index sums: squared error, time-weighted |error|, |deflection|.
    pub contributions: (f64, f64, f64),
}

/// Column names of a trajectory, in order. SI units, radians.
pub const COLUMNS: [&str; COLUMN_COUNT] = [
    "t",
    "V",
    "alpha",
    "beta",
    "x",
    "y",
    "z",
    "omega_x",
    "omega_y",
    "omega_z",
    "gamma",
    "psi",
    "phi",
    "gamma_ref",
    "psi_ref",
    "phi_ref",
    "delta_x",
    "delta_y",
    "delta_z",
    "M_cmd_x",
    "M_cmd_y",
    "M_cmd_z",
    "M_x",
    "M_y",
    "M_z",
    "d_x",
    "d_y",
    "d_z",
    "span",
    "J_x",
    "J_y",
    "J_z",
    "q",
    "mach",
];

impl Row {
    /// The row's values in [`COLUMNS`] order.
    pub fn values(&self) -> [f64; COLUMN_COUNT] {
        let mut v = [0.0; COLUMN_COUNT];
        v[0] = self.t;
        v[1..13].copy_from_slice(&self.state);
        v[13..16].copy_from_slice(&self.reference);
        v[16..19].copy_from_slice(&self.deflection);
        v[19..22].copy_from_slice(&self.torque_command);
        v[22..25].copy_from_slice(&self.moment);
        v[25..28].copy_from_slice(&self.disturbance);
        v[28] = self.span;
        v[29..32].copy_from_slice(&self.inertia);
        v[32] = self.dynamic_pressure;
        v[33] = self.mach;
        v
    }
}

/// Rows recorded over a run, column-major in one buffer reserved for the whole run, so the
/// columns hand over to NumPy as one array without a transpose. The buffer is never zeroed (a
/// step writes one value per column into reserved memory), and being one block of about a
/// megabyte it is the allocator's to reuse from run to run: the same data as many separate
/// columns came back from the OS every run, a page fault per 4 kB.
///
/// Hence the `unsafe` below: the safe store (a zeroed `Vec<f64>`, each row written through
/// `chunks_exact_mut`) took 11 % more instructions over ten recorded paper runs (callgrind,
/// `profile_episode run10`: 103.0 M against 92.6 M), 8.1 M of them zeroing the buffer and
/// 2.4 M the checked writes.
#[derive(Debug, Default)]
pub struct Trajectory {
    /// `COLUMN_COUNT` runs of `capacity` slots; the first `rows` of each are written.
    data: Vec<MaybeUninit<f64>>,
    capacity: usize,
    rows: usize,
    /// The run's indices over its recorded steps.
    pub indices: Indices,
    /// Why the run ended ([`Termination::None`]: it ran all its steps).
    pub termination: Termination,
}

/// `COLUMNS.len()`.
const COLUMN_COUNT: usize = 34;

impl Trajectory {
    /// Room for `rows` rows, at most [`MAX_STEPS`](crate::scenario::MAX_STEPS) (a run's most),
    /// reserved up front; more rows grow the buffer.
    pub fn with_capacity(rows: usize) -> Self {
        let rows = rows.min(crate::scenario::MAX_STEPS);
        Trajectory {
            data: uninit(slots(rows)),
            capacity: rows,
            ..Default::default()
        }
    }

    #[inline]
    /// Appends `row`, growing the store when it is full.
    pub fn push(&mut self, row: &Row) {
        if self.rows == self.capacity {
            self.grow();
        }
        let (rows, capacity) = (self.rows, self.capacity);
        // Divided rather than multiplied, so that no product can wrap round and pass.
        assert!(rows < capacity && capacity <= self.data.len() / COLUMN_COUNT);
        let slots = self.data.as_mut_ptr();
        for (c, v) in row.values().into_iter().enumerate() {
            // SAFETY: `c < COLUMN_COUNT` and `rows < capacity <= data.len() / COLUMN_COUNT`, so
            // `c * capacity + rows < data.len()`: the slot is inside `data` (asserted above).
            // (Why not a plain index: it re-checked its bound and walked a chunk iterator for
            // each of the columns, a twentieth of a recorded step.)
            unsafe { (*slots.add(c * capacity + rows)).write(v) };
        }
        self.rows += 1;
    }

    fn grow(&mut self) {
        let capacity = self.capacity.checked_mul(2).expect("trajectory rows overflow usize").max(64);
        let mut data = uninit(slots(capacity));
        for c in 0..COLUMN_COUNT {
            data[c * capacity..c * capacity + self.rows].copy_from_slice(&self.data[c * self.capacity..c * self.capacity + self.rows]);
        }
        self.data = data;
        self.capacity = capacity;
    }

    /// Rows recorded.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// One column by name (see [`COLUMNS`]).
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let c = COLUMNS.iter().position(|n| *n == name)?;
        let written = &self.data[c * self.capacity..c * self.capacity + self.rows];
        // SAFETY: the first `rows` slots of every column have been written by `push`, and
        // `MaybeUninit<f64>` has the layout of `f64`.
        Some(unsafe { &*(written as *const [MaybeUninit<f64>] as *const [f64]) })
    }

    /// All values column after column: `COLUMNS.len()` runs of `rows()` values.
    pub fn into_column_major(mut self) -> Vec<f64> {
        if self.rows != self.capacity {
            for c in 1..COLUMN_COUNT {
                self.data
                    .copy_within(c * self.capacity..c * self.capacity + self.rows, c * self.rows);
            }
        }
        self.data.truncate(COLUMN_COUNT * self.rows);
        let mut data = std::mem::ManuallyDrop::new(self.data);
        // SAFETY: after the compaction every one of the `COLUMN_COUNT * rows` slots left holds a
        // written value, and `MaybeUninit<f64>` has the size and alignment of `f64`, so the
        // allocation is a valid `Vec<f64>` of the same length and capacity.
        unsafe { Vec::from_raw_parts(data.as_mut_ptr().cast::<f64>(), data.len(), data.capacity()) }
    }
}

/// The slots of `rows` rows.
fn slots(rows: usize) -> usize {
    rows.checked_mul(COLUMN_COUNT).expect("trajectory size overflows usize")
}

/// `n` unwritten slots, without touching them.
fn uninit(n: usize) -> Vec<MaybeUninit<f64>> {
    Box::new_uninit_slice(n).into_vec()
}

impl Clone for Trajectory {
    fn clone(&self) -> Self {
        let mut data = uninit(self.data.len());
        for c in 0..COLUMN_COUNT {
            let written = c * self.capacity..c * self.capacity + self.rows;
            data[written.clone()].copy_from_slice(&self.data[written]);
        }
        Trajectory { data, ..*self }
    }
}

impl PartialEq for Trajectory {
    fn eq(&self, other: &Self) -> bool {
        self.rows == other.rows
            && self.indices == other.indices
            && self.termination == other.termination
            && COLUMNS.iter().all(|n| self.column(n) == other.column(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectory_columns_survive_growth_and_early_end() {
        let mut traj = Trajectory::with_capacity(3);
        for k in 0..70 {
            traj.push(&Row {
                t: k as f64,
                span: 1.0 + k as f64,
                ..Row::default()
            });
        }
        assert_eq!(traj.rows(), 70);
        assert_eq!(traj.column("t").unwrap()[69], 69.0);
        assert_eq!(Trajectory::default().column("t"), Some(&[][..]));
        assert_eq!(traj.clone(), traj);
        let data = traj.into_column_major();
        assert_eq!(data.len(), 70 * COLUMNS.len());
        let span = COLUMNS.iter().position(|c| *c == "span").unwrap();
        assert_eq!(data[span * 70 + 5], 6.0);
        assert_eq!(data[70 - 1], 69.0);
    }
}
