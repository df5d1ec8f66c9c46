//! `cranectl install` and `uninstall` into a staging root (`--root`): the plan of a dry
//! run changes nothing; an install puts every file, the user and the I/O alias in place;
//! a changed configuration survives a re-install; uninstall removes what install wrote
//! and keeps the configuration. Needs root (the staged /run/crane belongs to the staged
//! crane user) and systemd's tools (systemd-sysusers, systemd-tmpfiles, systemctl).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const CRANECTL: &str = env!("CARGO_BIN_EXE_cranectl");

fn bin_dir() -> PathBuf {
    Path::new(CRANECTL).parent().unwrap().to_path_buf()
}

fn cranectl(args: &[&str]) -> Output {
    Command::new(CRANECTL).args(args).output().unwrap()
}

fn stage(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crane-install-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn can_install() -> bool {
    let tools = ["systemd-sysusers", "systemd-tmpfiles", "systemctl"]
        .iter()
        .all(|t| Command::new(t).arg("--version").output().is_ok());
    if !nix::unistd::geteuid().is_root() || !tools {
        eprintln!("skipped: needs root and systemd's tools");
        return false;
    }
    true
}

#[test]
fn a_dry_run_prints_the_plan_and_changes_nothing() {
    let root = stage("dry");
    let root_s = root.to_str().unwrap();
    let bin = bin_dir();
    let out = cranectl(&[
        "install",
        "--dry-run",
        "--root",
        root_s,
        "--bin-dir",
        bin.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.starts_with(&format!(
            "install crane-rt into {root_s}: the plan (dry run, nothing is changed)"
        )),
        "{stdout}"
    );
    for expected in [
        "usr/local/bin/crane-sim",
        "usr/local/bin/cranectl",
        "etc/systemd/system/crane.target",
        "etc/systemd/system/crane-.service.d/10-crane-rt.conf",
        "etc/crane/crane.toml",
        "systemd-sysusers",
        "enable --force crane-sim.service",
    ] {
        assert!(
            stdout.contains(expected),
            "{expected} not in the plan:\n{stdout}"
        );
    }
    assert!(!root.exists(), "a dry run created {}", root.display());

    let out = cranectl(&["uninstall", "--dry-run", "--root", root_s]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(
        stdout.starts_with(&format!(
            "uninstall crane-rt from {root_s}: the plan (dry run, nothing is changed)"
        )),
        "{stdout}"
    );
    assert!(
        stdout.contains("remove  ") && stdout.contains("kept"),
        "{stdout}"
    );
    assert!(!root.exists());
}

#[test]
fn bad_arguments_are_refused_by_name() {
    let out = cranectl(&["install", "--dry-run", "--root", "relative/dir"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("--root relative/dir: must be an absolute path")
    );
    let out = cranectl(&[
        "install",
        "--dry-run",
        "--root",
        "/tmp/x",
        "--bin-dir",
        "/nonexistent",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--bin-dir /nonexistent: no crane-sim there"),
        "{stderr}"
    );
}

#[test]
fn install_then_uninstall_a_staging_root() {
    if !can_install() {
        return;
    }
    let root = stage("real");
    let root_s = root.to_str().unwrap();
    let bin = bin_dir();
    let install = |io: &str| {
        let out = cranectl(&[
            "install",
            "--root",
            root_s,
            "--bin-dir",
            bin.to_str().unwrap(),
            "--io",
            io,
        ]);
        assert!(
            out.status.success(),
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    install("sim");
    for file in [
        "usr/local/bin/crane-supervisor",
        "etc/systemd/system/crane-controller.service",
        "etc/systemd/system/crane-.service.d/10-crane-rt.conf",
        "etc/udev/rules.d/60-crane-rt.rules",
        "etc/crane/iceoryx2.toml",
        "usr/local/share/doc/crane-rt/operations.md",
    ] {
        assert!(root.join(file).is_file(), "{file} not installed");
    }
    let passwd = std::fs::read_to_string(root.join("etc/passwd")).unwrap();
    assert!(passwd.lines().any(|l| l.starts_with("crane:")), "{passwd}");
    assert!(root.join("run/crane/iceoryx2").is_dir());
    let alias = root.join("etc/systemd/system/crane-io.service");
    assert_eq!(
        std::fs::read_link(&alias).unwrap(),
        Path::new("/etc/systemd/system/crane-sim.service")
    );

    // An operator's change survives; switching the I/O process moves the alias.
    let config = root.join("etc/crane/crane.toml");
    std::fs::write(&config, "[runtime]\nservice_prefix = \"rig2\"\n").unwrap();
    let stdout = install("gts400");
    assert!(stdout.contains("keep    "), "{stdout}");
    assert_eq!(
        std::fs::read_to_string(&config).unwrap(),
        "[runtime]\nservice_prefix = \"rig2\"\n"
    );
    assert!(root.join("etc/crane/crane.toml.new").is_file());
    assert_eq!(
        std::fs::read_link(&alias).unwrap(),
        Path::new("/etc/systemd/system/crane-gts400.service")
    );

    let out = cranectl(&["uninstall", "--root", root_s]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for gone in [
        "usr/local/bin/crane-sim",
        "etc/systemd/system/crane.target",
        "etc/systemd/system/crane-io.service",
        "etc/systemd/system/crane-.service.d",
        "etc/sysusers.d/crane-rt.conf",
    ] {
        assert!(!root.join(gone).exists(), "{gone} left behind");
    }
    assert!(config.is_file(), "the configuration is kept");
    // --purge removes the shipped configuration, never a file of the operator's.
    std::fs::write(root.join("etc/crane/gts400.cfg"), "board\n").unwrap();
    let out = cranectl(&["uninstall", "--root", root_s, "--purge"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!config.exists() && !root.join("etc/crane/iceoryx2.toml").exists());
    assert!(root.join("etc/crane/gts400.cfg").is_file());
    std::fs::remove_file(root.join("etc/crane/gts400.cfg")).unwrap();
    let out = cranectl(&["uninstall", "--root", root_s, "--purge"]);
    assert!(out.status.success());
    assert!(
        !root.join("etc/crane").exists(),
        "--purge removes /etc/crane"
    );
    let _ = std::fs::remove_dir_all(&root);
}
