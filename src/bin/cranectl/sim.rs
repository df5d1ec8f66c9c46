//! `cranectl sim`: one move on the simulated crane, in-process.

use crate::Failure;
use crate::cli::{OnOff, SimArgs};
use crate::moves::{self, control_layer};
use crate::report::{self, RunSummary};
use crane_config::Config;
use crane_simulator::TickRecord;
use serde::Serialize;
use std::path::Path;

/// The command-line values, each as a one-key layer over the configuration, so they
/// pass the same checks as the file and an error names the flag.
fn overrides(args: &SimArgs) -> Vec<(&'static str, toml::Table)> {
    let mut out = Vec::new();
    if let Some(c) = args.controller {
        out.push((
            "--controller",
            control_layer("controller", c.config_name().into()),
        ));
    }
    if let Some(t) = args.run.target {
        out.push(("--target", control_layer("target_m", t.into())));
    }
    if let Some(ff) = args.friction_ff {
        out.push((
            "--friction-ff",
            control_layer("friction_feedforward", (ff == OnOff::On).into()),
        ));
    }
    out
}

pub fn run(config: &Config, args: &SimArgs) -> Result<(), Failure> {
    moves::check_duration(args.run.duration)?;
    let config = moves::apply_layers(config, overrides(args))?;
    let ticks = moves::ticks(&config, args.run.duration);

    let mut csv = match &args.csv {
        Some(path) => Some(open_csv(path)?),
        None => None,
    };
    let mut csv_error = None;
    let metrics = moves::simulate(&config, ticks, |rec| {
        if let Some(w) = csv.as_mut()
            && csv_error.is_none()
            && let Err(e) = w.serialize(CsvRow::from(rec))
        {
            csv_error = Some(e);
        }
    })?;
    if let (Some(path), Some(e)) = (&args.csv, csv_error) {
        return Err(Failure::Runtime(format!(
            "{}: cannot write: {e}",
            path.display()
        )));
    }
    if let (Some(path), Some(mut w)) = (&args.csv, csv) {
        w.flush()
            .map_err(|e| Failure::Runtime(format!("{}: cannot write: {e}", path.display())))?;
    }

    let summary = RunSummary {
        controller: config.control.kind.name(),
        friction_feedforward: config.control.friction_feedforward,
        target_m: config.control.target_m,
        metrics,
    };
    if args.json {
        println!("{}", report::json(&summary));
    } else {
        print!("{}", report::table(&summary, &config));
        if let Some(path) = &args.csv {
            println!("trajectory: {} ({ticks} rows)", path.display());
        }
    }
    Ok(())
}

fn open_csv(path: &Path) -> Result<csv::Writer<std::fs::File>, Failure> {
    csv::Writer::from_path(path)
        .map_err(|e| Failure::Input(format!("--csv {}: cannot create: {e}", path.display())))
}

/// One row of the trajectory CSV. Column names carry their units.
#[derive(Serialize)]
struct CsvRow {
    tick: u64,
    t_s: f64,
    x_m: f64,
    v_m_per_s: f64,
    theta_rad: f64,
    omega_rad_per_s: f64,
    x_measured_m: f64,
    v_estimated_m_per_s: f64,
    theta_measured_rad: f64,
    omega_estimated_rad_per_s: f64,
    force_n: f64,
    raw_force_n: f64,
    saturated: bool,
    feedforward_n: f64,
    sliding_surface: f64,
    disturbance_n: f64,
}

impl From<&TickRecord> for CsvRow {
    fn from(r: &TickRecord) -> Self {
        let e = &r.measurement.estimate;
        CsvRow {
            tick: r.tick,
            t_s: r.t_s,
            x_m: r.truth.x_m,
            v_m_per_s: r.truth.v_m_per_s,
            theta_rad: r.truth.theta_rad,
            omega_rad_per_s: r.truth.omega_rad_per_s,
            x_measured_m: e.x_m,
            v_estimated_m_per_s: e.v_m_per_s,
            theta_measured_rad: e.theta_rad,
            omega_estimated_rad_per_s: e.omega_rad_per_s,
            force_n: r.command.force_n,
            raw_force_n: r.command.raw_force_n,
            saturated: r.command.saturated,
            feedforward_n: r.command.diagnostics.feedforward_n,
            sliding_surface: r.command.diagnostics.sliding_surface,
            disturbance_n: r.disturbance_n,
        }
    }
}
