//! The model of the report: a [`Check`] per line, with its [`Status`], and the
//! [`Report`] of all of them in its two forms, text and JSON.

use crate::DeployError;
use serde::Serialize;
use std::fmt;

/// The verdict of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Nothing to do.
    Ok,
    /// A missing optimisation: the rig runs, with worse timing.
    Warn,
    /// A process with `require_realtime = true`, or the rig as a whole, cannot start.
    Fail,
}

impl Status {
    /// The word the text report starts the line with; FAIL in capitals so it stands out
    /// among the warnings.
    fn label(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Warn => "warn",
            Status::Fail => "FAIL",
        }
    }
}

/// One line of the report. Its `Display` is the line of the text report:
/// `status name found[; fix: fix]`, in columns.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Stable name of the check (also the JSON key `name`), one of
    /// [`CHECK_NAMES`](super::CHECK_NAMES).
    pub name: &'static str,
    /// The verdict.
    pub status: Status,
    /// What was found on this machine.
    pub found: String,
    /// What to do about it (none when ok).
    pub fix: Option<String>,
}

impl Check {
    pub(super) fn ok(name: &'static str, found: impl Into<String>) -> Check {
        Check {
            name,
            status: Status::Ok,
            found: found.into(),
            fix: None,
        }
    }

    pub(super) fn warn(
        name: &'static str,
        found: impl Into<String>,
        fix: impl Into<String>,
    ) -> Check {
        Check::with_fix(name, Status::Warn, found, fix)
    }

    pub(super) fn fail(
        name: &'static str,
        found: impl Into<String>,
        fix: impl Into<String>,
    ) -> Check {
        Check::with_fix(name, Status::Fail, found, fix)
    }

    /// Warn, or FAIL when `fatal`.
    pub(super) fn warn_or_fail(
        name: &'static str,
        fatal: bool,
        found: impl Into<String>,
        fix: impl Into<String>,
    ) -> Check {
        let status = if fatal { Status::Fail } else { Status::Warn };
        Check::with_fix(name, status, found, fix)
    }

    fn with_fix(
        name: &'static str,
        status: Status,
        found: impl Into<String>,
        fix: impl Into<String>,
    ) -> Check {
        Check {
            name,
            status,
            found: found.into(),
            fix: Some(fix.into()),
        }
    }
}

impl fmt::Display for Check {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:<4} {:<14} {}",
            self.status.label(),
            self.name,
            self.found
        )?;
        if let Some(fix) = &self.fix {
            write!(f, "; fix: {fix}")?;
        }
        Ok(())
    }
}

/// Every check, in report order. Its `Display` is the text report, one line per check,
/// each ending in a newline.
#[derive(Debug, Clone)]
pub struct Report {
    /// The checks, in the order of [`CHECK_NAMES`](super::CHECK_NAMES).
    pub checks: Vec<Check>,
}

impl Report {
    fn count(&self, status: Status) -> usize {
        self.checks.iter().filter(|c| c.status == status).count()
    }

    /// How many checks are a FAIL.
    pub fn failed(&self) -> usize {
        self.count(Status::Fail)
    }

    /// How many checks are a warn.
    pub fn warned(&self) -> usize {
        self.count(Status::Warn)
    }

    /// The JSON form: `{"checks": [{"fix", "found", "name", "status"}, ...], "failed": N,
    /// "warned": N}`, which scripts read (`cranectl doctor --json`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "checks": self.checks,
            "failed": self.failed(),
            "warned": self.warned(),
        })
    }

    /// Ok if no check failed, else [`DeployError::ChecksFailed`]: a machine that fails a
    /// check is not ready for the rig, which is a failure of the doctor's run.
    pub fn outcome(&self) -> Result<(), DeployError> {
        match self.failed() {
            0 => Ok(()),
            failed => Err(DeployError::ChecksFailed { failed }),
        }
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for check in &self.checks {
            writeln!(f, "{check}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_lines() {
        let ok = Check::ok("priorities", "fine").to_string();
        assert!(ok.starts_with("ok   priorities"));
        assert!(!ok.contains("fix:"));
        let fail = Check::fail("cpu_pinning", "offline", "pick another").to_string();
        assert!(fail.starts_with("FAIL cpu_pinning"));
        assert!(fail.ends_with("; fix: pick another"));
    }

    #[test]
    fn report_counts_and_forms() {
        let report = Report {
            checks: vec![
                Check::ok("priorities", "fine"),
                Check::warn("pm_qos", "missing", "add it"),
                Check::warn_or_fail("sched_fifo", true, "refused", "grant it"),
            ],
        };
        assert_eq!((report.failed(), report.warned()), (1, 1));
        assert_eq!(report.to_string().lines().count(), 3);
        assert!(report.to_string().ends_with("; fix: grant it\n"));
        let json = report.to_json();
        assert_eq!(json["failed"], 1);
        assert_eq!(json["checks"][0]["fix"], serde_json::Value::Null);
        assert_eq!(json["checks"][2]["status"], "fail");
        assert_eq!(report.outcome().unwrap_err().to_string(), "1 check failed");
    }
}
