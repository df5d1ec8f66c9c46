//! `crane-gts400`, the board driver, over the fake vendor library (`crates/gts-fake`, a
//! test fixture at the real C ABI): the real driver code, the real processes, real
//! iceoryx2. docs/rig.md.

mod support;

use crane_ipc::sensor_flags;
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;
use support::*;

/// A configuration layer for `crane-gts400` with `library` (and `extra`).
fn board_config(name: &str, library: &str, extra: &str) -> PathBuf {
    let path = tmp(&format!("gts-{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "[runtime]\nio_process = \"crane-gts400\"\n[gts400]\nlibrary = \"{library}\"\n{extra}"
        ),
    )
    .unwrap();
    path
}

/// A whole move with `crane-gts400` in place of `crane-sim`, through `cranectl run`
/// (controller, supervisor and logger unchanged; the swap is `runtime.io_process`), with
/// docs/rig.md's own layer config/rig-fake.toml, whose bare `libgts_fake.so` is found
/// beside the binaries.
#[test]
fn a_move_through_the_board_driver_reaches_the_target() {
    let _one = one_rig_at_a_time();
    let config = beside_the_binaries_config();
    let dir = tmp("gts-move-runs");
    let run: Value = serde_json::from_str(&ok(&cranectl(&[
        "run",
        "--config",
        &config,
        "--arm",
        "--controller",
        "planned-tracking",
        "--duration",
        "6",
        "--prefix",
        &prefix("gts-move"),
        "--log-dir",
        dir.to_str().unwrap(),
        "--json",
    ])))
    .unwrap();
    let names: Vec<&str> = run["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["process"].as_str().unwrap())
        .collect();
    assert!(names.contains(&"crane-gts400"), "{names:?}");
    assert!(!names.contains(&"crane-sim"), "{names:?}");
    assert!(
        run["final_position_error_m"].as_f64().unwrap() < 0.003,
        "not at the target: {run}"
    );
    assert_eq!(run["monitor"]["supervisor_trips"], 0, "{run}");
    assert!(run["logger"]["records"]["sensor"].as_u64().unwrap() > 5000);
    // The board is never run in lockstep.
    let out = cranectl(&[
        "run",
        "--config",
        &config,
        "--mode",
        "lockstep",
        "--prefix",
        &prefix("gts-lockstep"),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(dir);
}

/// config/rig-fake.toml, with the library its bare name means where `cargo build` puts
/// it: beside the binaries. `cargo test` alone leaves it in `deps/`; it is copied up as
/// `cargo build` would (a copy under a temporary name, renamed: tests run in parallel).
fn beside_the_binaries_config() -> String {
    let beside = std::path::Path::new(CRANECTL).with_file_name("libgts_fake.so");
    if !beside.is_file() {
        let built = fake_library();
        let part = beside.with_extension(format!("so.{}", std::process::id()));
        std::fs::copy(&built, &part).expect("copy libgts_fake.so beside the binaries");
        std::fs::rename(&part, &beside).expect("libgts_fake.so beside the binaries");
    }
    assert!(beside.is_file(), "no {}", beside.display());
    concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig-fake.toml").to_string()
}

/// A library that is not the vendor's, and a missing one, are refused by name.
#[test]
fn the_wrong_library_and_a_missing_one_are_refused_by_name() {
    let libm = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib/libm.so.6",
        "/lib64/libm.so.6",
    ]
    .into_iter()
    .find(|p| std::path::Path::new(p).exists())
    .unwrap();
    for (library, expected) in [
        (libm, "has no GT_Open"),
        (
            "/nonexistent/libgts.so",
            "cannot load the GTS-400 vendor library",
        ),
    ] {
        let config = board_config("wrong", library, "");
        let out = Command::new(GTS400)
            .args(["--config", config.to_str().unwrap(), "--ticks", "5"])
            .args(["--prefix", &prefix("gts-wrong")])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{err}");
        assert!(err.contains(library), "{err}");
        let _ = std::fs::remove_file(config);
    }
}

/// The fake's control and log files, and the environment that names them.
struct Fake {
    control: PathBuf,
    log: PathBuf,
    config: Option<PathBuf>,
}

impl Fake {
    fn new(name: &str, fake_config: Option<&str>) -> Fake {
        let control = tmp(&format!("gts-{name}.control"));
        let log = tmp(&format!("gts-{name}.log"));
        let _ = std::fs::remove_file(&control);
        let _ = std::fs::remove_file(&log);
        let config = fake_config.map(|text| {
            let p = tmp(&format!("gts-{name}.fake.toml"));
            std::fs::write(&p, text).unwrap();
            p
        });
        Fake {
            control,
            log,
            config,
        }
    }

    fn env(&self) -> Vec<(&'static str, String)> {
        let mut env = vec![
            ("GTS_FAKE_CONTROL", self.control.display().to_string()),
            ("GTS_FAKE_LOG", self.log.display().to_string()),
        ];
        if let Some(c) = &self.config {
            env.push(("GTS_FAKE_CONFIG", c.display().to_string()));
        }
        env
    }

    /// Replace the control file at once (write, then rename).
    fn set(&self, text: &str) {
        let part = self.control.with_extension("part");
        std::fs::write(&part, text).unwrap();
        std::fs::rename(&part, &self.control).unwrap();
    }

    fn log_lines(&self) -> Vec<String> {
        std::fs::read_to_string(&self.log)
            .unwrap_or_default()
            .lines()
            .map(str::to_string)
            .collect()
    }
}

impl Drop for Fake {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.control);
        let _ = std::fs::remove_file(&self.log);
        if let Some(c) = &self.config {
            let _ = std::fs::remove_file(c);
        }
    }
}

