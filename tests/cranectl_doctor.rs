//! `cranectl doctor`, run as the real binary.
//!
//! The checks read the real machine, so the tests assert the shape of the report and
//! only what is certain here (root may always set SCHED_FIFO). The --clean test makes
//! a real stale iceoryx2 node: this test binary re-runs itself as a child that creates
//! a node and exits without dropping it, in a directory whose config/iceoryx2.toml
//! points iceoryx2 at a private root, so neither the rig nor other tests are touched.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const CHECKS: [&str; 11] = [
    "kernel_preempt",
    "sched_fifo",
    "mlockall",
    "rt_throttling",
    "cpu_governor",
    "isolated_cpus",
    "cpu_pinning",
    "pm_qos",
    "iceoryx2_dirs",
    "iceoryx2_nodes",
    "priorities",
];

/// Set in the child that leaves a stale node behind.
const STALE_NODE_ENV: &str = "CRANECTL_DOCTOR_TEST_STALE_NODE";

fn doctor(args: &[&str], cwd: Option<&Path>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cranectl"));
    cmd.arg("doctor").args(args);
    if let Some(dir) = cwd {
        cmd.current_dir(dir);
    }
    cmd.output().expect("run cranectl")
}

fn stdout(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).expect("utf-8 output")
}

/// Exit 0, or 1 with the one-line summary; never 2 (bad input) or a crash.
fn assert_exit(out: &Output) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    match out.status.code() {
        Some(0) => {}
        Some(1) => assert!(
            stderr.contains("check failed") || stderr.contains("checks failed"),
            "exit 1 without summary: {stderr}"
        ),
        other => panic!("unexpected exit {other:?}: {stderr}"),
    }
}

fn doctor_json(args: &[&str], cwd: Option<&Path>) -> Value {
    let mut all = vec!["--json"];
    all.extend_from_slice(args);
    let out = doctor(&all, cwd);
    assert_exit(&out);
    let text = stdout(&out);
    let v: Value = serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"));
    let failed = v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["status"] == "fail")
        .count();
    assert_eq!(v["failed"], failed);
    assert_eq!(out.status.code() == Some(0), failed == 0);
    v
}

fn check<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no check {name}"))
}

fn euid() -> Option<u32> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("Uid:"))?;
    line.split_whitespace().nth(2)?.parse().ok()
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "cranectl-doctor-{tag}-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn json_report_has_every_check() {
    let v = doctor_json(&[], None);
    let checks = v["checks"].as_array().unwrap();
    let names: Vec<&str> = checks.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names, CHECKS);
    let mut warned = 0;
    for c in checks {
        let status = c["status"].as_str().unwrap();
        assert!(["ok", "warn", "fail"].contains(&status), "{c}");
        assert!(!c["found"].as_str().unwrap().is_empty(), "{c}");
        if status == "ok" {
            assert!(c["fix"].is_null(), "{c}");
        } else {
            assert!(!c["fix"].as_str().unwrap().is_empty(), "{c}");
        }
        warned += usize::from(status == "warn");
    }
    assert_eq!(v["warned"], warned);
    // The built-in configuration's priorities are io > supervisor > controller.
    assert_eq!(check(&v, "priorities")["status"], "ok");
    if euid() == Some(0) {
        let fifo = check(&v, "sched_fifo");
        assert_eq!(fifo["status"], "ok", "{fifo}");
    }
}

#[test]
fn text_lines_start_with_a_status() {
    let out = doctor(&[], None);
    assert_exit(&out);
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), CHECKS.len(), "{text}");
    for (line, name) in lines.iter().zip(CHECKS) {
        let mut words = line.split_whitespace();
        let status = words.next().unwrap();
        assert!(["ok", "warn", "FAIL"].contains(&status), "{line}");
        assert_eq!(words.next(), Some(name), "{line}");
        assert_eq!(status != "ok", line.contains("; fix: "), "{line}");
    }
}

#[test]
fn config_with_require_realtime() {
    let dir = temp_dir("config");
    let file = dir.join("rt.toml");
    std::fs::write(
        &file,
        "[runtime.io]\npriority = 60\nrequire_realtime = true\n\
         [runtime.controller]\npriority = 65\n",
    )
    .unwrap();
    let v = doctor_json(&["--config", file.to_str().unwrap()], None);
    // The file's priorities are read: controller above io is reported.
    let prio = check(&v, "priorities");
    assert_eq!(prio["status"], "warn", "{prio}");
    assert!(prio["found"].as_str().unwrap().contains("io 60"), "{prio}");
    assert!(
        prio["found"].as_str().unwrap().contains("controller 65"),
        "{prio}"
    );
    let fifo = check(&v, "sched_fifo");
    if euid() == Some(0) {
        assert_eq!(fifo["status"], "ok", "{fifo}");
    }

    let missing = doctor(&["--config", dir.join("nope.toml").to_str().unwrap()], None);
    assert_eq!(missing.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

/// Not a test of its own: in the child started by `clean_removes_stale_nodes` it
/// creates an iceoryx2 node and exits without dropping it, as a crashed process would.
#[test]
fn stale_node_child() {
    if std::env::var_os(STALE_NODE_ENV).is_none() {
        return;
    }
    use iceoryx2::prelude::*;
    let node = NodeBuilder::new()
        .create::<ipc::Service>()
        .expect("create node");
    std::mem::forget(node);
    std::process::exit(0);
}

#[test]
fn clean_removes_stale_nodes() {
    let dir = temp_dir("clean");
    let root = dir.join("iox2root");
    let prefix = format!("iox2cd{}_", std::process::id());
    std::fs::create_dir_all(dir.join("config")).unwrap();
    std::fs::write(
        dir.join("config/iceoryx2.toml"),
        format!(
            "[global]\nroot-path = \"{}/\"\nprefix = \"{prefix}\"\n",
            root.display()
        ),
    )
    .unwrap();

    let child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "stale_node_child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(STALE_NODE_ENV, "1")
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(child.status.success(), "{child:?}");
    assert!(root.exists(), "the child used the private iceoryx2 root");

    let before = doctor_json(&[], Some(&dir));
    let nodes = check(&before, "iceoryx2_nodes");
    assert_eq!(nodes["status"], "warn", "{nodes}");
    assert!(
        nodes["found"].as_str().unwrap().contains("0 alive, 1 dead"),
        "{nodes}"
    );
    assert_eq!(nodes["fix"], "cranectl doctor --clean");
    let dirs = check(&before, "iceoryx2_dirs")["found"].as_str().unwrap();
    assert!(dirs.contains(root.to_str().unwrap()), "{dirs}");

    let cleaned = doctor_json(&["--clean"], Some(&dir));
    let nodes = check(&cleaned, "iceoryx2_nodes");
    assert_eq!(nodes["status"], "ok", "{nodes}");
    assert!(
        nodes["found"].as_str().unwrap().contains("1 removed"),
        "{nodes}"
    );

    let after = doctor_json(&[], Some(&dir));
    let nodes = check(&after, "iceoryx2_nodes");
    assert_eq!(nodes["status"], "ok", "{nodes}");
    assert!(
        nodes["found"].as_str().unwrap().contains("0 alive, 0 dead"),
        "{nodes}"
    );
    std::fs::remove_dir_all(&dir).ok();
    // The child's node also made the global management segment of the private prefix.
    for entry in std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
    {
        if entry.file_name().to_string_lossy().starts_with(&prefix) {
            std::fs::remove_file(entry.path()).ok();
        }
    }
}
