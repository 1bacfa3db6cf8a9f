//! The reward (see [`crate::env`]): its weights and scales as a documented schema, and the
//! bounded reward of a control step that does not crash.

use crate::error::{Error, Result};
use crate::schema::Valid;

crate::config_struct! {
    /// The reward's weights and scales (see the module docs). The weights must sum to at most 1
    /// ([`RewardWeights::validate`]), so that a step that does not crash never earns less than 0.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct RewardWeights: "reward_weights" {
        /// `w_t`: weight of the tracking cost. With `w_e` it sets the trade-off between error and
        /// effort: 0.35 and 0.65 is where the best fixed gains keep TEC within the paper's +5 %
        /// (a CMA-ES over GainTuning's constant action around `tuned-mmfac-v0`, scored on
        /// `val-v0`: `w_e` 0.5 gave TEC +8.6 %, 0.7 gave +2.5 %, ATAE -37 % and -31 %).
        tracking: f64 = 0.35; "1"; Valid::closed(0.0, 1.0),
        /// `s_t`: summed absolute attitude error at which the tracking cost reaches `1 - 1/e` of
        /// its weight; below ~0.03 rad the cost is within 15 % of linear (ATAE's shape).
        tracking_scale: f64 = 0.1; "rad"; Valid::positive(),
        /// `w_e`: weight of the effort (deflection) cost.
        effort: f64 = 0.65; "1"; Valid::closed(0.0, 1.0),
        /// `s_e`: summed absolute deflection at which the effort cost reaches `1 - 1/e` of its
        /// weight (the three rudders' limits sum to 1.57 rad).
        effort_scale: f64 = 1.0; "rad"; Valid::positive(),
        /// The reward of a step in which the run diverges is `-crash`: below the 0 that every
        /// other step earns at least, so crashing never pays.
        crash: f64 = 1.0; "1"; Valid::left_open(0.0, 1.0),
    }
}

impl RewardWeights {
    /// Checks the rule between fields: `tracking + effort <= 1`.
    pub fn validate(&self) -> Result<()> {
        let sum = self.tracking + self.effort;
        if sum > 1.0 {
            return Err(Error::invalid(
                "reward_weights",
                format!("tracking + effort = {} + {} = {sum}", self.tracking, self.effort),
                "tracking + effort <= 1, so that no step that does not crash earns less than 0",
            ));
        }
        Ok(())
    }

    /// The reward of a control step that does not crash: summed absolute attitude error
    /// `abs_error` and summed absolute deflection `abs_deflection`, rad.
    #[inline]
    pub fn step_reward(&self, abs_error: f64, abs_deflection: f64) -> f64 {
        let tracking = -(-abs_error / self.tracking_scale).exp_m1();
        let effort = -(-abs_deflection / self.effort_scale).exp_m1();
        1.0 - self.tracking * tracking - self.effort * effort
    }
}
