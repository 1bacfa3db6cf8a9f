//! Gain sets: the adaptive-law gains of every loop (MMFAC, PD-MFAC, the rudder loop), per
//! channel, as one value that a file, a tuner, an env or a policy can hand around.
//!
//! A gain set holds only the gains of the laws (`eta, mu, rho..., lam, k_y, k_dy, phi_init /
//! xi_init`). Limits and numerical constants stay where they belong: the torque limit `u_max`
//! with the controller config, the deflection limit with the actuator, the control step with
//! the scenario, the reset thresholds `eps` with the controllers ([`crate::control`]).
//!
//! Names, as in gains files and dotted paths (`mmfac.roll.rho1`): loops [`GainSet::LOOPS`]
//! (`mmfac`, `pd-mfac`, `rudder`), channels in body-axis order `roll, yaw, pitch`, gains as the
//! fields of [`MmfacGains`], [`PdMfacGains`] and [`RudderGains`]. The paper's Tables 3-5 are
//! [`GainSet::paper`].

// `PerChannel` was first declared here: the path stays.
use crate::channel::Channel;
pub use crate::channel::PerChannel;
use crate::control::{DEFAULT_EPS, PD_MFAC_DEFAULT_EPS};
use crate::error::{Error, Result};
use crate::schema::{Configurable, Field, FieldType, Kind, Valid, Value, unknown_field};

/// The paper's value per channel, written in body-axis order.
const fn paper(roll: f64, yaw: f64, pitch: f64) -> PerChannel<f64> {
    PerChannel { roll, yaw, pitch }
}

crate::schema_struct! {
    /// MMFAC's gains for one channel (paper eqs. 16, 22-24, Table 3).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct MmfacGains: "mmfac gain" {
        /// Estimate step size `eta`.
        eta: f64; "1"; Valid::left_open(0.0, 1.0),
        /// Estimate regularisation `mu`.
        mu: f64; "1"; Valid::positive(),
        /// Weight `rho1` of the external loop's rate demand.
        rho1: f64; "1"; Valid::left_open(0.0, 1.0),
        /// Weight `rho2` of the reference rate.
        rho2: f64; "1"; Valid::left_open(0.0, 1.0),
        /// Control regularisation `lambda`.
        lam: f64; "1"; Valid::positive(),
        /// Initial estimate `phi_hat(1)`, about `T / J`; above the reset threshold `eps` (1e-10).
        phi_init: f64; "s/(kg m^2)"; Valid::open(DEFAULT_EPS, f64::INFINITY),
    }
}

crate::schema_struct! {
    /// PD-MFAC's gains for one channel (paper eqs. 9-10, Table 5).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct PdMfacGains: "pd-mfac gain" {
        /// Estimate step size `eta1`.
        eta: f64; "1"; Valid::left_open(0.0, 1.0),
        /// Estimate regularisation `mu1`.
        mu: f64; "1"; Valid::positive(),
        /// Control step size `rho`.
        rho: f64; "1"; Valid::left_open(0.0, 1.0),
        /// Control regularisation `lambda1`.
        lam: f64; "1"; Valid::positive(),
        /// Proportional damping gain `K_y`.
        k_y: f64; "N m/rad"; Valid::at_least(0.0),
        /// Derivative damping gain `K_dy`.
        k_dy: f64; "N m s/rad"; Valid::at_least(0.0),
        /// Initial estimate `xi_hat(1)`; above PD-MFAC's reset threshold `eps` (1e-4).
        xi_init: f64; "rad/(N m)"; Valid::open(PD_MFAC_DEFAULT_EPS, f64::INFINITY),
    }
}

crate::schema_struct! {
    /// The rudder-deflection MFAC loop's gains for one channel (paper eqs. 25-28, Table 4).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct RudderGains: "rudder gain" {
        /// Estimate step size `eta2`.
        eta: f64; "1"; Valid::left_open(0.0, 1.0),
        /// Estimate regularisation `mu2`.
        mu: f64; "1"; Valid::positive(),
        /// Control step size `rho3`.
        rho: f64; "1"; Valid::left_open(0.0, 1.0),
        /// Control regularisation `lambda2`.
        lam: f64; "1"; Valid::positive(),
        /// Initial estimate `phi_c(1)`: the moment per radian of deflection, in magnitude (a
        /// positive deflection gives a negative moment); above the reset threshold (1e-10).
        phi_init: f64; "N m/rad"; Valid::open(DEFAULT_EPS, f64::INFINITY),
    }
}

