//! What an action does, per kind (see [`crate::env`]): a Torque action is the torque command, a
//! Residual action a torque added to MMFAC's, a GainTuning action MMFAC's gains. Every value is
//! clipped to `[-1, 1]` first; [`check_action`] refuses what cannot be clipped.

use super::EnvKind;
use crate::channel::Channel;
use crate::error::{Error, Result};
use crate::gains::{GainSet, MmfacGains};

/// An action value clipped to `[-1, 1]`.
#[inline]
fn clip(v: f64) -> f64 {
    v.clamp(-1.0, 1.0)
}

/// A Torque action's torque command, body-axis order: each value times its channel's `limit`, N m.
#[inline]
pub(super) fn torque_command(action: &[f64], limit: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|c| clip(action[c]) * limit[c])
}

/// A Residual action's torque added to MMFAC's command, body-axis order: each value times
/// `residual_limit`, N m.
#[inline]
pub(super) fn residual_torque(action: &[f64], residual_limit: f64) -> [f64; 3] {
    [0, 1, 2].map(|c| clip(action[c]) * residual_limit)
}

/// The gains a GainTuning action sets: `base` with each channel's MMFAC gains moved by that
/// channel's values ([`gain_tuning_gains`]), channels in the order roll, yaw, pitch.
pub(super) fn gain_tuning_set(base: &GainSet, action: &[f64]) -> GainSet {
    let mut gains = *base;
    let per_channel = GAIN_TUNING_SPANS.len();
    for (i, c) in Channel::ALL.into_iter().enumerate() {
        gains.mmfac[c] = gain_tuning_gains(&gains.mmfac[c], std::array::from_fn(|j| clip(action[per_channel * i + j])));
    }
    gains
}

/// GainTuning's action, per channel: which MMFAC gain each value moves and over what factor.
/// Value `a` in `[-1, 1]` sets the gain to `base * span^a`, log-scaled around the base gains
/// [`EnvConfig::gains`](super::EnvConfig::gains) (the paper's, or a gains file's, so that an
/// agent can learn a schedule around the best fixed gains), and then into the gain's valid range
/// (`rho1`, `rho2` and `eta` at most 1). The spans cover what the tuners find from the paper's gains (`tuned-mmfac-v0`:
/// `rho2` 0.11 from 0.9, `mu` 16 and 0.02 from 1, roll `lam` 2e-11 from 1e-8):
///
/// | value | gain | span | range at the paper's gains (roll, yaw, pitch) |
/// |---|---|---|---|
/// | 0 | `rho1` | 10 | 8e-4-0.08, 1e-3-0.1, 1e-3-0.1 |
/// | 1 | `rho2` | 10 | 0.09-1, 0.09-1, 0.08-1 |
/// | 2 | `lam` | 1000 | 1e-11-1e-5, 1.2e-13-1.2e-7, 8e-14-8e-8 |
/// | 3 | `eta` | 10 | 0.005-0.5, 0.005-0.5, 0.001-0.1 |
/// | 4 | `mu` | 100 | 0.01-100 on every channel |
pub const GAIN_TUNING_SPANS: [(&str, f64); 5] = [("rho1", 10.0), ("rho2", 10.0), ("lam", 1000.0), ("eta", 10.0), ("mu", 100.0)];

/// MMFAC gains for one GainTuning action (one channel's values, in the order of
/// [`GAIN_TUNING_SPANS`], each clipped to `[-1, 1]`) around `base`. `a = 0` gives exactly
/// `base`; the other gains are kept.
pub fn gain_tuning_gains(base: &MmfacGains, a: [f64; 5]) -> MmfacGains {
    let [rho1, rho2, lam, eta, mu] = std::array::from_fn(|i| {
        let (_, span) = GAIN_TUNING_SPANS[i];
        span.powf(a[i].clamp(-1.0, 1.0))
    });
    MmfacGains {
        rho1: (base.rho1 * rho1).min(1.0),
        rho2: (base.rho2 * rho2).min(1.0),
        lam: base.lam * lam,
        eta: (base.eta * eta).min(1.0),
        mu: base.mu * mu,
        ..*base
    }
}

/// Length and finiteness of one action of `kind`; `name` prefixes the errors.
pub(super) fn check_action(kind: EnvKind, action: &[f64], name: &str) -> Result<()> {
    let n = kind.act_dim();
    if action.len() != n {
        return Err(Error::invalid_value(
            name,
            format!("must hold {n} values for the {} env, got {}", kind.name(), action.len()),
        ));
    }
    for (i, v) in action.iter().enumerate() {
        if !v.is_finite() {
            return Err(Error::NonFinite {
                name: format!("{name}[{i}]"),
                value: *v,
            });
        }
    }
    Ok(())
}
