//! Fault injection on the real rig: crane-sim, crane-supervisor and crane-controller
//! over real iceoryx2, each test on its own prefix (docs/safety.md, "Fault to safe
//! state").
//!
//! Every test arms the supervisor with `cranectl reset` as an operator would, injects
//! one fault, and asserts from the sensor samples how many ticks passed from the fault
//! to the first tick held in the safe state (`sensor[k + 1]` reports the output over
//! tick `k`: zero force and the SAFE_STATE flag), and that every process that should
//! still be running is. The latencies are printed as `fault-latency:` lines
//! (`cargo test --test faults -- --nocapture`). Bounds are in ticks, never durations:
//! the VM's stalls make wall-clock bounds a matter of luck.
//!
//! The simulated plant gets pivot damping here (`plant.pivot_damping_n_m_s_per_rad`)
//! so that a tripped crane, left to itself with zero force, comes to rest within
//! seconds and a reset can be accepted; the paper's model has no swing damping.

mod support;

use crane_envelope::Check;
use crane_ipc::{SensorSample, SupervisorSample, SupervisorState, sensor_flags};
use nix::sys::signal::Signal;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use support::*;

/// `runtime.verdict_staleness_ticks` and `runtime.staleness_ticks` of the default
/// configuration: the dead-man's bounds.
const DEAD_MAN_TICKS: u64 = 3;
/// Where the faults configured by tick are injected (well after start-up and arming).
const FAULT_TICK: u64 = 6000;

/// The configuration of a fault test: pivot damping, plus `extra`.
struct TestConfig(std::path::PathBuf);

impl TestConfig {
    fn new(name: &str, extra: &str) -> TestConfig {
        let path = tmp(&format!("{name}.toml"));
        let text = format!("[plant]\npivot_damping_n_m_s_per_rad = 1.5\n{extra}");
        std::fs::write(&path, text).unwrap();
        TestConfig(path)
    }

    fn path(&self) -> &str {
        self.0.to_str().unwrap()
    }
}

impl Drop for TestConfig {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Everything the test has seen on the rig.
struct Record {
    watch: Watch,
    sensors: Vec<SensorSample>,
    verdicts: Vec<SupervisorSample>,
}

impl Record {
    fn new(prefix: &str) -> Record {
        Record {
            watch: Watch::new(prefix),
            sensors: Vec::new(),
            verdicts: Vec::new(),
        }
    }

    fn collect(&mut self) {
        self.sensors.extend(self.watch.sensors());
        self.verdicts.extend(self.watch.verdicts());
    }

