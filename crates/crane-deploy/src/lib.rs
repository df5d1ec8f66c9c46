//! Deployment of crane-rt on a machine: what `cranectl install`, `cranectl uninstall`
//! and `cranectl doctor` do, without their command line.
//!
//! - [`install`]: the install and uninstall plans (the binaries, the systemd units, the
//!   shipped configuration), printable before anything is changed and applied step by
//!   step, into `/` or a staging root.
//! - [`doctor`]: the real-time readiness checks, returned as a [`doctor::Report`] with a
//!   text and a JSON form.
//!
//! Every failure is a [`DeployError`]; [`DeployError::is_input`] tells the user's input
//! (a path that cannot be used) from a failure of the work itself, which is what
//! cranectl's exit codes 2 and 1 stand for. The error texts name cranectl's flags
//! (`--root`, `--bin-dir`, `--dry-run`): the options here are those flags, one for one,
//! and the operator reads the message next to the command they typed.

pub mod doctor;
mod error;
pub mod install;

pub use error::DeployError;
