//! System tests of `cranectl sim`, `cranectl limit` and `cranectl config`: the real binary,
//! run as a user would run it.

use serde_json::Value;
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

fn json(args: &[&str]) -> Value {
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
        header.starts_with(
            "seq,t_s,x_measured_m,v_estimated_m_per_s,theta_measured_rad,omega_estimated_rad_per_s,x_true_m,"
        ),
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
        &["config", "check", "--config", path.to_str().expect("utf8")],
        // The deprecated positional form is the same check.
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

/// `--set KEY=VALUE` is one more layer on every command that takes `--config`: after
/// the file, in order, checked like it, and an error names the argument and the key.
#[test]
fn set_lays_single_keys_over_the_config_and_is_checked_like_it() {
    let dir = scratch("set");
    let path = dir.join("layer.toml");
    std::fs::write(
        &path,
        "[plant]\npayload_mass_kg = 0.9\n[runtime.io]\ncpu = 0\n",
    )
    .expect("write");
    let file = path.to_str().expect("utf8");
    let out = cranectl(&[
        "config",
        "show",
        "--config",
        file,
        "--set",
        "plant.payload_mass_kg=1.3",
        "--set",
        "runtime.io.priority=85",
    ]);
    let shown = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(shown.contains("payload_mass_kg = 1.3"), "{shown}");
    assert!(shown.contains("priority = 85"), "{shown}");
    assert!(
        shown.contains("cpu = 0"),
        "the file's key beside it stays: {shown}"
    );

    // The simulation runs with it: the same as the file saying so.
    let by_set = json(&["sim", "--set", "control.controller=lqr", "--json"]);
    assert_eq!(by_set["controller"], "lqr", "{by_set}");
    let lqr = dir.join("lqr.toml");
    std::fs::write(&lqr, "[control]\ncontroller = \"lqr\"\n").expect("write");
    let by_file = json(&["sim", "--config", lqr.to_str().expect("utf8"), "--json"]);
    assert_eq!(by_set["transport_time_s"], by_file["transport_time_s"]);

    for (args, says) in [
        (
            &["sim", "--set", "plant.payload_mass_kg=-1"][..],
            "--set plant.payload_mass_kg=-1: plant.payload_mass_kg = -1.0 is not allowed",
        ),
        (&["sim", "--set", "plant.no_such_key=1"], "no_such_key"),
        (
            &["sim", "--set", "payload_mass_kg"],
            "--set payload_mass_kg: not valid TOML: no `=`",
        ),
        (
            &["config", "check", "--set", "runtime.answer_spin_us=900"],
            "runtime.answer_spin_us = 900 is not allowed: 0 <= value <= 200",
        ),
    ] {
        let out = cranectl(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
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
    let check = cranectl(&["config", "check", "--config", path.to_str().expect("utf8")]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    std::fs::remove_dir_all(dir).ok();
}

/// `config check` takes `--config FILE` like every other command; without it, the
/// built-in configuration; the old positional `config check FILE` still works, with a
/// warning that names the new form.
#[test]
fn config_check_takes_config_like_every_command() {
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/config/sim.toml");
    let out = cranectl(&["config", "check", "--config", shipped]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        format!("{shipped}: ok\n")
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let out = Command::new(env!("CARGO_BIN_EXE_cranectl"))
        .args(["config", "check"])
        .env_remove("CRANE_CONFIG")
        .output()
        .expect("cranectl runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("built-in"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );

    let out = cranectl(&["config", "check", shipped]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        format!("{shipped}: ok\n")
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("deprecated") && err.contains("config check --config FILE"),
        "{err}"
    );
    // Both at once is a usage error.
    let out = cranectl(&["config", "check", shipped, "--config", shipped]);
    assert_eq!(out.status.code(), Some(2));
    // The positional form is not advertised.
    let help = cranectl(&["config", "check", "--help"]);
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(
        help.contains("--config <FILE>") && !help.contains("[FILE]"),
        "{help}"
    );
}

/// `cranectl --help` states the exit codes every command uses.
#[test]
fn the_help_states_the_exit_codes() {
    let out = cranectl(&["--help"]);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for line in ["0  success", "1  the command failed", "2  bad input"] {
        assert!(help.contains(line), "{line:?} not in:\n{help}");
    }
}

#[test]
fn every_shipped_config_checks() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config");
    let mut files = vec![
        dir.join("sim.toml"),
        dir.join("rig-fake.toml"),
        dir.join("placement-2cpu.toml"),
    ];
    for entry in std::fs::read_dir(dir.join("scenarios")).expect("config/scenarios") {
        files.push(entry.expect("entry").path());
    }
    assert!(files.len() >= 4);
    for f in files {
        let out = cranectl(&["config", "check", "--config", f.to_str().expect("utf8")]);
        assert!(
            out.status.success(),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

fn f(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"))
}

/// The minimum times of issue 14's table (solved there independently), to 1 %.
#[test]
fn limit_reproduces_the_time_optimal_table() {
    let table = [
        (0.3_f64, [2.231, 2.110, 1.952, 1.627]),
        (0.4, [2.565, 2.425, 2.242, 1.863]),
    ];
    for (target, times) in table {
        for (swing, expected) in [1.5_f64, 1.69, 2.0, 3.0].into_iter().zip(times) {
            let r = json(&[
                "limit",
                "--target",
                &target.to_string(),
                "--max-swing-deg",
                &swing.to_string(),
                "--json",
            ]);
            let t = f(&r, "time_optimal_s");
            let bound = f(&r, "swing_bound_s");
            println!(
                "{target} m, {swing} deg: T_opt {t:.4} s (reference {expected}), bound {bound:.4} s"
            );
            assert!(
                (t / expected - 1.0).abs() < 0.01,
                "{target} m {swing} deg: {t} vs {expected}"
            );
            let g_tan = 9.8 * swing.to_radians().tan();
            assert!((bound - 2.0 * (target / g_tan).sqrt()).abs() < 1e-9);
            assert!(t > bound);
            // planned-tracking's own path for the move is within a ramp of it.
            let planned = f(&r, "planned_path_s");
            assert!(planned > t && planned < t + 0.2, "planned {planned}");
        }
    }
}

#[test]
fn limit_refuses_a_swing_out_of_range_naming_the_flag() {
    let out = cranectl(&["limit", "--max-swing-deg", "75"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--max-swing-deg 75 is not allowed: 0 < degrees < 60"),
        "{err}"
    );
}

/// Every controller's scored move carries the settled time and the ratio to the
/// physical limit, and the default controller is the fastest that settles.
#[test]
fn sim_and_compare_report_settled_time_and_the_ratio_to_the_limit() {
    let sim = json(&["sim", "--target", "0.3", "--duration", "6", "--json"]);
    assert_eq!(sim["controller"], "planned-tracking", "the default");
    let settled = f(&sim, "settled_time_s");
    let ratio = f(&sim, "time_optimal_ratio");
    assert!(settled <= 2.25, "settled {settled}");
    assert!((ratio - settled / f(&sim, "time_optimal_s")).abs() < 1e-12);
    assert!(ratio > 1.0 && ratio <= 1.05, "ratio {ratio}");
    assert!(f(&sim, "swing_last_second_rad") <= 0.03f64.to_radians());

    let report = json(&["compare", "--target", "0.3", "--duration", "6", "--json"]);
    let runs = report["runs"].as_array().expect("runs");
    // lqr and smc without and with feed-forward, adaptive, planned-tracking.
    assert_eq!(runs.len(), 6, "{report}");
    for run in runs {
        // Present for every run: a number, or null for a move that never settles.
        for key in [
            "settled_time_s",
            "time_optimal_s",
            "time_optimal_ratio",
            "swing_last_second_rad",
        ] {
            assert!(run.get(key).is_some(), "{key} missing in {run}");
        }
        if run["controller"] == "planned-tracking" {
            assert_eq!(
                run["settled_time_s"], sim["settled_time_s"],
                "compare is sim"
            );
        } else if let Some(other) = run["settled_time_s"].as_f64() {
            assert!(
                other > settled,
                "{} settles at {other} s",
                run["controller"]
            );
        }
    }
}
