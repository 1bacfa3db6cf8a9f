//! Hidden conditions, one home: a [`Dispersion`] (the spec: a distribution per uncertain quantity
//! and the fault specs) and the [`Conditions`] it draws for one scenario, a pure function of the
//! scenario's seed and the dispersion ([`Dispersion::draw`]), applied to the scenario with
//! [`Conditions::apply`].
//!
//! The quantities ([`quantities`]) are run options and their ranges are the run options' schema
//! (`RunOptions`, `VehicleScale`, `SensorBias`): nothing is declared here a second time. Each
//! quantity and each fault draws from its own sub-stream of [`StableRng`], tagged by its name, so
//! adding a quantity leaves every other draw unchanged. The dispersion `none` (the default) draws
//! nothing and leaves a scenario as it was, bit for bit.
//!
//! A spec crosses the boundary as a [`Value`]: a name (`"none"`, `"default-v0"`) or a table
//! `{quantity: distribution, "effectiveness_fault": {...}, "disturbance_fault": {...}}`; a
//! distribution is a number (fixed) or `{"dist": "fixed" | "uniform" | "truncnormal" | "normal",
//! "value" | "low", "high" | "mean", "sigma"}` (`mean` defaults to the quantity's nominal value).

use std::sync::OnceLock;

use crate::channel::Channel;
use crate::error::{Error, Result};
use crate::rng::StableRng;
use crate::scenario::{
    DisturbanceFault, EffectivenessFault, FAULT_FRACTION_RANGE, FAULT_SCALE_RANGE, FAULT_TORQUE_RANGE, Faults, Scenario, SensorBias,
};
use crate::schema::{Configurable, Field, FieldType, Kind, Valid, Value};
use crate::sim::RunOptions;
use crate::vehicle::VehicleScale;

/// One dispersible quantity: a run option, with its schema's meaning, unit and range.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// The run option's (dotted) name: `input_delay_steps`, `sensor_bias.roll`, `vehicle_scale.mass`.
    pub name: String,
    /// Its value when not dispersed (the run option's default).
    pub nominal: f64,
    /// Its valid range (the run option's).
    pub valid: Valid,
    /// Its unit.
    pub unit: &'static str,
    /// Whether it is a whole number (drawn as one).
    pub integer: bool,
    /// What it means (the run option's doc comment).
    pub doc: &'static str,
}

/// The run options that may be dispersed, top level; `sensor_bias` and `vehicle_scale` come in
/// per field.
const SCALAR_OPTIONS: [&str; 4] = ["input_delay_steps", "delay_steps", "sensor_angle_std", "sensor_rate_std"];

/// Every dispersible quantity, in a fixed order (the order of [`Conditions::values`]).
pub fn quantities() -> &'static [Quantity] {
    static TABLE: OnceLock<Vec<Quantity>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let defaults = RunOptions::default();
        let of = |name: String, f: &'static Field| {
            let nominal = match defaults.get(&name).expect("a run option") {
                Value::Float(x) => x,
                Value::Int(i) => i as f64,
                other => unreachable!("{name} is numeric, got {other:?}"),
            };
            Quantity {
                name,
                nominal,
                valid: f.valid,
                unit: f.unit,
                integer: f.kind == Kind::Int,
                doc: f.doc,
            }
        };
        let mut q = Vec::new();
        for name in SCALAR_OPTIONS {
            q.push(of(name.to_string(), RunOptions::field(name).expect("a run option")));
        }
        for f in SensorBias::FIELDS {
            q.push(of(format!("sensor_bias.{}", f.name), f));
        }
        for f in VehicleScale::FIELDS {
            q.push(of(format!("vehicle_scale.{}", f.name), f));
        }
        q
    })
}

/// Index of quantity `name` in [`quantities`], refused naming the valid names.
fn quantity_index(name: &str) -> Result<usize> {
    quantities().iter().position(|q| q.name == name).ok_or_else(|| {
        let mut names: Vec<&str> = quantities().iter().map(|q| q.name.as_str()).collect();
        names.extend(FAULTS);
        Error::unknown("dispersion", name, &names)
    })
}

/// The fault entries a spec may hold besides the quantities.
pub const FAULTS: [&str; 2] = ["effectiveness_fault", "disturbance_fault"];

/// The distributions a spec may name.
pub const DISTRIBUTIONS: [&str; 4] = ["fixed", "uniform", "truncnormal", "normal"];

