//! The trajectory CSV, one row per tick: the same columns for `sim` (in-process) and
//! `run` (over the processes), so two runs compare row by row.

use crate::RunsError;
use crane_simulator::TickRecord;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Where the trajectory goes.
enum Out {
    File(PathBuf, csv::Writer<std::fs::File>),
    Stdout(csv::Writer<std::io::Stdout>),
}

/// The `--csv` file of a run, if one was asked for (`-`: standard output). The first
/// write error is kept and reported by [`Trajectory::finish`]; the run itself goes on.
pub struct Trajectory {
    out: Option<Out>,
    error: Option<csv::Error>,
    rows: u64,
}

/// `--csv -`: the trajectory on standard output.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

impl Trajectory {
    /// Create the file named by `--csv` (nothing if `None`; standard output for `-`).
    pub fn create(path: Option<&Path>) -> Result<Self, RunsError> {
        let out = match path {
            Some(p) if is_stdout(p) => {
                Some(Out::Stdout(csv::Writer::from_writer(std::io::stdout())))
            }
            Some(p) => Some(Out::File(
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

    /// Whether it goes to standard output (so nothing else may be printed there).
    pub fn to_stdout(&self) -> bool {
        matches!(self.out, Some(Out::Stdout(_)))
    }

    /// One row.
    pub fn write(&mut self, rec: &TickRecord) {
        if self.error.is_some() {
            return;
        }
        let row = CsvRow::from(rec);
        let done = match self.out.as_mut() {
            None => return,
            Some(Out::File(_, w)) => w.serialize(row),
            Some(Out::Stdout(w)) => w.serialize(row),
        };
        match done {
            Ok(()) => self.rows += 1,
            Err(e) => self.error = Some(e),
        }
    }

    /// Flush; the path (`-` for standard output) and row count, or the first error.
    pub fn finish(self) -> Result<Option<(PathBuf, u64)>, RunsError> {
        let (path, flushed) = match self.out {
            None => return Ok(None),
            Some(Out::File(path, mut w)) => {
                let flushed = if self.error.is_none() {
                    w.flush()
                } else {
                    Ok(())
                };
                (path, flushed)
            }
            Some(Out::Stdout(mut w)) => {
                let flushed = if self.error.is_none() {
                    w.flush()
                } else {
                    Ok(())
                };
                (PathBuf::from("-"), flushed)
            }
        };
        if let Some(e) = self.error {
            return Err(RunsError::write(&path, e));
        }
        flushed.map_err(|e| RunsError::write(&path, e))?;
        Ok(Some((path, self.rows)))
    }
}

/// One row of the trajectory CSV. Column names carry their units and are those of
/// `cranectl export` ([`crate::columns`]): `x_true_m` is the true position,
/// `x_measured_m` the encoder's.
#[derive(Serialize)]
pub struct CsvRow {
    seq: u64,
    t_s: f64,
    x_measured_m: f64,
    v_estimated_m_per_s: f64,
    theta_measured_rad: f64,
    omega_estimated_rad_per_s: f64,
    x_true_m: f64,
    v_true_m_per_s: f64,
    theta_true_rad: f64,
    omega_true_rad_per_s: f64,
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
            seq: r.tick,
            t_s: r.t_s,
            x_measured_m: e.x_m,
            v_estimated_m_per_s: e.v_m_per_s,
            theta_measured_rad: e.theta_rad,
            omega_estimated_rad_per_s: e.omega_rad_per_s,
            x_true_m: r.truth.x_m,
            v_true_m_per_s: r.truth.v_m_per_s,
            theta_true_rad: r.truth.theta_rad,
            omega_true_rad_per_s: r.truth.omega_rad_per_s,
            force_n: r.command.force_n,
            raw_force_n: r.command.raw_force_n,
            saturated: r.command.saturated,
            feedforward_n: r.command.diagnostics.feedforward_n,
            sliding_surface: r.command.diagnostics.sliding_surface,
            disturbance_n: r.disturbance_n,
        }
    }
}

/// The trajectory's column names, in order.
pub const COLUMNS: [&str; 16] = [
    crate::columns::SEQ,
    crate::columns::T_S,
    crate::columns::X_MEASURED_M,
    crate::columns::V_ESTIMATED_M_PER_S,
    crate::columns::THETA_MEASURED_RAD,
    crate::columns::OMEGA_ESTIMATED_RAD_PER_S,
    crate::columns::X_TRUE_M,
    crate::columns::V_TRUE_M_PER_S,
    crate::columns::THETA_TRUE_RAD,
    crate::columns::OMEGA_TRUE_RAD_PER_S,
    crate::columns::FORCE_N,
    crate::columns::RAW_FORCE_N,
    crate::columns::SATURATED,
    crate::columns::FEEDFORWARD_N,
    crate::columns::SLIDING_SURFACE,
    "disturbance_n",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trajectory_columns_are_the_shared_vocabulary() {
        let dir = std::env::temp_dir().join(format!("crane-runs-traj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        let mut t = Trajectory::create(Some(&path)).unwrap();
        assert!(!t.to_stdout());
        let config = crane_config::Config::default_sim();
        crate::simulate::simulate_moves(&config, config.plant.initial, &[], 3, |r| t.write(r))
            .unwrap();
        assert_eq!(t.finish().unwrap().unwrap().1, 3);
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().next().unwrap(), COLUMNS.join(","));
        std::fs::remove_dir_all(dir).ok();
        assert!(is_stdout(Path::new("-")));
    }
}