    /// Collect until `f` holds on the record, up to `timeout`.
    fn until(&mut self, timeout: Duration, what: &str, mut f: impl FnMut(&Record) -> bool) {
        let end = Instant::now() + timeout;
        loop {
            self.collect();
            if f(self) {
                return;
            }
            assert!(Instant::now() < end, "timed out waiting for {what}");
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn until_tick(&mut self, tick: u64) {
        self.until(Duration::from_secs(60), &format!("tick {tick}"), |r| {
            r.last_seq() >= tick
        });
    }

    /// Collect until the move just commanded is under way: 200 ticks with force
    /// applied since now, and the newest tick armed (not in the safe state).
    fn until_moving(&mut self) {
        let from = self.last_seq();
        self.until(Duration::from_secs(20), "the move under way", |r| {
            let pushed = r
                .sensors
                .iter()
                .filter(|s| s.seq > from && s.applied_force_n.abs() > 0.05)
                .count();
            pushed >= 200
                && r.sensors
                    .last()
                    .is_some_and(|s| s.flags & sensor_flags::SAFE_STATE == 0)
        });
    }

    fn last_seq(&self) -> u64 {
        self.sensors.last().map_or(0, |s| s.seq)
    }

    /// Run `cranectl args`, collecting meanwhile (its wait must not overflow the
    /// watch's 2 s buffer).
    fn cranectl(&mut self, args: &[&str]) -> Output {
        let mut child = Command::new(CRANECTL)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        while child.try_wait().unwrap().is_none() {
            self.collect();
            std::thread::sleep(Duration::from_millis(5));
        }
        let out = child.wait_with_output().unwrap();
        self.collect();
        out
    }

    /// The first tick at or after `from` whose output was in the safe state, checking
    /// that its force was zero.
    fn first_safe_tick(&self, from: u64) -> u64 {
        let s = self
            .sensors
            .iter()
            .find(|s| s.seq > from && s.flags & sensor_flags::SAFE_STATE != 0)
            .unwrap_or_else(|| panic!("no tick in the safe state after tick {from}"));
        assert_eq!(s.applied_force_n, 0.0, "sensor[{}]", s.seq);
        s.seq - 1
    }

    /// The first tick after `from` from which the output stayed in the safe state up to
    /// now, checking zero force. A host stall can delay the supervisor's verdict past
    /// its freshness and put the output in the safe state for a tick or two before an
    /// e-stop takes effect (the dead-man doing its job); that is not the e-stop's tick.
    fn safe_for_good_from(&self, from: u64) -> u64 {
        let after: Vec<_> = self.sensors.iter().filter(|s| s.seq > from).collect();
        let last_unsafe = after
            .iter()
            .rposition(|s| s.flags & sensor_flags::SAFE_STATE == 0)
            .map_or(0, |i| i + 1);
        let s = after
            .get(last_unsafe)
            .unwrap_or_else(|| panic!("no tick in the safe state for good after tick {from}"));
        assert_eq!(s.applied_force_n, 0.0, "sensor[{}]", s.seq);
        s.seq - 1
    }

    /// The first sensor tick stamped at or after `ns` (CLOCK_MONOTONIC).
    fn tick_at(&self, ns: u64) -> u64 {
        self.sensors
            .iter()
            .find(|s| s.stamp_ns >= ns)
            .expect("samples after the fault")
            .seq
    }

    /// The verdict that tripped the armed supervisor at or after tick `from`.
    fn trip_after(&self, from: u64) -> SupervisorSample {
        *self
            .verdicts
            .iter()
            .find(|v| {
                v.state == SupervisorState::Tripped.code() && v.trips > 0 && v.trip_seq >= from
            })
            .unwrap_or_else(|| panic!("the supervisor did not trip after tick {from}"))
    }

    fn armed_before(&self, tick: u64) {
        assert!(
            self.verdicts
                .iter()
                .any(|v| v.state == SupervisorState::Armed.code() && v.seq < tick),
            "the supervisor was not armed before tick {tick}: start-up too slow?"
        );
    }

    /// Every sample after `from` (up to now) has its output in the safe state.
    fn safe_from(&self, from: u64) -> usize {
        let after: Vec<_> = self.sensors.iter().filter(|s| s.seq > from + 1).collect();
        for s in &after {
            assert_ne!(s.flags & sensor_flags::SAFE_STATE, 0, "tick {}", s.seq - 1);
            assert_eq!(s.applied_force_n, 0.0, "tick {}", s.seq - 1);
        }
        after.len()
    }

    /// Wait until the crane has come to rest by itself (zero force, pivot damping),
    /// then reset; the reset is accepted.
    fn reset_once_at_rest(&mut self, prefix: &str) {
        self.until(Duration::from_secs(40), "the crane to come to rest", |r| {
            r.sensors.len() > 500
                && r.sensors[r.sensors.len() - 500..].iter().all(|s| {
                    s.theta_rad.abs() < 0.3f64.to_radians()
                        && s.omega_rad_per_s.abs() < 1f64.to_radians()
                        && s.v_m_per_s.abs() < 0.005
                })
        });
        let out = self.cranectl(&["reset", "--prefix", prefix]);
        ok(&out);
        self.until(Duration::from_secs(5), "force again after the reset", |r| {
            r.sensors
                .last()
                .is_some_and(|s| s.flags & sensor_flags::SAFE_STATE == 0)
        });
    }
}

fn report(fault: &str, from: u64, safe: u64) {
    println!(
        "fault-latency: {fault}: fault at tick {from}, safe state from tick {safe}: {} ticks ({} ms)",
        safe - from,
        safe - from
    );
}

fn alive(procs: &mut Procs, which: &[usize]) {
    for &i in which {
        let name = procs.0[i].0;
        assert!(
            procs.child(i).try_wait().unwrap().is_none(),
            "{name} stopped, and should not have"
        );
    }
}

/// A payload kick that swings beyond the 10 degree limit: the supervisor trips on the
/// swing check and latches; a reset is refused while the payload swings (even once it
/// is back inside the limit), and accepted once the crane is at rest.
#[test]
fn a_payload_kick_beyond_the_swing_limit_trips_latches_and_resets_only_at_rest() {
    let _one = one_rig_at_a_time();
    let p = prefix("kick");
    let config = TestConfig::new(
        "kick",
        &format!(
            "[plant.disturbance]\nkind = \"payload-kick\"\ntime_s = {}\ndelta_omega_rad_per_s = 1.5\n",
            FAULT_TICK as f64 / 1000.0
        ),
    );
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, Some(config.path()));
    rec.until_tick(FAULT_TICK + 1500);
    rec.armed_before(FAULT_TICK);

    let trip = rec.trip_after(FAULT_TICK);
    assert_eq!(trip.last_reason, Check::Swing.code(), "{trip:?}");
    let beyond = trip.trip_seq;
    let s = rec.sensors.iter().find(|s| s.seq == beyond).unwrap();
    assert!(s.theta_rad.abs() > 10f64.to_radians(), "{s:?}");
    assert!(
        rec.sensors
            .iter()
            .filter(|s| s.seq < beyond && s.seq >= FAULT_TICK)
            .all(|s| s.theta_rad.abs() <= 10f64.to_radians()),
        "the trip is on the first sample beyond the limit"
    );
    let safe = rec.first_safe_tick(beyond);
    report("payload kick beyond the swing limit", beyond, safe);
    assert!(safe - beyond <= DEAD_MAN_TICKS, "{beyond} -> {safe}");

    // Latched: still tripped once the swing is back inside the limit.
    rec.until(Duration::from_secs(10), "the swing back inside", |r| {
        r.sensors
            .iter()
            .any(|s| s.seq > beyond + 200 && s.theta_rad.abs() < 5f64.to_radians())
    });
    let inside = rec
        .sensors
        .iter()
        .find(|s| s.seq > beyond + 200 && s.theta_rad.abs() < 5f64.to_radians())
        .unwrap()
        .seq;
    rec.until_tick(inside + 50);
    assert!(
        rec.verdicts
            .iter()
            .filter(|v| v.seq > inside)
            .all(|v| v.state == SupervisorState::Tripped.code())
    );
    rec.safe_from(safe);
    // Refused while it still swings, saying why.
    let out = rec.cranectl(&["reset", "--prefix", &p]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("reset refused"), "{err}");
    assert!(
        err.contains("not at rest") || err.contains("swing"),
        "{err}"
    );
    rec.safe_from(safe);
    // At rest: accepted, and force is applied again.
    rec.reset_once_at_rest(&p);
    alive(&mut procs, &[rig.sim, rig.supervisor, rig.controller]);
}

/// The actuator wired the wrong way round from FAULT_TICK (simulator fault injection)
/// during a move: the controller's force drives the trolley away, and the supervisor
/// trips on the x4, stopping-distance or rail check while the trolley is still inside
/// the rail limits.
#[test]
fn a_diverging_force_trips_before_the_rail_end() {
    let _one = one_rig_at_a_time();
    let p = prefix("diverge");
    let config = TestConfig::new(
        "diverge",
        &format!("[faults]\ninvert_force_from_tick = {FAULT_TICK}\n"),
    );
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, Some(config.path()));
    rec.until_tick(FAULT_TICK - 2000);
    ok(&rec.cranectl(&["move", "0.4", "--prefix", &p]));
    rec.until_tick(FAULT_TICK + 3000);
    rec.armed_before(FAULT_TICK);