/// Most normal draws a `truncnormal` tries before it takes the nearer bound: an interval that
/// holds so little of its normal is a spec error in all but name, and the draw must end.
const TRUNCNORMAL_TRIES: usize = 10_000;

/// How one value is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Always `value`.
    Fixed(f64),
    /// Uniform on `[low, high]` (integers: each whole number of it equally likely).
    Uniform {
        /// Lowest value.
        low: f64,
        /// Highest value.
        high: f64,
    },
    /// Normal `(mean, sigma)` restricted to `[low, high]` (by rejection).
    TruncNormal {
        /// Mean of the underlying normal.
        mean: f64,
        /// Its standard deviation, > 0.
        sigma: f64,
        /// Lowest value.
        low: f64,
        /// Highest value.
        high: f64,
    },
    /// Normal `(mean, sigma)`, unbounded: only for a quantity whose range is unbounded.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation, > 0.
        sigma: f64,
    },
}

impl Distribution {
    /// The spec `v` for the quantity `name` of range `valid` and nominal `nominal`: every value it
    /// can draw must lie in `valid`, or it is refused naming `name` and `valid`.
    fn parse(name: &str, v: &Value, valid: Valid, nominal: f64, integer: bool) -> Result<Self> {
        let d = match v {
            Value::Int(_) | Value::Float(_) => Distribution::Fixed(number(name, v)?),
            Value::Table(entries) => {
                let get = |key: &str| entries.iter().find(|(k, _)| k == key).map(|(_, x)| x);
                let need = |key: &str| -> Result<f64> {
                    let x = get(key).ok_or_else(|| Error::invalid_value(format!("{name}.{key}"), "is required"))?;
                    number(&format!("{name}.{key}"), x)
                };
                let dist = match get("dist") {
                    Some(Value::Str(s)) => s.as_ref(),
                    Some(other) => {
                        return Err(Error::invalid_value(
                            format!("{name}.dist"),
                            format!("must be a string, got {}", other.type_name()),
                        ));
                    }
                    None => {
                        return Err(Error::invalid_value(
                            format!("{name}.dist"),
                            format!("is required: one of {}", DISTRIBUTIONS.join(", ")),
                        ));
                    }
                };
                let allowed: &[&str] = match dist {
                    "fixed" => &["dist", "value"],
                    "uniform" => &["dist", "low", "high"],
                    "truncnormal" => &["dist", "mean", "sigma", "low", "high"],
                    "normal" => &["dist", "mean", "sigma"],
                    other => return Err(Error::unknown(format!("{name}.dist"), other, &DISTRIBUTIONS)),
                };
                if let Some((k, _)) = entries.iter().find(|(k, _)| !allowed.contains(&k.as_str())) {
                    return Err(Error::unknown(format!("{name}.{k}"), k.as_str(), allowed));
                }
                let mean = || -> Result<f64> { if get("mean").is_some() { need("mean") } else { Ok(nominal) } };
                let sigma = || -> Result<f64> { Valid::positive().check(format!("{name}.sigma"), need("sigma")?) };
                match dist {
                    "fixed" => Distribution::Fixed(need("value")?),
                    "uniform" => Distribution::Uniform {
                        low: need("low")?,
                        high: need("high")?,
                    },
                    "truncnormal" => Distribution::TruncNormal {
                        mean: mean()?,
                        sigma: sigma()?,
                        low: need("low")?,
                        high: need("high")?,
                    },
                    _ => Distribution::Normal {
                        mean: mean()?,
                        sigma: sigma()?,
                    },
                }
            }
            other => {
                return Err(Error::invalid_value(
                    name,
                    format!("must be a number or a distribution table, got {}", other.type_name()),
                ));
            }
        };
        d.check(name, valid, integer)?;
        Ok(d)
    }

