//! Config schemas: every user-facing config field declared once, beside its value.
//!
//! A config struct is written with [`config_struct!`](crate::config_struct): each field carries its
//! doc comment (the meaning), its unit, its default and its valid range in one place, and the
//! macro derives the struct, its `Default`, and [`Configurable`]: the field list
//! ([`Configurable::FIELDS`]), get and set by name. The binding converts Python values to
//! [`Value`]s mechanically and calls [`Configurable::set`]; Python reads the defaults, docs and
//! ranges back through the same table, so no layer restates them.
//!
//! Nested configs (a table field such as `randomization` or `gains`) are reached by dotted
//! names: `set("randomization.speed_min", ...)`.

use std::borrow::Cow;
use std::fmt;

use crate::error::{Error, Result};

/// A config value as it crosses the boundary: what Python's `None`, `bool`, `int`, `float`,
/// `str` and `dict` become.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// No value: an optional field left at "none".
    None,
    /// A flag.
    Bool(bool),
    /// A whole number.
    Int(i128),
    /// A real number.
    Float(f64),
    /// A name (a choice).
    Str(Cow<'static, str>),
    /// A nested config: `(field, value)` in declaration order.
    Table(Vec<(String, Value)>),
}

impl Value {
    /// What kind of value this is, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::None => "none",
            Value::Bool(_) => "a bool",
            Value::Int(_) => "an integer",
            Value::Float(_) => "a float",
            Value::Str(_) => "a string",
            Value::Table(_) => "a table",
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::None => f.write_str("None"),
            Value::Bool(b) => write!(f, "{}", if *b { "True" } else { "False" }),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => write!(f, "{x}"),
            Value::Str(s) => write!(f, "{s:?}"),
            Value::Table(t) => {
                f.write_str("{")?;
                for (i, (k, v)) in t.iter().enumerate() {
                    write!(f, "{}{k}: {v}", if i > 0 { ", " } else { "" })?;
                }
                f.write_str("}")
            }
        }
    }
}

/// One end of a numeric range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// The value itself is allowed.
    Closed(f64),
    /// Values up to (or down from) it, not itself.
    Open(f64),
}

/// What values a field accepts, beyond its type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Valid {
    /// Any value of the type (a flag, a choice, a table: the type says it all).
    Any,
    /// A numeric interval; an infinite end is written `inf` and is allowed only when closed.
    Range(End, End),
}

impl Valid {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Valid::Range(End::Closed(lo), End::Closed(hi))
    }
    /// `(lo, hi]`.
    pub const fn left_open(lo: f64, hi: f64) -> Self {
        Valid::Range(End::Open(lo), End::Closed(hi))
    }
    /// `[lo, inf)`: finite values from `lo` on.
    pub const fn at_least(lo: f64) -> Self {
        Valid::Range(End::Closed(lo), End::Open(f64::INFINITY))
    }
    /// `(0, inf)`: finite positive values.
    pub const fn positive() -> Self {
        Valid::Range(End::Open(0.0), End::Open(f64::INFINITY))
    }
    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Valid::Range(End::Open(lo), End::Open(hi))
    }

    /// Whether `x` is inside. NaN never is.
    pub fn contains(&self, x: f64) -> bool {
        match *self {
            Valid::Any => !x.is_nan(),
            Valid::Range(lo, hi) => {
                let above = match lo {
                    End::Closed(l) => x >= l,
                    End::Open(l) => x > l,
                };
                let below = match hi {
                    End::Closed(h) => x <= h,
                    End::Open(h) => x < h,
                };
                above && below
            }
        }
    }

    /// Checks `x`, with an error naming `name` and this range (a NaN, or an infinity the range
    /// does not take, is "not finite").
    pub fn check(&self, name: impl fmt::Display, x: f64) -> Result<f64> {
        if self.contains(x) {
            Ok(x)
        } else if !x.is_finite() {
            Err(Error::NonFinite {
                name: name.to_string(),
                value: x,
            })
        } else {
            Err(Error::invalid(name.to_string(), x, self.to_string()))
        }
    }
}

fn write_number(f: &mut fmt::Formatter<'_>, x: f64) -> fmt::Result {
    if x == f64::INFINITY {
        f.write_str("inf")
    } else if x == f64::NEG_INFINITY {
        f.write_str("-inf")
    } else if x != 0.0 && (x.abs() < 1e-4 || x.abs() >= 1e7) {
        write!(f, "{x:e}")
    } else {
        write!(f, "{x}")
    }
}