    let trip = rec.trip_after(FAULT_TICK);
    let check = Check::from_code(trip.last_reason).unwrap();
    assert!(
        matches!(
            check,
            Check::X4 | Check::StoppingDistance | Check::RailLow | Check::RailHigh
        ),
        "tripped on {check:?}: {trip:?}"
    );
    let at = rec.sensors.iter().find(|s| s.seq == trip.trip_seq).unwrap();
    assert!(
        (-0.1..=0.7).contains(&at.truth[0]),
        "the trolley was at {} m when it tripped",
        at.truth[0]
    );
    let safe = rec.first_safe_tick(trip.trip_seq);
    println!(
        "fault-latency: diverging force: injected at tick {FAULT_TICK}, detected ({}) at tick {}, {} ticks later",
        check.name(),
        trip.trip_seq,
        trip.trip_seq - FAULT_TICK
    );
    report("diverging force, from the trip", trip.trip_seq, safe);
    assert!(safe - trip.trip_seq <= DEAD_MAN_TICKS);
    rec.safe_from(safe);
    alive(&mut procs, &[rig.sim, rig.supervisor, rig.controller]);
}

/// A NaN angle in one sensor sample (simulator fault injection) trips the supervisor
/// on that very sample.
#[test]
fn a_nan_in_a_sensor_sample_trips_the_supervisor() {
    let _one = one_rig_at_a_time();
    let p = prefix("nan");
    let config = TestConfig::new(
        "nan",
        &format!("[faults]\nnan_angle_at_tick = {FAULT_TICK}\n"),
    );
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, Some(config.path()));
    rec.until_tick(FAULT_TICK - 2000);
    ok(&rec.cranectl(&["move", "0.3", "--prefix", &p]));
    rec.until_tick(FAULT_TICK + 500);
    rec.armed_before(FAULT_TICK);
    let bad = rec.sensors.iter().find(|s| s.seq == FAULT_TICK).unwrap();
    assert!(bad.theta_rad.is_nan());
    let trip = rec.trip_after(FAULT_TICK);
    assert_eq!(trip.trip_seq, FAULT_TICK);
    assert_eq!(trip.last_reason, Check::NonFinite.code());
    let safe = rec.first_safe_tick(FAULT_TICK);
    report("NaN angle in sensor sample", FAULT_TICK, safe);
    assert!(safe - FAULT_TICK <= DEAD_MAN_TICKS);
    rec.safe_from(safe);
    alive(&mut procs, &[rig.sim, rig.supervisor, rig.controller]);
}

