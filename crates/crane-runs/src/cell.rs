//! One value of an export row, typed: written as a CSV cell by [`std::fmt::Display`]
//! (a missing value is an empty cell) and as a JSON value by [`Cell::to_json`] (a
//! missing value, or a NaN, is `null`). The CSV tables of `cranectl export`, the MCAP
//! export and the live Foxglove view (crane-foxglove) are built from the same rows, so a
//! column has one name and one meaning wherever a user meets it.

use serde_json::Value;
use std::fmt;

/// A typed cell of a [`crate::export::Row`].
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A measurement or a setting; `None` when the sample has none (no truth on the rig,
    /// no value on an accepted action).
    Number(Option<f64>),
    /// A count, a sequence number, a stamp in ns, a pid; `None` for "none" (no command
    /// applied yet, pid of a version-1 record).
    Integer(Option<u64>),
    /// A count that may be negative (encoder counts).
    Signed(i64),
    /// A yes/no column (`saturated`); `None` when the sample is missing.
    Bool(Option<bool>),
    /// A name: a code or a set of flags as words ([`crate::codes`]); empty for "none".
    Text(String),
}

/// The JSON-schema type of a cell's column, for the topics' schemas.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A JSON number, or `null` when missing.
    Number,
    /// A JSON integer, or `null` when missing.
    Integer,
    /// `true` or `false`.
    Bool,
    /// A string (empty for "none").
    Text,
}

impl Cell {
    /// The column's type.
    pub fn kind(&self) -> Kind {
        match self {
            Cell::Number(_) => Kind::Number,
            Cell::Integer(_) | Cell::Signed(_) => Kind::Integer,
            Cell::Bool(_) => Kind::Bool,
            Cell::Text(_) => Kind::Text,
        }
    }

    /// A missing value of the same column (a missing signed count is a missing
    /// integer).
    pub fn missing(&self) -> Cell {
        match self {
            Cell::Number(_) => Cell::Number(None),
            Cell::Integer(_) | Cell::Signed(_) => Cell::Integer(None),
            Cell::Bool(_) => Cell::Bool(None),
            Cell::Text(_) => Cell::Text(String::new()),
        }
    }

    /// The value as JSON: numbers and integers as numbers (`null` if missing or not
    /// finite: JSON has no NaN), a flag as a boolean, a name as a string.
    pub fn to_json(&self) -> Value {
        match self {
            Cell::Number(Some(v)) if v.is_finite() => Value::from(*v),
            Cell::Number(_) | Cell::Integer(None) | Cell::Bool(None) => Value::Null,
            Cell::Integer(Some(v)) => Value::from(*v),
            Cell::Signed(v) => Value::from(*v),
            Cell::Bool(Some(b)) => Value::Bool(*b),
            Cell::Text(s) => Value::String(s.clone()),
        }
    }
}

impl fmt::Display for Cell {
    /// The CSV cell: the shortest form that reads back to the same value; empty for a
    /// missing one.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cell::Number(Some(v)) => write!(f, "{v}"),
            Cell::Integer(Some(v)) => write!(f, "{v}"),
            Cell::Signed(v) => write!(f, "{v}"),
            Cell::Bool(Some(b)) => write!(f, "{b}"),
            Cell::Number(None) | Cell::Integer(None) | Cell::Bool(None) => Ok(()),
            Cell::Text(s) => f.write_str(s),
        }
    }
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Number(Some(v))
    }
}

impl From<u64> for Cell {
    fn from(v: u64) -> Self {
        Cell::Integer(Some(v))
    }
}

impl From<u32> for Cell {
    fn from(v: u32) -> Self {
        Cell::Integer(Some(u64::from(v)))
    }
}

impl From<i64> for Cell {
    fn from(v: i64) -> Self {
        Cell::Signed(v)
    }
}

impl From<bool> for Cell {
    fn from(b: bool) -> Self {
        Cell::Bool(Some(b))
    }
}

impl From<String> for Cell {
    fn from(s: String) -> Self {
        Cell::Text(s)
    }
}

impl From<std::borrow::Cow<'static, str>> for Cell {
    fn from(s: std::borrow::Cow<'static, str>) -> Self {
        Cell::Text(s.into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_json_forms() {
        assert_eq!(Cell::from(0.1 + 0.2).to_string(), "0.30000000000000004");
        assert_eq!(Cell::Number(None).to_string(), "");
        assert_eq!(Cell::Integer(None).to_string(), "");
        assert_eq!(Cell::from(7u64).to_json(), Value::from(7u64));
        assert_eq!(Cell::from(f64::NAN).to_json(), Value::Null);
        assert_eq!(Cell::from(f64::NAN).to_string(), "NaN");
        assert_eq!(Cell::from(true).to_string(), "true");
        assert_eq!(
            Cell::from("armed".to_string()).to_json(),
            Value::from("armed")
        );
        assert_eq!(Cell::from(1.5).missing(), Cell::Number(None));
        assert_eq!(Cell::from(-3i64).to_string(), "-3");
        assert_eq!(Cell::from(true).missing().to_string(), "");
    }
}
