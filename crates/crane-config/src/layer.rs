//! Layering a file over the built-in default.

use crate::raw::RawConfig;
use crate::{ConfigError, DEFAULT_TOML, echo};

/// Tables chosen whole: they select one of several alternatives, so mixing the
/// default's keys with the file's would make a nonsense combination.
const REPLACED_WHOLE: &[&[&str]] = &[&["plant", "disturbance"], &["control", "lqr"]];

pub(crate) fn layered_raw(user: toml::Table, source_name: &str) -> Result<RawConfig, ConfigError> {
    let mut base: toml::Table =
        DEFAULT_TOML
            .parse()
            .map_err(|e: toml::de::Error| ConfigError::Syntax {
                source_name: crate::DEFAULT_SOURCE.to_string(),
                message: e.to_string(),
            })?;
    merge(&mut base, user, &mut Vec::new());
    serde_path_to_error::deserialize(toml::Value::Table(base)).map_err(|e| {
        let field = e.path().to_string();
        let raw_message = e.into_inner().to_string();
        let mut message = echo::message(&raw_message);
        if let Some(hint) = unit_hint(&raw_message) {
            // At the end of serde's first line, before toml's "in `table`".
            let end = message.find('\n').unwrap_or(message.len());
            message.insert_str(end, &hint);
        }
        ConfigError::Schema {
            source_name: source_name.to_string(),
            field: if field == "." {
                "(top level)".to_string()
            } else {
                echo::path(&field)
            },
            message,
        }
    })
}

/// The units an angle is given in, as key suffixes: a key with the other one is
/// most likely the same quantity in the wrong unit.
const ANGLE_UNITS: [(&str, &str); 2] = [("_deg", "degrees"), ("_rad", "radians")];

/// For serde's "unknown field `max_swing_rad`, expected one of ..., `max_swing_deg`,
/// ...": the key the table has in the other angle unit, as `; ...` to append.
fn unit_hint(message: &str) -> Option<String> {
    let (_, rest) = message.split_once("unknown field `")?;
    let (key, expected) = rest.split_once('`')?;
    ANGLE_UNITS.iter().find_map(|&(unit, _)| {
        let (stem, tail) = key.rsplit_once(unit)?;
        ANGLE_UNITS
            .iter()
            .filter(|&&(other, _)| other != unit)
            .find_map(|&(other, name)| {
                let known = format!("{stem}{other}{tail}");
                expected
                    .contains(&format!("`{known}`"))
                    .then(|| format!("; this table gives it in {name}: `{known}`"))
            })
    })
}

/// Lay `user` over `base`, table by table; the tables of [`REPLACED_WHOLE`] are taken
/// whole from `user` (a file's semantics).
pub(crate) fn merge(base: &mut toml::Table, user: toml::Table, path: &mut Vec<String>) {
    merge_with(base, user, path, true);
}

/// Lay `user` over `base` key by key, into every table (a `--set`'s semantics: one key
/// changes, whatever table it is in).
pub(crate) fn merge_keys(base: &mut toml::Table, user: toml::Table) {
    merge_with(base, user, &mut Vec::new(), false);
}

fn merge_with(
    base: &mut toml::Table,
    user: toml::Table,
    path: &mut Vec<String>,
    alternatives_whole: bool,
) {
    for (key, value) in user {
        path.push(key.clone());
        let whole = alternatives_whole
            && REPLACED_WHOLE
                .iter()
                .any(|p| p.len() == path.len() && p.iter().zip(path.iter()).all(|(a, b)| a == b));
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) if !whole => {
                merge_with(b, u, path, alternatives_whole)
            }
            (_, value) => {
                base.insert(key, value);
            }
        }
        path.pop();
    }
}