/// The controller stalled (SIGSTOP) and then killed (SIGKILL) mid-move: zero force
/// within the staleness limit each time (the I/O process's own rule), and the
/// supervisor latches the silence, so a controller that comes back moves nothing
/// until a reset.
#[test]
fn a_stalled_or_killed_controller_means_the_safe_state_within_the_staleness_limit() {
    let _one = one_rig_at_a_time();
    let p = prefix("controller");
    let config = TestConfig::new("controller", "");
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, Some(config.path()));

    for (fault, signal, target) in [
        ("controller stalled (SIGSTOP)", Signal::SIGSTOP, "0.4"),
        ("controller killed (SIGKILL)", Signal::SIGKILL, "0.1"),
    ] {
        ok(&rec.cranectl(&["move", target, "--prefix", &p]));
        rec.until_moving();
        let fault_ns = crane_tick::monotonic_ns();
        procs.signal(rig.controller, signal);
        rec.until(Duration::from_secs(10), "ticks after the fault", |r| {
            r.sensors
                .last()
                .is_some_and(|s| s.stamp_ns > fault_ns + 200_000_000)
        });
        let from = rec.tick_at(fault_ns);
        let zero = rec
            .sensors
            .iter()
            .find(|s| s.seq > from && s.flags & sensor_flags::FORCE_HELD_ZERO != 0)
            .expect("zero force after the fault");
        assert_eq!(zero.applied_force_n, 0.0);
        let zero_tick = zero.seq - 1;
        report(fault, from, zero_tick.max(from));
        assert!(
            zero_tick <= from + DEAD_MAN_TICKS,
            "{fault}: fault at tick {from}, zero force from tick {zero_tick}"
        );
        let trip = rec.trip_after(from);
        assert_eq!(trip.last_reason, Check::CommandStale.code(), "{trip:?}");
        println!(
            "fault-latency: {fault}: supervisor latched (command stale) at tick {}",
            trip.trip_seq
        );
        if signal == Signal::SIGSTOP {
            procs.signal(rig.controller, Signal::SIGCONT);
            rec.until(
                Duration::from_secs(10),
                "the controller answering again",
                |r| {
                    r.sensors
                        .iter()
                        .rev()
                        .take(100)
                        .all(|s| s.flags & sensor_flags::FORCE_HELD_ZERO == 0)
                },
            );
            let back = rec.last_seq();
            rec.until_tick(back + 302);
            assert!(rec.safe_from(back) >= 300, "it moves nothing until a reset");
            rec.reset_once_at_rest(&p);
        }
    }
    alive(&mut procs, &[rig.sim, rig.supervisor]);
}

