//! `cranectl install` and `cranectl uninstall`: put the rig's services on this machine,
//! or take them off (docs/operations.md).
//!
//! Everything installed is carried in this binary (the files under `systemd/` and
//! `docs/operations.md`, by `include_str!`), except the process binaries, which are
//! copied from the directory this `cranectl` runs from. Each step is printed as it is
//! done; `--dry-run` prints the same plan and changes nothing. `--root DIR` installs
//! into a staging tree instead of `/` (CI verifies the units that way: `.ci/run`).
//!
//! Files are written to a temporary name and renamed into place, so a running binary is
//! replaced, never overwritten. Configuration under `/etc/crane` that an operator has
//! changed is kept: the shipped version goes next to it as `*.new`.

use crate::Failure;
use crate::cli::{InstallArgs, IoArg, UninstallArgs};
use std::ffi::OsString;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The process binaries and cranectl, installed into `usr/local/bin`.
pub const BINARIES: [&str; 6] = [
    "crane-sim",
    "crane-gts400",
    "crane-controller",
    "crane-supervisor",
    "crane-logger",
    "cranectl",
];

/// Where the binaries go, under the root.
const BIN_DIR: &str = "usr/local/bin";

/// The units, by name (all in `etc/systemd/system`).
pub const UNITS: [&str; 6] = [
    "crane.target",
    "crane-sim.service",
    "crane-gts400.service",
    "crane-controller.service",
    "crane-supervisor.service",
    "crane-logger.service",
];

