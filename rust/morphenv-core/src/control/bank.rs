//! The three channels of a loop stored lane by lane and stepped together: the closed loop's
//! MMFAC and rudder loops, bit-identical to three scalar loops.

use super::params::{MmfacParams, RudderParams};
use super::scalar::{CfdlMfac, Mmfac, cfdl_estimate, cfdl_input, mmfac_estimate, mmfac_torque};
use crate::channel::Channel;
use crate::error::Result;

/// Lanes of a channel bank: the three channels and an idle fourth that repeats the first, so
/// that a bank's arrays fill 256-bit registers and its arithmetic runs once for all channels.
const LANES: usize = 4;

/// Channel values in bank lanes (the idle lane repeats channel 0, so it never computes anything
/// the channels do not).
#[inline(always)]
fn lanes([a, b, c]: [f64; 3]) -> [f64; LANES] {
    [a, b, c, a]
}

#[inline(always)]
fn channels(x: &[f64; LANES]) -> [f64; 3] {
    [x[0], x[1], x[2]]
}

/// Whether every value is finite.
#[inline(always)]
fn all_finite(values: &[[f64; 3]]) -> bool {
    values.iter().flatten().fold(true, |finite, v| finite & v.is_finite())
}

/// Three [`Mmfac`] loops in axis order, stored lane by lane and stepped together: the same
/// arithmetic as three [`Mmfac::step`] calls, bit for bit (tests compare them).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MmfacBank {
    params: [MmfacParams; 3],
    eta: [f64; LANES],
    mu: [f64; LANES],
    rho1: [f64; LANES],
    rho2: [f64; LANES],
    lam: [f64; LANES],
    phi_init: [f64; LANES],
    u_max: [f64; LANES],
    dt: [f64; LANES],
    eps: [f64; LANES],
    phi_hat: [f64; LANES],
    u_prev: [f64; LANES],
    x2_prev: [f64; LANES],
    started: [bool; 3],
}

impl MmfacBank {
    pub fn new(params: [MmfacParams; 3]) -> Result<Self> {
        for (c, p) in params.iter().enumerate() {
            p.validate().map_err(|e| e.within(&format!("mmfac.{}", Channel::ALL[c].name())))?;
        }
        let gain = |f: fn(&MmfacParams) -> f64| lanes(params.each_ref().map(f));
        Ok(MmfacBank {
            params,
            eta: gain(|p| p.eta),
            mu: gain(|p| p.mu),
            rho1: gain(|p| p.rho1),
            rho2: gain(|p| p.rho2),
            lam: gain(|p| p.lam),
            phi_init: gain(|p| p.phi_init),
            u_max: gain(|p| p.u_max),
            dt: gain(|p| p.dt),
            eps: gain(|p| p.eps),
            phi_hat: gain(|p| p.phi_init),
            u_prev: [0.0; LANES],
            x2_prev: [0.0; LANES],
            started: [false; 3],
        })
    }

    pub fn phi_hat(&self) -> [f64; 3] {
        channels(&self.phi_hat)
    }

    /// Replaces the three channels' parameters mid-run, keeping their estimates and history.
    pub fn set_params(&mut self, params: [MmfacParams; 3]) -> Result<()> {
        let state = (self.phi_hat, self.u_prev, self.x2_prev, self.started);
        *self = Self::new(params)?;
        (self.phi_hat, self.u_prev, self.x2_prev, self.started) = state;
        Ok(())
    }

    /// The torques for angles `x1(k)`, rates `x2(k)` and the next references, axis order. A
    /// channel with a non-finite input gets 0 and keeps its state (its [`Mmfac::step`] refuses).
    #[inline(always)]
    pub fn step(&mut self, x1: [f64; 3], x2: [f64; 3], x1_ref_next: [f64; 3], x2_ref_next: [f64; 3]) -> [f64; 3] {
        if self.started == [true; 3] && all_finite(&[x1, x2, x1_ref_next, x2_ref_next]) {
            let [x1, x2, x1_ref_next, x2_ref_next] = [x1, x2, x1_ref_next, x2_ref_next].map(lanes);
            let mut u = [0.0; LANES];
            for c in 0..LANES {
                let phi = mmfac_estimate(
                    self.phi_hat[c],
                    self.eta[c],
                    self.mu[c],
                    self.eps[c],
                    self.phi_init[c],
                    self.u_prev[c],
                    x2[c],
                    self.x2_prev[c],
                );
                u[c] = mmfac_torque(
                    phi,
                    self.rho1[c],
                    self.rho2[c],
                    self.lam[c],
                    self.dt[c],
                    self.u_max[c],
                    x1[c],
                    x2[c],
                    x1_ref_next[c],
                    x2_ref_next[c],
                );
                self.phi_hat[c] = phi;
            }
            self.u_prev = u;
            self.x2_prev = x2;
            return channels(&u);
        }
        self.step_each(x1, x2, x1_ref_next, x2_ref_next)
    }