/// The I/O process stalled (SIGSTOP for 500 ms) mid-move: the tick after it resumes
/// applies no force (its answers are 500 ms old on the wall clock, whatever the tick
/// count says), the supervisor trips naming the stall, and the output stays in its
/// safe state until a reset.
#[test]
fn a_stalled_io_process_resumes_without_its_old_force_and_the_stall_is_named() {
    let _one = one_rig_at_a_time();
    let p = prefix("io-stall");
    let config = TestConfig::new("io-stall", "");
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, Some(config.path()));

    ok(&rec.cranectl(&["move", "0.4", "--prefix", &p]));
    rec.until_moving();
    procs.signal(rig.sim, Signal::SIGSTOP);
    std::thread::sleep(Duration::from_millis(500));
    procs.signal(rig.sim, Signal::SIGCONT);
    let resumed_ns = crane_tick::monotonic_ns();
    rec.until(Duration::from_secs(10), "ticks after the stall", |r| {
        r.sensors
            .last()
            .is_some_and(|s| s.stamp_ns > resumed_ns + 300_000_000)
    });
    // The first sample after the stall: its stamp jumped.
    let i = rec
        .sensors
        .windows(2)
        .position(|w| w[1].stamp_ns - w[0].stamp_ns > 400_000_000)
        .map(|i| i + 1)
        .expect("a 500 ms jump in the sensor stamps");
    let resumed = rec.sensors[i];
    let next = rec.sensors[i + 1];
    assert_eq!(
        next.seq,
        resumed.seq + 1,
        "the tick after the stall was recorded"
    );
    assert_eq!(
        next.applied_force_n, 0.0,
        "tick {} after the stall applied a force from before it",
        resumed.seq
    );
    let trip = rec.trip_after(resumed.seq - 1);
    assert_eq!(trip.last_reason, Check::SensorStall.code(), "{trip:?}");
    assert!(trip.last_value >= 400.0, "{trip:?}");
    let safe = rec.first_safe_tick(resumed.seq - 1);
    println!(
        "fault-latency: I/O process stalled 500 ms (SIGSTOP): resumed at tick {}, no force from tick {}, safe state from tick {safe}, supervisor tripped ({:.0} ms between samples) at tick {}",
        resumed.seq, resumed.seq, trip.last_value, trip.trip_seq
    );
    assert!(
        safe <= resumed.seq + DEAD_MAN_TICKS,
        "safe from tick {safe}"
    );
    rec.until_tick(resumed.seq + 302);
    assert!(rec.safe_from(safe) >= 300, "it moves nothing until a reset");
    rec.reset_once_at_rest(&p);
    alive(&mut procs, &[rig.sim, rig.controller, rig.supervisor]);
}

/// The supervisor stalled (SIGSTOP) and killed (SIGKILL) mid-move: the I/O process
/// goes to its safe state within the dead-man limit; a supervisor resumed after a
/// stall has lost samples and stays tripped; a restarted one starts tripped.
#[test]
fn a_stalled_or_killed_supervisor_means_the_safe_state_within_the_dead_man_limit() {
    let _one = one_rig_at_a_time();
    let p = prefix("supervisor");
    let config = TestConfig::new("supervisor", "");
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, Some(config.path()));
    let mut supervisor = rig.supervisor;

    for (fault, signal, target) in [
        ("supervisor stalled (SIGSTOP)", Signal::SIGSTOP, "0.4"),
        ("supervisor killed (SIGKILL)", Signal::SIGKILL, "0.1"),
    ] {
        ok(&rec.cranectl(&["move", target, "--prefix", &p]));
        rec.until_moving();
        let fault_ns = crane_tick::monotonic_ns();
        procs.signal(supervisor, signal);
        rec.until(Duration::from_secs(10), "ticks after the fault", |r| {
            r.sensors
                .last()
                .is_some_and(|s| s.stamp_ns > fault_ns + 500_000_000)
        });
        let from = rec.tick_at(fault_ns);
        let safe = rec.first_safe_tick(from.saturating_sub(1));
        report(fault, from, safe.max(from));
        assert!(
            safe <= from + DEAD_MAN_TICKS,
            "{fault}: fault at tick {from}, safe state from tick {safe}"
        );
        rec.safe_from(safe);
        let restarted = if signal == Signal::SIGSTOP {
            procs.signal(supervisor, Signal::SIGCONT);
            false
        } else {
            let _ = procs.child(supervisor).wait();
            supervisor = procs.start("crane-supervisor", SUPERVISOR, &["--prefix", &p]);
            true
        };
        // Back, but not armed: the resumed one lost samples (sensor gap), the
        // restarted one starts tripped.
        let resumed = rec.last_seq();
        rec.until(Duration::from_secs(20), "verdicts again", |r| {
            r.verdicts.iter().filter(|v| v.seq > resumed).count() > 300
        });
        let after: Vec<_> = rec.verdicts.iter().filter(|v| v.seq > resumed).collect();
        assert!(
            after
                .iter()
                .all(|v| v.state == SupervisorState::Tripped.code())
        );
        let why = after.last().unwrap().reason;
        if restarted {
            assert_eq!(why, crane_ipc::Reason::StartUp.code());
        } else {
            assert_eq!(why, Check::SensorGap.code());
        }
        rec.safe_from(safe);
        rec.reset_once_at_rest(&p);
    }
    alive(&mut procs, &[rig.sim, rig.controller, supervisor]);
}

