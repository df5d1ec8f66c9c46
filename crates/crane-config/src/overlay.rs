//! Values laid over a checked configuration by the operator's tools (a command-line
//! flag, an experiment's scenario), each checked like the file and named in errors.

use crate::{Config, ConfigError};

/// A one-key layer `[control] key = value`.
pub fn control_layer(key: &str, value: toml::Value) -> toml::Table {
    let mut control = toml::Table::new();
    control.insert(key.into(), value);
    let mut t = toml::Table::new();
    t.insert("control".into(), toml::Value::Table(control));
    t
}

impl Config {
    /// This configuration with each layer laid over it in turn and checked again; an
    /// error names the layer's source (a flag such as `--target`).
    pub fn with_layers<'a>(
        &self,
        layers: impl IntoIterator<Item = (&'a str, toml::Table)>,
    ) -> Result<Config, ConfigError> {
        let mut config = self.clone();
        for (source, layer) in layers {
            config = config.with_overrides(layer, source)?;
        }
        Ok(config)
    }

    /// Control periods in `duration_s`.
    pub fn ticks(&self, duration_s: f64) -> u64 {
        (duration_s / self.control.period_s).round() as u64
    }
}