/// Start crane-gts400 (with the fake's environment), the supervisor and the controller,
/// arm, and start a move to 0.4 m; the index of crane-gts400 in `procs`.
fn board_rig(procs: &mut Procs, p: &str, config: &str, fake: &Fake) -> usize {
    let env = fake.env();
    let env: Vec<(&str, &str)> = env.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let args = ["--prefix", p, "--config", config];
    let board = procs.start_env("crane-gts400", GTS400, &args, &env);
    procs.start("crane-supervisor", SUPERVISOR, &args);
    procs.start("crane-controller", CONTROLLER, &args);
    arm_once_answering(p);
    ok(&cranectl(&["move", "0.4", "--prefix", p]));
    board
}

/// The hardware e-stop input, a limit switch and a drive alarm, each on the fake board
/// during a move, reach the safe state in the tick they are read: `sensor[k]` carries
/// the input, `sensor[k + 1]` reports zero force over tick k.
#[test]
fn hardware_inputs_reach_the_safe_state_in_the_same_tick() {
    let _one = one_rig_at_a_time();
    let lib = fake_library();
    for (input, flag, fake_config, control) in [
        (
            "estop",
            sensor_flags::ESTOP_INPUT,
            None,
            Some("estop = 1\n"),
        ),
        (
            "alarm",
            sensor_flags::DRIVE_ALARM,
            None,
            Some("alarm = 1\n"),
        ),
        (
            "limit",
            sensor_flags::LIMIT_POSITIVE,
            Some("limit_positive_m = 0.2\n"),
            None,
        ),
    ] {
        let p = prefix(&format!("gts-{input}"));
        let fake = Fake::new(input, fake_config);
        let config = board_config(input, lib.to_str().unwrap(), "");
        let mut procs = Procs::default();
        let watch = Watch::new(&p);
        let board = board_rig(&mut procs, &p, config.to_str().unwrap(), &fake);
        let mut sensors = Vec::new();
        assert!(until(Duration::from_secs(10), || {
            sensors.extend(watch.sensors());
            sensors.iter().filter(|s| s.applied_force_n != 0.0).count() > 300
        }));
        if let Some(text) = control {
            fake.set(text);
        }
        assert!(
            until(Duration::from_secs(10), || {
                sensors.extend(watch.sensors());
                sensors
                    .iter()
                    .position(|s| s.flags & flag != 0)
                    .is_some_and(|i| sensors.len() > i + 100)
            }),
            "{input}: the input never showed in the sensor flags"
        );
        let i = sensors.iter().position(|s| s.flags & flag != 0).unwrap();
        let k = sensors[i].seq;
        let next = sensors[i + 1];
        assert_eq!(next.seq, k + 1);
        assert_ne!(
            next.flags & sensor_flags::SAFE_STATE,
            0,
            "{input}: tick {k}"
        );
        assert_eq!(next.applied_force_n, 0.0, "{input}: tick {k}");
        println!(
            "fault-latency: {input} on the board: read at tick {k}, safe state from tick {k}: 0 ticks"
        );
        // The driver disabled the axis and zeroed the DAC on entering the safe state.
        let log = fake.log_lines();
        assert!(log.iter().any(|l| l == "GT_AxisOff 1"), "{input}: {log:?}");
        assert!(procs.child(board).try_wait().unwrap().is_none());
        let _ = std::fs::remove_file(config);
    }
}

/// A call that fails is named with its code's meaning, and the driver leaves the output
/// safe (DAC 0, axis off) and the board closed; SIGTERM does the same.
#[test]
fn a_board_error_and_sigterm_leave_the_dac_at_zero_and_the_axis_off() {
    let _one = one_rig_at_a_time();
    let lib = fake_library();
    for how in ["error", "sigterm"] {
        let p = prefix(&format!("gts-{how}"));
        let fake = Fake::new(how, None);
        let config = board_config(how, lib.to_str().unwrap(), "");
        let mut procs = Procs::default();
        let watch = Watch::new(&p);
        let board = board_rig(&mut procs, &p, config.to_str().unwrap(), &fake);
        let mut moving = 0;
        assert!(until(Duration::from_secs(10), || {
            moving += watch
                .sensors()
                .iter()
                .filter(|s| s.applied_force_n != 0.0)
                .count();
            moving > 300
        }));
        if how == "error" {
            fake.set("fail.GT_GetSts = -10\n");
        } else {
            procs.signal(board, nix::sys::signal::Signal::SIGTERM);
        }
        let (_, child) = procs.0.remove(board);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        if how == "error" {
            assert_eq!(out.status.code(), Some(1), "{err}");
            assert!(
                err.contains("GT_GetSts returned -10: PCIe communication failed"),
                "{err}"
            );
        } else {
            assert_eq!(out.status.code(), Some(0), "{err}");
        }
        let log = fake.log_lines();
        let tail: Vec<&str> = log.iter().rev().take(4).map(String::as_str).collect();
        // Last DAC value 0, then the axis off, and the board closed last.
        let last_dac = log
            .iter()
            .rev()
            .find(|l| l.starts_with("GT_SetDac"))
            .unwrap();
        assert_eq!(last_dac, "GT_SetDac 1 0", "{how}: {tail:?}");
        assert_eq!(log.last().unwrap(), "GT_Close", "{how}: {tail:?}");
        let off = log.iter().rposition(|l| l == "GT_AxisOff 1").unwrap();
        let on = log.iter().rposition(|l| l == "GT_AxisOn 1").unwrap();
        assert!(off > on, "{how}: the axis is left off: {tail:?}");
        let _ = std::fs::remove_file(config);
    }
}

