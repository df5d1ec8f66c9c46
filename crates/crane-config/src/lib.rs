//! The crane-rt configuration.
//!
//! A configuration is TOML (schema: [`raw`], documented in `config/sim.toml`). It is
//! read in two stages, so nothing runs on a value that was not checked:
//!
//! 1. **Layering**: the file is laid over the built-in default ([`DEFAULT_TOML`], the
//!    same text as `config/sim.toml`), so a scenario file only states what differs.
//!    Tables that choose between alternatives (`[plant.disturbance]`,
//!    `[control.lqr]`) are taken whole from the file when it has them. Unknown keys are
//!    refused, with their path.
//! 2. **Validation** into [`Config`], whose fields are the checked types of the pure
//!    crates ([`crane_plant::CraneParams`], [`crane_sensing::SensorSpec`], ...). Every
//!    range check is written as "inside the range", so a NaN fails it; every failure
//!    names the file, the field, the value and the allowed range, and all failures of a
//!    file are reported together.
//! 3. **Cross-checks** between tables, on the values that passed their own checks:
//!    the supervisor's rail limits and the initial position strictly inside
//!    `simulation.limit_switches_m`; the initial position and `control.target_m` on the
//!    rail the supervisor allows; the initial swing (`_rad`) and the planner's swing
//!    bounds (`_deg`) inside `supervisor.max_swing_deg`, compared in one unit and
//!    reported in both; a directly given `control.lqr.gain` that makes
//!    `[control.model]`, linearised at the target, stable under `u = -K X` (otherwise
//!    the closed-loop eigenvalue of `A - B K` with the largest real part is reported).
//!
//! Error messages stay readable whatever the input: echoed strings are cut to 60
//! characters with their length appended, numbers keep at most 17 significant digits
//! (`1e308`, not 309 digits), a file that is not UTF-8 or not TOML is reported with the
//! line and column of the first bad byte or token, and an unknown key with `_deg` for
//! `_rad` (or the reverse) is told the key the table has.
//!
//! [`ControlConfig::build`] then designs the configured controller (an LQR gain from
//! the Riccati equation can fail too, and is reported the same way).
//!
//! ```
//! let cfg = crane_config::Config::default_sim();
//! assert_eq!(cfg.plant.params.rope_length_m, 0.8);
//!
//! let err = crane_config::Config::from_toml_str("[plant]\nrope_length_m = -1.0\n", "scenario.toml")
//!     .unwrap_err();
//! assert!(err.to_string().contains("scenario.toml: plant.rope_length_m = -1"));
//! ```

mod checked;
mod cross;
mod echo;
mod layer;
mod overlay;
pub mod raw;

pub use checked::{
    Config, ControlConfig, ControllerKind, Faults, Gts400Config, IoProcess, LoggerConfig,
    MetricsConfig, PlantConfig, ProcessRealtime, RuntimeConfig, SimulationConfig, SupervisorConfig,
    WakeMode,
};
pub use overlay::{control_layer, layer_with_settings, setting_layer};

use std::fmt;
use std::path::Path;

/// The built-in default configuration: the simulated rig of `config/sim.toml`.
pub const DEFAULT_TOML: &str = include_str!("../../../config/sim.toml");

/// Where a configuration came from, for error messages.
pub const DEFAULT_SOURCE: &str = "<built-in config/sim.toml>";

/// One value outside its allowed range.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Dotted path of the key, e.g. `plant.rope_length_m`.
    pub field: String,
    /// The value as found.
    pub value: String,
    /// What is allowed, e.g. `0 < value <= 100`.
    pub allowed: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {} is not allowed: {}",
            self.field, self.value, self.allowed
        )
    }
}

/// Why a configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{source_name}: cannot read: {error}")]
    Read {
        /// The file.
        source_name: String,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The file is not UTF-8 text (TOML must be).
    #[error(
        "{source_name}: not valid UTF-8 at line {line}, column {column} (byte {offset}): a configuration is UTF-8 text"
    )]
    Encoding {
        /// The file.
        source_name: String,
        /// 1-based line of the first invalid byte.
        line: usize,
        /// 1-based column of the first invalid byte, in characters.
        column: usize,
        /// Its offset in the file, in bytes from 0.
        offset: usize,
    },
    /// The file is not valid TOML.
    #[error("{source_name}: not valid TOML: {message}")]
    Syntax {
        /// The file.
        source_name: String,
        /// The parser's message, with line and column and an excerpt of the line (the
        /// echoed input cut to a readable length).
        message: String,
    },
    /// A key is unknown, missing or of the wrong type.
    #[error("{source_name}: {field}: {message}")]
    Schema {
        /// The file.
        source_name: String,
        /// Dotted path of the offending key or table.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// Values out of range (all of them, one per line).
    #[error("{}", format_invalid(source_name, problems))]
    Invalid {
        /// The file.
        source_name: String,
        /// Every value out of range.
        problems: Vec<FieldError>,
    },
    /// The controller could not be designed from the configuration.
    #[error("{source_name}: {field}: {message}")]
    Design {
        /// The file.
        source_name: String,
        /// The table of the controller.
        field: String,
        /// Why the design failed.
        message: String,
    },
}

