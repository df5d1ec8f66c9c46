//! The problem collector every table's checker writes to, and where paths come from.
//!
//! A message names its field by the dotted path of the file (`control.smc.ks`). That
//! path is never typed by hand: [`at!`] takes it from the very field access that reads
//! the value (`at!(smc.ks)` reads `smc.value.ks` at `<smc's path>.ks`), and [`field_path!`]
//! builds a path to another table's field from an access into [`RawConfig`] that the
//! compiler checks. A renamed or removed field in [`crate::raw`] is a compile error
//! here, not a stale name in a message. Both rely on what `raw.rs` states: a key is its
//! Rust field's name (no `serde(rename)` on fields).
//!
//! [`RawConfig`]: crate::raw::RawConfig

use super::range::Range;
use crate::FieldError;
use crate::echo::{string, value};

/// A value of the file (a number, or a whole table) and its dotted path.
#[derive(Debug, Clone)]
pub(crate) struct At<T> {
    /// The dotted path (empty for the whole file).
    pub(crate) path: String,
    /// The value as the file gives it.
    pub(crate) value: T,
}

impl<T> At<T> {
    /// The whole file, at the empty path.
    pub(crate) fn root(value: T) -> At<T> {
        At {
            path: String::new(),
            value,
        }
    }

    /// The path of `key` inside this table. Only [`at!`] calls it, with the name of the
    /// field it reads.
    pub(crate) fn key(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// The key's own name, the last of its path (for a message on a value of the same
    /// table).
    pub(crate) fn name(&self) -> &str {
        self.path.rsplit('.').next().unwrap_or(&self.path)
    }
}

impl<const N: usize> At<[f64; N]> {
    /// Element `i`, at `path[i]`.
    pub(crate) fn index(&self, i: usize) -> At<f64> {
        At {
            path: format!("{}[{i}]", self.path),
            value: self.value[i],
        }
    }
}

impl<T: Copy> At<Option<T>> {
    /// The value at the same path, if the file gives one.
    pub(crate) fn given(&self) -> Option<At<T>> {
        self.value.map(|value| At {
            path: self.path.clone(),
            value,
        })
    }
}

/// The field `key` of the table `t` (an [`At`] of a raw table), with its path:
/// `at!(t.key)` copies a plain value, `at!(&t.key)` borrows a table or a string, and
/// `at!(t, key)` takes a value a pattern bound to the field's own name (the variants
/// of `[plant.disturbance]`).
macro_rules! at {
    ($t:ident . $key:ident) => {
        $crate::checked::checker::At {
            path: $t.key(stringify!($key)),
            value: $t.value.$key,
        }
    };
    (& $t:ident . $key:ident) => {
        $crate::checked::checker::At {
            path: $t.key(stringify!($key)),
            value: &$t.value.$key,
        }
    };
    ($t:ident, $key:ident) => {
        $crate::checked::checker::At {
            path: $t.key(stringify!($key)),
            value: $key,
        }
    };
}
pub(crate) use at;

/// The dotted path of a field of the file, written as an access into
/// [`crate::raw::RawConfig`] (`field_path!(control.max_force_n)`): for messages that name
/// another table's field, and for the cross-checks.
macro_rules! field_path {
    ($($key:ident).+) => {{
        // Never called: it only makes the compiler check that the path is a field of
        // the schema.
        let _ = |raw: &$crate::raw::RawConfig| {
            let _ = &raw $(. $key)+;
        };
        [$(stringify!($key)),+].join(".")
    }};
}
pub(crate) use field_path;

/// Collects every problem of a file, so that all are reported together.
pub(crate) struct Checker {
    pub(super) problems: Vec<FieldError>,
}

impl Checker {
    /// No problem yet.
    pub(crate) fn new() -> Checker {
        Checker {
            problems: Vec::new(),
        }
    }

    /// Whether a problem was reported for any of `fields` or inside them
    /// (`simulation.limit_switches_m` covers `simulation.limit_switches_m[0]`). A
    /// cross-check is only made on values that passed their own checks: one bad value
    /// is one message.
    pub(crate) fn reported(&self, fields: &[&str]) -> bool {
        self.problems
            .iter()
            .any(|p| fields.iter().any(|f| p.field.starts_with(f)))
    }

    /// The real value `v`, reported unless inside `range`.
    pub(crate) fn f(&mut self, v: &At<f64>, range: Range) -> f64 {
        if !range.contains(v.value) {
            self.problems.push(FieldError {
                field: v.path.clone(),
                value: value(v.value),
                allowed: range.to_string(),
            });
        }
        v.value
    }

    /// Every element of `v`, each reported (as `path[i]`) unless inside `range`.
    pub(crate) fn array<const N: usize>(&mut self, v: &At<[f64; N]>, range: Range) -> [f64; N] {
        for i in 0..N {
            self.f(&v.index(i), range);
        }
        v.value
    }

    /// The whole number `v`, reported unless in `lo..=hi`, and clamped into it (so the
    /// narrowing casts of the callers are exact).
    pub(crate) fn int(&mut self, v: &At<i64>, lo: i64, hi: i64) -> i64 {
        if !(lo..=hi).contains(&v.value) {
            self.problems.push(FieldError {
                field: v.path.clone(),
                value: v.value.to_string(),
                allowed: format!("{lo} <= value <= {hi} (whole number)"),
            });
        }
        v.value.clamp(lo, hi)
    }

    /// The choice `v` names among `choices` (name, value); an unknown name is reported
    /// with `allowed` and gives the first choice, so the check goes on.
    pub(crate) fn one_of<T: Copy>(
        &mut self,
        v: &At<&String>,
        choices: &[(&str, T)],
        allowed: &str,
    ) -> T {
        match choices.iter().find(|(name, _)| *name == v.value.as_str()) {
            Some(&(_, choice)) => choice,
            None => {
                self.other(&v.path, string(v.value), allowed);
                choices[0].1
            }
        }
    }

    /// `value` (already formatted by [`crate::echo`]) of `field` is not allowed.
    pub(crate) fn other(&mut self, field: &str, value: String, allowed: &str) {
        self.problems.push(FieldError {
            field: field.to_string(),
            value,
            allowed: allowed.to_string(),
        });
    }
}