/// `cranectl gts probe` over the fake board: status, encoders and inputs, the configured
/// encoders in SI units (the resolutions of `[sensors]` and the signs of `[gts400]`, not
/// the fake's own), and the servo never enabled. The library is the bare name of
/// config/rig-fake.toml, found beside cranectl.
#[test]
fn the_probe_reads_everything_in_counts_and_si_units_and_never_enables_the_servo() {
    beside_the_binaries_config();
    // The payload swings from the first call: the angle encoder counts.
    let fake = Fake::new("probe", None);
    fake.set("kick_omega_rad_per_s = 0.8\n");
    let config = board_config(
        "probe",
        "libgts_fake.so",
        "angle_sign = -1\n[sensors]\nposition_counts_per_m = 50000.0\nangle_counts_per_rad = 1000.0\n",
    );
    let env = fake.env();
    let out = Command::new(CRANECTL)
        .args(["gts", "probe", "--config", config.to_str().unwrap()])
        .args(["--count", "5", "--interval-ms", "50"])
        .envs(env.iter().map(|(k, v)| (*k, v.as_str())))
        .output()
        .unwrap();
    let text = ok(&out);
    assert_eq!(text.matches("clock ").count(), 5, "{text}");
    assert!(text.contains("enc1 ") && text.contains("enc8 "), "{text}");
    assert!(text.contains("axis 1 status"), "{text}");
    assert!(text.contains("limit+ "), "{text}");
    assert!(
        text.contains("x = position_sign (+1) x count / 50000 counts/m, theta = angle_sign (-1) x count / 1000 counts/rad"),
        "{text}"
    );
    // Every reading: the counts and their SI values, which agree.
    let number = |word: &str| word.trim_start_matches('(').parse::<f64>().unwrap();
    let mut swinging = 0;
    let xs: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("x "))
        .collect();
    let thetas: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("theta "))
        .collect();
    assert_eq!((xs.len(), thetas.len()), (5, 5), "{text}");
    for (x, theta) in xs.iter().zip(&thetas) {
        // "x     enc1   <n> counts = <m> m, v <m/s> m/s"
        let w: Vec<&str> = x.split_whitespace().collect();
        assert_eq!((w[1], w[3], w[6]), ("enc1", "counts", "m,"), "{x}");
        assert!((number(w[5]) - number(w[2]) / 50000.0).abs() < 1e-5, "{x}");
        // "theta enc2 <n> counts = <rad> rad (<deg> deg), omega ..."
        let w: Vec<&str> = theta.split_whitespace().collect();
        assert_eq!(
            (w[1], w[3], w[6], w[8]),
            ("enc2", "counts", "rad", "deg),"),
            "{theta}"
        );
        let (counts, rad, deg) = (number(w[2]), number(w[5]), number(w[7]));
        assert!((rad + counts / 1000.0).abs() < 1e-4, "{theta}");
        assert!((deg - rad.to_degrees()).abs() < 0.01, "{theta}");
        swinging += usize::from(counts != 0.0);
    }
    assert!(swinging > 0, "the kicked payload never swung: {text}");
    let log = fake.log_lines();
    assert!(!log.iter().any(|l| l.starts_with("GT_AxisOn")), "{log:?}");
    assert_eq!(log.last().map(String::as_str), Some("GT_Close"), "{log:?}");
    let _ = std::fs::remove_file(config);
}

/// A bare library name found nowhere names each place looked at.
#[test]
fn a_bare_library_name_found_nowhere_names_the_places_looked_at() {
    let config = board_config("nowhere", "libcrane_no_board.so", "");
    let out = Command::new(CRANECTL)
        .args([
            "gts",
            "probe",
            "--config",
            config.to_str().unwrap(),
            "--count",
            "1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    let beside = std::path::Path::new(CRANECTL).with_file_name("libcrane_no_board.so");
    assert!(
        err.contains(&format!("{} (no such file)", beside.display())),
        "{err}"
    );
    assert!(err.contains("dynamic loader's search path"), "{err}");
    let _ = std::fs::remove_file(config);
}