/// A file shipped in this binary: where it goes under the root, its text, its mode.
struct Shipped {
    path: &'static str,
    text: &'static str,
    mode: u32,
}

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
const FILES: [Shipped; 11] = [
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
        "etc/systemd/system/crane-.service.d/10-crane-rt.conf",
        "systemd/crane-.service.d/10-crane-rt.conf"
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

/// The PM QoS device the real-time processes hold (`runtime.*.pm_qos`).
const PM_QOS_DEVICE: &str = "/dev/cpu_dma_latency";

/// The drop-in directory, removed with its file.
const DROP_IN_DIR: &str = "etc/systemd/system/crane-.service.d";

/// The operator's configuration: written if absent, kept if changed.
const CONFIG: [Shipped; 2] = [
    shipped!("etc/crane/crane.toml", "systemd/etc/crane.toml"),
    shipped!("etc/crane/iceoryx2.toml", "systemd/etc/iceoryx2.toml"),
];

/// One step of an install or uninstall.
#[derive(Debug)]
enum Step {
    /// Copy a binary into place (mode 0755).
    Copy { from: PathBuf, to: PathBuf },
    /// Write a shipped file.
    Write {
        to: PathBuf,
        text: &'static str,
        mode: u32,
    },
    /// A configuration file that exists and differs: keep it, write the shipped one
    /// beside it as `.new`.
    Keep {
        path: PathBuf,
        new: PathBuf,
        text: &'static str,
    },
    /// Run a program; `optional` steps warn on failure instead of stopping.
    Run {
        program: &'static str,
        args: Vec<OsString>,
        why: &'static str,
        optional: bool,
    },
    /// Remove a file (or an empty directory) if it is there.
    Remove { path: PathBuf },
    /// Something left in place on purpose, said aloud.
    Note(String),
}

impl Step {
    fn describe(&self) -> String {
        match self {
            Step::Copy { from, to } => format!("copy    {} -> {}", from.display(), to.display()),
            Step::Write { to, .. } => format!("write   {}", to.display()),
            Step::Keep { path, new, .. } => format!(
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
                format!("run     {program} {}   # {why}", args.join(" "))
            }
            Step::Remove { path } => format!("remove  {}", path.display()),
            Step::Note(note) => format!("note    {note}"),
        }
    }

    fn apply(&self) -> Result<(), Failure> {
        match self {
            Step::Copy { from, to } => {
                let bytes = std::fs::read(from).map_err(|e| io_error("read", from, e))?;
                put(to, &bytes, 0o755)
            }
            Step::Write { to, text, mode } => put(to, text.as_bytes(), *mode),
            Step::Keep { new, text, .. } => put(new, text.as_bytes(), 0o644),
            Step::Run {
                program,
                args,
                optional,
                ..
            } => {
                let outcome = Command::new(program).args(args).status();
                let problem = match outcome {
                    Ok(status) if status.success() => return Ok(()),
                    Ok(status) => format!("{program} failed ({status})"),
                    Err(e) => format!("cannot run {program}: {e}"),
                };
                if *optional {
                    eprintln!("warning: {problem}; going on");
                    Ok(())
                } else {
                    Err(Failure::Runtime(problem))
                }
            }
            Step::Remove { path } => {
                let removed = if path.is_dir() && !path.is_symlink() {
                    std::fs::remove_dir(path)
                } else {
                    std::fs::remove_file(path)
                };
                match removed {
                    Ok(()) => Ok(()),
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
                    Err(e) if e.kind() == std::io::ErrorKind::DirectoryNotEmpty => {
                        println!("          kept {}: it holds files of yours", path.display());
                        Ok(())
                    }
                    Err(e) => Err(io_error("remove", path, e)),
                }
            }
            Step::Note(_) => Ok(()),
        }
    }
}

fn io_error(what: &str, path: &Path, e: std::io::Error) -> Failure {
    Failure::Runtime(format!("cannot {what} {}: {e}", path.display()))
}

/// Write `bytes` to `to` through a temporary file in the same directory and a rename.
fn put(to: &Path, bytes: &[u8], mode: u32) -> Result<(), Failure> {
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

fn check_root(root: &Path) -> Result<PathBuf, Failure> {
    if !root.is_absolute() {
        return Err(Failure::Input(format!(
            "--root {}: must be an absolute path",
            root.display()
        )));
    }
    Ok(root.to_path_buf())
}

fn needs_privilege(root: &Path, dry_run: bool) -> Result<(), Failure> {
    if !dry_run && root == Path::new("/") && !nix::unistd::geteuid().is_root() {
        return Err(Failure::Runtime(
            "installing into / writes /etc and /usr/local: run as root (sudo), or see the plan with --dry-run".into(),
        ));
    }
    Ok(())
}

fn io_unit(io: IoArg) -> &'static str {
    match io {
        IoArg::Sim => "crane-sim.service",
        IoArg::Gts400 => "crane-gts400.service",
    }
}

/// The install plan.
fn install_plan(args: &InstallArgs) -> Result<Vec<Step>, Failure> {
    let root = check_root(&args.root)?;
    let bin_from = match &args.bin_dir {
        Some(dir) => dir.clone(),
        None => std::env::current_exe()
            .map_err(|e| Failure::Runtime(format!("cannot find this cranectl's directory: {e}")))?
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    };
    let mut plan = Vec::new();
    let bin_to = under(&root, BIN_DIR);
    for name in BINARIES {
        let from = bin_from.join(name);
        if !from.is_file() {
            return Err(Failure::Input(format!(
                "--bin-dir {}: no {name} there (build the binaries first: cargo build --release, then run target/release/cranectl install)",
                bin_from.display()
            )));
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
        OsString::from(io_unit(args.io)),
    ]);
    plan.push(Step::Run {
        program: "systemctl",
        args: enable,
        why: "make it crane-io.service, the I/O process of crane.target",
        optional: false,
    });
    Ok(plan)
}

/// The uninstall plan.
fn uninstall_plan(args: &UninstallArgs) -> Result<Vec<Step>, Failure> {
    let root = check_root(&args.root)?;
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
    plan.push(Step::Remove {
        path: under(&root, DROP_IN_DIR),
    });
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
    if args.purge {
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
    Ok(plan)
}

fn execute(what: &str, root: &Path, plan: &[Step], dry_run: bool) -> Result<(), Failure> {
    if dry_run {
        println!(
            "{what} crane-rt into {}: the plan (dry run, nothing is changed)",
            root.display()
        );
    } else {
        println!("{what} crane-rt into {}", root.display());
    }
    for step in plan {
        println!("  {}", step.describe());
        if !dry_run {
            step.apply()?;
        }
    }
    Ok(())
}

pub fn install(args: &InstallArgs) -> Result<(), Failure> {
    let plan = install_plan(args)?;
    needs_privilege(&args.root, args.dry_run)?;
    execute("install", &args.root, &plan, args.dry_run)?;
    if !args.dry_run {
        let io = io_unit(args.io);
        println!("done: {io} is crane-io.service. Next (docs/operations.md):");
        println!("  systemctl start crane.target            # the supervisor starts tripped");
        println!("  sudo -u crane cranectl --help           # operate as the crane user, with");
        println!("  export CRANE_CONFIG=/etc/crane/crane.toml  # the rig's configuration");
        println!("  systemctl enable crane.target           # optional: start at boot");
    }
    Ok(())
}

pub fn uninstall(args: &UninstallArgs) -> Result<(), Failure> {
    let plan = uninstall_plan(args)?;
    needs_privilege(&args.root, args.dry_run)?;
    execute("uninstall", &args.root, &plan, args.dry_run)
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
}