    /// [`MmfacBank::step`] channel by channel: the first step, and any with a non-finite input.
    #[cold]
    #[inline(never)]
    fn step_each(&mut self, x1: [f64; 3], x2: [f64; 3], x1_ref_next: [f64; 3], x2_ref_next: [f64; 3]) -> [f64; 3] {
        let mut u = [0.0; 3];
        for c in 0..3 {
            if ![x1[c], x2[c], x1_ref_next[c], x2_ref_next[c]].iter().all(|v| v.is_finite()) {
                continue;
            }
            let mut one = Mmfac {
                params: self.params[c],
                phi_hat: self.phi_hat[c],
                u_prev: self.u_prev[c],
                x2_prev: self.x2_prev[c],
                started: self.started[c],
            };
            u[c] = one.step_finite(x1[c], x2[c], x1_ref_next[c], x2_ref_next[c]);
            self.phi_hat[c] = one.phi_hat;
            self.u_prev[c] = one.u_prev;
            self.x2_prev[c] = one.x2_prev;
            self.started[c] = true;
        }
        // The idle lane follows channel 0.
        self.phi_hat[3] = self.phi_hat[0];
        self.u_prev[3] = self.u_prev[0];
        self.x2_prev[3] = self.x2_prev[0];
        u
    }
}

/// Three [`RudderMfac`](super::RudderMfac) loops in axis order, stored lane by lane and stepped
/// together: the same arithmetic as three [`RudderMfac::step`](super::RudderMfac::step) calls, bit
/// for bit (tests compare them).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RudderBank {
    params: [RudderParams; 3],
    eta: [f64; LANES],
    mu: [f64; LANES],
    rho: [f64; LANES],
    lam: [f64; LANES],
    phi_init: [f64; LANES],
    eps: [f64; LANES],
    delta_max: [f64; LANES],
    phi_hat: [f64; LANES],
    u_prev: [f64; LANES],
    du_prev: [f64; LANES],
    y_prev: [f64; LANES],
    started: [bool; 3],
}

impl RudderBank {
    pub fn new(params: [RudderParams; 3]) -> Result<Self> {
        for (c, p) in params.iter().enumerate() {
            p.validate().map_err(|e| e.within(&format!("rudder.{}", Channel::ALL[c].name())))?;
        }
        let gain = |f: fn(&RudderParams) -> f64| lanes(params.each_ref().map(f));
        Ok(RudderBank {
            params,
            eta: gain(|p| p.eta),
            mu: gain(|p| p.mu),
            rho: gain(|p| p.rho),
            lam: gain(|p| p.lam),
            phi_init: gain(|p| p.phi_init),
            eps: gain(|p| p.eps),
            delta_max: gain(|p| p.delta_max),
            phi_hat: gain(|p| p.phi_init),
            u_prev: [0.0; LANES],
            du_prev: [0.0; LANES],
            y_prev: [0.0; LANES],
            started: [false; 3],
        })
    }

    /// Replaces the three channels' parameters mid-run, keeping their estimates and history.
    pub fn set_params(&mut self, params: [RudderParams; 3]) -> Result<()> {
        let state = (self.phi_hat, self.u_prev, self.du_prev, self.y_prev, self.started);
        *self = Self::new(params)?;
        (self.phi_hat, self.u_prev, self.du_prev, self.y_prev, self.started) = state;
        Ok(())
    }

    /// The estimates `phi_c`, axis order.
    pub fn phi_hat(&self) -> [f64; 3] {
        channels(&self.phi_hat)
    }

    /// The deflections from the measured moments and the commanded ones, axis order. A channel
    /// with a non-finite input gets `otherwise` and keeps its state (its
    /// [`RudderMfac::step`](super::RudderMfac::step) refuses).
    #[inline(always)]
    pub fn step(&mut self, torque: [f64; 3], torque_cmd: [f64; 3], otherwise: [f64; 3]) -> [f64; 3] {
        if self.started == [true; 3] && all_finite(&[torque, torque_cmd]) {
            let [torque, torque_cmd] = [torque, torque_cmd].map(lanes);
            let mut u = [0.0; LANES];
            let mut y = [0.0; LANES];
            for c in 0..LANES {
                // CFDL-MFAC on the torque error with reference 0 (RudderMfac::step).
                y[c] = torque_cmd[c] - torque[c];
                let phi = cfdl_estimate(
                    self.phi_hat[c],
                    self.eta[c],
                    self.mu[c],
                    self.eps[c],
                    self.phi_init[c],
                    self.du_prev[c],
                    y[c],
                    self.y_prev[c],
                );
                u[c] = cfdl_input(self.u_prev[c], self.rho[c], phi, self.lam[c], self.delta_max[c], y[c], 0.0);
                self.phi_hat[c] = phi;
                self.du_prev[c] = u[c] - self.u_prev[c];
            }
            self.u_prev = u;
            self.y_prev = y;
            return channels(&u);
        }
        self.step_each(torque, torque_cmd, otherwise)
    }