/// The hardware e-stop input (a sensor flag, injected by the simulator from
/// FAULT_TICK for 300 ticks) puts the output into its safe state in the tick it is
/// read, without any other process; the supervisor latches it, so releasing the
/// button does not move the crane.
#[test]
fn a_hardware_estop_input_means_the_safe_state_in_the_same_tick() {
    let _one = one_rig_at_a_time();
    let p = prefix("hw-estop");
    let config = TestConfig::new(
        "hw-estop",
        &format!("[faults]\nestop_input_from_tick = {FAULT_TICK}\nestop_input_ticks = 300\n"),
    );
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, Some(config.path()));
    rec.until_tick(FAULT_TICK - 2000);
    ok(&rec.cranectl(&["move", "0.4", "--prefix", &p]));
    rec.until_tick(FAULT_TICK + 1000);
    rec.armed_before(FAULT_TICK);
    let pressed = rec.sensors.iter().find(|s| s.seq == FAULT_TICK).unwrap();
    assert_ne!(pressed.flags & sensor_flags::ESTOP_INPUT, 0);
    let before = rec.sensors.iter().find(|s| s.seq == FAULT_TICK).unwrap();
    assert_eq!(before.flags & sensor_flags::SAFE_STATE, 0, "armed up to it");
    let safe = rec.first_safe_tick(FAULT_TICK - 1);
    report("hardware e-stop input", FAULT_TICK, safe);
    assert_eq!(safe, FAULT_TICK, "the same tick");
    let trip = rec.trip_after(FAULT_TICK);
    assert_eq!(trip.last_reason, Check::HardwareStop.code());
    // Released at FAULT_TICK + 300: still safe, latched by the supervisor.
    assert!(rec.safe_from(safe) > 900);
    rec.reset_once_at_rest(&p);
    alive(&mut procs, &[rig.sim, rig.supervisor, rig.controller]);
}

/// `cranectl estop` from another terminal mid-move: the supervisor trips at once and
/// the output is in its safe state within a few ticks; `status` shows the trip.
#[test]
fn an_operator_estop_trips_at_once_and_status_shows_it() {
    let _one = one_rig_at_a_time();
    let p = prefix("estop");
    let config = TestConfig::new("estop", "");
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, Some(config.path()));
    ok(&rec.cranectl(&["move", "0.4", "--prefix", &p]));
    rec.until_moving();
    let sent_ns = crane_tick::monotonic_ns();
    let out = rec.cranectl(&["estop", "--prefix", &p]);
    let text = ok(&out);
    assert!(text.contains("TRIPPED"), "{text}");
    rec.until(Duration::from_secs(5), "ticks after the e-stop", |r| {
        r.sensors
            .last()
            .is_some_and(|s| s.stamp_ns > sent_ns + 100_000_000)
    });
    let from = rec.tick_at(sent_ns);
    let safe = rec.safe_for_good_from(from.saturating_sub(1));
    report(
        "operator e-stop, from starting `cranectl estop` (its own start-up included)",
        from,
        safe.max(from),
    );
    let trip = rec.trip_after(from);
    assert_eq!(trip.last_reason, crane_ipc::Reason::EStop.code());
    println!(
        "fault-latency: operator e-stop: supervisor tripped at tick {}, safe from tick {safe}: {} ticks",
        trip.trip_seq,
        safe.saturating_sub(trip.trip_seq)
    );
    assert!(safe <= trip.trip_seq + DEAD_MAN_TICKS);
    rec.safe_from(safe);
    let status = rec.cranectl(&["status", "--prefix", &p]);
    let text = ok(&status);
    assert!(text.contains("TRIPPED, operator e-stop"), "{text}");
    assert!(text.contains("1 e-stops"), "{text}");
    alive(&mut procs, &[rig.sim, rig.supervisor, rig.controller]);
}

