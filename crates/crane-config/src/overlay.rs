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

/// A `--set KEY=VALUE` as a layer: the dotted key (`plant.payload_mass_kg`,
/// `runtime.io.cpu`) as nested tables, the value as TOML (`1.2`, `true`, `"a b"`); a
/// value that is not TOML is taken as a string, so `control.controller=lqr` needs no
/// quotes. Refused with the argument named when it has no `=`, or a key part is empty
/// or not a bare TOML key.
pub fn setting_layer(assignment: &str) -> Result<toml::Table, ConfigError> {
    let bad = |why: &str| ConfigError::Syntax {
        source_name: format!("--set {assignment}"),
        message: format!("{why}: give KEY=VALUE with a dotted KEY, e.g. plant.payload_mass_kg=1.2"),
    };
    let (key, value) = assignment.split_once('=').ok_or_else(|| bad("no `=`"))?;
    let parts: Vec<&str> = key.trim().split('.').collect();
    let bare = |p: &&str| {
        !p.is_empty()
            && p.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    };
    if parts.len() < 2 || !parts.iter().all(bare) {
        return Err(bad(&format!("`{}` is not a dotted key", key.trim())));
    }
    let value = value.trim();
    let value = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let mut layer = toml::Table::new();
    layer.insert(parts[parts.len() - 1].to_string(), value);
    for part in parts[..parts.len() - 1].iter().rev() {
        let mut outer = toml::Table::new();
        outer.insert((*part).to_string(), toml::Value::Table(layer));
        layer = outer;
    }
    Ok(layer)
}

/// `layer` with each `--set KEY=VALUE` laid into it (as [`Config::with_settings`] lays
/// them over a configuration): a file that `--config` takes and that says the same.
pub fn layer_with_settings(
    mut layer: toml::Table,
    assignments: &[String],
) -> Result<toml::Table, ConfigError> {
    for a in assignments {
        crate::layer::merge_keys(&mut layer, setting_layer(a)?);
    }
    Ok(layer)
}

impl Config {
    /// This configuration with each `--set KEY=VALUE` laid over it in turn, one key
    /// each (into any table, even one a file replaces whole), and checked again like a
    /// file; an error names the `--set` argument and the key.
    pub fn with_settings(&self, assignments: &[String]) -> Result<Config, ConfigError> {
        let mut config = self.clone();
        for a in assignments {
            let source = format!("--set {a}");
            let mut base = match toml::Value::try_from(&config.raw) {
                Ok(toml::Value::Table(t)) => t,
                _ => toml::Table::new(),
            };
            crate::layer::merge_keys(&mut base, setting_layer(a)?);
            let source_name = config.source_name.clone();
            config = Config::from_table(base, &source)?;
            config.source_name = source_name;
        }
        Ok(config)
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    fn set(args: &[&str]) -> Result<Config, ConfigError> {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        Config::default_sim().with_settings(&args)
    }

    #[test]
    fn a_setting_changes_one_key_in_any_table_and_keeps_its_neighbours() {
        let base = Config::from_toml_str("[runtime.io]\ncpu = 1\n", "file.toml").unwrap();
        let args = [
            "runtime.io.priority=85".to_string(),
            "plant.payload_mass_kg = 1.2".to_string(),
            "control.controller=lqr".to_string(),
        ];
        let c = base.with_settings(&args).unwrap();
        assert_eq!(c.runtime.io.priority, 85);
        assert_eq!(c.runtime.io.cpu, Some(1), "the file's neighbour key stays");
        assert_eq!(c.plant.params.payload_mass_kg, 1.2);
        assert!(c.to_toml().contains("controller = \"lqr\""));
        assert_eq!(c.source_name, base.source_name);
    }

    #[test]
    fn the_last_setting_of_a_key_wins() {
        let c = set(&["plant.payload_mass_kg=1.1", "plant.payload_mass_kg=1.3"]).unwrap();
        assert_eq!(c.plant.params.payload_mass_kg, 1.3);
    }

    #[test]
    fn a_bad_setting_is_refused_naming_the_argument_and_the_key() {
        let e = set(&["plant.payload_mass_kg=-1"]).unwrap_err().to_string();
        assert!(
            e.starts_with("--set plant.payload_mass_kg=-1: plant.payload_mass_kg = -1"),
            "{e}"
        );
        let e = set(&["plant.no_such_key=1"]).unwrap_err().to_string();
        assert!(
            e.contains("--set plant.no_such_key=1") && e.contains("no_such_key"),
            "{e}"
        );
        let e = set(&["plant.payload_mass_kg=heavy"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("plant.payload_mass_kg"), "{e}");
        for bad in [
            "plant",
            "payload_mass_kg=1",
            "plant..x=1",
            ".x=1",
            "pl ant.x=1",
        ] {
            let e = set(&[bad]).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--set {bad}: ")), "{e}");
            assert!(e.contains("KEY=VALUE"), "{e}");
        }
    }
}