impl fmt::Display for Valid {
    /// Interval notation: `[0, 100]`, `(0, inf)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Valid::Any => f.write_str("any"),
            Valid::Range(lo, hi) => {
                let (open, l) = match lo {
                    End::Closed(l) => ("[", l),
                    End::Open(l) => ("(", l),
                };
                let (close, h) = match hi {
                    End::Closed(h) => ("]", h),
                    End::Open(h) => (")", h),
                };
                f.write_str(open)?;
                write_number(f, l)?;
                f.write_str(", ")?;
                write_number(f, h)?;
                f.write_str(close)
            }
        }
    }
}

/// The type of a field's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A real number.
    Float,
    /// A whole number.
    Int,
    /// A flag.
    Bool,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// A nested config, whose schema is [`Configurable::FIELDS`] of the named type.
    Table(&'static str),
}

impl Kind {
    /// The kind as a word: `float`, `int`, `bool`, `str`, `table`.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::Float => "float",
            Kind::Int => "int",
            Kind::Bool => "bool",
            Kind::Choice(_) => "str",
            Kind::Table(_) => "table",
        }
    }
}

/// One field of a config: what [`config_struct!`](crate::config_struct) records beside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// The name, as in files, Python keyword arguments and dotted paths.
    pub name: &'static str,
    /// Its meaning: the field's doc comment.
    pub doc: &'static str,
    /// SI unit (`rad`, `N m`, `s`), `1` for a plain number, `` for names, flags and tables.
    pub unit: &'static str,
    /// The value's type.
    pub kind: Kind,
    /// `None` is accepted (meaning stated in `doc`).
    pub optional: bool,
    /// The range a number must lie in.
    pub valid: Valid,
}

impl Field {
    /// What is valid, as a message fragment: `[0, 100]`, `one of "mfac", "ideal"`, `a table`.
    pub fn valid_text(&self) -> String {
        let base = match self.kind {
            Kind::Choice(names) => names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", "),
            Kind::Bool => "True or False".to_string(),
            Kind::Table(t) => format!("a table of {t} fields"),
            Kind::Float | Kind::Int => {
                let range = self.valid.to_string();
                if self.kind == Kind::Int {
                    format!("an integer in {range}")
                } else {
                    range
                }
            }
        };
        if self.optional { format!("{base}, or None") } else { base }
    }
}

/// A config whose fields are declared with [`config_struct!`](crate::config_struct).
pub trait Configurable: Sized {
    /// Every field, in declaration order.
    const FIELDS: &'static [Field];

    /// The value of field `name` (dotted for nested configs).
    fn get(&self, name: &str) -> Result<Value>;

    /// Sets field `name` (dotted for nested configs) after checking its type and range; refused
    /// with nothing changed. Cross-field rules are checked by the config's own `validate`.
    fn set(&mut self, name: &str, value: &Value) -> Result<()>;

    /// The field called `name` (top level), if any.
    fn field(name: &str) -> Option<&'static Field> {
        Self::FIELDS.iter().find(|f| f.name == name)
    }

    /// Every field's value, in declaration order (nested configs as tables).
    fn values(&self) -> Vec<(String, Value)> {
        Self::FIELDS
            .iter()
            .map(|f| (f.name.to_string(), self.get(f.name).expect("a declared field")))
            .collect()
    }
}

/// The names of a config's fields, for "unknown field" errors.
pub fn field_names(fields: &[Field]) -> Vec<&'static str> {
    fields.iter().map(|f| f.name).collect()
}

/// The error for dotted name `path` whose first part `fields` does not have; `scope` names the config.
pub fn unknown_field(scope: &str, path: &str, fields: &[Field]) -> Error {
    Error::UnknownField {
        config: scope.into(),
        path: path.into(),
        field: split_path(path).0.into(),
        fields: field_names(fields).into_iter().map(String::from).collect(),
    }
}

fn wrong_type(name: &str, expected: &str, got: &Value) -> Error {
    Error::invalid_value(name, format!("must be {expected}, got {}", got.type_name()))
}

/// A type a config field can have: how it converts to and from a [`Value`].
pub trait FieldType: Sized {
    /// The kind recorded in the field's [`Field`].
    const KIND: Kind;
    /// Whether `None` is a value of it.
    const OPTIONAL: bool = false;

    /// The field's value.
    fn to_value(&self) -> Value;

