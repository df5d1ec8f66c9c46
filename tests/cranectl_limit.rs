//! System tests of `cranectl limit` and of the time-optimal figures beside every scored
//! move: the real binary, run as a user would run it.

use serde_json::Value;
use std::process::{Command, Output};

fn cranectl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cranectl"))
        .args(args)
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
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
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