/// Supervised recovery on the default, undamped plant (no pivot damping: left alone,
/// the payload swings for minutes): an operator's e-stop mid-move, a plain reset
/// refused because the payload swings, `cranectl reset --recover --wait` that holds the
/// trolley and damps the swing under the recovery's limits and ends armed within 10 s
/// of plant time, then a normal move that settles at its target.
#[test]
fn a_trip_mid_move_on_the_undamped_plant_recovers_under_supervision_then_moves_again() {
    let _one = one_rig_at_a_time();
    let p = prefix("recover");
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, None);
    ok(&rec.cranectl(&["move", "0.4", "--prefix", &p]));
    rec.until_moving();
    // Mid-move: the payload lags the accelerating trolley.
    let moving_from = rec.last_seq();
    rec.until_tick(moving_from + 400);
    ok(&rec.cranectl(&["estop", "--prefix", &p]));
    let trip = rec.trip_after(moving_from);
    let tripped_at = trip.trip_seq;
    // The brake stops the trolley; the payload swings on.
    rec.until_tick(tripped_at + 1500);
    let swing_after_trip = rec
        .sensors
        .iter()
        .filter(|s| s.seq > tripped_at + 500)
        .map(|s| s.theta_rad.abs())
        .fold(0.0, f64::max);
    assert!(
        swing_after_trip > 1f64.to_radians(),
        "the trip left the payload swinging {:.2} deg only",
        swing_after_trip.to_degrees()
    );
    let out = rec.cranectl(&["reset", "--prefix", &p]);
    assert_eq!(out.status.code(), Some(1), "a plain reset while it swings");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not at rest") && err.contains("--recover"),
        "{err}"
    );

    let out = rec.cranectl(&[
        "reset",
        "--recover",
        "--wait",
        "--timeout",
        "30",
        "--prefix",
        &p,
    ]);
    let text = ok(&out);
    print!("{text}");
    assert!(
        text.contains("RECOVERING") && text.contains("ARMED"),
        "{text}"
    );
    let began = rec
        .verdicts
        .iter()
        .find(|v| v.state == SupervisorState::Recovering.code())
        .expect("a recovering verdict")
        .seq;
    let armed = rec
        .verdicts
        .iter()
        .find(|v| v.seq > began && v.state == SupervisorState::Armed.code())
        .expect("armed after the recovery")
        .seq;
    let during: Vec<SensorSample> = rec
        .sensors
        .iter()
        .filter(|s| s.seq > began + 1 && s.seq <= armed)
        .copied()
        .collect();
    let peak_force = during
        .iter()
        .map(|s| s.applied_force_n.abs())
        .fold(0.0, f64::max);
    let peak_speed = during.iter().map(|s| s.v_m_per_s.abs()).fold(0.0, f64::max);
    let drift = during
        .iter()
        .map(|s| (s.x_m - during[0].x_m).abs())
        .fold(0.0, f64::max);
    println!(
        "recovery: e-stop at tick {tripped_at}, swing {:.2} deg after it; recovery from tick \
         {began} to armed at tick {armed}: {} ticks; peak force {peak_force:.2} N, peak speed \
         {peak_speed:.3} m/s, drift {:.1} mm",
        swing_after_trip.to_degrees(),
        armed - began,
        drift * 1000.0
    );
    assert!(
        armed - began <= 10_000,
        "at rest and armed within 10 s of plant time"
    );
    assert!(peak_force <= 5.0 + 1e-9, "within recovery_max_force_n");
    assert!(peak_speed <= 0.25, "within recovery_max_speed_m_per_s");
    let other = rec
        .verdicts
        .iter()
        .find(|v| v.seq > tripped_at && v.seq <= armed && v.trips != trip.trips);
    assert!(
        other.is_none(),
        "no trip during the recovery: {other:?}, {trip:?}"
    );
    // The trip cancelled the move to 0.4 m: armed, the crane holds where it stands.
    rec.until_tick(armed + 1000);
    let held = rec.sensors.last().unwrap();
    assert!(
        (held.x_m - during.last().unwrap().x_m).abs() < 0.01,
        "{held:?}"
    );
    // A normal move.
    ok(&rec.cranectl(&["move", "0.2", "--prefix", &p]));
    rec.until(
        Duration::from_secs(30),
        "the move to 0.2 m to settle",
        |r| {
            r.sensors.len() > 1000
                && r.sensors[r.sensors.len() - 1000..].iter().all(|s| {
                    (s.x_m - 0.2).abs() < 0.003
                        && s.theta_rad.abs() < 0.2f64.to_radians()
                        && s.flags & sensor_flags::SAFE_STATE == 0
                })
        },
    );
    let other = rec
        .verdicts
        .iter()
        .find(|v| v.seq > tripped_at && v.trips != trip.trips);
    assert!(other.is_none(), "no trip after the recovery: {other:?}");
    alive(&mut procs, &[rig.sim, rig.supervisor, rig.controller]);
}