impl MmfacGains {
    /// Table 3 of the paper.
    pub fn paper(c: Channel) -> Self {
        MmfacGains {
            eta: paper(0.05, 0.05, 0.01)[c],
            mu: 1.0,
            rho1: paper(0.008, 0.01, 0.01)[c],
            rho2: paper(0.9, 0.9, 0.8)[c],
            // Table 3's row reads `8 × 10−112 × 10−111 × 10−8` (pitch, yaw, roll) in the
            // extracted text. With pitch 8e-11 the rest splits as 2e-11 and 1e-8; a yaw of
            // 12e-11 would need pitch 8e-1, ten orders above every other lambda.
            lam: paper(1e-8, 2e-11, 8e-11)[c],
            phi_init: paper(2e-4, 2e-5, 1e-5)[c],
        }
    }
}

impl PdMfacGains {
    /// Table 5 of the paper.
    pub fn paper(c: Channel) -> Self {
        PdMfacGains {
            eta: paper(0.1, 0.1, 0.5)[c],
            mu: 1.0,
            rho: paper(0.9, 0.9, 0.4)[c],
            lam: paper(1e-5, 5e-7, 2e-7)[c],
            k_y: paper(9e3, 6.5e4, 5e4)[c],
            k_dy: paper(8e2, 8e3, 6.5e3)[c],
            xi_init: paper(1.7e-2, 1.8e-3, 3.5e-4)[c],
        }
    }
}

impl RudderGains {
    /// Table 4 of the paper.
    pub fn paper(c: Channel) -> Self {
        RudderGains {
            eta: 0.5,
            mu: 1.0,
            rho: paper(0.5, 0.5, 0.75)[c],
            lam: 1.0,
            phi_init: paper(8e2, 9.5e2, 3.1e3)[c],
        }
    }
}

/// Checks every field of a gain struct against its schema (a struct built in Rust, not through
/// `set`, may hold anything): the one home of the gains' ranges, which the controllers'
/// parameter structs check too.
pub fn validate_gain_fields<G: Configurable>(g: &G) -> Result<()> {
    for f in G::FIELDS {
        if let Value::Float(x) = g.get(f.name)? {
            f.valid.check(f.name, x)?;
        }
    }
    Ok(())
}

macro_rules! per_channel_table {
    ($gains:ty, $scope:literal) => {
        impl FieldType for PerChannel<$gains> {
            const KIND: Kind = Kind::Table($scope);

            fn to_value(&self) -> Value {
                Value::Table(
                    Channel::ALL
                        .iter()
                        .map(|&c| (c.name().to_string(), Value::Table(self[c].values())))
                        .collect(),
                )
            }

            fn from_value(v: &Value, field: &Field) -> Result<Self> {
                Err(Error::invalid_value(
                    field.name,
                    format!("set a gain table through GainSet, not as {}", v.type_name()),
                ))
            }

            fn set_nested(&mut self, rest: &str, v: &Value, field: &Field) -> Result<()> {
                let (channel, name) = rest
                    .split_once('.')
                    .ok_or_else(|| Error::invalid_value(format!("{}.{rest}", field.name), "name a channel and a gain"))?;
                let c = Channel::by_name(channel).map_err(|e| e.within(field.name))?;
                self[c]
                    .set(name, v)
                    .map_err(|e| e.within(&format!("{}.{channel}", field.name)))
            }

            fn get_nested(&self, rest: &str, field: &Field) -> Result<Value> {
                let (channel, name) = match rest.split_once('.') {
                    Some((c, n)) => (c, Some(n)),
                    None => (rest, None),
                };
                let c = Channel::by_name(channel).map_err(|e| e.within(field.name))?;
                match name {
                    None => Ok(Value::Table(self[c].values())),
                    Some(n) => self[c].get(n).map_err(|e| e.within(&format!("{}.{channel}", field.name))),
                }
            }
        }
    };
}

per_channel_table!(MmfacGains, "mmfac gains by channel");
per_channel_table!(PdMfacGains, "pd-mfac gains by channel");
per_channel_table!(RudderGains, "rudder gains by channel");

/// The gains of every loop, every channel. [`Default`] is [`GainSet::paper`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSet {
    /// MMFAC, the paper's method.
    pub mmfac: PerChannel<MmfacGains>,
    /// PD-MFAC, the paper's baseline.
    pub pd_mfac: PerChannel<PdMfacGains>,
    /// The rudder MFAC loop that turns a torque command into deflections.
    pub rudder: PerChannel<RudderGains>,
}

impl Default for GainSet {
    fn default() -> Self {
        Self::paper()
    }
}

