//! System tests of `cranectl sim` and `cranectl config`: the real binary, run as a user
//! would run it.

use std::path::PathBuf;
use std::process::{Command, Output};

fn cranectl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cranectl"))
        .args(args)
        // Any directory: the default configuration is built in.
        .current_dir(std::env::temp_dir())
        .output()
        .expect("cranectl runs")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = cranectl(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crane-rt-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

#[test]
fn sim_moves_the_crane_to_the_target_with_each_baseline() {
    for controller in ["lqr", "smc"] {
        let m = json(&[
            "sim",
            "--controller",
            controller,
            "--friction-ff",
            "on",
            "--target",
            "0.4",
            "--json",
        ]);
        assert_eq!(m["controller"], controller);
        assert_eq!(m["friction_feedforward"], true);
        assert_eq!(m["samples"], 10_000);
        let t = m["transport_time_s"]
            .as_f64()
            .unwrap_or_else(|| panic!("{controller} did not arrive: {m}"));
        assert!(t > 0.5 && t < 10.0, "{controller}: transport time {t}");
        assert!(m["final_position_error_m"].as_f64().expect("error") < 0.003);
        assert!(m["max_swing_rad"].as_f64().expect("swing") < 10f64.to_radians());
        assert!(m["peak_force_n"].as_f64().expect("force") <= 30.0);
    }
}

#[test]
fn sim_is_deterministic() {
    let args = ["sim", "--controller", "smc", "--duration", "3", "--json"];
    assert_eq!(cranectl(&args).stdout, cranectl(&args).stdout);
}

#[test]
fn sim_writes_the_trajectory_csv() {
    let dir = scratch("csv");
    let path = dir.join("run.csv");
    let out = cranectl(&[
        "sim",
        "--duration",
        "0.5",
        "--csv",
        path.to_str().expect("utf8"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&path).expect("csv written");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(
        header.starts_with("tick,t_s,x_m,v_m_per_s,theta_rad,omega_rad_per_s,"),
        "{header}"
    );
    assert!(header.contains("force_n"));
    assert_eq!(lines.count(), 500);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_input_exits_with_code_2_and_names_the_field() {
    let dir = scratch("bad");
    let path = dir.join("bad.toml");
    std::fs::write(&path, "[plant.friction]\nquadratic_n_s2_per_m2 = 0.5\n").expect("write");
    let out = cranectl(&["sim", "--config", path.to_str().expect("utf8")]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml: plant.friction.quadratic_n_s2_per_m2 = 0.5 is not allowed: -10000 <= value <= 0"),
        "{err}"
    );
    for args in [
        &["sim", "--target", "nan"][..],
        &["sim", "--duration", "0"],
        &["sim", "--controller", "pid"],
        &["sim", "--config", "/nonexistent/crane.toml"],
        &["config", "check", path.to_str().expect("utf8")],
    ] {
        let out = cranectl(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn config_show_prints_a_file_that_checks() {
    let out = cranectl(&["config", "show"]);
    assert!(out.status.success());
    let dir = scratch("show");
    let path = dir.join("shown.toml");
    std::fs::write(&path, &out.stdout).expect("write");
    let check = cranectl(&["config", "check", path.to_str().expect("utf8")]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn every_shipped_config_checks() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config");
    let mut files = vec![dir.join("sim.toml")];
    for entry in std::fs::read_dir(dir.join("scenarios")).expect("config/scenarios") {
        files.push(entry.expect("entry").path());
    }
    assert!(files.len() >= 4);
    for f in files {
        let out = cranectl(&["config", "check", f.to_str().expect("utf8")]);
        assert!(
            out.status.success(),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