/// A flood of observers (loggers here; monitors and bridges join the same way) takes
/// every slot observers may have on the tick channels: the next one is refused with a
/// message that names the limit, and a supervisor killed and started again still
/// joins, and the rig is re-armed.
#[test]
fn an_observer_flood_cannot_lock_a_restarted_supervisor_out() {
    let _one = one_rig_at_a_time();
    let p = prefix("flood");
    let dir = tmp("flood-runs");
    std::fs::create_dir_all(&dir).unwrap();
    let mut procs = Procs::default();
    let mut rec = Record::new(&p);
    let rig = start_rig(&mut procs, &p, None);
    let mut running = Vec::new();
    let mut refused = Vec::new();
    for n in 0..crane_ipc::channels::MAX_SUBSCRIBERS {
        let id = format!("flood-{n}");
        let i = procs.start_logger(&p, &dir, &id);
        // A logger that is refused exits at once; one that joined keeps running.
        let exited = until(Duration::from_millis(500), || {
            procs.child(i).try_wait().unwrap().is_some()
        });
        rec.collect();
        if exited {
            refused.push(i);
        } else {
            running.push(i);
        }
    }
    // Observers join while more than the reserved slots are free: on `sensor` the
    // supervisor, the controller and the test's own watch hold three of the slots
    // observers may have.
    let allowed = crane_ipc::channels::MAX_SUBSCRIBERS - crane_ipc::channels::SAFETY_SLOTS;
    let (_, child) = procs.0.remove(refused[0]);
    let out = child.wait_with_output().unwrap();
    assert_ne!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        running.len(),
        allowed - 3,
        "loggers that joined; the first refused: {err}"
    );
    assert!(
        err.contains(&format!("observers may take {allowed} of its"))
            && err.contains("stop a logger, monitor or bridge first"),
        "{err}"
    );
    let supervisor = if refused[0] < rig.supervisor {
        rig.supervisor - 1
    } else {
        rig.supervisor
    };
    procs.signal(supervisor, Signal::SIGKILL);
    let _ = procs.child(supervisor).wait();
    let killed_at = rec.last_seq();
    rec.until_tick(killed_at + 200);
    rec.safe_from(killed_at + DEAD_MAN_TICKS);
    let again = procs.start("crane-supervisor", SUPERVISOR, &["--prefix", &p]);
    rec.until(
        Duration::from_secs(30),
        "verdicts of the new supervisor",
        |r| r.verdicts.iter().any(|v| v.seq > killed_at && v.trips == 0),
    );
    assert!(
        procs.child(again).try_wait().unwrap().is_none(),
        "the restarted supervisor joined"
    );
    let out = rec.cranectl(&["reset", "--prefix", &p]);
    assert!(ok(&out).contains("ARMED"));
    rec.until(Duration::from_secs(5), "force again", |r| {
        r.sensors
            .last()
            .is_some_and(|s| s.flags & sensor_flags::SAFE_STATE == 0)
    });
    println!(
        "observer flood: {} loggers joined, the next refused; the supervisor killed at tick \
         {killed_at} and started again joined and re-armed",
        running.len()
    );
    drop(procs);
    let _ = std::fs::remove_dir_all(&dir);
}