    /// Refuses a distribution that can draw outside `valid` (or, for an integer, a fixed value
    /// that is not whole), naming `name` and `valid`.
    fn check(&self, name: &str, valid: Valid, integer: bool) -> Result<()> {
        let bounds = |low: f64, high: f64| -> Result<()> {
            valid.check(format!("{name}.low"), low)?;
            valid.check(format!("{name}.high"), high)?;
            if low > high {
                return Err(Error::invalid(format!("{name}.high"), high, format!("[{low}, ...]: at least low")));
            }
            if integer && low.ceil() > high.floor() {
                return Err(Error::invalid_value(name, format!("[{low}, {high}] holds no whole number")));
            }
            Ok(())
        };
        match *self {
            Distribution::Fixed(x) => {
                valid.check(name, x)?;
                if integer && x.fract() != 0.0 {
                    return Err(Error::invalid(name, x, format!("an integer in {valid}")));
                }
                Ok(())
            }
            Distribution::Uniform { low, high } => bounds(low, high),
            Distribution::TruncNormal { mean, low, high, .. } => {
                Valid::open(f64::NEG_INFINITY, f64::INFINITY).check(format!("{name}.mean"), mean)?;
                bounds(low, high)
            }
            Distribution::Normal { mean, .. } => {
                if valid != Valid::open(f64::NEG_INFINITY, f64::INFINITY) && valid != Valid::Any {
                    return Err(Error::invalid(
                        format!("{name}.dist"),
                        "\"normal\"",
                        format!("a bounded distribution (fixed, uniform, truncnormal): the range is {valid}"),
                    ));
                }
                Valid::open(f64::NEG_INFINITY, f64::INFINITY).check(format!("{name}.mean"), mean)?;
                Ok(())
            }
        }
    }

    /// One value from `rng` (whole for an integer quantity).
    fn draw(&self, rng: &mut StableRng, integer: bool) -> f64 {
        match *self {
            Distribution::Fixed(x) => x,
            Distribution::Uniform { low, high } if integer => {
                let (lo, hi) = (low.ceil(), high.floor());
                lo + rng.index((hi - lo) as usize + 1) as f64
            }
            Distribution::Uniform { low, high } => rng.uniform_in(low, high),
            Distribution::TruncNormal { mean, sigma, low, high } => {
                let mut x = f64::NAN;
                for _ in 0..TRUNCNORMAL_TRIES {
                    x = mean + sigma * rng.standard_normal();
                    if (low..=high).contains(&x) {
                        break;
                    }
                }
                let x = x.clamp(low, high);
                if integer {
                    x.round_ties_even().clamp(low.ceil(), high.floor())
                } else {
                    x
                }
            }
            Distribution::Normal { mean, sigma } => {
                let x = mean + sigma * rng.standard_normal();
                if integer { x.round_ties_even() } else { x }
            }
        }
    }

    /// The largest value it can draw.
    fn upper(&self) -> f64 {
        match *self {
            Distribution::Fixed(x) => x,
            Distribution::Uniform { high, .. } | Distribution::TruncNormal { high, .. } => high,
            Distribution::Normal { .. } => f64::INFINITY,
        }
    }

    fn to_value(self) -> Value {
        let f = |k: &str, x: f64| (k.to_string(), Value::Float(x));
        let dist = |d: &'static str| ("dist".to_string(), Value::Str(d.into()));
        match self {
            Distribution::Fixed(x) => Value::Table(vec![dist("fixed"), f("value", x)]),
            Distribution::Uniform { low, high } => Value::Table(vec![dist("uniform"), f("low", low), f("high", high)]),
            Distribution::TruncNormal { mean, sigma, low, high } => Value::Table(vec![
                dist("truncnormal"),
                f("mean", mean),
                f("sigma", sigma),
                f("low", low),
                f("high", high),
            ]),
            Distribution::Normal { mean, sigma } => Value::Table(vec![dist("normal"), f("mean", mean), f("sigma", sigma)]),
        }
    }
}

fn number(name: &str, v: &Value) -> Result<f64> {
    match v {
        Value::Float(x) => Ok(*x),
        Value::Int(i) => Ok(*i as f64),
        other => Err(Error::invalid_value(name, format!("must be a number, got {}", other.type_name()))),
    }
}

/// The range of a fault's probability.
const PROBABILITY: Valid = Valid::closed(0.0, 1.0);
/// The range of a fault's onset before the episode's length is known, s.
const ONSET: Valid = Valid::at_least(0.0);

/// Which channel an effectiveness fault strikes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultChannel {
    /// One drawn uniformly.
    Any,
    /// This one.
    Named(Channel),
}

/// An effectiveness fault's spec (see [`EffectivenessFault`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectivenessFaultSpec {
    /// Chance that a scenario has the fault, in `[0, 1]`.
    pub probability: f64,
    /// The channel struck.
    pub channel: FaultChannel,
    /// The remaining fraction, within `(0, 1]`.
    pub fraction: Distribution,
    /// The onset, s, within the episode.
    pub onset: Distribution,
}

