//! The one error type of the crate.

use std::path::PathBuf;
use std::process::ExitStatus;

/// Why an install, an uninstall or the doctor failed.
///
/// The messages are complete sentences for the operator, so each `#[source]` error is
/// also in the message: cranectl prints the message alone, not the chain.
#[derive(Debug, thiserror::Error)]
pub enum DeployError {
    /// The root to install into is relative (the user's input).
    #[error("--root {}: must be an absolute path", root.display())]
    RelativeRoot {
        /// The root as given.
        root: PathBuf,
    },
    /// A binary to install is not in the binary directory (the user's input).
    #[error(
        "--bin-dir {}: no {binary} there (build the binaries first: cargo build --release, then run target/release/cranectl install)",
        bin_dir.display()
    )]
    MissingBinary {
        /// The directory the binaries are copied from.
        bin_dir: PathBuf,
        /// The binary that is not there.
        binary: &'static str,
    },
    /// No binary directory was given and the running executable's could not be found.
    #[error("cannot find this cranectl's directory: {source}")]
    CurrentExe {
        /// Why `std::env::current_exe` failed.
        #[source]
        source: std::io::Error,
    },
    /// Installing into `/` (not a dry run) without being root.
    #[error(
        "installing into / writes /etc and /usr/local: run as root (sudo), or see the plan with --dry-run"
    )]
    NotRoot,
    /// A file operation of a step failed.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What was being done: `read`, `create`, `write`, `rename into`, ...
        action: &'static str,
        /// The file or directory it was done to.
        path: PathBuf,
        /// The operating system's answer.
        #[source]
        source: std::io::Error,
    },
    /// A program of a step could not be started.
    #[error("cannot run {program}: {source}")]
    Spawn {
        /// The program.
        program: &'static str,
        /// Why it could not be started.
        #[source]
        source: std::io::Error,
    },
    /// A program of a step ran and failed.
    #[error("{program} failed ({status})")]
    Program {
        /// The program.
        program: &'static str,
        /// How it ended.
        status: ExitStatus,
    },
    /// At least one doctor check is a FAIL.
    #[error("{failed} check{} failed", plural(.failed))]
    ChecksFailed {
        /// How many checks failed.
        failed: usize,
    },
}

/// The `s` of "checks" for any count but one.
fn plural(count: &usize) -> &'static str {
    if *count == 1 { "" } else { "s" }
}

impl DeployError {
    /// Whether the user's input is at fault (a path given that cannot be used), as
    /// opposed to the machine or the work (running as the wrong user, a file that cannot
    /// be written, a program that fails, a failed check).
    pub fn is_input(&self) -> bool {
        match self {
            DeployError::RelativeRoot { .. } | DeployError::MissingBinary { .. } => true,
            DeployError::CurrentExe { .. }
            | DeployError::NotRoot
            | DeployError::Io { .. }
            | DeployError::Spawn { .. }
            | DeployError::Program { .. }
            | DeployError::ChecksFailed { .. } => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_errors_are_the_paths_given() {
        let relative = DeployError::RelativeRoot {
            root: "relative/dir".into(),
        };
        assert!(relative.is_input());
        assert_eq!(
            relative.to_string(),
            "--root relative/dir: must be an absolute path"
        );
        assert!(!DeployError::NotRoot.is_input());
        let failed = |failed| DeployError::ChecksFailed { failed }.to_string();
        assert_eq!(failed(1), "1 check failed");
        assert_eq!(failed(3), "3 checks failed");
    }
}