    /// The value `v` for `field`, with its type and range checked.
    fn from_value(v: &Value, field: &Field) -> Result<Self>;

    /// Sets a nested field (`rest` of a dotted name); only tables have any.
    fn set_nested(&mut self, rest: &str, _v: &Value, field: &Field) -> Result<()> {
        Err(Error::invalid_value(
            format!("{}.{rest}", field.name),
            format!("{} is not a table", field.name),
        ))
    }

    /// Gets a nested field; only tables have any.
    fn get_nested(&self, rest: &str, field: &Field) -> Result<Value> {
        Err(Error::invalid_value(
            format!("{}.{rest}", field.name),
            format!("{} is not a table", field.name),
        ))
    }
}

impl FieldType for f64 {
    const KIND: Kind = Kind::Float;

    fn to_value(&self) -> Value {
        Value::Float(*self)
    }

    fn from_value(v: &Value, field: &Field) -> Result<Self> {
        let x = match v {
            Value::Float(x) => *x,
            Value::Int(i) => *i as f64,
            other => return Err(wrong_type(field.name, "a float", other)),
        };
        field.valid.check(field.name, x)
    }
}

macro_rules! integer_field_type {
    ($($t:ty),*) => {$(
        impl FieldType for $t {
            const KIND: Kind = Kind::Int;

            fn to_value(&self) -> Value {
                Value::Int(*self as i128)
            }

            fn from_value(v: &Value, field: &Field) -> Result<Self> {
                let Value::Int(i) = v else {
                    return Err(wrong_type(field.name, "an integer", v));
                };
                // The range's ends are f64; every integer field's bounds are far below 2^53.
                if !field.valid.contains(*i as f64) || <$t>::try_from(*i).is_err() {
                    return Err(Error::invalid(field.name, i, field.valid_text()));
                }
                Ok(*i as $t)
            }
        }
    )*};
}

integer_field_type!(usize, u32, u64);

impl FieldType for bool {
    const KIND: Kind = Kind::Bool;

    fn to_value(&self) -> Value {
        Value::Bool(*self)
    }

    fn from_value(v: &Value, field: &Field) -> Result<Self> {
        match v {
            Value::Bool(b) => Ok(*b),
            other => Err(wrong_type(field.name, "a bool", other)),
        }
    }
}

impl<T: FieldType> FieldType for Option<T> {
    const KIND: Kind = T::KIND;
    const OPTIONAL: bool = true;

    fn to_value(&self) -> Value {
        self.as_ref().map_or(Value::None, T::to_value)
    }

    fn from_value(v: &Value, field: &Field) -> Result<Self> {
        match v {
            Value::None => Ok(None),
            other => T::from_value(other, field).map(Some),
        }
    }
}

/// An enum chosen by name (`"mfac"`, `"ideal"`): the field type of every choice.
pub trait Named: Sized + Copy + 'static {
    /// Every name, in the enum's order.
    const NAMES: &'static [&'static str];
    /// The variant called `name`; the error lists the names.
    fn by_name(name: &str) -> Result<Self>;
    /// This variant's name.
    fn name(self) -> &'static str;
}

impl<T: Named> FieldType for T {
    const KIND: Kind = Kind::Choice(T::NAMES);

    fn to_value(&self) -> Value {
        Value::Str(Cow::Borrowed(self.name()))
    }

    fn from_value(v: &Value, field: &Field) -> Result<Self> {
        match v {
            Value::Str(s) => T::by_name(s).map_err(|_| Error::unknown(field.name, s.as_ref(), T::NAMES)),
            other => Err(wrong_type(field.name, "a string", other)),
        }
    }
}

/// Declares a config struct with [`Configurable`] (see the module docs). Each field is
/// `doc comments, name: type = default; "unit"; valid range`. Also implements `Default` from the
/// declared defaults, and [`FieldType`], so the struct can be a table field of another config.
#[macro_export]
macro_rules! config_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident: $scope:literal {
            $(
                $(#[doc = $doc:literal])*
                $field:ident: $ty:ty = $default:expr; $unit:literal; $valid:expr
            ),* $(,)?
        }
    ) => {
        $crate::schema_struct! {
            $(#[$meta])*
            pub struct $name: $scope {
                $(
                    $(#[doc = $doc])*
                    $field: $ty; $unit; $valid,
                )*
            }
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $($field: $default,)* }
            }
        }

        $crate::table_field_type!($name, $scope);
    };
}

