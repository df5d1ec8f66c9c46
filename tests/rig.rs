//! System tests of the multi-process rig: the real binaries (crane-sim,
//! crane-controller, cranectl) over real iceoryx2, each test on its own service prefix.
//!
//! Timing on this VM is judged by nothing here: the assertions are about what the
//! processes do (bit-for-bit equality, zero force after a fault, refusals), with tick
//! counts rather than durations wherever a bound is needed.

mod support;

use crane_ipc::{NO_COMMAND, sensor_flags};
use serde_json::Value;
use std::process::Command;
use std::time::Duration;
use support::*;

fn metrics_of(json: &Value) -> Value {
    let mut m = serde_json::Map::new();
    for key in [
        "transport_time_s",
        "max_swing_rad",
        "residual_swing_rad",
        "settled_time_s",
        "swing_last_second_rad",
        "time_optimal_s",
        "time_optimal_ratio",
        "final_position_error_m",
        "peak_force_n",
        "control_effort_n2_s",
        "duration_s",
        "samples",
        "non_finite_samples",
    ] {
        m.insert(key.into(), json[key].clone());
    }
    Value::Object(m)
}

/// The lockstep pipeline over the processes is the offline simulation, sample for
/// sample: same forces, same trajectory, same metrics, bit for bit (the CSVs print
/// every f64 in its shortest round-trip form, so equal text is equal bits).
#[test]
fn lockstep_over_the_processes_equals_the_offline_simulation_bit_for_bit() {
    let _one = one_rig_at_a_time();
    for controller in ["lqr", "planned-tracking"] {
        let p = prefix(&format!("lockstep-{controller}"));
        let offline_csv = tmp(&format!("offline-{controller}.csv"));
        let rig_csv = tmp(&format!("rig-{controller}.csv"));
        let common = ["--controller", controller, "--duration", "4", "--json"];
        let offline = ok(&cranectl(
            &[
                &["sim"][..],
                &common[..],
                &["--csv", offline_csv.to_str().unwrap()],
            ]
            .concat(),
        ));
        let rig = ok(&cranectl(
            &[
                &["run", "--mode", "lockstep", "--prefix", &p][..],
                &common[..],
                &["--csv", rig_csv.to_str().unwrap()],
            ]
            .concat(),
        ));
        let offline: Value = serde_json::from_str(&offline).unwrap();
        let rig: Value = serde_json::from_str(&rig).unwrap();
        assert_eq!(
            rig["monitor"]["sensor_gaps"], 0,
            "cranectl lost samples: {rig}"
        );
        assert_eq!(rig["monitor"]["ticks_without_command"], 0, "{rig}");
        assert_eq!(
            rig["monitor"]["safe_state_ticks"], 0,
            "armed from tick 0: {rig}"
        );
        assert_eq!(metrics_of(&rig), metrics_of(&offline), "{controller}");
        let a = std::fs::read_to_string(&offline_csv).unwrap();
        let b = std::fs::read_to_string(&rig_csv).unwrap();
        assert_eq!(a.lines().count(), 4001, "header + 4000 ticks");
        if let Some((i, (x, y))) = a
            .lines()
            .zip(b.lines())
            .enumerate()
            .find(|(_, (x, y))| x != y)
        {
            panic!(
                "{controller}: first difference at line {}:\noffline: {x}\nrig:     {y}",
                i + 1
            );
        }
        assert_eq!(a.lines().count(), b.lines().count());
        let _ = std::fs::remove_file(offline_csv);
        let _ = std::fs::remove_file(rig_csv);
    }
}

