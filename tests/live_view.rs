//! Watching the rig (docs/watching.md) with the real binaries: `cranectl run` draws its
//! progress line on a terminal and not elsewhere; `crane-bridge` serves the rig's
//! channels over the Foxglove WebSocket protocol to a real client (Python's
//! `websockets`), whose sensor samples match the run file; `cranectl export --mcap`
//! writes a file that Python's `mcap` reader (PyPI) reads with every record of the run.
//!
//! `.ci/run` names a Python with `websockets` and `mcap` in `CRANE_TEST_PYTHON`: there the
//! Python parts must run. Elsewhere they run if the system's python3 has the packages,
//! and say so on stderr if not.

mod support;

use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use support::*;

/// The Python to run the independent readers with, and whether it must have them.
fn python() -> (String, bool) {
    match std::env::var("CRANE_TEST_PYTHON") {
        Ok(p) => (p, true),
        Err(_) => ("python3".to_string(), false),
    }
}

/// Whether `python` can import `module`; a CI Python that cannot fails the test.
fn has_module(python: &str, required: bool, module: &str) -> bool {
    let found = Command::new(python)
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        found || !required,
        "{python} (CRANE_TEST_PYTHON) has no module {module}: .ci/run installs it"
    );
    if !found {
        eprintln!("{python} has no module {module}: that part of the test is skipped");
    }
    found
}

/// The run file in `dir`.
fn run_file(dir: &Path) -> PathBuf {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "cranerun"))
        .expect("a run file")
}

/// A logged two-second lockstep move to 0.4 m on prefix `p`, its run file in `dir`.
fn lockstep_run(p: &str, dir: &Path) {
    ok(&cranectl(&[
        "run",
        "--mode",
        "lockstep",
        "--target",
        "0.4",
        "--duration",
        "2",
        "--prefix",
        p,
        "--log-dir",
        dir.to_str().unwrap(),
        "--json",
    ]));
}

#[test]
fn run_draws_its_progress_line_on_a_terminal_only() {
    let _one = one_rig_at_a_time();
    let p = prefix("progress");
    let args = format!("{CRANECTL} run --target 0.4 --duration 2 --no-log --prefix {p}");
    // `script` gives the command a pseudo-terminal and copies what it writes.
    let out = Command::new("script")
        .args(["-qefc", &args, "/dev/null"])
        .stdin(Stdio::null())
        .output()
        .expect("script (util-linux) runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    for part in [
        " / 2.00 s  x ",
        " m -> 0.4000 m  theta ",
        " deg  u ",
        "ARMED",
    ] {
        assert!(
            text.contains(part),
            "the progress line shows {part:?}:\n{text}"
        );
    }
    assert!(text.contains("transport"), "the summary follows: {text}");

    // Not a terminal: no progress line, the same summary.
    let out = cranectl(&[
        "run",
        "--target",
        "0.4",
        "--duration",
        "2",
        "--no-log",
        "--prefix",
        &p,
    ]);
    let stdout = ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stdout.contains("transport"), "{stdout}");
    assert!(
        !stderr.contains(" m -> 0.4000 m") && !stdout.contains(" m -> 0.4000 m  theta"),
        "no progress line without a terminal:\n{stderr}"
    );
}

/// The Foxglove WebSocket client: subscribes to `/sensor`, says so, and prints, once
/// the samples stop coming, what it was advertised and every message it received.
const WS_CLIENT: &str = r#"
import json, struct, sys
from websockets.sync.client import connect
url = sys.argv[1]
with connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
    channels = {}
    server_info = None
    while "/sensor" not in channels:
        m = ws.recv(timeout=20)
        if isinstance(m, bytes):
            continue
        m = json.loads(m)
        if m["op"] == "serverInfo":
            server_info = m
        if m["op"] == "advertise":
            for c in m["channels"]:
                channels[c["topic"]] = c
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channels["/sensor"]["id"]}]}))
    print("subscribed", flush=True)
    messages = []
    timeout = 60
    while True:
        try:
            m = ws.recv(timeout=timeout)
        except TimeoutError:
            break
        timeout = 3
        if isinstance(m, bytes) and m[0] == 1:
            sub, log_time = struct.unpack_from("<IQ", m, 1)
            assert sub == 7, sub
            messages.append({"log_time": log_time, "msg": json.loads(m[13:])})
    print(json.dumps({
        "server": server_info["name"],
        "topics": sorted(channels),
        "sensor": channels["/sensor"],
        "messages": messages,
    }), flush=True)
