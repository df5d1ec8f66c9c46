//! `cranectl monitor` attached to a real rig (the real binaries over real iceoryx2):
//! headless with --capture during a lockstep move, and on a pseudo-terminal (util-linux
//! `script`) where its e-stop key trips the supervisor and `q` leaves.
//!
//! No assertion is about timing: the waits are generous timeouts against hangs only.

mod support;

use std::io::Write;
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use support::*;

/// `cranectl run --mode lockstep` on `p` for `duration` seconds of ticks (tens of
/// seconds on the wall clock), killed at the end of the test if still running.
fn lockstep_run(procs: &mut Procs, p: &str, duration: &str) -> usize {
    procs.start(
        "cranectl run",
        CRANECTL,
        &[
            "run",
            "--mode",
            "lockstep",
            "--target",
            "0.4",
            "--duration",
            duration,
            "--prefix",
            p,
            "--no-log",
        ],
    )
}

/// A lockstep run on a fresh prefix for `test` (`duration` seconds of ticks), once its
/// move toward 0.4 m is under way: its prefix, the test's own subscriber, the run.
fn moving(test: &str, duration: &str) -> (String, Watch, Procs) {
    let p = prefix(test);
    let watch = Watch::new(&p);
    let mut procs = Procs::default();
    lockstep_run(&mut procs, &p, duration);
    assert!(heads_for(&watch, 0.4), "the run never began its move");
    (p, watch, procs)
}

/// Whether the controller's commands head for `target_m` within a minute.
fn heads_for(watch: &Watch, target_m: f64) -> bool {
    until(Duration::from_secs(60), || {
        watch.commands().iter().any(|c| c.target_m == target_m)
    })
}

#[test]
fn a_capture_during_a_lockstep_move_shows_the_armed_supervisor_the_position_and_the_target() {
    let _one = one_rig_at_a_time();
    let (p, _watch, _run) = moving("monitor-capture", "600");

    let frame = ok(&cranectl(&[
        "monitor",
        "--prefix",
        &p,
        "--capture",
        "2",
        "--size",
        "120x36",
    ]));
    println!("{frame}");
    assert_eq!(frame.lines().count(), 36, "{frame}");
    assert!(frame.lines().all(|l| l.chars().count() <= 120), "{frame}");
    for shown in [
        &format!("monitor · {p}") as &str,
        "ARMED",
        "force permitted",
        "→ x_d 0.4000 m",
        "rail -0.100 .. 0.700 m",
        "limit ±10.00°",
        "E-STOP",
    ] {
        assert!(frame.contains(shown), "{shown:?} is not in\n{frame}");
    }
    // A position, in metres, and the processes' timing answers.
    let header = frame.lines().next().unwrap();
    let x: f64 = header
        .split("│ x ")
        .nth(1)
        .and_then(|rest| rest.split(" m").next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no position in {header:?}"));
    assert!((-0.1..=0.7).contains(&x), "{header}");
    for process in ["sim ", "controller ", "supervisor "] {
        assert!(frame.contains(process), "{process:?} is not in\n{frame}");
    }
}

#[test]
fn the_monitor_refuses_to_run_without_a_terminal_and_names_capture() {
    let out = cranectl(&["monitor", "--prefix", "monitor-no-terminal"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--capture"), "{stderr}");
}

/// `cranectl monitor` on a pseudo-terminal of 120 x 36, its keys written by the test.
fn monitor_on_a_terminal(p: &str) -> Child {
    let command = format!("stty rows 36 cols 120; exec {CRANECTL} monitor --prefix {p}");
    Command::new("script")
        .args(["-qefc", &command, "/dev/null"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("script (util-linux) starts")
}

#[test]
fn on_a_terminal_the_keys_e_stop_reset_and_move_the_rig_and_q_quits() {
    let _one = one_rig_at_a_time();
    let (p, watch, _run) = moving("monitor-keys", "3000");

    let mut monitor = monitor_on_a_terminal(&p);
    let mut keys = monitor.stdin.take().unwrap();
    // What the terminal shows, read as it comes.
    let screen = std::sync::Arc::new(std::sync::Mutex::new(Vec::<u8>::new()));
    let reader = {
        let screen = screen.clone();
        let mut out = monitor.stdout.take().unwrap();
        std::thread::spawn(move || {
            let mut chunk = [0u8; 4096];
            while let Ok(n @ 1..) = std::io::Read::read(&mut out, &mut chunk) {
                screen.lock().unwrap().extend_from_slice(&chunk[..n]);
            }
        })
    };
    let shown = |what: &str| String::from_utf8_lossy(&screen.lock().unwrap()).contains(what);
    assert!(
        until(Duration::from_secs(30), || shown("E-STOP")
            && shown("ARMED")),
        "the monitor never drew the armed rig:\n{}",
        String::from_utf8_lossy(&screen.lock().unwrap())
    );
    std::thread::sleep(Duration::from_secs(1));
    watch.verdicts();
    let mut press = |k: &[u8]| {
        keys.write_all(k).unwrap();
        keys.flush().unwrap();
    };
    press(b"e");
    assert!(
        until(Duration::from_secs(30), || watch
            .verdicts()
            .iter()
            .any(|v| !v.permits_force() && v.estops > 0)),
        "the e-stop key did not trip the supervisor"
    );
    let status = ok(&cranectl(&["status", "--prefix", &p]));
    assert!(status.contains("TRIPPED, operator e-stop"), "{status}");

    // r re-arms once the crane is at rest (asked again while the supervisor refuses).
    assert!(
        until(Duration::from_secs(30), || {
            press(b"r");
            until(Duration::from_secs(2), || {
                watch.verdicts().iter().any(|v| v.permits_force())
            })
        }),
        "the reset key never re-armed the supervisor"
    );
    // m asks for the target; Enter sends it as `cranectl move` would.
    press(b"m0.2\r");
    assert!(
        heads_for(&watch, 0.2),
        "the controller never took the target typed"
    );
    // A target beyond the rail is refused before it is sent, and said.
    press(b"m5\r");
    std::thread::sleep(Duration::from_secs(1));
    assert!(
        watch.commands().iter().all(|c| c.target_m != 5.0),
        "a target beyond the rail was sent"
    );
    press(b"q");
    assert!(
        until(Duration::from_secs(30), || matches!(
            monitor.try_wait(),
            Ok(Some(_))
        )),
        "q did not end the monitor"
    );
    let status = monitor.wait().unwrap();
    reader.join().unwrap();
    let screen = String::from_utf8_lossy(&screen.lock().unwrap()).into_owned();
    assert!(status.success(), "{status:?}\n{screen}");
    // It showed the trip, and once the terminal was restored it listed the answers to
    // its requests (the refusal with the rail's limits among them).
    assert!(screen.contains("TRIPPED"), "{screen}");
    let said: Vec<&str> = screen
        .lines()
        // (the first after the escapes that restore the terminal)
        .filter_map(|l| l.split_once("monitor: ").map(|(_, said)| said.trim()))
        .collect();
    for answer in [
        "e-stop confirmed: the supervisor is TRIPPED",
        "reset accepted at tick",
        "target 0.2 m taken by the controller",
        "move to 5 m: target 5 m is outside the rail: supervisor.rail_min_m = -0.1 m",
    ] {
        assert!(
            said.iter().any(|l| l.starts_with(answer)),
            "{answer:?} is not in {said:#?}"
        );
    }
}
