//! The real-time processes without the privilege for SCHED_FIFO and mlockall: they
//! warn and run as SCHED_OTHER, unless the config says `require_realtime = true`, when
//! they refuse to start with an error naming the step and the fix.
//!
//! The test drops to user `nobody` with `setpriv` (util-linux), so it needs root; it
//! runs the real crane-sim in a directory whose `config/iceoryx2.toml` gives iceoryx2 a
//! private root that `nobody` may write.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SIM: &str = env!("CARGO_BIN_EXE_crane-sim");

fn is_root() -> bool {
    nix::unistd::geteuid().is_root()
}

/// A directory `nobody` can use, with a copy of crane-sim and a private iceoryx2 root.
fn sandbox(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crane-unpriv-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("config")).unwrap();
    std::fs::create_dir_all(dir.join("iox")).unwrap();
    for d in [&dir, &dir.join("config"), &dir.join("iox")] {
        std::fs::set_permissions(d, std::fs::Permissions::from_mode(0o777)).unwrap();
    }
    std::fs::write(
        dir.join("config/iceoryx2.toml"),
        format!(
            "[global]\nroot-path = \"{}/\"\nprefix = \"iox2up{}_\"\n",
            dir.join("iox").display(),
            std::process::id()
        ),
    )
    .unwrap();
    std::fs::copy(SIM, dir.join("crane-sim")).unwrap();
    std::fs::set_permissions(
        dir.join("crane-sim"),
        std::fs::Permissions::from_mode(0o755),
    )
    .unwrap();
    dir
}

fn as_nobody(dir: &Path, args: &[&str]) -> Output {
    Command::new("setpriv")
        .args([
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            "--inh-caps=-all",
            "--bounding-set=-all",
            "--",
        ])
        .arg(dir.join("crane-sim"))
        .args(args)
        .current_dir(dir)
        .env_remove("RUST_LOG")
        .output()
        .expect("setpriv runs")
}

#[test]
fn without_privilege_the_simulator_warns_and_runs_as_sched_other() {
    if !is_root() {
        eprintln!("skipped: needs root to drop to nobody");
        return;
    }
    let dir = sandbox("warn");
    let out = as_nobody(&dir, &["--prefix", "unpriv-warn", "--ticks", "200"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("SCHED_FIFO"),
        "the refusal is named: {stderr}"
    );
    assert!(
        stderr.contains("RLIMIT_RTPRIO"),
        "the limit is named: {stderr}"
    );
    let report: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap();
    assert_eq!(report["policy"], "Other", "{report}");
    assert!(report["ticks"].as_u64().unwrap() >= 200, "{report}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn without_privilege_require_realtime_refuses_to_start() {
    if !is_root() {
        eprintln!("skipped: needs root to drop to nobody");
        return;
    }
    let dir = sandbox("refuse");
    std::fs::write(
        dir.join("rig.toml"),
        "[runtime.io]\npriority = 80\nrequire_realtime = true\nlock_memory = false\nprefault_stack_kib = 256\npm_qos = false\n",
    )
    .unwrap();
    let out = as_nobody(
        &dir,
        &[
            "--config",
            "rig.toml",
            "--prefix",
            "unpriv-refuse",
            "--ticks",
            "10",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("crane-sim"), "{stderr}");
    assert!(stderr.contains("EPERM"), "the kernel's answer: {stderr}");
    assert!(stderr.contains("LimitRTPRIO"), "the fix: {stderr}");
    assert!(out.stdout.is_empty(), "no report: it never ran");
    let _ = std::fs::remove_dir_all(&dir);
}