"#;

#[test]
fn the_bridge_serves_live_sensor_samples_that_match_the_run_file() {
    let (python, required) = python();
    if !has_module(&python, required, "websockets") {
        return;
    }
    let _one = one_rig_at_a_time();
    let p = prefix("bridge");
    let dir = tmp("bridge");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut procs = Procs::default();
    let bridge = procs.start(
        "crane-bridge",
        BRIDGE,
        &["--prefix", &p, "--listen", "127.0.0.1:0"],
    );
    let mut bridge_out = BufReader::new(procs.child(bridge).stdout.take().unwrap());
    let mut first = String::new();
    bridge_out.read_line(&mut first).unwrap();
    let url = first
        .trim()
        .strip_prefix("crane-bridge: serving ")
        .unwrap_or_else(|| panic!("the bridge says where it serves: {first:?}"))
        .to_string();
    assert!(url.starts_with("ws://127.0.0.1:"), "loopback: {url}");

    let mut client = Command::new(&python)
        .args(["-c", WS_CLIENT, &url])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python runs");
    let mut client_out = BufReader::new(client.stdout.take().unwrap());
    let mut line = String::new();
    client_out.read_line(&mut line).unwrap();
    assert_eq!(
        line.trim(),
        "subscribed",
        "the client subscribed to /sensor"
    );

    lockstep_run(&p, &dir);
    line.clear();
    client_out.read_line(&mut line).unwrap();
    let status = client.wait().unwrap();
    let mut stderr = String::new();
    if let Some(mut e) = client.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    assert!(status.success(), "the client: {stderr}");
    let got: Value = serde_json::from_str(line.trim()).expect("the client's JSON");

    let topics: Vec<&str> = got["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    for t in [
        "/sensor",
        "/command",
        "/supervisor",
        "/setpoint",
        "/request",
        "/status",
        "/action",
    ] {
        assert!(topics.contains(&t), "{t} advertised: {topics:?}");
    }
    let channel = &got["sensor"];
    assert_eq!(channel["encoding"], "json");
    assert_eq!(channel["schemaEncoding"], "jsonschema");
    let schema: Value = serde_json::from_str(channel["schema"].as_str().unwrap()).unwrap();
    let properties = schema["properties"].as_object().expect("schema properties");

    let run = crane_runs::load(&run_file(&dir)).expect("the run file loads");
    let messages = got["messages"].as_array().unwrap();
    assert!(
        messages.len() >= 100,
        "live samples received: {}",
        messages.len()
    );
    let mut matched = 0;
    for m in messages {
        let msg = m["msg"].as_object().unwrap();
        for key in msg.keys() {
            assert!(properties.contains_key(key), "{key} is in the schema");
        }
        let seq = msg["seq"].as_u64().unwrap();
        let s = run
            .sensors
            .iter()
            .find(|s| s.seq == seq)
            .unwrap_or_else(|| panic!("sample {seq} is in the run file"));
        assert_eq!(msg["x_measured_m"].as_f64(), Some(s.x_m), "x at {seq}");
        assert_eq!(
            msg["theta_measured_rad"].as_f64(),
            Some(s.theta_rad),
            "theta at {seq}"
        );
        assert_eq!(
            msg["applied_force_n"].as_f64(),
            Some(s.applied_force_n),
            "u at {seq}"
        );
        assert_eq!(
            msg["x_true_m"].as_f64(),
            Some(s.truth[0]),
            "true x at {seq}"
        );
        assert_eq!(msg["stamp_ns"].as_u64(), Some(s.stamp_ns), "stamp at {seq}");
        matched += 1;
    }
    let moved = messages
        .iter()
        .filter_map(|m| m["msg"]["x_measured_m"].as_f64())
        .fold(0.0f64, f64::max);
    assert!(moved > 0.2, "the samples show the move: max x {moved}");
    eprintln!(
        "bridge: {matched} live sensor samples, all equal to the run file's ({} in the file)",
        run.sensors.len()
    );

    // Its report when it stops: what it received per channel.
    procs.signal(bridge, nix::sys::signal::Signal::SIGTERM);
    let (_, mut child) = procs.0.remove(bridge);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    let mut rest = String::new();
    use std::io::Read;
    bridge_out.read_to_string(&mut rest).unwrap();
    let report: Value = serde_json::from_str(rest.trim()).expect("the bridge's report");
    assert_eq!(report["process"], "crane-bridge");
    assert!(report["channels"][0][1]["received"].as_u64().unwrap() >= matched as u64);
}

