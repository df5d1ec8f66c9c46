//! Validation of the raw file into checked types: one checker per table, each in a
//! module of its own beside the checked type it builds, and [`validate`] calling them
//! in the order of the file's tables (the order of the messages).
//!
//! A checked value keeps the type the pure crates take (`f64`, `CraneParams`, ...), so
//! those crates need not know this one; what a field of [`Config`] guarantees is
//! stated in its docs. The law constructors of `crane_control` check their inputs again:
//! they are public and built from other sources too (tests, benches), and a value
//! refused there gives [`ConfigError::Design`], never a panic.

mod checker;
mod control;
mod crane;
mod faults;
mod gts400;
mod logger;
mod metrics;
mod plant;
mod range;
mod runtime;
mod sensors;
mod simulation;
mod supervisor;

pub(crate) use checker::{Checker, field_path};
pub use control::{ControlConfig, ControllerKind};
pub use faults::Faults;
pub use gts400::Gts400Config;
pub use logger::LoggerConfig;
pub use metrics::MetricsConfig;
pub use plant::PlantConfig;
pub use runtime::{IoProcess, ProcessRealtime, RuntimeConfig, WakeMode};
pub use simulation::SimulationConfig;
pub use supervisor::SupervisorConfig;

use crate::raw::RawConfig;
use crate::{ConfigError, cross};
use checker::{At, at};
use crane_plant::Plant;
use crane_sensing::SensorSpec;

/// A checked configuration. Every field holds a value inside its documented range.
#[derive(Debug, Clone)]
pub struct Config {
    /// The simulated plant (the truth).
    pub plant: PlantConfig,
    /// Integrator settings.
    pub simulation: SimulationConfig,
    /// The simulated sensors.
    pub sensors: SensorSpec,
    /// The controller.
    pub control: ControlConfig,
    /// How moves are scored.
    pub metrics: MetricsConfig,
    /// The processes, channels and tick.
    pub runtime: RuntimeConfig,
    /// The supervisor: its safety envelope (gravity and rope length from
    /// `[control.model]`: the supervisor, like the controllers, does not know the truth)
    /// and when it accepts a reset.
    pub supervisor: SupervisorConfig,
    /// Where and how the logger writes run files.
    pub logger: LoggerConfig,
    /// The GTS-400 board (`crane-gts400`; docs/rig.md).
    pub gts400: Gts400Config,
    /// Faults the simulator injects (none by default).
    pub faults: Faults,
    /// Where it came from (for error messages of later stages).
    pub source_name: String,
    pub(crate) raw: RawConfig,
}

impl Config {
    /// The simulated plant at the control period.
    pub fn plant_model(&self) -> Plant {
        Plant::new(
            self.plant.params,
            self.plant.friction,
            self.plant.disturbance,
            self.control.period_s,
            self.simulation.rk4_substeps,
        )
        .with_pivot_damping(self.plant.pivot_damping_n_m_s)
    }