/// A disturbance fault's spec (see [`DisturbanceFault`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceFaultSpec {
    /// Chance that a scenario has the fault, in `[0, 1]`.
    pub probability: f64,
    /// The onset, s, within the episode.
    pub onset: Distribution,
    /// The added constant torque per channel (roll, yaw, pitch), N m.
    pub torque: [Distribution; 3],
    /// The factor on the scenario's disturbance.
    pub scale: Distribution,
}

/// A dispersion: how the hidden conditions of a scenario are drawn. `Default`: none.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dispersion {
    /// Its name when it is a named one ([`Dispersion::NAMES`]); None for a spec given as a table.
    pub name: Option<&'static str>,
    /// `(index in quantities(), distribution)`, in [`quantities`] order.
    pub quantities: Vec<(usize, Distribution)>,
    /// The effectiveness fault, if any.
    pub effectiveness_fault: Option<EffectivenessFaultSpec>,
    /// The disturbance fault, if any.
    pub disturbance_fault: Option<DisturbanceFaultSpec>,
}

/// Sub-stream tag of the conditions as a whole (off the scenario seed's stream).
const CONDITIONS_TAG: u64 = 0x636f_6e64_6974_696f; // "conditio"

/// A version-stable tag for a name (FNV-1a of its bytes): the sub-stream of that quantity or fault.
fn tag(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

impl Dispersion {
    /// The named dispersions.
    pub const NAMES: [&'static str; 2] = ["none", "default-v0"];

    /// No dispersion: every scenario as it is.
    pub fn none() -> Self {
        Dispersion {
            name: Some("none"),
            ..Default::default()
        }
    }

    /// Whether it draws nothing.
    pub fn is_none(&self) -> bool {
        self.quantities.is_empty() && self.effectiveness_fault.is_none() && self.disturbance_fault.is_none()
    }

    /// A named dispersion (see `docs/conditions.md` for why each range is what it is).
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "none" => Ok(Self::none()),
            "default-v0" => Ok(Dispersion {
                name: Some("default-v0"),
                ..Self::parse_table(&default_v0_spec())?
            }),
            other => Err(Error::unknown("dispersion", other, &Self::NAMES)),
        }
    }

    /// The spec of a named dispersion as a table (what [`Dispersion::parse`] takes back).
    pub fn spec_of(name: &str) -> Result<Value> {
        match name {
            "none" => Ok(Value::Table(Vec::new())),
            "default-v0" => Ok(default_v0_spec()),
            other => Err(Error::unknown("dispersion", other, &Self::NAMES)),
        }
    }

    /// A dispersion from a name or a spec table; every entry checked, by name.
    pub fn parse(v: &Value) -> Result<Self> {
        match v {
            Value::None => Ok(Self::none()),
            Value::Str(s) => Self::by_name(s),
            Value::Table(_) => Self::parse_table(v),
            other => Err(Error::invalid_value(
                "dispersion",
                format!("must be a name or a table, got {}", other.type_name()),
            )),
        }
    }

    fn parse_table(v: &Value) -> Result<Self> {
        let Value::Table(entries) = v else { unreachable!("a table") };
        let mut d = Dispersion::default();
        for (key, x) in entries {
            match key.as_str() {
                "effectiveness_fault" => d.effectiveness_fault = Some(parse_effectiveness(x)?),
                "disturbance_fault" => d.disturbance_fault = Some(parse_disturbance(x)?),
                name => {
                    let i = quantity_index(name)?;
                    let q = &quantities()[i];
                    let dist = Distribution::parse(name, x, q.valid, q.nominal, q.integer)?;
                    d.quantities.retain(|(j, _)| *j != i);
                    d.quantities.push((i, dist));
                }
            }
        }
        d.quantities.sort_by_key(|(i, _)| *i);
        Ok(d)
    }

    /// The spec as a table (the name for a named one).
    pub fn to_value(&self) -> Value {
        if let Some(name) = self.name {
            return Value::Str(name.into());
        }
        let mut t: Vec<(String, Value)> = self
            .quantities
            .iter()
            .map(|(i, d)| (quantities()[*i].name.clone(), d.to_value()))
            .collect();
        if let Some(f) = self.effectiveness_fault {
            let channel = match f.channel {
                FaultChannel::Any => "any",
                FaultChannel::Named(c) => c.name(),
            };
            t.push((
                "effectiveness_fault".into(),
                Value::Table(vec![
                    ("probability".into(), Value::Float(f.probability)),
                    ("channel".into(), Value::Str(channel.into())),
                    ("fraction".into(), f.fraction.to_value()),
                    ("onset".into(), f.onset.to_value()),
                ]),
            ));
        }
        if let Some(f) = self.disturbance_fault {
            let torque = Channel::ALL
                .iter()
                .zip(f.torque)
                .map(|(c, d)| (c.name().to_string(), d.to_value()))
                .collect();
            t.push((
                "disturbance_fault".into(),
                Value::Table(vec![
                    ("probability".into(), Value::Float(f.probability)),
                    ("onset".into(), f.onset.to_value()),
                    ("torque".into(), Value::Table(torque)),
                    ("scale".into(), f.scale.to_value()),
                ]),
            ));
        }
        Value::Table(t)
    }

    /// Refuses a fault onset that can fall past `duration` (s), the episode's length, by name.
    pub fn check_duration(&self, duration: f64) -> Result<()> {
        let range = Valid::closed(0.0, duration);
        let onsets = [
            ("effectiveness_fault.onset", self.effectiveness_fault.map(|f| f.onset)),
            ("disturbance_fault.onset", self.disturbance_fault.map(|f| f.onset)),
        ];
        for (name, onset) in onsets {
            if let Some(d) = onset
                && d.upper() > duration
            {
                return Err(Error::invalid(name, d.upper(), format!("{range} s (within the episode)")));
            }
        }
        Ok(())
    }

    /// The conditions of the scenario seeded `seed`: a pure function of `(seed, self)`.
    pub fn draw(&self, seed: u64) -> Conditions {
        let base = StableRng::seed_from_u64(seed).fork(CONDITIONS_TAG);
        let values = self
            .quantities
            .iter()
            .map(|(i, d)| {
                let q = &quantities()[*i];
                (*i, d.draw(&mut base.fork(tag(&q.name)), q.integer))
            })
            .collect();
        let effectiveness = self.effectiveness_fault.and_then(|f| {
            let mut g = base.fork(tag("effectiveness_fault"));
            // Every value is drawn whether the fault happens or not, in this order, so that a
            // changed probability changes which scenarios have it, not what they have.
            let happens = g.uniform() < f.probability;
            let channel = match f.channel {
                FaultChannel::Any => Channel::ALL[g.index(3)],
                FaultChannel::Named(c) => c,
            };
            let fraction = f.fraction.draw(&mut g, false);
            let onset = f.onset.draw(&mut g, false);
            happens.then_some(EffectivenessFault { channel, fraction, onset })
        });
        let disturbance = self.disturbance_fault.and_then(|f| {
            let mut g = base.fork(tag("disturbance_fault"));
            let happens = g.uniform() < f.probability;
            let onset = f.onset.draw(&mut g, false);
            let torque = f.torque.map(|d| d.draw(&mut g, false));
            let scale = f.scale.draw(&mut g, false);
            happens.then_some(DisturbanceFault { onset, torque, scale })
        });
        Conditions {
            values,
            faults: Faults {
                effectiveness,
                disturbance,
            },
        }
    }
}

