//! The trajectory CSV, one row per tick: the same columns for `sim` (in-process) and
//! `run` (over the processes), so two runs compare row by row.

use crate::RunsError;
use crane_simulator::TickRecord;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The `--csv` file of a run, if one was asked for. The first write error is kept and
/// reported by [`Trajectory::finish`]; the run itself goes on.
pub struct Trajectory {
    out: Option<(PathBuf, csv::Writer<std::fs::File>)>,
    error: Option<csv::Error>,
    rows: u64,
}

impl Trajectory {
    /// Create the file named by `--csv` (nothing if `None`).
    pub fn create(path: Option<&Path>) -> Result<Self, RunsError> {
        let out = match path {
            Some(p) => Some((
                p.to_path_buf(),
                csv::Writer::from_path(p).map_err(|source| RunsError::CreateCsv {
                    path: p.to_path_buf(),
                    source,
                })?,
            )),
            None => None,
        };
        Ok(Trajectory {
            out,
            error: None,
            rows: 0,
        })
    }

    /// One row.
    pub fn write(&mut self, rec: &TickRecord) {
        if let Some((_, w)) = self.out.as_mut()
            && self.error.is_none()
        {
            match w.serialize(CsvRow::from(rec)) {
                Ok(()) => self.rows += 1,
                Err(e) => self.error = Some(e),
            }
        }
    }

    /// Flush; the path and row count, or the first error.
    pub fn finish(self) -> Result<Option<(PathBuf, u64)>, RunsError> {
        let Some((path, mut w)) = self.out else {
            return Ok(None);
        };
        if let Some(e) = self.error {
            return Err(RunsError::write(&path, e));
        }
        w.flush().map_err(|e| RunsError::write(&path, e))?;
        Ok(Some((path, self.rows)))
    }
}

/// One row of the trajectory CSV. Column names carry their units.
#[derive(Serialize)]
pub struct CsvRow {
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