impl GainSet {
    /// Loop names, as in gains files.
    pub const LOOPS: [&'static str; 3] = ["mmfac", "pd-mfac", "rudder"];

    /// The paper's Tables 3-5.
    pub fn paper() -> Self {
        GainSet {
            mmfac: PerChannel::from_fn(MmfacGains::paper),
            pd_mfac: PerChannel::from_fn(PdMfacGains::paper),
            rudder: PerChannel::from_fn(RudderGains::paper),
        }
    }

    /// Checks every gain against its range, naming it `loop.channel.name`.
    pub fn validate(&self) -> Result<()> {
        for c in Channel::ALL {
            let scope = |l: &str| format!("{l}.{}", c.name());
            validate_gain_fields(&self.mmfac[c]).map_err(|e| e.within(&scope("mmfac")))?;
            validate_gain_fields(&self.pd_mfac[c]).map_err(|e| e.within(&scope("pd-mfac")))?;
            validate_gain_fields(&self.rudder[c]).map_err(|e| e.within(&scope("rudder")))?;
        }
        Ok(())
    }

    /// `(loop.channel.name, value)` of every gain, in loop, channel (body-axis) and field order.
    pub fn entries(&self) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        let mut push = |l: &str, c: Channel, table: Vec<(String, Value)>| {
            for (name, v) in table {
                if let Value::Float(x) = v {
                    out.push((format!("{l}.{}.{name}", c.name()), x));
                }
            }
        };
        for c in Channel::ALL {
            push("mmfac", c, self.mmfac[c].values());
        }
        for c in Channel::ALL {
            push("pd-mfac", c, self.pd_mfac[c].values());
        }
        for c in Channel::ALL {
            push("rudder", c, self.rudder[c].values());
        }
        out
    }
}

impl Configurable for GainSet {
    const FIELDS: &'static [Field] = &[
        Field {
            name: "mmfac",
            doc: "MMFAC's gains by channel (roll, yaw, pitch).",
            unit: "",
            kind: Kind::Table("mmfac gains by channel"),
            optional: false,
            valid: Valid::Any,
        },
        Field {
            name: "pd-mfac",
            doc: "PD-MFAC's gains by channel (roll, yaw, pitch).",
            unit: "",
            kind: Kind::Table("pd-mfac gains by channel"),
            optional: false,
            valid: Valid::Any,
        },
        Field {
            name: "rudder",
            doc: "The rudder loop's gains by channel (roll, yaw, pitch).",
            unit: "",
            kind: Kind::Table("rudder gains by channel"),
            optional: false,
            valid: Valid::Any,
        },
    ];

    fn get(&self, name: &str) -> Result<Value> {
        let (head, rest) = crate::schema::split_path(name);
        let field = Self::field(head).ok_or_else(|| unknown_field("gains loop", name, Self::FIELDS))?;
        match (head, rest) {
            ("mmfac", None) => Ok(self.mmfac.to_value()),
            ("pd-mfac", None) => Ok(self.pd_mfac.to_value()),
            ("rudder", None) => Ok(self.rudder.to_value()),
            ("mmfac", Some(r)) => self.mmfac.get_nested(r, field),
            ("pd-mfac", Some(r)) => self.pd_mfac.get_nested(r, field),
            (_, Some(r)) => self.rudder.get_nested(r, field),
            _ => unreachable!("head is a declared loop"),
        }
    }

    /// Sets one gain, `loop.channel.name`, or a table of them (`loop`, `loop.channel`).
    fn set(&mut self, name: &str, value: &Value) -> Result<()> {
        let (head, rest) = crate::schema::split_path(name);
        let field = Self::field(head).ok_or_else(|| unknown_field("gains loop", name, Self::FIELDS))?;
        if let Value::Table(entries) = value {
            let mut next = *self;
            for (k, v) in entries {
                next.set(&format!("{name}.{k}"), v)?;
            }
            *self = next;
            return Ok(());
        }
        let rest = rest.ok_or_else(|| Error::invalid_value(name, "expected a table {channel: {gain: value}}"))?;
        match head {
            "mmfac" => self.mmfac.set_nested(rest, value, field),
            "pd-mfac" => self.pd_mfac.set_nested(rest, value, field),
            _ => self.rudder.set_nested(rest, value, field),
        }
    }
}