/// [`config_struct!`] without the defaults: for configs whose values come from elsewhere (the
/// paper's gains differ per channel). Each field is `doc comments, name: type; "unit"; valid`.
#[macro_export]
macro_rules! schema_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident: $scope:literal {
            $(
                $(#[doc = $doc:literal])*
                $field:ident: $ty:ty; $unit:literal; $valid:expr
            ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        pub struct $name {
            $(
                $(#[doc = $doc])*
                #[doc = concat!("\n\nUnit: `", $unit, "`. Valid: `", stringify!($valid), "`.")]
                pub $field: $ty,
            )*
        }

        impl $crate::schema::Configurable for $name {
            const FIELDS: &'static [$crate::schema::Field] = &[$(
                $crate::schema::Field {
                    name: stringify!($field),
                    doc: concat!($($doc, "\n"),*),
                    unit: $unit,
                    kind: <$ty as $crate::schema::FieldType>::KIND,
                    optional: <$ty as $crate::schema::FieldType>::OPTIONAL,
                    valid: $valid,
                },
            )*];

            fn get(&self, name: &str) -> $crate::Result<$crate::schema::Value> {
                let (head, rest) = $crate::schema::split_path(name);
                match head {
                    $(stringify!($field) => match rest {
                        None => Ok($crate::schema::FieldType::to_value(&self.$field)),
                        Some(rest) => $crate::schema::FieldType::get_nested(
                            &self.$field, rest, Self::field(head).expect("declared")),
                    },)*
                    _ => Err($crate::schema::unknown_field($scope, name, Self::FIELDS)),
                }
            }

            fn set(&mut self, name: &str, value: &$crate::schema::Value) -> $crate::Result<()> {
                let (head, rest) = $crate::schema::split_path(name);
                match head {
                    $(stringify!($field) => {
                        let field = Self::field(head).expect("declared");
                        match rest {
                            None => self.$field = <$ty as $crate::schema::FieldType>::from_value(value, field)?,
                            Some(rest) => $crate::schema::FieldType::set_nested(&mut self.$field, rest, value, field)?,
                        }
                    })*
                    _ => return Err($crate::schema::unknown_field($scope, name, Self::FIELDS)),
                }
                Ok(())
            }
        }
    };
}

/// [`FieldType`] for a [`Configurable`] type, so it can be a table field of another config: set
/// as a whole from a table (every key checked, the rest at their defaults) or field by field
/// through dotted names.
#[macro_export]
macro_rules! table_field_type {
    ($name:ty, $scope:literal) => {
        impl $crate::schema::FieldType for $name {
            const KIND: $crate::schema::Kind = $crate::schema::Kind::Table($scope);

            fn to_value(&self) -> $crate::schema::Value {
                $crate::schema::Value::Table($crate::schema::Configurable::values(self))
            }

            fn from_value(v: &$crate::schema::Value, field: &$crate::schema::Field) -> $crate::Result<Self> {
                let $crate::schema::Value::Table(entries) = v else {
                    return Err($crate::Error::invalid_value(
                        field.name,
                        format!("expected a table, got {}", v.type_name()),
                    ));
                };
                let mut out = <$name>::default();
                for (k, x) in entries {
                    $crate::schema::Configurable::set(&mut out, k, x).map_err(|e| e.within(field.name))?;
                }
                Ok(out)
            }

            fn set_nested(&mut self, rest: &str, v: &$crate::schema::Value, field: &$crate::schema::Field) -> $crate::Result<()> {
                $crate::schema::Configurable::set(self, rest, v).map_err(|e| e.within(field.name))
            }

            fn get_nested(&self, rest: &str, field: &$crate::schema::Field) -> $crate::Result<$crate::schema::Value> {
                $crate::schema::Configurable::get(self, rest).map_err(|e| e.within(field.name))
            }
        }
    };
}

/// `"a.b.c"` -> `("a", Some("b.c"))`.
pub fn split_path(name: &str) -> (&str, Option<&str>) {
    match name.split_once('.') {
        Some((head, rest)) => (head, Some(rest)),
        None => (name, None),
    }
}

