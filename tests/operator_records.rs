//! What an operator does to a running rig reaches its record, and each move is scored
//! against its own target: a real-time `cranectl run` with the real binaries, moved,
//! e-stopped and reset from other `cranectl`s, then read back with `report` and
//! `export` (docs/operations.md, docs/run-file.md).

mod support;

use serde_json::Value;
use std::collections::HashMap;
use std::process::{Command, Stdio};
use std::time::Duration;
use support::*;

/// The rows of a CSV file as maps from column name to cell.
fn csv_rows(path: &std::path::Path) -> Vec<HashMap<String, String>> {
    let mut reader = csv::Reader::from_path(path).expect("the export is there");
    let names: Vec<String> = reader
        .headers()
        .expect("a header row")
        .iter()
        .map(str::to_string)
        .collect();
    reader
        .records()
        .map(|r| {
            let r = r.expect("a whole row");
            names
                .iter()
                .cloned()
                .zip(r.iter().map(str::to_string))
                .collect()
        })
        .collect()
}

fn fails_with(out: &std::process::Output, code: i32, says: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{stderr}");
    assert!(stderr.contains(says), "expected {says:?} in: {stderr}");
}

#[test]
fn moves_an_estop_and_resets_reach_the_record_and_each_move_is_scored_on_its_own_target() {
    let _one = one_rig_at_a_time();
    let p = prefix("records");
    let dir = tmp("records");
    let _ = std::fs::remove_dir_all(&dir);
    let watch = Watch::new(&p);
    let run = Command::new(CRANECTL)
        .args(["run", "--target", "0.4", "--duration", "16", "--json"])
        .args(["--prefix", &p, "--log-dir", dir.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cranectl run starts");
    let run_pid = run.id().to_string();
    // Not killed if the test fails: the run ends by itself after its duration.

    // The first move (cranectl run's own set-point) under way and done.
    assert!(
        until(Duration::from_secs(20), || watch.commands().iter().any(
            |c| c.target_m == 0.4 && c.flags & crane_ipc::command_flags::HOLDING == 0
        )),
        "the run never began its move"
    );
    std::thread::sleep(Duration::from_secs(3));

    // A target beyond the rail is bad input, named with the limits, and never sent.
    fails_with(
        &cranectl(&["move", "5", "--prefix", &p]),
        2,
        "supervisor.rail_max_m = 0.7",
    );
    ok(&cranectl(&["move", "0.2", "--prefix", &p]));
    std::thread::sleep(Duration::from_millis(2500));
    ok(&cranectl(&["estop", "--prefix", &p]));
    // While tripped nothing would move: refused, not sent.
    fails_with(
        &cranectl(&["move", "0.3", "--prefix", &p]),
        1,
        "reset first",
    );
    ok(&cranectl(&["reset", "--wait", "--prefix", &p]));
    ok(&cranectl(&["reset", "--prefix", &p]));
    ok(&cranectl(&["move", "0.3", "--prefix", &p]));

    let out = run.wait_with_output().expect("cranectl run ends");
    let outcome: Value = serde_json::from_str(&ok(&out)).expect("run --json");

    // Scored per move, each against its own target.
    let targets: Vec<f64> = outcome["moves"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["target_m"].as_f64().unwrap())
        .collect();
    assert_eq!(targets, [0.4, 0.2, 0.3], "{outcome}");
    assert_eq!(
        outcome["totals"]["targets_m"],
        serde_json::json!([0.4, 0.2, 0.3])
    );
    let last = &outcome["moves"][2];
    assert!(
        last["final_position_error_m"].as_f64().unwrap() < 0.005,
        "the last move ends at its own target: {last}"
    );
    assert_eq!(outcome["target_m"], 0.3, "the top level is the last move");

    let run_file = outcome["run_file"]
        .as_str()
        .expect("a run file")
        .to_string();
    // `report --json` has one entry per move, the same as the live scoring.
    let report: Value = serde_json::from_str(&ok(&cranectl(&["report", &run_file, "--json"])))
        .expect("report --json");
    let moves = report["moves"].as_array().expect("moves in the report");
    assert_eq!(moves.len(), 3, "{report}");
    for (live, read) in outcome["moves"].as_array().unwrap().iter().zip(moves) {
        assert_eq!(live["target_m"], read["target_m"]);
        assert_eq!(
            live["settled_time_s"], read["settled_time_s"],
            "{live}\n{read}"
        );
    }

    // The record replays bit for bit, the trip and the re-arming included (the
    // commands say where the law was started afresh).
    let replay = ok(&cranectl(&["replay", &run_file]));
    assert!(replay.contains("identical to the record"), "{replay}");

    // Every operator action is in the export, with who answered and what came of it.
    let export = dir.join("export");
    ok(&cranectl(&[
        "export",
        &run_file,
        "--csv",
        export.to_str().unwrap(),
    ]));
    let actions = csv_rows(&export.join("action.csv"));
    let seen: Vec<(&str, &str, &str, bool)> = actions
        .iter()
        .map(|a| {
            (
                a["kind"].as_str(),
                a["answered_by"].as_str(),
                a["outcome"].as_str(),
                a["sender_pid"] == run_pid,
            )
        })
        .collect();
    // cranectl run's own: the reset that armed the crane, then its set-point; then the
    // test's: two moves, the e-stop and two resets, each from its own cranectl.
    let by_run = [("reset", "crane-supervisor"), ("move", "crane-controller")];
    let by_operator = [
        ("move", "crane-controller"),
        ("estop", "crane-supervisor"),
        ("reset", "crane-supervisor"),
        ("reset", "crane-supervisor"),
        ("move", "crane-controller"),
    ];
    // The stop at the end (cranectl run's) is answered too, but the logger, stopping
    // at the same request, may or may not record the answer.
    let of = |run: bool| -> Vec<(&str, &str)> {
        seen.iter()
            .filter(|(k, _, o, r)| *o == "accepted" && *r == run && *k != "stop")
            .map(|(k, b, _, _)| (*k, *b))
            .collect()
    };
    assert_eq!(of(true), by_run, "{seen:?}");
    assert_eq!(of(false), by_operator, "{seen:?}");
    let move_targets: Vec<&str> = actions
        .iter()
        .filter(|a| a["kind"] == "move")
        .map(|a| a["target_m"].as_str())
        .collect();
    assert_eq!(move_targets, ["0.4", "0.2", "0.3"]);
    let pids: std::collections::HashSet<&str> =
        actions.iter().map(|a| a["sender_pid"].as_str()).collect();
    assert_eq!(
        pids.len(),
        6,
        "each action names the cranectl that sent it: {actions:?}"
    );
    assert!(
        seen.iter().all(|(k, _, _, r)| *k != "stop" || *r),
        "only cranectl run stops: {seen:?}"
    );
    assert!(!pids.contains(""));
    let _ = std::fs::remove_dir_all(&dir);
}
