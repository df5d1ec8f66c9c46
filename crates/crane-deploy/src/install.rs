//! The install and uninstall plans: put the rig's services on this machine, or take them
//! off (docs/operations.md).
//!
//! Everything installed is carried in this crate (the files under `systemd/` and
//! `docs/operations.md`, by `include_str!`), except the process binaries, which are
//! copied from a directory of built binaries. A plan is made first and can be shown
//! whole ([`Step`]'s `Display`) before any step is applied, which is what a dry run
//! is. A root other than `/` installs into a staging tree (CI verifies the units that
//! way: `.ci/run`).
//!
//! Files are written to a temporary name and renamed into place, so a running binary is
//! replaced, never overwritten. Configuration under `/etc/crane` that an operator has
//! changed is kept: the shipped version goes next to it as `*.new`.

use crate::DeployError;
use crane_config::IoProcess;
use crane_tick::PM_QOS_DEVICE;
use std::ffi::OsString;
use std::fmt;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The process binaries and cranectl, installed into `usr/local/bin`.
pub const BINARIES: [&str; 7] = [
    "crane-sim",
    "crane-gts400",
    "crane-controller",
    "crane-supervisor",
    "crane-logger",
    "crane-bridge",
    "cranectl",
];

/// Where the binaries go, under the root.
const BIN_DIR: &str = "usr/local/bin";

/// The units, by name (all in `etc/systemd/system`).
pub const UNITS: [&str; 7] = [
    "crane.target",
    "crane-sim.service",
    "crane-gts400.service",
    "crane-controller.service",
    "crane-supervisor.service",
    "crane-logger.service",
    "crane-bridge.service",
];

/// A file shipped in this crate: where it goes under the root, its text, its mode.
struct Shipped {
    path: &'static str,
    text: &'static str,
    mode: u32,
}

// The shipped files live at the top of the workspace (systemd/, docs/), three levels up
// from this file, where the system tests and scripts/check-units read them too.
macro_rules! shipped {
    ($path:literal, $source:literal) => {
        Shipped {
            path: $path,
            text: include_str!(concat!("../../../", $source)),
            mode: 0o644,
        }
    };
}

/// Files owned by the project: replaced on every install, removed by uninstall.
const FILES: [Shipped; 13] = [
    shipped!("etc/systemd/system/crane.target", "systemd/crane.target"),
    shipped!(
        "etc/systemd/system/crane-sim.service",
        "systemd/crane-sim.service"
    ),
    shipped!(
        "etc/systemd/system/crane-gts400.service",
        "systemd/crane-gts400.service"
    ),
    shipped!(
        "etc/systemd/system/crane-controller.service",
        "systemd/crane-controller.service"
    ),
    shipped!(
        "etc/systemd/system/crane-supervisor.service",
        "systemd/crane-supervisor.service"
    ),
    shipped!(
        "etc/systemd/system/crane-logger.service",
        "systemd/crane-logger.service"
    ),
    shipped!(
        "etc/systemd/system/crane-bridge.service",
        "systemd/crane-bridge.service"
    ),
    shipped!(
        "etc/systemd/system/crane-.service.d/10-crane-rt.conf",
        "systemd/crane-.service.d/10-crane-rt.conf"
    ),
    shipped!(
        "etc/systemd/system/crane-bridge.service.d/20-network.conf",
        "systemd/crane-bridge.service.d/20-network.conf"
    ),
    shipped!("etc/sysusers.d/crane-rt.conf", "systemd/crane-rt.sysusers"),
    shipped!("etc/tmpfiles.d/crane-rt.conf", "systemd/crane-rt.tmpfiles"),
    shipped!(
        "etc/udev/rules.d/60-crane-rt.rules",
        "systemd/60-crane-rt.rules"
    ),
    shipped!(
        "usr/local/share/doc/crane-rt/operations.md",
        "docs/operations.md"
    ),
];

/// The drop-in directories, removed with their files.
const DROP_IN_DIRS: [&str; 2] = [
    "etc/systemd/system/crane-.service.d",
    "etc/systemd/system/crane-bridge.service.d",
];

/// The operator's configuration: written if absent, kept if changed.
const CONFIG: [Shipped; 2] = [
    shipped!("etc/crane/crane.toml", "systemd/etc/crane.toml"),
    shipped!("etc/crane/iceoryx2.toml", "systemd/etc/iceoryx2.toml"),
];

/// What to install, and where (cranectl's `install` flags).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InstallOptions {
    /// The directory installed into as if it were `/` (absolute).
    pub root: PathBuf,
    /// Make the plan only: no privilege is needed, since nothing will be changed.
    pub dry_run: bool,
    /// Where the binaries to install are; `None`: the running executable's directory.
    pub bin_dir: Option<PathBuf>,
    /// The I/O process enabled as `crane-io.service`.
    pub io: IoProcess,
}