fn fault_entries<'a>(name: &str, v: &'a Value, allowed: &[&str]) -> Result<&'a [(String, Value)]> {
    let Value::Table(entries) = v else {
        return Err(Error::invalid_value(name, format!("must be a table, got {}", v.type_name())));
    };
    if let Some((k, _)) = entries.iter().find(|(k, _)| !allowed.contains(&k.as_str())) {
        return Err(Error::unknown(format!("{name}.{k}"), k.as_str(), allowed));
    }
    Ok(entries)
}

fn entry<'a>(entries: &'a [(String, Value)], key: &str) -> Option<&'a Value> {
    entries.iter().find(|(k, _)| k == key).map(|(_, x)| x)
}

fn required<'a>(name: &str, entries: &'a [(String, Value)], key: &str) -> Result<&'a Value> {
    entry(entries, key).ok_or_else(|| Error::invalid_value(format!("{name}.{key}"), "is required"))
}

fn probability(name: &str, entries: &[(String, Value)]) -> Result<f64> {
    let p = number(&format!("{name}.probability"), required(name, entries, "probability")?)?;
    PROBABILITY.check(format!("{name}.probability"), p)
}

fn parse_effectiveness(v: &Value) -> Result<EffectivenessFaultSpec> {
    const NAME: &str = "effectiveness_fault";
    let e = fault_entries(NAME, v, &["probability", "channel", "fraction", "onset"])?;
    let channel = match entry(e, "channel") {
        None => FaultChannel::Any,
        Some(Value::Str(s)) if s == "any" => FaultChannel::Any,
        Some(Value::Str(s)) => FaultChannel::Named(
            Channel::by_name(s).map_err(|_| Error::unknown(format!("{NAME}.channel"), s.as_ref(), &["any", "roll", "yaw", "pitch"]))?,
        ),
        Some(other) => {
            return Err(Error::invalid_value(
                format!("{NAME}.channel"),
                format!("must be a string, got {}", other.type_name()),
            ));
        }
    };
    Ok(EffectivenessFaultSpec {
        probability: probability(NAME, e)?,
        channel,
        fraction: Distribution::parse(
            &format!("{NAME}.fraction"),
            required(NAME, e, "fraction")?,
            FAULT_FRACTION_RANGE,
            1.0,
            false,
        )?,
        onset: Distribution::parse(&format!("{NAME}.onset"), required(NAME, e, "onset")?, ONSET, 0.0, false)?,
    })
}

