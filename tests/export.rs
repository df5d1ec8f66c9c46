//! `cranectl export` and `replay --config` on a run file the real binaries wrote: the
//! tables open with named, unit-suffixed columns and decoded codes (Python's `csv`, and
//! pandas where it is installed), "none" is an empty cell, the merged table goes to
//! stdout with `--csv -`, `sim --csv` shares the names, and a what-if replay exits 0
//! with the force difference and both sets of metrics.

mod support;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use support::*;

/// A two-second lockstep run of planned-tracking, logged; its run file and directory.
fn logged_run(name: &str) -> (PathBuf, PathBuf) {
    let dir = tmp(&format!("export-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = prefix(name);
    ok(&cranectl(&[
        "run",
        "--mode",
        "lockstep",
        "--controller",
        "planned-tracking",
        "--prefix",
        &p,
        "--duration",
        "2",
        "--log-dir",
        dir.to_str().unwrap(),
        "--json",
    ]));
    let file = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "cranerun"))
        .expect("a run file");
    (file, dir)
}

fn header(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .next()
        .unwrap()
        .split(',')
        .map(String::from)
        .collect()
}

/// The values of column `name` of a CSV file.
fn column(path: &Path, name: &str) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = head
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no column {name} in {}", path.display()));
    lines
        .map(|l| l.split(',').nth(i).unwrap_or("").to_string())
        .collect()
}

/// Python reads the merged table by column name: the states are names, the measured
/// and true positions numbers, a missing command an empty cell; pandas too if it is
/// installed. Prints what it checked.
const PYTHON: &str = r#"
import csv, sys
path = sys.argv[1]
with open(path, newline="") as f:
    rows = list(csv.DictReader(f))
assert rows, "no rows"
for col in ["seq", "lifetime", "t_s", "x_measured_m", "x_true_m", "force_n", "state", "sensor_flags"]:
    assert col in rows[0], col
states = {r["state"] for r in rows}
assert states <= {"tripped", "armed", "recovering", ""}, states
assert "armed" in states, states
float(rows[-1]["x_true_m"]); float(rows[-1]["t_s"])
assert rows[0]["applied_command_seq"] == "", rows[0]["applied_command_seq"]
print("csv", len(rows), sorted(states))
try:
    import pandas as pd
except ImportError:
    print("pandas not installed")
else:
    df = pd.read_csv(path)
    assert "x_measured_m" in df.columns and df["x_true_m"].dtype.kind == "f"
    assert set(df["state"].dropna()) <= {"tripped", "armed", "recovering"}
    print("pandas", df.shape)
"#;