    /// The configuration with `overrides` (same schema, e.g. from command-line flags)
    /// laid over it and validated again; errors name `source_name`.
    pub fn with_overrides(
        &self,
        overrides: toml::Table,
        source_name: &str,
    ) -> Result<Config, ConfigError> {
        let mut base = match toml::Value::try_from(&self.raw) {
            Ok(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        crate::layer::merge(&mut base, overrides, &mut Vec::new());
        let mut cfg = Config::from_table(base, source_name)?;
        cfg.source_name = self.source_name.clone();
        Ok(cfg)
    }
}

/// Every table's check, then the cross-checks; all problems of the file together.
pub(crate) fn validate(raw: &RawConfig, source_name: &str) -> Result<Config, ConfigError> {
    let mut c = Checker::new();
    let file = At::root(raw);
    let plant = plant::check(&mut c, at!(&file.plant));
    let simulation = simulation::check(&mut c, at!(&file.simulation));
    let sensors = sensors::check(&mut c, at!(&file.sensors));
    let control = control::check(&mut c, at!(&file.control));
    let metrics = metrics::check(&mut c, at!(&file.metrics));
    let runtime = runtime::check(&mut c, at!(&file.runtime));
    let supervisor = supervisor::check(
        &mut c,
        at!(&file.supervisor),
        &control.model,
        control.max_force_n,
        control.period_s,
    );
    let faults = faults::check(&mut c, at!(&file.faults));
    let gts400 = gts400::check(&mut c, at!(&file.gts400));
    let logger = logger::check(&mut c, at!(&file.logger));
    cross::check(
        &mut c,
        cross::Checked {
            raw,
            plant: &plant,
            simulation: &simulation,
            control: &control,
            supervisor: &supervisor,
        },
    );
    if !c.problems.is_empty() {
        return Err(ConfigError::Invalid {
            source_name: source_name.to_string(),
            problems: c.problems,
        });
    }
    Ok(Config {
        plant,
        simulation,
        sensors,
        control,
        metrics,
        runtime,
        supervisor,
        logger,
        gts400,
        faults,
        source_name: source_name.to_string(),
        raw: raw.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value at the dotted `path` of `table` (`a.b[1]` indexes an array).
    fn lookup<'t>(table: &'t toml::Table, path: &str) -> Option<&'t toml::Value> {
        let mut keys = path.split('.');
        let mut here = table.get(keys.next()?)?;
        for key in keys {
            let (name, index) = match key.split_once('[') {
                Some((name, rest)) => (name, Some(rest.strip_suffix(']')?.parse().ok()?)),
                None => (key, None),
            };
            here = here.as_table()?.get(name)?;
            if let Some(i) = index {
                here = here.as_array()?.get::<usize>(i)?;
            }
        }
        Some(here)
    }

    /// Every leaf of `value` set to something no check accepts (booleans are always
    /// valid; `kind` is left as it is).
    fn spoil(value: &mut toml::Value) {
        match value {
            toml::Value::Float(f) => *f = f64::NAN,
            toml::Value::Integer(i) => *i = i64::MIN,
            toml::Value::String(s) => *s = "\u{1}".to_string(),
            toml::Value::Array(a) => a.iter_mut().for_each(spoil),
            // `kind` selects the schema of its table: another is a schema error.
            toml::Value::Table(t) => t
                .iter_mut()
                .filter(|(key, _)| *key != "kind")
                .for_each(|(_, v)| spoil(v)),
            toml::Value::Boolean(_) | toml::Value::Datetime(_) => {}
        }
    }

    /// The dotted paths of every value of `table` that is not a table.
    fn leaves(table: &toml::Table, at: &str, out: &mut Vec<String>) {
        for (key, value) in table {
            let path = if at.is_empty() {
                key.clone()
            } else {
                format!("{at}.{key}")
            };
            match value {
                toml::Value::Table(t) => leaves(t, &path, out),
                _ => out.push(path),
            }
        }
    }

    /// `spoilt` applied to the value at `path`.
    fn set(table: &mut toml::Table, path: &str, spoilt: impl FnOnce(&mut toml::Value)) {
        let (head, last) = path.rsplit_once('.').unwrap_or(("", path));
        let mut t = table;
        for key in head.split('.').filter(|k| !k.is_empty()) {
            t = t.get_mut(key).and_then(toml::Value::as_table_mut).unwrap();
        }
        spoilt(t.get_mut(last).unwrap());
    }

    /// Every path a message names is a key of the file: the paths come from the schema
    /// (`at!`, `field_path!`), and this shows they read back as keys.
    #[test]
    fn every_reported_field_is_a_key_of_the_file() {
        let default: toml::Table = crate::DEFAULT_TOML.parse().unwrap();
        let mut variants = vec![{
            let mut all = toml::Value::Table(default.clone());
            spoil(&mut all);
            all
        }];
        let mut paths = Vec::new();
        leaves(&default, "", &mut paths);
        for path in &paths {
            let mut one = default.clone();
            set(&mut one, path, spoil);
            variants.push(toml::Value::Table(one));
        }
        let mut reported = 0;
        for variant in variants {
            let toml::Value::Table(table) = variant else {
                unreachable!()
            };
            let Err(ConfigError::Invalid { problems, .. }) =
                Config::from_table(table.clone(), "t.toml")
            else {
                continue;
            };
            for p in problems {
                reported += 1;
                assert!(
                    lookup(&table, &p.field).is_some(),
                    "{} is not a key of the file",
                    p.field
                );
            }
        }
        assert!(reported > paths.len(), "only {reported} problems reported");
    }
}