fn parse_disturbance(v: &Value) -> Result<DisturbanceFaultSpec> {
    const NAME: &str = "disturbance_fault";
    let e = fault_entries(NAME, v, &["probability", "onset", "torque", "scale"])?;
    let mut torque = [Distribution::Fixed(0.0); 3];
    if let Some(t) = entry(e, "torque") {
        let t = fault_entries(&format!("{NAME}.torque"), t, &Channel::NAMES)?;
        for (k, x) in t {
            let c = Channel::by_name(k)? as usize;
            torque[c] = Distribution::parse(&format!("{NAME}.torque.{k}"), x, FAULT_TORQUE_RANGE, 0.0, false)?;
        }
    }
    let scale = match entry(e, "scale") {
        None => Distribution::Fixed(1.0),
        Some(x) => Distribution::parse(&format!("{NAME}.scale"), x, FAULT_SCALE_RANGE, 1.0, false)?,
    };
    Ok(DisturbanceFaultSpec {
        probability: probability(NAME, e)?,
        onset: Distribution::parse(&format!("{NAME}.onset"), required(NAME, e, "onset")?, ONSET, 0.0, false)?,
        torque,
        scale,
    })
}

fn table(entries: Vec<(&str, Value)>) -> Value {
    Value::Table(entries.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
}

fn uniform(low: f64, high: f64) -> Value {
    table(vec![
        ("dist", Value::Str("uniform".into())),
        ("low", Value::Float(low)),
        ("high", Value::Float(high)),
    ])
}

/// A normal around 1 with sigma a third of `bound`, truncated at 3 sigma: `morphenv robustness`'s
/// default vehicle scales.
fn scale_within(bound: f64) -> Value {
    table(vec![
        ("dist", Value::Str("truncnormal".into())),
        ("mean", Value::Float(1.0)),
        ("sigma", Value::Float(bound / 3.0)),
        ("low", Value::Float(1.0 - bound)),
        ("high", Value::Float(1.0 + bound)),
    ])
}

/// `default-v0`: typical pre-flight uncertainty, hard but flyable (why each range: `docs/conditions.md`).
fn default_v0_spec() -> Value {
    let mut t: Vec<(String, Value)> = Vec::new();
    // The vehicle: `morphenv robustness`'s default bounds (mass 5 %, inertias 10 %, aerodynamic
    // coefficients 15 %, control effectiveness 20 %, each a 3-sigma truncated normal).
    for (names, bound) in [
        (&["mass"][..], 0.05),
        (&["inertia_x", "inertia_y", "inertia_z"][..], 0.10),
        (&["C_A", "C_N", "C_Z", "C_m", "C_n", "C_l"][..], 0.15),
        (&["C_m_delta", "C_n_delta", "C_l_delta"][..], 0.20),
    ] {
        for n in names {
            t.push((format!("vehicle_scale.{n}"), scale_within(bound)));
        }
    }
    // Input delay up to 10 control steps (0.1 s): the paper's gains degrade strongly past that
    // (ATAE 82 at 10 steps, 173 at 20), and tuned-mmfac-v0 fails every scenario at 20.
    t.push(("input_delay_steps".into(), uniform(0.0, 10.0)));
    // Measurement delay: a sensor pipeline's 0-2 steps.
    t.push(("delay_steps".into(), uniform(0.0, 2.0)));
    // Noise: up to test-noise-v0's level (1e-4 rad, 1e-3 rad/s).
    t.push(("sensor_angle_std".into(), uniform(0.0, 1e-4)));
    t.push(("sensor_rate_std".into(), uniform(0.0, 1e-3)));
    // Bias: up to 0.1 deg (1.7e-3 rad) per angle, an alignment error of an IMU.
    for c in Channel::NAMES {
        t.push((format!("sensor_bias.{c}"), uniform(-1.7e-3, 1.7e-3)));
    }
    // A quarter of the scenarios lose 20-70 % of one channel's effectiveness at a time in 5-30 s.
    t.push((
        "effectiveness_fault".into(),
        table(vec![
            ("probability", Value::Float(0.25)),
            ("channel", Value::Str("any".into())),
            ("fraction", uniform(0.3, 0.8)),
            ("onset", uniform(5.0, 30.0)),
        ]),
    ));
    // A quarter meet a disturbance regime change in 5-30 s: the disturbance up to doubled and a
    // constant torque of up to 20 N m per channel (eq. 43's peak in yaw and pitch).
    t.push((
        "disturbance_fault".into(),
        table(vec![
            ("probability", Value::Float(0.25)),
            ("onset", uniform(5.0, 30.0)),
            ("torque", table(Channel::NAMES.iter().map(|c| (*c, uniform(-20.0, 20.0))).collect())),
            ("scale", uniform(1.0, 2.0)),
        ]),
    ));
    Value::Table(t)
}

impl FieldType for Dispersion {
    const KIND: Kind = Kind::Choice(&Dispersion::NAMES);

    fn to_value(&self) -> Value {
        Dispersion::to_value(self)
    }

    fn from_value(v: &Value, field: &Field) -> Result<Self> {
        Dispersion::parse(v).map_err(|e| if field.name == "dispersion" { e } else { e.within(field.name) })
    }
}

/// The hidden conditions of one scenario, drawn by [`Dispersion::draw`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Conditions {
    /// `(index in quantities(), value)`, in [`quantities`] order.
    pub values: Vec<(usize, f64)>,
    /// The faults drawn.
    pub faults: Faults,
}

