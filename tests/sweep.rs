//! `cranectl sweep` and `cranectl sweep merge`, the real binary: every run equals
//! `cranectl sim` with the same settings, bit for bit; the shards merged equal the
//! unsharded sweep, row for row; a seeded sample is the same every time; bad input
//! exits 2 naming the argument.

mod support;

use serde_json::Value;
use std::path::{Path, PathBuf};
use support::{cranectl, ok};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crane-rt-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("JSON")
}

const VARY: [&str; 4] = [
    "--vary",
    "plant.payload_mass_kg=0.84..1.56:3",
    "--vary",
    "plant.friction.coulomb_n=0.5..2.5:2",
];

fn sweep(out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "sweep",
        "--duration",
        "6",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(VARY);
    args.extend(extra);
    serde_json::from_str(&ok(&cranectl(&args))).expect("JSON summary")
}

/// Every row of a grid is the `cranectl sim` of its values, bit for bit, whatever the
/// number of threads; the CSV has a row per run.
#[test]
fn every_run_of_a_sweep_is_the_sim_of_its_values_bit_for_bit() {
    let dir = scratch("bits");
    let printed = sweep(&dir.join("two"), &["--threads", "2"]);
    assert_eq!(printed["runs"], 6, "{printed}");
    assert_eq!(printed["refused"], 0, "{printed}");
    let result = read_json(&dir.join("two/sweep.json"));
    let rows = result["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    let names: Vec<&str> = result["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    for row in rows {
        let values = row["values"].as_array().unwrap();
        let mass = format!("plant.payload_mass_kg={:?}", values[0].as_f64().unwrap());
        let coulomb = format!("plant.friction.coulomb_n={:?}", values[1].as_f64().unwrap());
        let sim: Value = serde_json::from_str(&ok(&cranectl(&[
            "sim",
            "--duration",
            "6",
            "--json",
            "--set",
            &mass,
            "--set",
            &coulomb,
        ])))
        .unwrap();
        for (i, name) in names.iter().enumerate() {
            let want = if *name == "final_position_error_m" {
                sim[name]
                    .as_f64()
                    .map(f64::abs)
                    .map(Value::from)
                    .unwrap_or(Value::Null)
            } else {
                sim[name].clone()
            };
            assert_eq!(
                row["metrics"][i], want,
                "run {}: {name} ({mass}, {coulomb})",
                row["run"]
            );
        }
    }
    // One thread: the same rows.
    sweep(&dir.join("one"), &["--threads", "1"]);
    assert_eq!(
        read_json(&dir.join("one/sweep.json"))["rows"],
        result["rows"]
    );
    let csv = std::fs::read_to_string(dir.join("two/sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7, "{csv}");
    assert!(
        csv.starts_with("run,plant.payload_mass_kg,plant.friction.coulomb_n,settled_time_s,"),
        "{csv}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// Three shards, merged, are the unsharded sweep: the same rows, the same summary, the
/// same CSV; a merge that lacks a shard is refused.
#[test]
fn shards_merged_equal_the_unsharded_sweep_row_for_row() {
    let dir = scratch("shards");
    sweep(&dir.join("whole"), &[]);
    for i in 1..=3 {
        let shard = format!("{i}/3");
        let printed = sweep(&dir.join(format!("shard{i}")), &["--shard", &shard]);
        assert_eq!(printed["runs"], 2, "{printed}");
    }
    let merged = dir.join("merged");
    let s = |p: &str| dir.join(p).to_str().unwrap().to_string();
    let (a, b, c) = (s("shard3"), s("shard1/sweep.json"), s("shard2"));
    ok(&cranectl(&[
        "sweep",
        "merge",
        &a,
        &b,
        &c,
        "--out",
        merged.to_str().unwrap(),
        "--json",
    ]));
    let whole = read_json(&dir.join("whole/sweep.json"));
    let joined = read_json(&merged.join("sweep.json"));
    assert_eq!(joined["rows"], whole["rows"]);
    assert_eq!(joined["summary"], whole["summary"]);
    assert_eq!(joined, whole, "the merged file is the unsharded one");
    assert_eq!(
        std::fs::read_to_string(merged.join("sweep.csv")).unwrap(),
        std::fs::read_to_string(dir.join("whole/sweep.csv")).unwrap()
    );
    let out = cranectl(&["sweep", "merge", &a, &b, "--out", &s("partial")]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("shard 2/3 is missing"));
    let _ = std::fs::remove_dir_all(dir);
}

/// A random sample with a seed is the same every time and stays in its ranges; the
/// plots are written.
#[test]
fn a_seeded_sample_repeats_and_is_drawn() {
    let dir = scratch("sample");
    let run = |out: &str, plot: Option<&str>| {
        let out = dir.join(out);
        let mut args = vec![
            "sweep",
            "--duration",
            "3",
            "--json",
            "--samples",
            "4",
            "--seed",
            "11",
            "--vary",
            "plant.payload_mass_kg=0.9..1.5",
            "--out",
            out.to_str().unwrap(),
        ];
        let plot = plot.map(|p| dir.join(p).to_str().unwrap().to_string());
        if let Some(p) = &plot {
            args.extend(["--plot", p.as_str()]);
        }
        let printed: Value = serde_json::from_str(&ok(&cranectl(&args))).unwrap();
        (read_json(&out.join("sweep.json")), printed)
    };
    let (first, printed) = run("a", Some("plots"));
    let (again, _) = run("b", None);
    assert_eq!(first["rows"], again["rows"]);
    for row in first["rows"].as_array().unwrap() {
        let m = row["values"][0].as_f64().unwrap();
        assert!((0.9..1.5).contains(&m), "{m}");
    }
    let plots = printed["plots"].as_array().unwrap();
    assert!(
        plots.iter().any(|p| p
            .as_str()
            .unwrap()
            .ends_with("settled_time_s-vs-max_swing_deg.png")),
        "{plots:?}"
    );
    assert!(
        plots
            .iter()
            .all(|p| Path::new(p.as_str().unwrap()).exists())
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// Bad input exits 2 and names what is wrong; the rows of an earlier sweep are never
/// overwritten.
#[test]
fn bad_sweeps_are_refused_naming_the_argument() {
    let dir = scratch("bad");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    for (args, says) in [
        (
            vec!["sweep", "--vary", "plant.payload_mass_kg=1..2", "--out", o],
            "has no number of points",
        ),
        (
            vec!["sweep", "--vary", "plant.no_such=1..2:3", "--out", o],
            "no_such",
        ),
        (
            vec![
                "sweep",
                "--vary",
                "plant.payload_mass_kg=-1..2:3",
                "--out",
                o,
            ],
            "plant.payload_mass_kg = -1.0 is not allowed",
        ),
        (
            vec![
                "sweep",
                "--vary",
                "plant.payload_mass_kg=2..1:3",
                "--out",
                o,
            ],
            "LO must not be above HI",
        ),
        (
            vec![
                "sweep",
                "--vary",
                "plant.payload_mass_kg=1..2:3",
                "--shard",
                "4/3",
                "--out",
                o,
            ],
            "--shard 4/3",
        ),
        (vec!["sweep", "--out", o], "at least one --vary"),
    ] {
        let r = cranectl(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let small = [
        "sweep",
        "--duration",
        "1",
        "--vary",
        "plant.payload_mass_kg=1..1.2:2",
        "--out",
        o,
    ];
    ok(&cranectl(&small));
    let r = cranectl(&small);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("sweep.json exists"));
    let _ = std::fs::remove_dir_all(dir);
}

/// docs/tuning.md's Slurm job array, run here as Slurm would run it (one task per
/// shard, then the merge): the merged rows are the unsharded sweep's.
#[test]
fn the_slurm_job_array_script_runs_the_shards_and_merges_them() {
    let dir = scratch("slurm");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/slurm-sweep.sh");
    let args =
        "--duration 2 --vary plant.payload_mass_kg=1..1.3:4 --vary plant.friction.coulomb_n=1..2:2";
    let out = dir.join("cluster");
    let run = |task: Option<&str>| {
        let mut c = std::process::Command::new("bash");
        c.arg(script)
            .env("CRANECTL", env!("CARGO_BIN_EXE_cranectl"))
            .env("OUT", &out)
            .env("SWEEP_ARGS", args)
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_CPUS_PER_TASK", "1");
        match task {
            Some(t) => c.env("SLURM_ARRAY_TASK_ID", t),
            None => c.arg("merge"),
        };
        ok(&c.output().expect("bash runs"))
    };
    for task in ["0", "1", "2"] {
        run(Some(task));
    }
    run(None);
    let whole = dir.join("whole");
    let mut direct = vec!["sweep", "--out", whole.to_str().unwrap()];
    direct.extend(args.split(' '));
    ok(&cranectl(&direct));
    assert_eq!(
        read_json(&out.join("whole/sweep.json"))["rows"],
        read_json(&whole.join("sweep.json"))["rows"]
    );
    assert!(out.join("whole/plots").is_dir());
    let _ = std::fs::remove_dir_all(dir);
}