#[test]
fn an_exported_run_has_names_times_and_empty_cells_and_opens_in_python() {
    let _one = one_rig_at_a_time();
    let (file, dir) = logged_run("tables");
    let out = dir.join("csv");
    let listing = ok(&cranectl(&[
        "export",
        file.to_str().unwrap(),
        "--csv",
        out.to_str().unwrap(),
    ]));
    for name in [
        "sensor.csv",
        "command.csv",
        "supervisor.csv",
        "setpoint.csv",
        "request.csv",
        "status.csv",
        "gaps.csv",
        "ticks.csv",
        "action.csv",
        "config.toml",
        "run.json",
    ] {
        assert!(out.join(name).is_file(), "{name}: {listing}");
        let text = std::fs::read_to_string(out.join(name)).unwrap();
        assert!(
            !text.contains("18446744073709551615"),
            "{name} has u64::MAX"
        );
    }

    let sensor = header(&out.join("sensor.csv"));
    for col in [
        "seq",
        "lifetime",
        "t_s",
        "x_measured_m",
        "theta_measured_rad",
        "x_true_m",
        "theta_true_rad",
        "applied_command_seq",
        "flags",
        "flags_raw",
    ] {
        assert!(sensor.iter().any(|c| c == col), "{col}: {sensor:?}");
    }
    let flags = column(&out.join("sensor.csv"), "flags");
    assert!(flags[0].contains("truth_valid") && flags[0].contains("lockstep"));
    assert_eq!(column(&out.join("sensor.csv"), "t_s").len(), flags.len());
    assert_eq!(
        column(&out.join("sensor.csv"), "applied_command_seq")[0],
        "",
        "no command before the first tick"
    );

    let command = header(&out.join("command.csv"));
    for col in [
        "payload_error_m",
        "trolley_mass_hat_kg",
        "funnel_rho_m",
        "saturated",
    ] {
        assert!(command.iter().any(|c| c == col), "{col}: {command:?}");
    }
    assert!(
        !command
            .iter()
            .any(|c| c.starts_with("error_") || c.starts_with("estimate_"))
    );

    let states = column(&out.join("supervisor.csv"), "state");
    assert!(states.iter().any(|s| s == "armed"), "{:?}", &states[..3]);
    assert!(
        states
            .iter()
            .all(|s| ["tripped", "armed", "recovering"].contains(&s.as_str()))
    );
    let reasons = column(&out.join("supervisor.csv"), "reason");
    assert_eq!(reasons.last().unwrap(), "", "armed: no reason");
    assert!(
        reasons.iter().all(|r| r.parse::<u32>().is_err()),
        "names, not codes"
    );
    assert!(
        column(&out.join("request.csv"), "kind")
            .iter()
            .all(|k| k.parse::<u32>().is_err())
    );

    let ticks = header(&out.join("ticks.csv"));
    let mut unique = ticks.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), ticks.len(), "{ticks:?}");
    for col in [
        "sensor_stamp_ns",
        "command_stamp_ns",
        "verdict_stamp_ns",
        "force_n",
        "state",
    ] {
        assert!(ticks.iter().any(|c| c == col), "{col}");
    }
    // The last row is the closing sample: no command answers it.
    let force = column(&out.join("ticks.csv"), "force_n");
    assert_eq!(force.last().unwrap(), "");
    assert!(force[10].parse::<f64>().is_ok());

    let meta: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(meta["controller"], "planned-tracking");
    assert!(meta["run_id"].as_str().is_some_and(|s| !s.is_empty()));
    assert!(meta["start_utc"].as_str().unwrap().ends_with('Z'));
    let sensor_meta = meta["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "sensor")
        .unwrap();
    assert_eq!(sensor_meta["records"], flags.len());
    assert_eq!(sensor_meta["lost"], 0);
    assert!(meta["end_note"].is_string());
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(config.contains("[control]"), "{config}");

    // `.ci/run` names a Python with pandas (its virtual environment): there it must be
    // pandas that reads the table; elsewhere the system's python3, pandas if it has it.
    let (python, need_pandas) = match std::env::var("CRANE_TEST_PYTHON") {
        Ok(p) => (p, true),
        Err(_) => ("python3".to_string(), false),
    };
    let py = Command::new(&python)
        .args(["-c", PYTHON, out.join("ticks.csv").to_str().unwrap()])
        .output()
        .expect("python runs");
    let said = ok(&py);
    assert!(said.starts_with("csv "), "{said}");
    if need_pandas {
        assert!(said.contains("\npandas ("), "pandas must read it: {said}");
    }
    eprintln!("python: {said}");

    // `--csv -`: the merged table on stdout, the same bytes as ticks.csv.
    let stdout = Command::new(CRANECTL)
        .args(["export", file.to_str().unwrap(), "--csv", "-"])
        .stderr(Stdio::inherit())
        .output()
        .unwrap();
    assert!(stdout.status.success());
    assert_eq!(
        String::from_utf8(stdout.stdout).unwrap(),
        std::fs::read_to_string(out.join("ticks.csv")).unwrap()
    );
    assert!(!Path::new("-").exists());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn sim_csv_to_stdout_uses_the_names_of_the_export() {
    let out = cranectl(&["sim", "--duration", "0.2", "--csv", "-"]);
    let csv = ok(&out);
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(
        csv.lines().count(),
        201,
        "header and 200 ticks, nothing else"
    );
    for col in [
        "seq",
        "t_s",
        "x_measured_m",
        "x_true_m",
        "theta_measured_rad",
        "theta_true_rad",
        "force_n",
        "raw_force_n",
        "saturated",
    ] {
        assert!(head.contains(&col), "{col}: {head:?}");
    }
    assert!(!head.contains(&"x_m"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("transport time"),
        "the metrics on stderr: {err}"
    );
    assert!(!Path::new("-").exists());
}

#[test]
fn replay_with_other_gains_is_a_what_if_that_exits_0() {
    let _one = one_rig_at_a_time();
    let (file, dir) = logged_run("what-if");
    let lqr = dir.join("lqr.toml");
    std::fs::write(&lqr, "[control]\ncontroller = \"lqr\"\n").unwrap();
    let args = [
        "replay",
        file.to_str().unwrap(),
        "--config",
        lqr.to_str().unwrap(),
    ];
    let text = ok(&cranectl(&args));
    eprintln!("{text}");
    assert!(text.contains("force difference"), "{text}");
    assert!(text.contains("first differs at tick"), "{text}");
    assert!(text.contains("simulated"), "{text}");
    assert!(text.contains("transport time"), "{text}");

    let mut json_args = args.to_vec();
    json_args.push("--json");
    let v: Value = serde_json::from_str(&ok(&cranectl(&json_args))).unwrap();
    let w = &v["what_if"];
    assert_eq!(w["recorded_controller"], "planned-tracking");
    assert_eq!(w["what_if_controller"], "lqr");
    let d = &w["difference"];
    assert!(d["rms_n"].as_f64().unwrap() > 0.0, "{d}");
    assert!(d["max_abs_n"].as_f64().unwrap() >= d["rms_n"].as_f64().unwrap());
    assert!(d["max_at"]["t_s"].as_f64().is_some(), "{d}");
    assert!(d["differing"].as_u64().unwrap() > 0);
    assert_eq!(d["compared"], v["compared"]);
    for side in ["recorded_forces", "what_if_forces"] {
        assert!(w[side]["peak_force_n"].as_f64().unwrap() > 0.0, "{side}");
        assert!(w[side]["saturated_ticks"].is_u64());
    }
    let sim = &w["simulated"];
    assert!(sim["ticks"].as_u64().unwrap() >= 2000, "{sim}");
    assert!(sim["recorded"]["peak_force_n"].as_f64().unwrap() > 0.0);
    assert!(sim["what_if"]["max_swing_rad"].as_f64().is_some());
    assert_ne!(sim["recorded"], sim["what_if"]);

    // Without --config it stays the bit-for-bit check.
    let same = ok(&cranectl(&["replay", file.to_str().unwrap()]));
    assert!(
        same.contains("identical to the record, bit for bit"),
        "{same}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