fn format_invalid(source_name: &str, problems: &[FieldError]) -> String {
    problems
        .iter()
        .map(|p| format!("{source_name}: {p}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The environment variable that names the configuration file when no `--config` is
/// given ([`Config::load_or_default`]).
pub const CONFIG_ENV: &str = "CRANE_CONFIG";

/// The layer that sets `runtime.service_prefix` (what a `--prefix` flag means).
pub fn prefix_layer(prefix: &str) -> toml::Table {
    let mut runtime = toml::Table::new();
    runtime.insert("service_prefix".into(), prefix.into());
    let mut layer = toml::Table::new();
    layer.insert("runtime".into(), toml::Value::Table(runtime));
    layer
}

impl Config {
    /// The built-in default (the simulated rig).
    pub fn default_sim() -> Config {
        // The default is checked by the test suite; failing here would be a build
        // defect, not bad input, and no input can reach it.
        match Config::from_toml_str(DEFAULT_TOML, DEFAULT_SOURCE) {
            Ok(c) => c,
            Err(e) => unreachable!("the built-in configuration is invalid: {e}"),
        }
    }

    /// Read, layer and validate the file at `path`.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let source_name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|error| ConfigError::Read {
            source_name: source_name.clone(),
            error,
        })?;
        Config::from_toml_bytes(&bytes, &source_name)
    }

    /// The configuration a command runs with: the file `path` (a `--config` flag), else
    /// the file named by the environment variable [`CONFIG_ENV`] (the installed rig's
    /// `/etc/crane/crane.toml`, docs/operations.md), else the built-in default.
    pub fn load_or_default(path: Option<&Path>) -> Result<Config, ConfigError> {
        let from_env = std::env::var_os(CONFIG_ENV)
            .filter(|p| !p.is_empty())
            .map(std::path::PathBuf::from);
        match path.or(from_env.as_deref()) {
            Some(p) => Config::load(p),
            None => Ok(Config::default_sim()),
        }
    }

    /// The same configuration on the rig `prefix` (a `--prefix` flag), checked as the
    /// file's `runtime.service_prefix` would be.
    pub fn with_service_prefix(&self, prefix: &str) -> Result<Config, ConfigError> {
        self.with_overrides(prefix_layer(prefix), "--prefix")
    }

    /// As [`Config::from_toml_str`], for the bytes of a file: bytes that are not UTF-8
    /// are refused with the line and column of the first invalid one.
    pub fn from_toml_bytes(bytes: &[u8], source_name: &str) -> Result<Config, ConfigError> {
        let text = std::str::from_utf8(bytes).map_err(|e| {
            let offset = e.valid_up_to();
            // The bytes before the first invalid one are valid UTF-8 by definition.
            let valid = std::str::from_utf8(&bytes[..offset]).unwrap_or_default();
            let (line, column) = echo::line_column(valid, offset);
            ConfigError::Encoding {
                source_name: source_name.to_string(),
                line,
                column,
                offset,
            }
        })?;
        Config::from_toml_str(text, source_name)
    }

    /// Layer `text` over the default and validate it; `source_name` names it in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Config, ConfigError> {
        let user: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ConfigError::Syntax {
                source_name: source_name.to_string(),
                message: syntax_message(text, &e),
            })?;
        Config::from_table(user, source_name)
    }

    /// Layer an already parsed table over the default and validate it.
    pub fn from_table(user: toml::Table, source_name: &str) -> Result<Config, ConfigError> {
        let raw = layer::layered_raw(user, source_name)?;
        checked::validate(&raw, source_name)
    }

    /// The effective configuration as TOML (what `cranectl config show` prints).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.raw).unwrap_or_else(|e| format!("# cannot print: {e}\n"))
    }
}

/// The TOML parser's complaint about `text` as `line L, column C: what`, with an
/// excerpt of the line. Not the parser's own rendering: that repeats the whole line,
/// however long.
fn syntax_message(text: &str, e: &toml::de::Error) -> String {
    let what = echo::message(e.message());
    match e.span() {
        Some(span) => {
            let (line, column) = echo::line_column(text, span.start);
            format!(
                "line {line}, column {column}: {what}\n{}",
                echo::excerpt(text, span.start)
            )
        }
        None => what,
    }
}