impl Conditions {
    /// Whether nothing was drawn.
    pub fn is_none(&self) -> bool {
        self.values.is_empty() && self.faults.is_none()
    }

    /// Puts the conditions into `scenario`: a dispersed delay, noise level or bias replaces the
    /// scenario's own; a vehicle scale multiplies its vehicle (a `vehicle_scale` option included);
    /// the faults are the scenario's. Refused, by name, when a fault's onset falls past the
    /// scenario's end.
    pub fn apply(&self, scenario: &mut Scenario) -> Result<()> {
        let mut scale = VehicleScale::default();
        let mut scaled = false;
        for &(i, v) in &self.values {
            let name = quantities()[i].name.as_str();
            match name {
                "input_delay_steps" => scenario.input_delay_steps = v as usize,
                "delay_steps" => scenario.delay_steps = v as usize,
                "sensor_angle_std" => scenario.sensor_noise.angle_std = v,
                "sensor_rate_std" => scenario.sensor_noise.rate_std = v,
                _ => {
                    if let Some(c) = name.strip_prefix("sensor_bias.") {
                        scenario.sensor_noise.angle_bias[Channel::by_name(c)? as usize] = v;
                    } else if let Some(f) = name.strip_prefix("vehicle_scale.") {
                        scale.set(f, &Value::Float(v))?;
                        scaled = true;
                    }
                }
            }
        }
        if scaled {
            scenario.plant.vehicle = scale.apply(&scenario.plant.vehicle);
        }
        scenario.faults = self.faults;
        scenario.faults.validate(scenario.steps as f64 * scenario.dt)
    }

    /// The drawn values as `(name, value)` pairs, faults as tables: what `info["conditions"]` holds.
    pub fn to_value(&self) -> Value {
        let mut t: Vec<(String, Value)> = self
            .values
            .iter()
            .map(|&(i, v)| {
                let q = &quantities()[i];
                let value = if q.integer { Value::Int(v as i128) } else { Value::Float(v) };
                (q.name.clone(), value)
            })
            .collect();
        if let Some(f) = self.faults.effectiveness {
            t.push((
                "effectiveness_fault".into(),
                table(vec![
                    ("channel", Value::Str(f.channel.name().into())),
                    ("fraction", Value::Float(f.fraction)),
                    ("onset", Value::Float(f.onset)),
                ]),
            ));
        }
        if let Some(f) = self.faults.disturbance {
            t.push((
                "disturbance_fault".into(),
                table(vec![
                    ("onset", Value::Float(f.onset)),
                    (
                        "torque",
                        table(Channel::NAMES.iter().zip(f.torque).map(|(c, x)| (*c, Value::Float(x))).collect()),
                    ),
                    ("scale", Value::Float(f.scale)),
                ]),
            ));
        }
        Value::Table(t)
    }

