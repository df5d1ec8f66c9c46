//! Layering a file over the built-in default.

use crate::raw::RawConfig;
use crate::{ConfigError, DEFAULT_TOML};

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
        ConfigError::Schema {
            source_name: source_name.to_string(),
            field: if field == "." {
                "(top level)".to_string()
            } else {
                field
            },
            message: e.into_inner().to_string().trim_end().to_string(),
        }
    })
}

fn merge(base: &mut toml::Table, user: toml::Table, path: &mut Vec<String>) {
    for (key, value) in user {
        path.push(key.clone());
        let whole = REPLACED_WHOLE
            .iter()
            .any(|p| p.len() == path.len() && p.iter().zip(path.iter()).all(|(a, b)| a == b));
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) if !whole => merge(b, u, path),
            (_, value) => {
                base.insert(key, value);
            }
        }
        path.pop();
    }
}
