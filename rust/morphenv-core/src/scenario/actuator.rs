//! What stands between the controllers and the plant: sensor noise and the rudder actuators.

use crate::error::Result;
use crate::schema::Valid;

/// Valid rudder deflection limits, rad: up to 1 rad (57 deg), beyond which the linear control
/// derivatives of the vehicle model mean nothing.
pub const RUDDER_LIMIT_RANGE: Valid = Valid::left_open(0.0, 1.0);
/// Valid lag time constants, s (0: no lag).
pub const RUDDER_LAG_RANGE: Valid = Valid::at_least(0.0);
/// Valid rate limits, rad/s (infinite: none).
pub const RUDDER_RATE_LIMIT_RANGE: Valid = Valid::left_open(0.0, f64::INFINITY);
/// Valid sensor-noise standard deviations (rad or rad/s).
pub const SENSOR_STD_RANGE: Valid = Valid::at_least(0.0);

/// Gaussian noise on the measured angles and body rates, and a constant bias on the measured
/// angles (zero by default: the paper has none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorNoise {
    /// Standard deviation on each Euler angle, rad. Default 0.
    pub angle_std: f64,
    /// Standard deviation on each body rate, rad/s. Default 0.
    pub rate_std: f64,
    /// Bias added to each measured Euler angle, in body-axis order (roll `gamma`, yaw `psi`,
    /// pitch `phi`), rad, each in [`SENSOR_BIAS_RANGE`]. Default 0.
    pub angle_bias: [f64; 3],
}

/// The range of a sensor bias, rad (about 5.7 deg).
pub const SENSOR_BIAS_RANGE: crate::schema::Valid = crate::schema::Valid::closed(-0.1, 0.1);

crate::config_struct! {
    /// A constant bias on each measured Euler angle ([`SensorNoise::angle_bias`]).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct SensorBias: "sensor_bias" {
        /// Bias on the measured roll angle `gamma`.
        roll: f64 = 0.0; "rad"; SENSOR_BIAS_RANGE,
        /// Bias on the measured yaw angle `psi`.
        yaw: f64 = 0.0; "rad"; SENSOR_BIAS_RANGE,
        /// Bias on the measured pitch angle `phi`.
        pitch: f64 = 0.0; "rad"; SENSOR_BIAS_RANGE,
    }
}

impl SensorBias {
    /// In body-axis order (roll, yaw, pitch).
    pub fn to_array(&self) -> [f64; 3] {
        [self.roll, self.yaw, self.pitch]
    }
}

/// The rudder actuators, one per channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// Deflection limit, rad. Default 0.52 (30 deg).
    pub limit: f64,
    /// First-order lag time constant, s; 0 means none (the paper). Default 0.
    pub time_constant: f64,
    /// Rate limit, rad/s; infinite means none (the paper). Default infinite.
    pub rate_limit: f64,
}

impl Default for Actuator {
    fn default() -> Self {
        Actuator {
            limit: 0.52,
            time_constant: 0.0,
            rate_limit: f64::INFINITY,
        }
    }
}

impl Actuator {
    /// Refuses (naming the parameter and its range) a limit, lag or rate limit outside its range above.
    pub fn validate(&self) -> Result<()> {
        RUDDER_LIMIT_RANGE.check("rudder_limit", self.limit)?;
        RUDDER_LAG_RANGE.check("rudder_lag", self.time_constant)?;
        RUDDER_RATE_LIMIT_RANGE.check("rudder_rate_limit", self.rate_limit)?;
        Ok(())
    }

    /// The deflection reached over one step of `dt` from `current` towards `command`: the limit,
    /// then the discrete first-order lag, then the rate limit.
    #[inline]
    pub fn respond(&self, current: f64, command: f64, dt: f64) -> f64 {
        self.respond_with(current, command, dt, self.lag_fraction(dt))
    }

    /// The share of the gap to the command that the lag closes in a step of `dt`,
    /// `1 - exp(-dt / time_constant)`; `None` without a lag.
    pub fn lag_fraction(&self, dt: f64) -> Option<f64> {
        (self.time_constant > 0.0).then(|| 1.0 - (-dt / self.time_constant).exp())
    }

    /// [`Actuator::respond`] given its [`Actuator::lag_fraction`] for `dt`.
    // The closed loop computes the fraction once: inline here, the `exp` was hoisted out of the
    // lag's branch and called every step, lag or not.
    #[inline]
    pub fn respond_with(&self, current: f64, command: f64, dt: f64, lag_fraction: Option<f64>) -> f64 {
        let command = command.clamp(-self.limit, self.limit);
        let lagged = match lag_fraction {
            Some(fraction) => current + fraction * (command - current),
            None => command,
        };
        let max_move = self.rate_limit * dt;
        current + (lagged - current).clamp(-max_move, max_move)
    }
}