crate::table_field_type!(GainSet, "gains");

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{MmfacParams, PdMfacParams, RudderParams};

    #[test]
    fn the_paper_preset_is_tables_3_to_5() {
        // The paper's tables list pitch, yaw, roll.
        let g = GainSet::paper();
        g.validate().unwrap();
        let rows = |c: Channel| match c {
            Channel::Pitch => 0,
            Channel::Yaw => 1,
            Channel::Roll => 2,
        };
        let mmfac: [[f64; 6]; 3] = [
            [0.01, 1.0, 0.01, 0.8, 8e-11, 1e-5],
            [0.05, 1.0, 0.01, 0.9, 2e-11, 2e-5],
            [0.05, 1.0, 0.008, 0.9, 1e-8, 2e-4],
        ];
        let pd_mfac: [[f64; 7]; 3] = [
            [0.5, 1.0, 0.4, 2e-7, 5e4, 6.5e3, 3.5e-4],
            [0.1, 1.0, 0.9, 5e-7, 6.5e4, 8e3, 1.8e-3],
            [0.1, 1.0, 0.9, 1e-5, 9e3, 8e2, 1.7e-2],
        ];
        let rudder: [[f64; 5]; 3] = [[0.5, 1.0, 0.75, 1.0, 3.1e3], [0.5, 1.0, 0.5, 1.0, 9.5e2], [0.5, 1.0, 0.5, 1.0, 8e2]];
        for c in Channel::ALL {
            let m = g.mmfac[c];
            assert_eq!([m.eta, m.mu, m.rho1, m.rho2, m.lam, m.phi_init], mmfac[rows(c)], "{c:?}");
            let p = g.pd_mfac[c];
            assert_eq!([p.eta, p.mu, p.rho, p.lam, p.k_y, p.k_dy, p.xi_init], pd_mfac[rows(c)], "{c:?}");
            let r = g.rudder[c];
            assert_eq!([r.eta, r.mu, r.rho, r.lam, r.phi_init], rudder[rows(c)], "{c:?}");
            assert_eq!(MmfacParams::paper(c).gains(), m);
            assert_eq!(PdMfacParams::paper(c).gains(), p);
            assert_eq!(RudderParams::paper(c).gains(), r);
        }
    }

    #[test]
    fn set_by_dotted_name_and_tables_round_trip() {
        let mut g = GainSet::paper();
        g.set("mmfac.roll.rho1", &Value::Float(0.02)).unwrap();
        assert_eq!(g.mmfac.roll.rho1, 0.02);
        assert_eq!(g.get("mmfac.roll.rho1").unwrap(), Value::Float(0.02));
        let mut h = GainSet::paper();
        h.set("mmfac", &g.get("mmfac").unwrap()).unwrap();
        assert_eq!(g, h);
        let whole = g.to_value();
        assert_eq!(GainSet::from_value(&whole, GainSet::field("mmfac").unwrap()).unwrap(), g);
        assert_eq!(g.entries().len(), 3 * (6 + 7 + 5));
        assert_eq!(g.entries()[0], ("mmfac.roll.eta".to_string(), 0.05));
    }

    #[test]
    fn refusals_name_the_gain_and_change_nothing() {
        let mut g = GainSet::paper();
        let cases = [
            (
                "mmfac.roll.rho1",
                Value::Float(1.5),
                "mmfac.roll.rho1 = 1.5 is out of range: valid range is (0, 1]",
            ),
            (
                "pd-mfac.yaw.k_y",
                Value::Float(-1.0),
                "pd-mfac.yaw.k_y = -1 is out of range: valid range is [0, inf)",
            ),
            (
                "rudder.pitch.eta",
                Value::Str("x".into()),
                "rudder.pitch.eta: must be a float, got a string",
            ),
            (
                "mmfac.up.rho1",
                Value::Float(0.1),
                "unknown mmfac.channel \"up\": valid choices are roll, yaw, pitch",
            ),
            (
                "mmfac.roll.u_max",
                Value::Float(1.0),
                "unknown mmfac gain field \"u_max\" in \"mmfac.roll.u_max\": valid fields are eta, mu, rho1, rho2, lam, phi_init",
            ),
            (
                "pd_mfac.roll.eta",
                Value::Float(0.1),
                "unknown gains loop field \"pd_mfac\" in \"pd_mfac.roll.eta\": valid fields are mmfac, pd-mfac, rudder",
            ),
        ];
        for (name, v, message) in cases {
            assert_eq!(g.set(name, &v).unwrap_err().to_string(), message, "{name}");
            assert_eq!(g, GainSet::paper());
        }
        // A table is all or nothing.
        let table = Value::Table(vec![(
            "roll".into(),
            Value::Table(vec![("rho1".into(), Value::Float(0.02)), ("rho2".into(), Value::Float(7.0))]),
        )]);
        assert!(g.set("mmfac", &table).is_err());
        assert_eq!(g, GainSet::paper());
    }
}