/// Reads an MCAP file with the `mcap` package and prints, as JSON, the messages per
/// topic, the channels' encodings, the first and last `/sensor` messages decoded, the
/// metadata records and attachments.
const MCAP_READER: &str = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f)
    counts, encodings, sensor = {}, {}, []
    for schema, channel, message in reader.iter_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        encodings[channel.topic] = [channel.message_encoding, schema.encoding, schema.name]
        if channel.topic == "/sensor":
            sensor.append((message.log_time, json.loads(message.data)))
    metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    attachments = [a.name for a in reader.iter_attachments()]
print(json.dumps({"counts": counts, "encodings": encodings, "first": sensor[0], "last": sensor[-1],
                  "metadata": metadata, "attachments": attachments}))
"#;

#[test]
fn an_mcap_export_reads_back_in_pythons_mcap_reader() {
    let (python, required) = python();
    let _one = one_rig_at_a_time();
    let p = prefix("mcap");
    let dir = tmp("mcap");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    lockstep_run(&p, &dir);
    let file = run_file(&dir);
    let mcap = dir.join("run.mcap");
    let said = ok(&cranectl(&[
        "export",
        file.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]));
    assert!(said.contains("/sensor "), "{said}");
    // An existing file is refused, as bad input.
    let again = cranectl(&[
        "export",
        file.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    assert_eq!(again.status.code(), Some(2));

    if !has_module(&python, required, "mcap") {
        return;
    }
    let out = Command::new(&python)
        .args(["-c", MCAP_READER, mcap.to_str().unwrap()])
        .output()
        .expect("python runs");
    let got: Value = serde_json::from_str(ok(&out).trim()).expect("the reader's JSON");

    let run = crane_runs::load(&file).expect("the run file loads");
    let expected = [
        ("/sensor", run.sensors.len()),
        ("/command", run.commands.len()),
        ("/supervisor", run.verdicts.len()),
        ("/setpoint", run.setpoints.len()),
        ("/request", run.requests.len()),
        ("/status", run.statuses.len()),
        ("/action", run.actions.len()),
    ];
    for (topic, n) in expected {
        let count = got["counts"][topic].as_u64().unwrap_or(0) as usize;
        assert_eq!(
            count, n,
            "{topic}: messages in the MCAP file = records in the run file"
        );
        if n > 0 {
            assert_eq!(got["encodings"][topic][0], "json", "{topic}");
            assert_eq!(got["encodings"][topic][1], "jsonschema", "{topic}");
        }
    }
    assert!(run.sensors.len() > 1000 && run.actions.len() >= 2);
    for (which, s) in [("first", run.sensors.first()), ("last", run.sensors.last())] {
        let s = s.unwrap();
        let m = &got[which][1];
        assert_eq!(m["seq"].as_u64(), Some(s.seq), "{which}");
        assert_eq!(m["x_measured_m"].as_f64(), Some(s.x_m), "{which}");
        assert_eq!(m["theta_true_rad"].as_f64(), Some(s.truth[2]), "{which}");
        let h = &run.file.header;
        let log_time = got[which][0].as_u64().unwrap();
        assert_eq!(
            log_time,
            h.start_unix_ns + (s.stamp_ns - h.start_monotonic_ns),
            "{which}"
        );
    }
    let meta = &got["metadata"]["crane-rt.run"];
    assert_eq!(meta["run_id"], run.file.header.run_id.as_str());
    assert_eq!(got["attachments"], serde_json::json!(["config.toml"]));
    eprintln!("mcap: {}", got["counts"]);
}