/// What to uninstall, and from where (cranectl's `uninstall` flags).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UninstallOptions {
    /// The directory uninstalled from as if it were `/` (absolute).
    pub root: PathBuf,
    /// Make the plan only: no privilege is needed, since nothing will be changed.
    pub dry_run: bool,
    /// Also remove the shipped configuration in `etc/crane` (never an operator's file).
    pub purge: bool,
}

/// One step of an install or uninstall. Its `Display` is the plan's line for it.
#[derive(Debug)]
pub enum Step {
    /// Copy a binary into place (mode 0755).
    Copy {
        /// The built binary.
        from: PathBuf,
        /// Where it is installed.
        to: PathBuf,
    },
    /// Write a shipped file.
    Write {
        /// Where it is installed.
        to: PathBuf,
        /// Its content.
        text: &'static str,
        /// Its permission bits.
        mode: u32,
    },
    /// A configuration file that exists and differs: keep it, write the shipped one
    /// beside it as `.new`.
    Keep {
        /// The operator's file, left as it is.
        path: PathBuf,
        /// Where the shipped version goes.
        new: PathBuf,
        /// The shipped version.
        text: &'static str,
    },
    /// Run a program; `optional` steps warn on failure instead of stopping.
    Run {
        /// The program, found on `PATH`.
        program: &'static str,
        /// Its arguments.
        args: Vec<OsString>,
        /// Why it is run, for the plan.
        why: &'static str,
        /// A failure is reported ([`Applied::Warned`]) and the plan goes on.
        optional: bool,
    },
    /// Remove a file (or an empty directory) if it is there.
    Remove {
        /// The file or directory.
        path: PathBuf,
    },
    /// Something left in place on purpose, said aloud.
    Note(String),
}

/// What applying a [`Step`] did, when it did not fail.
#[derive(Debug)]
pub enum Applied {
    /// The step was done (or, for a note or a file already gone, there was nothing to do).
    Done,
    /// A directory to remove still holds files the install did not put there: kept.
    KeptNonEmpty(PathBuf),
    /// An optional program failed; the plan goes on.
    Warned(DeployError),
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Step::Copy { from, to } => {
                write!(f, "copy    {} -> {}", from.display(), to.display())
            }
            Step::Write { to, .. } => write!(f, "write   {}", to.display()),
            Step::Keep { path, new, .. } => write!(
                f,
                "keep    {} (changed here); the shipped version goes to {}",
                path.display(),
                new.display()
            ),
            Step::Run {
                program, args, why, ..
            } => {
                let args: Vec<String> = args
                    .iter()
                    .map(|a| a.to_string_lossy().into_owned())
                    .collect();
                write!(f, "run     {program} {}   # {why}", args.join(" "))
            }
            Step::Remove { path } => write!(f, "remove  {}", path.display()),
            Step::Note(note) => write!(f, "note    {note}"),
        }
    }
}

impl Step {
    /// Do the step on this machine.
    pub fn apply(&self) -> Result<Applied, DeployError> {
        match self {
            Step::Copy { from, to } => {
                let bytes = std::fs::read(from).map_err(|e| io_error("read", from, e))?;
                put(to, &bytes, 0o755)?;
            }
            Step::Write { to, text, mode } => put(to, text.as_bytes(), *mode)?,
            Step::Keep { new, text, .. } => put(new, text.as_bytes(), 0o644)?,
            Step::Run {
                program,
                args,
                optional,
                ..
            } => {
                let problem = match Command::new(program).args(args).status() {
                    Ok(status) if status.success() => return Ok(Applied::Done),
                    Ok(status) => DeployError::Program { program, status },
                    Err(source) => DeployError::Spawn { program, source },
                };
                return if *optional {
                    Ok(Applied::Warned(problem))
                } else {
                    Err(problem)
                };
            }
            Step::Remove { path } => {
                let removed = if path.is_dir() && !path.is_symlink() {
                    std::fs::remove_dir(path)
                } else {
                    std::fs::remove_file(path)
                };
                match removed {
                    Ok(()) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) if e.kind() == std::io::ErrorKind::DirectoryNotEmpty => {
                        return Ok(Applied::KeptNonEmpty(path.clone()));
                    }
                    Err(e) => return Err(io_error("remove", path, e)),
                }
            }
            Step::Note(_) => {}
        }
        Ok(Applied::Done)
    }
}

