//! The one error type of the core. Every fallible entry point returns [`Result`];
//! the Python binding maps each variant to one exception class.

use std::fmt;

/// Why a request to the core was refused. Refused requests never change state, except where an
/// [`Error::Internal`] says otherwise (a bug met halfway through).
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A numeric parameter outside its valid range.
    InvalidParameter {
        /// Parameter name as the user spelt it (for example `eta` or `pitch.rho1`).
        name: String,
        /// The offending value, formatted.
        value: String,
        /// The valid range, in interval notation (for example `(0, 1]`).
        valid: String,
    },
    /// A name that is not one of the accepted choices.
    UnknownChoice { name: String, value: String, choices: Vec<String> },
    /// A config field name the config does not have.
    UnknownField {
        /// Which config (`env config`, `randomization`, `mmfac gain`).
        config: String,
        /// The whole dotted name asked for (`gains.mmfac.pitch.u_max`).
        path: String,
        /// The part of it that is not a field (`u_max`).
        field: String,
        /// The fields the config has.
        fields: Vec<String>,
    },
    /// A measurement or action that is NaN or infinite.
    NonFinite { name: String, value: f64 },
    /// A value or request that is wrong as a whole (a schedule out of order, two settings that
    /// exclude each other).
    Invalid { name: String, message: String },
    /// A request the object's current state does not allow (a step before `reset` or after the
    /// end of the run): no parameter is wrong, the call comes at the wrong time.
    State { name: String, message: String },
    /// A bug in the core, caught where it cannot be left to unwind (a panic in a worker thread):
    /// not the caller's doing, so the binding raises `InternalError`, not `ParameterError`.
    Internal { message: String },
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn invalid(name: impl Into<String>, value: impl fmt::Display, valid: impl Into<String>) -> Self {
        Error::InvalidParameter {
            name: name.into(),
            value: value.to_string(),
            valid: valid.into(),
        }
    }

    pub fn unknown(name: impl Into<String>, value: impl Into<String>, choices: &[&str]) -> Self {
        Error::UnknownChoice {
            name: name.into(),
            value: value.into(),
            choices: choices.iter().map(|c| c.to_string()).collect(),
        }
    }

    pub fn invalid_value(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Invalid {
            name: name.into(),
            message: message.into(),
        }
    }

    /// A request refused because of the object's state, not its parameters.
    pub fn state(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::State {
            name: name.into(),
            message: message.into(),
        }
    }

    /// The parameter (or operation) the error is about.
    pub fn name(&self) -> &str {
        match self {
            Error::InvalidParameter { name, .. }
            | Error::UnknownChoice { name, .. }
            | Error::UnknownField { path: name, .. }
            | Error::NonFinite { name, .. }
            | Error::Invalid { name, .. }
            | Error::State { name, .. } => name,
            Error::Internal { .. } => "internal",
        }
    }

    /// What is valid, where the error says: a range (`(0, 1]`), the choices, or "finite".
    pub fn valid(&self) -> Option<String> {
        match self {
            Error::InvalidParameter { valid, .. } => Some(valid.clone()),
            Error::UnknownChoice { choices, .. } | Error::UnknownField { fields: choices, .. } => Some(choices.join(", ")),
            Error::NonFinite { .. } => Some("a finite number".into()),
            Error::Invalid { .. } | Error::State { .. } | Error::Internal { .. } => None,
        }
    }

    /// [`Error::Internal`] from a caught panic's payload, with its message when it has one.
    pub fn from_panic(payload: &(dyn std::any::Any + Send)) -> Self {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Error::Internal { message }
    }

    /// Prefixes the parameter name, so `eta` inside the pitch channel reads `pitch.eta`.
    pub fn within(self, scope: &str) -> Self {
        let scoped = |name: String| format!("{scope}.{name}");
        match self {
            Error::InvalidParameter { name, value, valid } => Error::InvalidParameter {
                name: scoped(name),
                value,
                valid,
            },
            Error::UnknownChoice { name, value, choices } => Error::UnknownChoice {
                name: scoped(name),
                value,
                choices,
            },
            Error::UnknownField {
                config,
                path,
                field,
                fields,
            } => Error::UnknownField {
                config,
                path: scoped(path),
                field,
                fields,
            },
            Error::NonFinite { name, value } => Error::NonFinite { name: scoped(name), value },
            Error::Invalid { name, message } => Error::Invalid {
                name: scoped(name),
                message,
            },
            Error::State { name, message } => Error::State {
                name: scoped(name),
                message,
            },
            internal @ Error::Internal { .. } => internal,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidParameter { name, value, valid } => {
                write!(f, "{name} = {value} is out of range: valid range is {valid}")
            }
            Error::UnknownChoice { name, value, choices } => {
                write!(f, "unknown {name} {value:?}: valid choices are {}", choices.join(", "))
            }
            Error::UnknownField {
                config,
                path,
                field,
                fields,
            } => {
                write!(f, "unknown {config} field {field:?}")?;
                if path != field {
                    write!(f, " in {path:?}")?;
                }
                write!(f, ": valid fields are {}", fields.join(", "))
            }
            Error::NonFinite { name, value } => write!(f, "{name} = {value} is not finite: it must be a finite number"),
            Error::Invalid { name, message } | Error::State { name, message } => write!(f, "{name}: {message}"),
            Error::Internal { message } => write!(f, "internal error in morphenv's Rust core (please report): {message}"),
        }
    }
}

impl std::error::Error for Error {}

/// Range checks shared by every parameter struct, each returning the error that names the parameter.
///
/// A name is anything displayable, so a composite one (`reference[2].phi`) is passed as
/// `format_args!` and only formatted when the check fails: validation runs every time a run
/// is built, and eager formatting was most of that cost.
pub(crate) mod check {
    use std::fmt::Display;

    use super::{Error, Result};

    pub fn finite(name: impl Display, v: f64) -> Result<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Error::NonFinite {
                name: name.to_string(),
                value: v,
            })
        }
    }

    /// `v > 0`, finite.
    pub fn positive(name: impl Display, v: f64) -> Result<f64> {
        finite(&name, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(Error::invalid(name.to_string(), v, "(0, inf)"))
        }
    }

    /// `v >= 0`, finite.
    pub fn non_negative(name: impl Display, v: f64) -> Result<f64> {
        finite(&name, v)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(Error::invalid(name.to_string(), v, "[0, inf)"))
        }
    }

    /// `lo < v <= hi`.
    pub fn in_left_open(name: impl Display, v: f64, lo: f64, hi: f64) -> Result<f64> {
        finite(&name, v)?;
        if v > lo && v <= hi {
            Ok(v)
        } else {
            Err(Error::invalid(name.to_string(), v, format!("({lo}, {hi}]")))
        }
    }

    /// `lo <= v <= hi`.
    pub fn in_closed(name: impl Display, v: f64, lo: f64, hi: f64) -> Result<f64> {
        finite(&name, v)?;
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(Error::invalid(name.to_string(), v, format!("[{lo}, {hi}]")))
        }
    }

    /// Nonzero and finite.
    pub fn nonzero(name: impl Display, v: f64) -> Result<f64> {
        finite(&name, v)?;
        if v != 0.0 {
            Ok(v)
        } else {
            Err(Error::invalid(name.to_string(), v, "(-inf, 0) or (0, inf)"))
        }
    }
}