/// In real time the move is the offline one up to the ticks whose command came late
/// (applied a tick later) or not at all. The run must always complete, with both
/// processes reporting, every tick scored, and the trolley at the target at the end.
/// When at most 5 % of the ticks had a late or missing command, the metrics must also be
/// within 0.3 s of transport time and 0.5 degrees of swing of the offline run
/// (docs/realtime.md, "Real time against offline"); on a host so stalled that more were
/// late, that comparison says nothing about the code, and the test says so instead of
/// failing on timing alone.
#[test]
fn a_real_time_run_reaches_the_target_like_the_offline_run() {
    let _one = one_rig_at_a_time();
    let p = prefix("realtime");
    let args = [
        "--controller",
        "planned-tracking",
        "--duration",
        "8",
        "--json",
    ];
    let offline: Value =
        serde_json::from_str(&ok(&cranectl(&[&["sim"][..], &args[..]].concat()))).unwrap();
    let rig: Value = serde_json::from_str(&ok(&cranectl(
        &[&["run", "--prefix", &p][..], &args[..]].concat(),
    )))
    .unwrap();
    let sim = rig["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["process"] == "crane-sim")
        .unwrap()
        .clone();
    assert!(
        rig["processes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["process"] == "crane-controller"),
        "{rig}"
    );
    assert_eq!(rig["samples"], 8000, "every tick of the move scored: {rig}");
    assert_eq!(rig["monitor"]["sensor_gaps"], 0, "{rig}");
    let late = sim["late"].as_u64().unwrap();
    let missed = sim["missed"].as_u64().unwrap();
    let context = format!(
        "commands late {late}, missed {missed}, overruns {}, latency {}",
        sim["overruns"], sim["timing"]["latency"]
    );
    assert!(
        rig["final_position_error_m"].as_f64().unwrap() < 0.003,
        "the trolley is not at the target after 8 s: {context}\n{rig}"
    );
    if late + missed > 8000 / 20 {
        eprintln!(
            "note: metrics not compared with the offline run: the host delayed too many \
             commands ({context})"
        );
        return;
    }
    let t_off = offline["transport_time_s"]
        .as_f64()
        .expect("offline arrives");
    let t_rig = rig["transport_time_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("the real-time run did not arrive: {context}"));
    assert!(
        (t_rig - t_off).abs() <= 0.3,
        "{t_rig} vs {t_off}: {context}"
    );
    let s_off = offline["max_swing_rad"].as_f64().unwrap().to_degrees();
    let s_rig = rig["max_swing_rad"].as_f64().unwrap().to_degrees();
    assert!(
        (s_rig - s_off).abs() <= 0.5,
        "{s_rig} vs {s_off}: {context}"
    );
    // The move settles (3 mm, 0.03 deg) as offline, to 10 % (issue 14).
    let settled_off = offline["settled_time_s"].as_f64().expect("offline settles");
    let settled_rig = rig["settled_time_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("the real-time run never settled: {context}\n{rig}"));
    eprintln!("settled: real time {settled_rig} s, offline {settled_off} s ({context})");
    assert!(
        (settled_rig / settled_off - 1.0).abs() <= 0.1,
        "{settled_rig} vs {settled_off}: {context}"
    );
}

/// SIGKILL of the controller mid-move: the simulator goes to zero force within the
/// staleness limit (3 ticks), keeps ticking, and a new controller is picked up without
/// restarting it (the dead one's iceoryx2 resources are removed by the new one).
#[test]
fn a_killed_controller_means_zero_force_and_a_restarted_one_is_picked_up() {
    let _one = one_rig_at_a_time();
    let p = prefix("kill");
    let mut procs = Procs::default();
    let watch = Watch::new(&p);
    let rig = start_rig(&mut procs, &p, None);
    let (sim, ctl) = (rig.sim, rig.controller);
    let controller_args = ["--prefix", p.as_str()];
    ok(&cranectl(&["move", "0.4", "--prefix", &p]));
    // Let the move get going: a few hundred ticks of non-zero force.
    let mut moving = 0;
    assert!(until(Duration::from_secs(20), || {
        moving += watch
            .sensors()
            .iter()
            .filter(|s| s.applied_force_n.abs() > 0.1)
            .count();
        moving > 300
    }));
    watch.commands();
    watch.sensors();

    procs.signal(ctl, nix::sys::signal::Signal::SIGKILL);
    let _ = procs.child(ctl).wait();
    let dead_name = format!("crane-controller@{p}");
    assert_eq!(dead_nodes(&dead_name), 1, "SIGKILL leaves the node behind");
    // The sensor samples around its death: each names the command whose force it
    // applied over the previous tick.
    let mut sensors = Vec::new();
    assert!(until(Duration::from_secs(10), || {
        sensors.extend(watch.sensors());
        sensors
            .iter()
            .filter(|s| s.applied_command_seq == NO_COMMAND)
            .count()
            > 100
    }));
    let last_applied = sensors
        .iter()
        .filter(|s| s.applied_command_seq != NO_COMMAND)
        .map(|s| s.applied_command_seq)
        .max()
        .expect("commands applied up to the kill");
    let first_zero_tick = sensors
        .iter()
        .filter(|s| s.seq > last_applied && s.flags & sensor_flags::FORCE_HELD_ZERO != 0)
        .map(|s| s.seq - 1) // sensor[k] reports the force over tick k - 1
        .min()
        .expect("zero force held after the controller died");
    // Commands 3 ticks old or older are not applied (runtime.staleness_ticks = 3).
    assert!(
        first_zero_tick <= last_applied + 3,
        "last command applied answered tick {last_applied}; zero force only from tick {first_zero_tick}"
    );
    for s in sensors.iter().filter(|s| s.seq > first_zero_tick + 1) {
        assert_eq!(s.applied_force_n, 0.0, "tick {}", s.seq - 1);
        assert_eq!(s.applied_command_seq, NO_COMMAND);
    }
    assert!(
        procs.child(sim).try_wait().unwrap().is_none(),
        "the simulator must keep running"
    );

    // A new controller on the same prefix is picked up by the running simulator: its
    // commands are fresh again. They move nothing: the supervisor latched the dead
    // controller's silence, and only an operator's reset re-arms it.
    let ctl2 = procs.start("crane-controller", CONTROLLER, &controller_args);
    let mut fresh_again = Vec::new();
    assert!(
        until(Duration::from_secs(20), || {
            fresh_again.extend(watch.sensors().into_iter().filter(|s| {
                s.flags & sensor_flags::FORCE_HELD_ZERO == 0 && s.missed_in_a_row == 0
            }));
            fresh_again.len() > 50
        }),
        "the restarted controller's commands were never taken"
    );
    for s in &fresh_again {
        assert_ne!(s.flags & sensor_flags::SAFE_STATE, 0, "tick {}", s.seq);
        assert_eq!(s.applied_force_n, 0.0, "tick {}", s.seq);
    }
    let v = watch.verdicts().last().copied().expect("verdicts");
    assert_eq!(v.state, crane_ipc::SupervisorState::Tripped.code());
    assert_eq!(v.reason, crane_envelope::Check::CommandStale.code());
    // Stop everything cleanly; the new controller reports the dead node it removed.
    procs.signal(ctl2, nix::sys::signal::Signal::SIGTERM);
    procs.signal(sim, nix::sys::signal::Signal::SIGTERM);
    procs.signal(rig.supervisor, nix::sys::signal::Signal::SIGTERM);
    let out2 = std::mem::take(&mut procs.0);
    let mut reports = Vec::new();
    for (name, child) in out2 {
        let out = child.wait_with_output().unwrap();
        if name == "crane-controller" && out.status.code() == Some(0) {
            reports.push(String::from_utf8_lossy(&out.stdout).into_owned());
        }
    }
    let report: Value = serde_json::from_str(reports.last().expect("report").trim()).unwrap();
    assert!(report["ticks"].as_u64().unwrap() > 0, "{report}");
    // The dead controller's node is gone: the restarted one (or iceoryx2 on its behalf)
    // removed it when it took the command publisher.
    assert_eq!(dead_nodes(&dead_name), 0);
}

/// A second simulator on a running rig's prefix is refused, naming the first.
#[test]
fn a_second_simulator_is_refused_with_a_clear_message() {
    let _one = one_rig_at_a_time();
    let p = prefix("second");
    let mut procs = Procs::default();
    let first = procs.start("crane-sim", SIM, &["--prefix", &p]);
    let watch = Watch::new(&p);
    assert!(until(Duration::from_secs(20), || !watch
        .sensors()
        .is_empty()));
    let pid = procs.child(first).id();
    let out = Command::new(SIM).args(["--prefix", &p]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("already has its publisher"), "{err}");
    assert!(err.contains(&format!("crane-sim@{p} (pid {pid})")), "{err}");
    assert!(
        procs.child(first).try_wait().unwrap().is_none(),
        "the first simulator keeps running"
    );
    // And `cranectl run` on that prefix refuses before starting anything, naming the
    // running rig's processes only: not itself, not the test's watcher.
    let out = cranectl(&["run", "--prefix", &p, "--duration", "1"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!(
            "a rig is already running on prefix {p:?} (crane-sim pid {pid}); stop it"
        )),
        "{err}"
    );
}

/// `cranectl status` lists the processes with their counters; `cranectl move` changes
/// the target the controller works to.
#[test]
fn status_shows_the_running_rig_and_move_changes_the_target() {
    let _one = one_rig_at_a_time();
    let p = prefix("status");
    let mut procs = Procs::default();
    let watch = Watch::new(&p);
    start_rig(&mut procs, &p, None);

    let status: Value =
        serde_json::from_str(&ok(&cranectl(&["status", "--prefix", &p, "--json"]))).unwrap();
    let names: Vec<&str> = status["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["process"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["crane-controller", "crane-sim", "crane-supervisor"],
        "{status}"
    );
    assert_eq!(status["supervisor"]["state"], "armed", "{status}");
    for proc in status["processes"].as_array().unwrap() {
        assert!(proc["report"]["ticks"].as_u64().unwrap() > 0, "{proc}");
    }
    assert!(status["last_sensor"]["seq"].as_u64().is_some(), "{status}");

    ok(&cranectl(&["move", "0.25", "--prefix", &p]));
    assert!(
        until(Duration::from_secs(10), || watch
            .commands()
            .iter()
            .any(|c| c.target_m == 0.25)),
        "the controller never worked to the new target"
    );
    let text = ok(&cranectl(&["status", "--prefix", &p]));
    assert!(text.contains("crane-sim"), "{text}");
    assert!(text.contains("toward 0.2500 m"), "{text}");
    assert!(
        text.starts_with(&format!("rig on prefix {p} at "))
            && text.contains(": the newest samples of a 0.3 s snapshot"),
        "{text}"
    );
    assert!(text.contains("supervisor at tick "), "{text}");
    assert!(!text.contains('['), "a bare number in brackets: {text}");

    // A move with nothing to follow it is refused.
    let out = cranectl(&["move", "0.1", "--prefix", &prefix("nobody")]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no controller is running"));
}

/// `cranectl status --watch` into a pipe: a whole snapshot about every 0.5 s, each after
/// a separator line, until SIGINT, which ends it with exit code 0.
#[test]
fn status_watch_prints_snapshot_after_snapshot_until_sigint() {
    use std::io::BufRead;
    let _one = one_rig_at_a_time();
    let p = prefix("watch");
    let mut procs = Procs::default();
    let rig = start_rig(&mut procs, &p, None);
    let sim_pid = procs.child(rig.sim).id();
    let mut watch = spawn_piped(Command::new(CRANECTL).args(["status", "--watch", "--prefix", &p]));
    let stdout = watch.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            if line.map(|l| tx.send(l)).is_err() {
                break;
            }
        }
    });
    let mut lines: Vec<String> = Vec::new();
    let headers = |lines: &[String]| lines.iter().filter(|l| l.starts_with("rig on ")).count();
    assert!(
        until(Duration::from_secs(30), || {
            lines.extend(rx.try_iter());
            headers(&lines) >= 4
        }),
        "fewer than 4 snapshots: {lines:#?}"
    );
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(watch.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let mut code = None;
    assert!(
        until(Duration::from_secs(10), || {
            code = watch.try_wait().unwrap().map(|s| s.code());
            code.is_some()
        }),
        "status --watch did not stop on SIGINT"
    );
    assert_eq!(code, Some(Some(0)));
    reader.join().unwrap();
    lines.extend(rx.try_iter());
    let text = lines.join("\n");
    let snapshots: Vec<&str> = text.split(&format!("\n{}\n", "-".repeat(64))).collect();
    assert!(snapshots.len() >= 4, "{text}");
    let mut ticks = Vec::new();
    for snapshot in &snapshots {
        assert!(
            snapshot.starts_with(&format!("rig on prefix {p} at ")),
            "{snapshot}"
        );
        for process in ["crane-controller", "crane-sim", "crane-supervisor"] {
            assert!(snapshot.contains(&format!("  {process} ")), "{snapshot}");
        }
        assert!(snapshot.contains(&format!(" pid {sim_pid}")), "{snapshot}");
        assert!(snapshot.contains("supervisor at tick "), "{snapshot}");
        let tick: u64 = snapshot
            .split("sensor at tick ")
            .nth(1)
            .and_then(|rest| rest.split(':').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no sensor tick: {snapshot}"));
        ticks.push(tick);
    }
    // Each snapshot is a new one: the rig's ticks go on between them.
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "{ticks:?}");
}

/// SIGTERM stops the simulator cleanly: exit code 0, a report, zero force at the end.
#[test]
fn sigterm_stops_the_simulator_cleanly_with_a_report() {
    let _one = one_rig_at_a_time();
    let p = prefix("sigterm");
    let mut procs = Procs::default();
    let sim = procs.start("crane-sim", SIM, &["--prefix", &p]);
    let watch = Watch::new(&p);
    let mut seen = 0;
    assert!(until(Duration::from_secs(20), || {
        seen += watch.sensors().len();
        seen > 50
    }));
    let (report, stderr) = procs.terminate_with_stderr(sim);
    assert!(report["ticks"].as_u64().unwrap() > 50, "{report}");
    assert!(
        stderr.contains("safe state (zero force)"),
        "the actuator is left at zero force"
    );
    let last = watch.sensors().last().copied().expect("the closing sample");
    assert_ne!(last.flags & sensor_flags::FINAL, 0);
}

/// `cranectl run --no-arm` leaves the supervisor tripped, as on the rig: the run
/// completes, every tick of it in the safe state, and the trolley does not move.
#[test]
fn a_run_without_arming_moves_nothing() {
    let _one = one_rig_at_a_time();
    let p = prefix("no-arm");
    let rig: Value = serde_json::from_str(&ok(&cranectl(&[
        "run",
        "--prefix",
        &p,
        "--no-arm",
        "--duration",
        "1",
        "--json",
    ])))
    .unwrap();
    assert_eq!(rig["monitor"]["safe_state_ticks"], 1000, "{rig}");
    assert_eq!(rig["peak_force_n"], 0.0, "{rig}");
    assert_eq!(rig["monitor"]["supervisor_trips"], 0, "{rig}");
}

/// The optional eq. (15) check in the supervisor: in warn mode a move that leaves the
/// envelope (every controller here does in the first second of a 0.4 m move from rest,
/// docs/safety.md) is counted and not stopped; in trip mode it is stopped and latched.
#[test]
fn the_eq15_check_warns_or_trips_as_configured() {
    let _one = one_rig_at_a_time();
    for (mode, trips) in [("warn", 0), ("trip", 1)] {
        let p = prefix(&format!("eq15-{mode}"));
        let config = tmp(&format!("eq15-{mode}.toml"));
        std::fs::write(&config, format!("[supervisor]\neq15 = \"{mode}\"\n")).unwrap();
        let rig: Value = serde_json::from_str(&ok(&cranectl(&[
            "run",
            "--mode",
            "lockstep",
            "--prefix",
            &p,
            "--config",
            config.to_str().unwrap(),
            "--duration",
            "2",
            "--json",
        ])))
        .unwrap();
        let _ = std::fs::remove_file(&config);
        let m = &rig["monitor"];
        assert_eq!(m["supervisor_trips"], trips, "{mode}: {rig}");
        if mode == "warn" {
            assert!(m["eq15_warnings"].as_u64().unwrap() > 0, "{rig}");
            assert_eq!(m["safe_state_ticks"], 0, "{rig}");
        } else {
            let why = m["last_trip"].as_str().unwrap();
            assert!(why.contains("eq. (15) position bound"), "{why}");
            assert!(m["safe_state_ticks"].as_u64().unwrap() > 1900, "{rig}");
        }
    }
}

/// Under systemd (`Type=notify`, `WatchdogSec=`): a process says READY=1 once it ticks,
/// and pings WATCHDOG=1 while its loop moves (a socket of the test's stands in for
/// systemd's).
#[test]
fn under_systemd_a_process_says_ready_and_pings_the_watchdog() {
    let _one = one_rig_at_a_time();
    let path = tmp("notify.sock");
    let _ = std::fs::remove_file(&path);
    let socket = std::os::unix::net::UnixDatagram::bind(&path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let mut procs = Procs::default();
    let p = prefix("notify");
    procs.start_env(
        "crane-sim",
        SIM,
        &["--prefix", &p],
        &[
            ("NOTIFY_SOCKET", path.to_str().unwrap()),
            ("WATCHDOG_USEC", "200000"),
        ],
    );
    let mut messages = Vec::new();
    let mut buf = [0u8; 256];
    let end = std::time::Instant::now() + Duration::from_secs(3);
    while std::time::Instant::now() < end {
        if let Ok(n) = socket.recv(&mut buf) {
            messages.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
    }
    let ready = messages.iter().filter(|m| m.contains("READY=1")).count();
    let pings = messages.iter().filter(|m| m.contains("WATCHDOG=1")).count();
    assert_eq!(ready, 1, "{messages:?}");
    assert!(pings >= 10, "every 100 ms while it ticks: {messages:?}");
    drop(procs);
    let _ = std::fs::remove_file(&path);
}

/// `cranectl bench` shows where the time goes and measures its floors beside the rig:
/// every stage of the breakdown has ticks, the bare hop answered (the rig's own binaries
/// on a prefix of their own), cyclictest ran before and after if it is installed and is
/// said to be missing if not, and each figure comes as a ratio to them. Timing itself
/// is not judged here (docs/realtime.md): only that each was measured.
#[test]
fn bench_breaks_the_tick_into_stages_and_measures_its_floors() {
    let _one = one_rig_at_a_time();
    let p = prefix("bench");
    let bench: Value = serde_json::from_str(&ok(&cranectl(&[
        "bench",
        "--prefix",
        &p,
        "--duration",
        "2",
        "--floor-duration",
        "1",
        "--json",
    ])))
    .unwrap();
    let stages = bench["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 12, "{stages:?}");
    for s in stages {
        assert!(
            s["count"].as_u64().unwrap() > 500,
            "{} measured over most of 2000 ticks: {s}",
            s["stage"]
        );
    }
    let floors = &bench["floors"];
    let hop = &floors["bare_hop"];
    assert_eq!(hop["role"], "ping", "{hop}");
    assert!(hop["samples"].as_u64().unwrap() >= 999, "{hop}");
    assert!(hop["one_way"]["count"].as_u64().unwrap() > 500, "{hop}");
    let ratios: Vec<&str> = bench["ratios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["what"].as_str().unwrap())
        .collect();
    assert!(hop["publish"]["count"].as_u64().unwrap() > 500, "{hop}");
    for r in [
        "sensor-to-command p99 / bare hop p99",
        "I/O work p50 / bare hop send + notify p50",
        "supervisor work p50 / bare hop send + notify p50",
    ] {
        assert!(ratios.contains(&r), "{r}: {ratios:?}");
    }
    let installed = Command::new("cyclictest").arg("--help").output().is_ok();
    if installed {
        for when in ["before", "after"] {
            assert_eq!(
                floors[format!("cyclictest_{when}")]["loops"],
                1000,
                "{floors}"
            );
            assert!(
                ratios.contains(&format!("tick lateness p99 / cyclictest p99 {when}").as_str()),
                "{ratios:?}"
            );
        }
    } else {
        assert!(floors["cyclictest_before"].is_null(), "{floors}");
        eprintln!("note: cyclictest (rt-tests) is not installed: its floor was not measured");
    }
    // The text output names the stages and the floors.
    let text = ok(&cranectl(&[
        "bench",
        "--prefix",
        &p,
        "--duration",
        "1",
        "--no-floors",
    ]));
    assert!(text.contains("controller-wake"), "{text}");
    assert!(!text.contains("the floors"), "--no-floors: {text}");
}