fn io_error(action: &'static str, path: &Path, source: std::io::Error) -> DeployError {
    DeployError::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// Write `bytes` to `to` through a temporary file in the same directory and a rename.
fn put(to: &Path, bytes: &[u8], mode: u32) -> Result<(), DeployError> {
    let dir = to.parent().unwrap_or(Path::new("/"));
    std::fs::create_dir_all(dir).map_err(|e| io_error("create", dir, e))?;
    let mut name = to.file_name().unwrap_or_default().to_os_string();
    name.push(".crane-install");
    let tmp = dir.join(name);
    std::fs::write(&tmp, bytes).map_err(|e| io_error("write", &tmp, e))?;
    std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(mode))
        .map_err(|e| io_error("set the mode of", &tmp, e))?;
    std::fs::rename(&tmp, to).map_err(|e| io_error("rename into", to, e))
}

/// `root` joined with a root-relative path.
fn under(root: &Path, relative: &str) -> PathBuf {
    root.join(relative)
}

/// `--root=DIR` for the systemd tools when not installing into `/`.
fn root_flag(root: &Path) -> Vec<OsString> {
    if root == Path::new("/") {
        Vec::new()
    } else {
        let mut flag = OsString::from("--root=");
        flag.push(root);
        vec![flag]
    }
}

/// Whether systemd runs this machine (and so should be told about new units).
fn systemd_running(root: &Path) -> bool {
    root == Path::new("/") && Path::new("/run/systemd/system").is_dir()
}

fn check_root(root: &Path) -> Result<PathBuf, DeployError> {
    if !root.is_absolute() {
        return Err(DeployError::RelativeRoot {
            root: root.to_path_buf(),
        });
    }
    Ok(root.to_path_buf())
}

/// Checked after the plan is made, so that a wrong path is reported before a missing
/// privilege: the user fixes the command first.
fn needs_privilege(root: &Path, dry_run: bool) -> Result<(), DeployError> {
    if !dry_run && root == Path::new("/") && !nix::unistd::geteuid().is_root() {
        return Err(DeployError::NotRoot);
    }
    Ok(())
}

/// The unit of the I/O process, which `crane-io.service` becomes an alias of.
pub fn io_unit(io: IoProcess) -> String {
    format!("{}.service", io.binary())
}

/// The install plan; an error if the options cannot be used or, unless a dry run,
/// installing into `/` needs root.
pub fn install_plan(options: &InstallOptions) -> Result<Vec<Step>, DeployError> {
    let root = check_root(&options.root)?;
    let bin_from = match &options.bin_dir {
        Some(dir) => dir.clone(),
        None => std::env::current_exe()
            .map_err(|source| DeployError::CurrentExe { source })?
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    };
    let mut plan = Vec::new();
    let bin_to = under(&root, BIN_DIR);
    for name in BINARIES {
        let from = bin_from.join(name);
        if !from.is_file() {
            return Err(DeployError::MissingBinary {
                bin_dir: bin_from,
                binary: name,
            });
        }
        let to = bin_to.join(name);
        let same = match (from.canonicalize(), to.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        };
        if same {
            plan.push(Step::Note(format!("{} is already in place", to.display())));
        } else {
            plan.push(Step::Copy { from, to });
        }
    }
    for file in &FILES {
        plan.push(Step::Write {
            to: under(&root, file.path),
            text: file.text,
            mode: file.mode,
        });
    }
    for file in &CONFIG {
        let path = under(&root, file.path);
        match std::fs::read_to_string(&path) {
            Ok(existing) if existing == file.text => {
                plan.push(Step::Note(format!("{} is the shipped one", path.display())))
            }
            Ok(_) => plan.push(Step::Keep {
                new: PathBuf::from(format!("{}.new", path.display())),
                path,
                text: file.text,
            }),
            Err(_) => plan.push(Step::Write {
                to: path,
                text: file.text,
                mode: 0o644,
            }),
        }
    }
    let flag = root_flag(&root);
    let mut sysusers = flag.clone();
    sysusers.push(under(&root, "etc/sysusers.d/crane-rt.conf").into());
    plan.push(Step::Run {
        program: "systemd-sysusers",
        args: sysusers,
        why: "create the system user crane",
        optional: false,
    });
    let mut tmpfiles = vec![OsString::from("--create")];
    tmpfiles.extend(flag.clone());
    tmpfiles.push(under(&root, "etc/tmpfiles.d/crane-rt.conf").into());
    plan.push(Step::Run {
        program: "systemd-tmpfiles",
        args: tmpfiles,
        why: "create /run/crane/iceoryx2 for the crane user",
        optional: false,
    });
    if root == Path::new("/") {
        plan.push(Step::Run {
            program: "udevadm",
            args: vec!["control".into(), "--reload".into()],
            why: "load the PM QoS device rule",
            optional: true,
        });
        if Path::new(PM_QOS_DEVICE).exists() {
            plan.push(Step::Run {
                program: "chgrp",
                args: vec!["crane".into(), PM_QOS_DEVICE.into()],
                why: "what the udev rule does at the next boot, now",
                optional: true,
            });
            plan.push(Step::Run {
                program: "chmod",
                args: vec!["0660".into(), PM_QOS_DEVICE.into()],
                why: "the crane group may hold the PM QoS request",
                optional: true,
            });
        }
    }
    if systemd_running(&root) {
        plan.push(Step::Run {
            program: "systemctl",
            args: vec!["daemon-reload".into()],
            why: "load the new units",
            optional: false,
        });
    }
    let mut enable = flag;
    if !systemd_running(&root) {
        enable.push("--no-reload".into());
    }
    enable.extend([
        OsString::from("enable"),
        OsString::from("--force"),
        OsString::from(io_unit(options.io)),
    ]);
    plan.push(Step::Run {
        program: "systemctl",
        args: enable,
        why: "make it crane-io.service, the I/O process of crane.target",
        optional: false,
    });
    needs_privilege(&root, options.dry_run)?;
    Ok(plan)
}

