//! `cranectl tune`, the real binary: from a deliberately detuned gain set it finds gains
//! whose worst settled time over the robustness set is within 5 % of the shipped
//! default's, breaking no constraint, in a bounded number of evaluations; what it
//! writes is a layer `--config` takes and `config check` passes; what it cannot tune it
//! refuses.

mod support;

use serde_json::Value;
use std::path::{Path, PathBuf};
use support::{cranectl, ok};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crane-rt-tune-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn tune(out: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["tune", "--json", "--out", out.to_str().unwrap()];
    args.extend(extra);
    serde_json::from_str(&ok(&cranectl(&args))).expect("JSON")
}

const DETUNED: [&str; 6] = [
    "--set",
    "control.tracking.poles_rad_per_s=[0.5, 0.5, 0.5, 0.5]",
    "--set",
    "control.tracking.swing_observer_rad_per_s=2",
    "--set",
    "control.tracking.trolley_observer_rad_per_s=40",
];

#[test]
fn a_detuned_controller_is_tuned_back_to_within_5_percent_of_the_default() {
    let dir = scratch("detuned");
    // The shipped default on the robustness set: the start of a one-evaluation tune.
    let default = tune(&dir.join("default.toml"), &["--max-evals", "1"]);
    let default_worst = default["start"]["worst_settled_s"]
        .as_f64()
        .expect("it settles");
    assert_eq!(
        default["start"]["violations"],
        Value::Array(vec![]),
        "{default}"
    );

    let out = dir.join("tuned.toml");
    let mut args = vec!["--max-evals", "60"];
    args.extend(DETUNED);
    let tuned = tune(&out, &args);
    let start = &tuned["start"];
    assert!(
        start["worst_settled_s"].is_null() || !start["violations"].as_array().unwrap().is_empty(),
        "the start is detuned: {start}"
    );
    let best = &tuned["best"];
    let worst = best["worst_settled_s"]
        .as_f64()
        .expect("the tuned moves settle");
    assert_eq!(best["violations"], Value::Array(vec![]), "{best}");
    assert!(
        worst <= 1.05 * default_worst,
        "worst settled {worst} s against the default's {default_worst} s"
    );
    assert!(tuned["path"].as_array().unwrap().len() <= 60);
    println!(
        "tune: detuned start -> worst settled {worst:.3} s (default {default_worst:.3} s) at evaluation {}",
        best["eval"]
    );

    // The layer is a configuration: it checks, and `sim` with it scores the nominal
    // case as the tune did.
    let file = out.to_str().unwrap();
    ok(&cranectl(&["config", "check", "--config", file]));
    let sim: Value = serde_json::from_str(&ok(&cranectl(&[
        "sim",
        "--config",
        file,
        "--duration",
        "6",
        "--json",
    ])))
    .unwrap();
    let nominal = &best["cases"][0];
    assert_eq!(nominal["case"], "nominal");
    assert_eq!(sim["settled_time_s"], nominal["settled_s"]);
    assert_eq!(sim["max_swing_rad"], nominal["max_swing_rad"]);

    // Never overwritten.
    let again = cranectl(&["tune", "--max-evals", "1", "--out", file]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_baselines_tune_and_what_cannot_be_tuned_is_refused() {
    let dir = scratch("baselines");
    for controller in ["lqr", "smc"] {
        let out = dir.join(format!("{controller}.toml"));
        // The baselines stall short of the target under friction they do not know (34 cm
        // with f1 = 4.4 N and the feed-forward of 1 N): the search and the layer are what
        // is checked here, with a final-error limit they meet.
        let t = tune(
            &out,
            &[
                "--controller",
                controller,
                "--max-evals",
                "12",
                "--set",
                "control.friction_feedforward=true",
                "--max-final-error-mm",
                "1000",
            ],
        );
        assert_eq!(t["controller"], controller, "{t}");
        let best = &t["best"];
        assert_eq!(best["violations"], Value::Array(vec![]), "{best}");
        assert!(best["eval"].as_u64().unwrap() <= 12);
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(
            text.contains(&format!("controller = \"{controller}\"")),
            "{text}"
        );
        ok(&cranectl(&[
            "config",
            "check",
            "--config",
            out.to_str().unwrap(),
        ]));
    }
    let out = dir.join("adaptive.toml");
    let r = cranectl(&[
        "tune",
        "--controller",
        "adaptive",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("adaptive has no gain set"));
    // A limit no gain set can meet: refused, and nothing is written.
    let r = cranectl(&[
        "tune",
        "--max-evals",
        "3",
        "--max-force-n",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(r.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&r.stderr).contains("no gain set met the constraints"));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(dir);
}
