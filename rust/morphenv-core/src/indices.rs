//! The paper's performance indices (eqs. 44-46), accumulated step by step.
//!
//! Step `i = 1..N` is the `i`-th control step (trajectory row `i - 1`): its attitude error is the
//! reference minus the attitude at the row's time, and its deflections are those applied over it,
//! so the indices can be recomputed from the trajectory's columns alone.

/// ASE, ATAE and TEC of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Indices {
    /// Average squared attitude error, rad^2.
    pub ase: f64,
    /// Average time-weighted absolute attitude error, rad (weighted by the step index).
    pub atae: f64,
    /// Average total absolute deflection ("energy consumption"), rad.
    pub tec: f64,
}

/// Running sums behind [`Indices`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IndexAccumulator {
    steps: u64,
    squared_error: f64,
    weighted_abs_error: f64,
    abs_deflection: f64,
}

impl IndexAccumulator {
    /// Adds one step: attitude error `(phi_e, psi_e, gamma_e)` and applied deflections, rad.
    /// Returns this step's contributions `(squared error, time-weighted |error|, |deflection|)`.
    #[inline]
    pub fn push(&mut self, error: [f64; 3], deflection: [f64; 3]) -> (f64, f64, f64) {
        self.steps += 1;
        let sq = error.iter().map(|e| e * e).sum::<f64>();
        let weighted = self.steps as f64 * error.iter().map(|e| e.abs()).sum::<f64>();
        let defl = deflection.iter().map(|d| d.abs()).sum::<f64>();
        self.squared_error += sq;
        self.weighted_abs_error += weighted;
        self.abs_deflection += defl;
        (sq, weighted, defl)
    }

    /// Steps pushed so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The indices over the steps pushed so far (zeros before the first).
    pub fn indices(&self) -> Indices {
        if self.steps == 0 {
            return Indices::default();
        }
        let n = self.steps as f64;
        Indices {
            ase: self.squared_error / n,
            atae: self.weighted_abs_error / n,
            tec: self.abs_deflection / n,
        }
    }
}