    /// [`RudderBank::step`] channel by channel: the first step, and any with a non-finite input.
    #[cold]
    #[inline(never)]
    fn step_each(&mut self, torque: [f64; 3], torque_cmd: [f64; 3], otherwise: [f64; 3]) -> [f64; 3] {
        let mut u = otherwise;
        for c in 0..3 {
            if !(torque[c].is_finite() && torque_cmd[c].is_finite()) {
                continue;
            }
            let mut one = CfdlMfac {
                params: self.params[c].as_cfdl(),
                phi_hat: self.phi_hat[c],
                u_prev: self.u_prev[c],
                du_prev: self.du_prev[c],
                y_prev: self.y_prev[c],
                started: self.started[c],
            };
            u[c] = one.step_finite(torque_cmd[c] - torque[c], 0.0);
            self.phi_hat[c] = one.phi_hat;
            self.u_prev[c] = one.u_prev;
            self.du_prev[c] = one.du_prev;
            self.y_prev[c] = one.y_prev;
            self.started[c] = true;
        }
        self.phi_hat[3] = self.phi_hat[0];
        self.u_prev[3] = self.u_prev[0];
        self.du_prev[3] = self.du_prev[0];
        self.y_prev[3] = self.y_prev[0];
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::RudderMfac;

    /// Inputs for step `k` of channel `c`: smooth, with a NaN now and then in one channel.
    fn input(k: usize, c: usize, which: usize) -> f64 {
        if k % 37 == 11 && c == k % 3 && which == k % 2 {
            return f64::NAN;
        }
        let t = k as f64 * 0.01;
        (1.0 + c as f64) * 1e-2 * (t * (2.0 + which as f64 + c as f64)).sin() + 1e-3 * which as f64
    }

    #[test]
    fn mmfac_bank_is_three_mmfac_loops_bit_for_bit() {
        let params = Channel::ALL.map(MmfacParams::paper);
        let mut bank = MmfacBank::new(params).unwrap();
        let mut loops = params.map(|p| Mmfac::new(p).unwrap());
        for k in 0..500 {
            if k == 250 {
                // New gains mid-run keep the estimate and history, in the bank as in one loop.
                let tuned = MmfacParams { rho1: 0.3, ..params[1] };
                let mut all = params;
                all[1] = tuned;
                bank.set_params(all).unwrap();
                loops[1].set_params(tuned).unwrap();
            }
            let [x1, x2, r1] = [0, 1, 2].map(|which| [0, 1, 2].map(|c| input(k, c, which)));
            let u = bank.step(x1, x2, r1, [0.0; 3]);
            for c in 0..3 {
                let one = loops[c].step(x1[c], x2[c], r1[c], 0.0).unwrap_or(0.0);
                assert_eq!(u[c].to_bits(), one.to_bits(), "step {k}, channel {c}");
                assert_eq!(bank.phi_hat()[c].to_bits(), loops[c].phi_hat().to_bits());
            }
        }
    }

    #[test]
    fn rudder_bank_is_three_rudder_loops_bit_for_bit() {
        let params = Channel::ALL.map(RudderParams::paper);
        let mut bank = RudderBank::new(params).unwrap();
        let mut loops = params.map(|p| RudderMfac::new(p).unwrap());
        let mut held = [0.0; 3];
        for k in 0..500 {
            if k == 250 {
                let tuned = RudderParams { rho: 0.3, ..params[2] };
                let mut all = params;
                all[2] = tuned;
                bank.set_params(all).unwrap();
                loops[2].set_params(tuned).unwrap();
            }
            let [torque, command] = [0, 1].map(|which| [0, 1, 2].map(|c| 300.0 * input(k, c, which)));
            let delta = bank.step(torque, command, held);
            for c in 0..3 {
                let one = loops[c].step(torque[c], command[c]).unwrap_or(held[c]);
                assert_eq!(delta[c].to_bits(), one.to_bits(), "step {k}, channel {c}");
                assert_eq!(bank.phi_hat()[c].to_bits(), loops[c].phi_hat().to_bits());
            }
            held = delta;
        }
    }

    #[test]
    fn banks_name_the_channel_of_a_bad_gain() {
        let mut params = Channel::ALL.map(MmfacParams::paper);
        params[2].mu = -1.0;
        let err = MmfacBank::new(params).unwrap_err().to_string();
        assert!(err.contains("mmfac.pitch.mu"), "{err}");
        let mut bank = MmfacBank::new(Channel::ALL.map(MmfacParams::paper)).unwrap();
        let before = bank.clone();
        let mut bad = Channel::ALL.map(MmfacParams::paper);
        bad[0].eta = 2.0;
        assert!(bank.set_params(bad).is_err());
        assert_eq!(bank, before, "a refused change leaves the bank as it was");
    }
}