/// The uninstall plan; an error if the root cannot be used or, unless a dry run,
/// uninstalling from `/` needs root.
pub fn uninstall_plan(options: &UninstallOptions) -> Result<Vec<Step>, DeployError> {
    let root = check_root(&options.root)?;
    let mut plan = Vec::new();
    let flag = root_flag(&root);
    if systemd_running(&root) {
        let mut stop = vec![OsString::from("stop")];
        stop.extend(UNITS.iter().map(OsString::from));
        plan.push(Step::Run {
            program: "systemctl",
            args: stop,
            why: "stop every crane service",
            optional: true,
        });
    }
    let mut disable = flag;
    if !systemd_running(&root) {
        disable.push("--no-reload".into());
    }
    disable.push("disable".into());
    disable.extend(UNITS.iter().map(OsString::from));
    plan.push(Step::Run {
        program: "systemctl",
        args: disable,
        why: "remove the units' links (crane-io.service, crane.target's wants)",
        optional: true,
    });
    for file in &FILES {
        plan.push(Step::Remove {
            path: under(&root, file.path),
        });
    }
    for dir in DROP_IN_DIRS {
        plan.push(Step::Remove {
            path: under(&root, dir),
        });
    }
    plan.push(Step::Remove {
        path: under(&root, "usr/local/share/doc/crane-rt"),
    });
    for name in BINARIES {
        plan.push(Step::Remove {
            path: under(&root, BIN_DIR).join(name),
        });
    }
    if systemd_running(&root) {
        plan.push(Step::Run {
            program: "systemctl",
            args: vec!["daemon-reload".into()],
            why: "forget the removed units",
            optional: true,
        });
    }
    if options.purge {
        for file in &CONFIG {
            let path = under(&root, file.path);
            plan.push(Step::Remove {
                path: PathBuf::from(format!("{}.new", path.display())),
            });
            plan.push(Step::Remove { path });
        }
        plan.push(Step::Remove {
            path: under(&root, "etc/crane"),
        });
    } else {
        plan.push(Step::Note(format!(
            "{} kept (--purge removes it)",
            under(&root, "etc/crane").display()
        )));
    }
    plan.push(Step::Note(format!(
        "the run files in {} and the user crane are kept (userdel crane removes the user)",
        under(&root, "var/lib/crane").display()
    )));
    needs_privilege(&root, options.dry_run)?;
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_unit_is_shipped_and_every_shipped_unit_is_named() {
        for unit in UNITS {
            let path = format!("etc/systemd/system/{unit}");
            assert!(FILES.iter().any(|f| f.path == path), "{unit} not shipped");
        }
        let units_shipped = FILES
            .iter()
            .filter(|f| f.path.starts_with("etc/systemd/system/") && !f.path.contains(".d/"))
            .count();
        assert_eq!(units_shipped, UNITS.len());
    }

    #[test]
    fn every_unit_runs_an_installed_binary_with_the_installed_config() {
        for file in FILES.iter().filter(|f| f.path.ends_with(".service")) {
            let exec = file
                .text
                .lines()
                .find_map(|l| l.strip_prefix("ExecStart="))
                .unwrap_or_else(|| panic!("{} has no ExecStart=", file.path));
            let binary = exec.split_whitespace().next().unwrap_or_default();
            let name = binary.strip_prefix("/usr/local/bin/").unwrap_or_default();
            assert!(BINARIES.contains(&name), "{}: {binary}", file.path);
            assert!(
                exec.contains("--config /etc/crane/crane.toml"),
                "{}: {exec}",
                file.path
            );
        }
    }

    #[test]
    fn the_io_units_are_shipped() {
        for io in [IoProcess::Simulator, IoProcess::Gts400] {
            assert!(UNITS.contains(&io_unit(io).as_str()), "{io:?}");
        }
    }
}