/// A field's doc as one line of prose: each line trimmed, joined with spaces.
pub fn doc_text(doc: &str) -> String {
    doc.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Mode {
        Fast,
        Slow,
    }

    impl Named for Mode {
        const NAMES: &'static [&'static str] = &["fast", "slow"];
        fn by_name(name: &str) -> Result<Self> {
            match name {
                "fast" => Ok(Mode::Fast),
                "slow" => Ok(Mode::Slow),
                other => Err(Error::unknown("mode", other, Self::NAMES)),
            }
        }
        fn name(self) -> &'static str {
            Self::NAMES[self as usize]
        }
    }

    crate::config_struct! {
        /// Inner test config.
        #[derive(Debug, Clone, PartialEq)]
        pub struct Inner: "inner" {
            /// A gain.
            gain: f64 = 0.5; "1"; Valid::left_open(0.0, 1.0),
        }
    }

    crate::config_struct! {
        /// Outer test config.
        #[derive(Debug, Clone, PartialEq)]
        pub struct Outer: "outer" {
            /// Steps,
            /// over two lines.
            steps: usize = 10; "1"; Valid::closed(1.0, 100.0),
            /// A length.
            length: Option<f64> = None; "m"; Valid::positive(),
            /// A mode.
            mode: Mode = Mode::Fast; ""; Valid::Any,
            /// A flag.
            flag: bool = false; ""; Valid::Any,
            /// Nested.
            inner: Inner = Inner::default(); ""; Valid::Any,
        }
    }

    #[test]
    fn fields_carry_docs_units_kinds_and_ranges() {
        let steps = Outer::field("steps").unwrap();
        assert_eq!(doc_text(steps.doc), "Steps, over two lines.");
        assert_eq!(steps.unit, "1");
        assert_eq!(steps.kind, Kind::Int);
        assert_eq!(steps.valid_text(), "an integer in [1, 100]");
        assert_eq!(Outer::field("length").unwrap().valid_text(), "(0, inf), or None");
        assert_eq!(Outer::field("mode").unwrap().kind, Kind::Choice(&["fast", "slow"]));
        assert_eq!(Outer::field("inner").unwrap().kind, Kind::Table("inner"));
    }

    #[test]
    fn set_checks_type_and_range_and_changes_nothing_when_refused() {
        let mut c = Outer::default();
        c.set("steps", &Value::Int(7)).unwrap();
        c.set("length", &Value::Float(2.0)).unwrap();
        c.set("mode", &Value::Str("slow".into())).unwrap();
        c.set("inner.gain", &Value::Int(1)).unwrap();
        assert_eq!((c.steps, c.length, c.mode, c.inner.gain), (7, Some(2.0), Mode::Slow, 1.0));
        let before = c.clone();
        let refusals = [
            (
                "steps",
                Value::Int(0),
                "steps = 0 is out of range: valid range is an integer in [1, 100]",
            ),
            ("steps", Value::Float(3.0), "steps: must be an integer, got a float"),
            ("length", Value::Float(0.0), "length = 0 is out of range: valid range is (0, inf)"),
            (
                "length",
                Value::Float(f64::INFINITY),
                "length = inf is not finite: it must be a finite number",
            ),
            (
                "mode",
                Value::Str("medium".into()),
                "unknown mode \"medium\": valid choices are fast, slow",
            ),
            (
                "inner.gain",
                Value::Float(2.0),
                "inner.gain = 2 is out of range: valid range is (0, 1]",
            ),
            (
                "inner.nope",
                Value::Float(2.0),
                "unknown inner field \"nope\" in \"inner.nope\": valid fields are gain",
            ),
            (
                "nope",
                Value::Int(1),
                "unknown outer field \"nope\": valid fields are steps, length, mode, flag, inner",
            ),
            ("flag.x", Value::Int(1), "flag.x: flag is not a table"),
        ];
        for (name, v, message) in refusals {
            assert_eq!(c.set(name, &v).unwrap_err().to_string(), message);
            assert_eq!(c, before);
        }
        assert!(matches!(c.set("length", &Value::Float(f64::NAN)), Err(Error::NonFinite { .. })));
        c.set("length", &Value::None).unwrap();
        assert_eq!(c.length, None);
    }

    #[test]
    fn values_round_trip_through_set() {
        let mut c = Outer::default();
        c.set("steps", &Value::Int(42)).unwrap();
        c.set("inner.gain", &Value::Float(0.25)).unwrap();
        let mut d = Outer::default();
        for (k, v) in c.values() {
            d.set(&k, &v).unwrap();
        }
        assert_eq!(c, d);
        assert_eq!(d.get("inner.gain").unwrap(), Value::Float(0.25));
    }
}