    /// Every drawn value's bits in a fixed order, for the scenario's fingerprint.
    pub fn digest_words(&self) -> Vec<u64> {
        let mut w = Vec::new();
        for &(i, v) in &self.values {
            w.push(tag(&quantities()[i].name));
            w.push(v.to_bits());
        }
        if let Some(f) = self.faults.effectiveness {
            w.extend([
                tag("effectiveness_fault"),
                f.channel as u64,
                f.fraction.to_bits(),
                f.onset.to_bits(),
            ]);
        }
        if let Some(f) = self.faults.disturbance {
            w.extend([tag("disturbance_fault"), f.onset.to_bits(), f.scale.to_bits()]);
            w.extend(f.torque.map(f64::to_bits));
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(entries: Vec<(&str, Value)>) -> Value {
        table(entries)
    }

    #[test]
    fn none_draws_nothing_and_default_draws_in_range() {
        assert!(Dispersion::none().draw(7).is_none());
        let d = Dispersion::by_name("default-v0").unwrap();
        for seed in 0..200 {
            let c = d.draw(seed);
            for &(i, v) in &c.values {
                let q = &quantities()[i];
                assert!(q.valid.contains(v), "{} = {v}", q.name);
                if q.integer {
                    assert_eq!(v.fract(), 0.0);
                }
            }
            let mut s = Scenario::default();
            c.apply(&mut s).unwrap();
            s.validate().unwrap();
        }
    }

    #[test]
    fn draws_are_pure_and_per_quantity() {
        let d = Dispersion::by_name("default-v0").unwrap();
        assert_eq!(d.draw(3), d.draw(3));
        assert_ne!(d.draw(3), d.draw(4));
        // Dropping one quantity leaves the others' draws as they were.
        let mut fewer = d.clone();
        fewer.quantities.remove(0);
        let (a, b) = (d.draw(11), fewer.draw(11));
        assert_eq!(&a.values[1..], &b.values[..]);
        assert_eq!(a.faults, b.faults);
    }

    #[test]
    fn bad_specs_are_refused_by_name() {
        let cases: Vec<(Value, &str)> = vec![
            (spec(vec![("wind", Value::Float(1.0))]), "dispersion"),
            (spec(vec![("input_delay_steps", Value::Int(101))]), "input_delay_steps"),
            (spec(vec![("input_delay_steps", uniform(0.0, 101.0))]), "input_delay_steps.high"),
            (
                spec(vec![(
                    "vehicle_scale.mass",
                    table(vec![("dist", Value::Str("normal".into())), ("sigma", Value::Float(0.1))]),
                )]),
                "vehicle_scale.mass.dist",
            ),
            (
                spec(vec![(
                    "effectiveness_fault",
                    table(vec![
                        ("probability", Value::Float(1.0)),
                        ("fraction", Value::Float(1.5)),
                        ("onset", Value::Float(1.0)),
                    ]),
                )]),
                "effectiveness_fault.fraction",
            ),
            (
                spec(vec![(
                    "effectiveness_fault",
                    table(vec![
                        ("probability", Value::Float(1.0)),
                        ("fraction", Value::Float(0.0)),
                        ("onset", Value::Float(1.0)),
                    ]),
                )]),
                "effectiveness_fault.fraction",
            ),
            (Value::Str("wild".into()), "dispersion"),
        ];
        for (v, name) in cases {
            let err = Dispersion::parse(&v).unwrap_err();
            assert_eq!(err.name(), name, "{err}");
        }
        let late = spec(vec![(
            "effectiveness_fault",
            table(vec![
                ("probability", Value::Float(1.0)),
                ("fraction", Value::Float(0.5)),
                ("onset", Value::Float(40.0)),
            ]),
        )]);
        let err = Dispersion::parse(&late).unwrap().check_duration(36.0).unwrap_err();
        assert_eq!(err.name(), "effectiveness_fault.onset", "{err}");
    }

    #[test]
    fn a_spec_round_trips_through_its_value() {
        let d = Dispersion::by_name("default-v0").unwrap();
        let table = Dispersion::spec_of("default-v0").unwrap();
        let back = Dispersion::parse(&Dispersion { name: None, ..d.clone() }.to_value()).unwrap();
        assert_eq!(back, Dispersion { name: None, ..d });
        assert_eq!(Dispersion::parse(&table).unwrap().name, None);
    }
}
