//! The fake board through its C ABI, called directly (the crate is also an rlib), and
//! once through the built `libgts_fake.so` loaded at run time as the driver does.
//!
//! The fake's state and the environment variables it reads are process-global, so
//! every scenario holds [`LOCK`] for its whole run.

// Calling the exported `unsafe extern "C"` functions and setting environment variables
// (unsafe in edition 2024) need `unsafe`; each block states why it is sound.
#![allow(unsafe_code)]

use std::ffi::{CString, c_char, c_double, c_long, c_short, c_ulong};
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use gts_fake::*;

static LOCK: Mutex<()> = Mutex::new(());

/// One scenario: the lock, and a fresh directory holding its files.
struct Scenario {
    dir: PathBuf,
    _guard: MutexGuard<'static, ()>,
}

impl Scenario {
    /// Hold the lock, point the fake at fresh files (`config` written if given) and
    /// close a board a failed scenario may have left open.
    fn new(name: &str, config: Option<&str>) -> Scenario {
        let guard = LOCK.lock().unwrap_or_else(PoisonError::into_inner);
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("gts-fake-{name}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let s = Scenario { dir, _guard: guard };
        // SAFETY: every test that touches the environment holds LOCK, and the fake only
        // reads it inside its calls, which are made from the thread holding LOCK.
        unsafe {
            match config {
                Some(text) => {
                    std::fs::write(s.path("config.toml"), text).unwrap();
                    std::env::set_var(CONFIG_ENV, s.path("config.toml"));
                }
                None => std::env::remove_var(CONFIG_ENV),
            }
            std::env::set_var(CONTROL_ENV, s.path("control"));
            std::env::set_var(LOG_ENV, s.path("log"));
        }
        GT_Close();
        s
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Replace the control file atomically.
    fn control(&self, text: &str) {
        let tmp = self.path("control.tmp");
        std::fs::write(&tmp, text).unwrap();
        std::fs::rename(&tmp, self.path("control")).unwrap();
    }

    fn log(&self) -> Vec<String> {
        std::fs::read_to_string(self.path("log"))
            .unwrap_or_default()
            .lines()
            .map(str::to_string)
            .collect()
    }
}

impl Drop for Scenario {
    fn drop(&mut self) {
        GT_Close();
    }
}

const SENTINEL: f64 = -12345.5;

fn enc_pos(first: c_short, count: usize) -> (c_short, Vec<f64>) {
    let mut v = vec![SENTINEL; count + 1];
    // SAFETY: `v` has room for `count` values (and one more, which must stay untouched).
    let code = unsafe {
        GT_GetEncPos(
            first,
            v.as_mut_ptr(),
            count as c_short,
            std::ptr::null_mut(),
        )
    };
    assert_eq!(v[count], SENTINEL, "wrote past count");
    v.truncate(count);
    (code, v)
}

fn enc_vel(first: c_short, count: usize) -> (c_short, Vec<f64>) {
    let mut v = vec![SENTINEL; count + 1];
    // SAFETY: as in enc_pos.
    let code = unsafe {
        GT_GetEncVel(
            first,
            v.as_mut_ptr(),
            count as c_short,
            std::ptr::null_mut(),
        )
    };
    assert_eq!(v[count], SENTINEL, "wrote past count");
    v.truncate(count);
    (code, v)
}

fn pos(encoder: c_short) -> f64 {
    let (code, v) = enc_pos(encoder, 1);
    assert_eq!(code, 0);
    v[0]
}

fn vel(encoder: c_short) -> f64 {
    let (code, v) = enc_vel(encoder, 1);
    assert_eq!(code, 0);
    v[0]
}

fn sts(axis: c_short) -> c_long {
    let mut s: c_long = -1;
    let mut clock: c_ulong = 0;
    // SAFETY: one status word and one clock.
    assert_eq!(unsafe { GT_GetSts(axis, &mut s, 1, &mut clock) }, 0);
    s
}

fn di(kind: c_short) -> c_long {
    let mut v: c_long = -1;
    // SAFETY: one value.
    assert_eq!(unsafe { GT_GetDi(kind, &mut v) }, 0);
    v
}

fn dac(first: c_short, values: &[c_short]) -> c_short {
    let mut v = values.to_vec();
    // SAFETY: `v` holds `values.len()` values.
    unsafe { GT_SetDac(first, v.as_mut_ptr(), v.len() as c_short) }
}

fn load_config(path: &str) -> c_short {
    let c = CString::new(path).unwrap();
    // SAFETY: a NUL-terminated string.
    unsafe { GT_LoadConfig(c.as_ptr() as *mut c_char) }
}

fn sleep_ms(ms: u64) {
    std::thread::sleep(Duration::from_millis(ms));
}

const ALARM: c_long = 1 << 1;
const FOLLOWING_ERROR: c_long = 1 << 4;
const LIMIT_POSITIVE: c_long = 1 << 5;
const LIMIT_NEGATIVE: c_long = 1 << 6;
const ESTOP: c_long = 1 << 8;
const SERVO_ON: c_long = 1 << 9;

#[test]
fn open_twice_and_close_twice_are_refused() {
    let _s = Scenario::new("open-close", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_Open(0, 1), -6, "already open");
    assert_eq!(sts(1) & SERVO_ON, 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(GT_Close(), 0);
    assert_eq!(GT_Close(), -6, "already closed");
    assert_eq!(GT_AxisOff(1), -6);
    // A new board: the axis is off again.
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(sts(1) & SERVO_ON, 0);
    assert_eq!(GT_Close(), 0);
}

#[test]
fn every_call_before_open_returns_minus_6_and_writes_nothing() {
    let _s = Scenario::new("before-open", None);
    let mut v = [SENTINEL; 2];
    let mut l: c_long = 77;
    let mut clock: c_ulong = 77;
    let mut d: [c_short; 1] = [100];
    let file = CString::new("/etc/hostname").unwrap();
    assert_eq!(GT_Close(), -6);
    assert_eq!(GT_Reset(), -6);
    // SAFETY: a NUL-terminated string.
    assert_eq!(unsafe { GT_LoadConfig(file.as_ptr() as *mut c_char) }, -6);
    assert_eq!(GT_ClrSts(1, 1), -6);
    assert_eq!(GT_AxisOn(1), -6);
    assert_eq!(GT_AxisOff(1), -6);
    // SAFETY: the buffers hold what each call may write.
    unsafe {
        assert_eq!(GT_GetEncPos(1, v.as_mut_ptr(), 2, &mut clock), -6);
        assert_eq!(GT_GetEncVel(1, v.as_mut_ptr(), 2, &mut clock), -6);
        assert_eq!(GT_SetDac(1, d.as_mut_ptr(), 1), -6);
        assert_eq!(GT_GetSts(1, &mut l, 1, &mut clock), -6);
        assert_eq!(GT_GetDi(0, &mut l), -6);
    }
    assert_eq!(GT_SetEncPos(1, 0), -6);
    assert_eq!(GT_ZeroPos(1, 1), -6);
    assert_eq!(GT_Stop(1, 1), -6);
    assert_eq!(GT_SetDoBit(10, 1, 0), -6);
    assert_eq!((v, l, clock), ([SENTINEL; 2], 77, 77));
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_Close(), 0);
}

#[test]
fn the_dac_drives_the_trolley_in_real_time() {
    let _s = Scenario::new("dac", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(sts(1) & SERVO_ON, SERVO_ON);
    assert_eq!(dac(1, &[16384]), 0); // +5 V, 15 N
    sleep_ms(60);
    let (x, v, theta) = (pos(1), vel(1), pos(2));
    assert!(x > 0.0, "x = {x}");
    assert!(v > 0.0, "v = {v}");
    assert!(theta < 0.0, "the payload lags behind: theta = {theta}");
    assert_eq!(GT_Close(), 0);

    // The other way.
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(dac(1, &[-16384]), 0);
    sleep_ms(60);
    assert!(pos(1) < 0.0 && vel(1) < 0.0);
    assert_eq!(GT_Close(), 0);

    // No force while the axis is off, or its servo-enable output is inactive: the
    // plant stays exactly at rest.
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(dac(1, &[16384]), 0);
    sleep_ms(30);
    assert_eq!((pos(1), vel(1), pos(2)), (0.0, 0.0, 0.0));
    // (The DAC is zero whenever the drive is on for a moment: the plant is continuous,
    // so even microseconds of +15 N would move it.)
    assert_eq!(dac(1, &[0]), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(GT_SetDoBit(10, 1, 1), 0);
    assert_eq!(sts(1) & SERVO_ON, 0);
    assert_eq!(dac(1, &[16384]), 0);
    sleep_ms(30);
    assert_eq!((pos(1), vel(1)), (0.0, 0.0));
    // Another DAC moves nothing.
    assert_eq!(dac(1, &[0]), 0);
    assert_eq!(GT_SetDoBit(10, 1, 0), 0);
    assert_eq!(dac(2, &[16384]), 0);
    sleep_ms(30);
    assert_eq!((pos(1), vel(1)), (0.0, 0.0));
    assert_eq!(GT_Close(), 0);
}

#[test]
fn null_outputs_return_7_and_a_null_clock_is_fine() {
    let _s = Scenario::new("null", None);
    assert_eq!(GT_Open(0, 1), 0);
    let null_d: *mut c_double = std::ptr::null_mut();
    let null_l: *mut c_long = std::ptr::null_mut();
    let null_c: *mut c_ulong = std::ptr::null_mut();
    let mut clock: c_ulong = 0;
    // SAFETY: null pointers are what is tested; the others are valid.
    unsafe {
        assert_eq!(GT_GetEncPos(1, null_d, 1, &mut clock), 7);
        assert_eq!(GT_GetEncVel(1, null_d, 1, null_c), 7);
        assert_eq!(GT_SetDac(1, std::ptr::null_mut(), 1), 7);
        assert_eq!(GT_GetSts(1, null_l, 1, null_c), 7);
        assert_eq!(GT_GetDi(0, null_l), 7);
        assert_eq!(GT_LoadConfig(std::ptr::null_mut()), 7);
        let mut v = 0.0;
        assert_eq!(GT_GetEncPos(1, &mut v, 1, null_c), 0);
        let mut s: c_long = 0;
        assert_eq!(GT_GetSts(1, &mut s, 1, null_c), 0);
    }
    assert_eq!(GT_Close(), 0);
}

#[test]
fn bad_indices_and_counts_return_7() {
    let _s = Scenario::new("bad-params", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(enc_pos(0, 1).0, 7);
    assert_eq!(enc_pos(9, 1).0, 7);
    assert_eq!(enc_pos(8, 2).0, 7);
    assert_eq!(enc_pos(1, 0).0, 7);
    assert_eq!(enc_vel(-1, 1).0, 7);
    assert_eq!(enc_pos(1, 8).0, 0);
    assert_eq!(dac(5, &[0]), 7);
    assert_eq!(dac(4, &[0, 0]), 7);
    assert_eq!(dac(1, &[]), 7);
    assert_eq!(GT_AxisOn(0), 7);
    assert_eq!(GT_AxisOn(5), 7);
    assert_eq!(GT_AxisOff(5), 7);
    assert_eq!(GT_ClrSts(1, 5), 7);
    assert_eq!(GT_ZeroPos(0, 1), 7);
    assert_eq!(GT_SetEncPos(9, 0), 7);
    assert_eq!(GT_SetDoBit(13, 1, 0), 7);
    assert_eq!(GT_SetDoBit(10, 5, 0), 7);
    assert_eq!(GT_SetDoBit(12, 17, 0), 7);
    assert_eq!(GT_SetDoBit(12, 16, 0), 0);
    let mut l: c_long = 0;
    // SAFETY: one value.
    assert_eq!(unsafe { GT_GetDi(5, &mut l) }, 7);
    let mut s = [0 as c_long; 5];
    // SAFETY: room for five; the count of five is out of range.
    assert_eq!(
        unsafe { GT_GetSts(1, s.as_mut_ptr(), 5, std::ptr::null_mut()) },
        7
    );
    // SAFETY: room for four.
    assert_eq!(
        unsafe { GT_GetSts(1, s.as_mut_ptr(), 4, std::ptr::null_mut()) },
        0
    );
    assert_eq!(GT_Close(), 0);
}

#[test]
fn the_control_file_injects_failures() {
    let s = Scenario::new("fail", None);
    // Even GT_Open can be made to fail; the board then stays closed.
    s.control("fail.GT_Open = -8\n");
    assert_eq!(GT_Open(0, 1), -8);
    assert_eq!(GT_Close(), -6);
    s.control("fail.GT_GetEncPos = -10\nfail.GT_SetDac = -7\n");
    assert_eq!(GT_Open(0, 1), 0);
    let (code, v) = enc_pos(1, 2);
    assert_eq!(code, -10);
    assert_eq!(v, [SENTINEL; 2], "a failed call writes nothing");
    assert_eq!(enc_vel(1, 1).0, 0, "other calls work");
    assert_eq!(dac(1, &[100]), -7);
    // Cleared.
    s.control("fail.GT_GetEncPos = 0\n");
    assert_eq!(enc_pos(1, 1).0, 0);
    assert_eq!(dac(1, &[100]), 0);
    // Any code, any function.
    s.control("fail.GT_Close = 3\n");
    assert_eq!(GT_Close(), 3);
    std::fs::remove_file(s.path("control")).unwrap();
    assert_eq!(GT_Close(), 0);
    // The failed calls are not in the log.
    assert_eq!(s.log(), ["GT_Open 0 1", "GT_SetDac 1 100", "GT_Close"]);
}

#[test]
fn the_control_file_sets_estop_alarm_and_following_error() {
    let s = Scenario::new("inputs", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!((sts(1), di(2), di(4)), (SERVO_ON, 0, 0));

    s.control("estop = 1\n");
    assert_eq!(sts(1), ESTOP, "the e-stop turns the axis off");
    assert_eq!(sts(2), ESTOP);
    assert_eq!(di(4), 1);
    s.control("estop = 0\n");
    assert_eq!(sts(1), ESTOP, "latched");
    assert_eq!(di(4), 0);
    assert_eq!(GT_ClrSts(1, 4), 0);
    assert_eq!(sts(1), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(sts(1), SERVO_ON);

    s.control("alarm = 1\nfollowing_error = 1\n");
    assert_eq!(sts(1), ALARM | FOLLOWING_ERROR);
    assert_eq!(sts(2), 0);
    assert_eq!(di(2), 1);
    assert_eq!(GT_ClrSts(1, 1), 0);
    assert_eq!(sts(1) & ALARM, ALARM, "the alarm is still active");
    std::fs::remove_file(s.path("control")).unwrap();
    assert_eq!(sts(1), ALARM, "latched");
    assert_eq!(GT_ClrSts(1, 1), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(sts(1), SERVO_ON);
    assert_eq!(GT_Close(), 0);
}

#[test]
fn a_kick_sets_the_payload_swinging_once() {
    let s = Scenario::new("kick", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(pos(2), 0.0);
    s.control("kick_omega_rad_per_s = 0.5\n");
    // 0.5 rad/s is 0.64 counts/ms on the angle encoder.
    let w = vel(2);
    assert!((w - 0.5 * 1273.2395447351628 / 1000.0).abs() < 0.1, "{w}");
    sleep_ms(30);
    assert!(pos(2) > 5.0, "theta = {}", pos(2));
    // The same value again: no second kick (the swing slows down, it does not jump).
    s.control("kick_omega_rad_per_s = 0.5\n# rewritten\n");
    let w2 = vel(2);
    assert!(w2 < w + 0.01, "{w2} after {w}");
    assert_eq!(GT_Close(), 0);
}

#[test]
fn state_changing_calls_are_logged_and_reads_are_not() {
    let s = Scenario::new("log", None);
    std::fs::write(s.path("board.cfg"), "cfg").unwrap();
    let cfg = s.path("board.cfg").display().to_string();
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_Reset(), 0);
    assert_eq!(load_config(&cfg), 0);
    assert_eq!(GT_ClrSts(1, 1), 0);
    assert_eq!(GT_SetDoBit(10, 1, 0), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(GT_ZeroPos(1, 1), 0);
    assert_eq!(GT_SetEncPos(2, 0), 0);
    let _ = (pos(1), vel(1), sts(1), di(0));
    assert_eq!(dac(1, &[-1234]), 0);
    assert_eq!(dac(1, &[5, 6]), 0);
    assert_eq!(dac(9, &[5]), 7);
    assert_eq!(GT_Stop(1, 1), 0);
    assert_eq!(dac(1, &[0]), 0);
    assert_eq!(GT_AxisOff(1), 0);
    assert_eq!(GT_SetDoBit(10, 1, 1), 0);
    assert_eq!(GT_Close(), 0);
    assert_eq!(
        s.log(),
        [
            "GT_Open 0 1".to_string(),
            "GT_Reset".into(),
            format!("GT_LoadConfig {cfg}"),
            "GT_ClrSts 1 1".into(),
            "GT_SetDoBit 10 1 0".into(),
            "GT_AxisOn 1".into(),
            "GT_ZeroPos 1 1".into(),
            "GT_SetEncPos 2 0".into(),
            "GT_SetDac 1 -1234".into(),
            "GT_SetDac 1 5 6".into(),
            "GT_Stop 1 1".into(),
            "GT_SetDac 1 0".into(),
            "GT_AxisOff 1".into(),
            "GT_SetDoBit 10 1 1".into(),
            "GT_Close".into(),
        ]
    );
    // Appended across opens.
    assert_eq!(GT_Open(1, 0), 0);
    assert_eq!(GT_Close(), 0);
    assert_eq!(s.log().len(), 17);
    assert_eq!(s.log()[15], "GT_Open 1 0");
}

#[test]
fn limit_switches_follow_the_configured_positions() {
    let _s = Scenario::new("limit-positive", Some("limit_positive_m = -0.01\n"));
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(sts(1) & (LIMIT_POSITIVE | LIMIT_NEGATIVE), LIMIT_POSITIVE);
    assert_eq!(sts(2) & (LIMIT_POSITIVE | LIMIT_NEGATIVE), 0);
    assert_eq!((di(0), di(1)), (1, 0));
    // The board withholds a force into the active limit, not one out of it.
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(dac(1, &[16384]), 0);
    sleep_ms(30);
    assert_eq!(pos(1), 0.0);
    assert_eq!(dac(1, &[-16384]), 0);
    sleep_ms(30);
    assert!(pos(1) < 0.0);
    assert_eq!(GT_Close(), 0);
    drop(_s);

    let _s = Scenario::new("limit-negative", Some("limit_negative_m = 0.01\n"));
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(sts(1) & (LIMIT_POSITIVE | LIMIT_NEGATIVE), LIMIT_NEGATIVE);
    assert_eq!((di(0), di(1)), (0, 1));
    assert_eq!(GT_Close(), 0);
    drop(_s);

    let _s = Scenario::new("limit-none", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(sts(1) & (LIMIT_POSITIVE | LIMIT_NEGATIVE), 0);
    assert_eq!((di(0), di(1), di(3)), (0, 0, 0));
    assert_eq!(GT_Close(), 0);
}

#[test]
fn encoder_reads_fill_count_consecutive_values() {
    let _s = Scenario::new("encoders", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_SetEncPos(1, 1000), 0);
    assert_eq!(GT_SetEncPos(2, -50), 0);
    assert_eq!(GT_SetEncPos(8, 7), 0);
    assert_eq!(enc_pos(1, 2), (0, vec![1000.0, -50.0]));
    assert_eq!(enc_pos(1, 3), (0, vec![1000.0, -50.0, 0.0]));
    assert_eq!(enc_pos(7, 2), (0, vec![0.0, 7.0]));
    assert_eq!(enc_vel(1, 2), (0, vec![0.0, 0.0]));
    assert_eq!(GT_ZeroPos(1, 1), 0);
    assert_eq!(enc_pos(1, 2), (0, vec![0.0, -50.0]));
    assert_eq!(GT_ZeroPos(2, 1), 0, "axis 2 zeroes encoder 2");
    assert_eq!(enc_pos(1, 2), (0, vec![0.0, 0.0]));
    // Moving: both values are read at the same instant.
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(dac(1, &[16384]), 0);
    sleep_ms(40);
    let (code, v) = enc_vel(1, 2);
    assert_eq!(code, 0);
    assert!(v[0] > 0.0 && v[1] < 0.0, "{v:?}");
    assert_eq!(GT_Close(), 0);
}

#[test]
fn a_custom_scale_and_wiring_are_used() {
    let _s = Scenario::new(
        "wiring",
        Some("counts_per_m = -1000\nposition_encoder = 3\nangle_encoder = 4\ndac = 2\n"),
    );
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(dac(1, &[16384]), 0);
    sleep_ms(30);
    assert_eq!(enc_pos(1, 4), (0, vec![0.0; 4]), "DAC 1 drives nothing");
    assert_eq!(dac(1, &[0, 16384]), 0);
    sleep_ms(60);
    let (_, v) = enc_pos(1, 4);
    assert_eq!(&v[..2], [0.0, 0.0]);
    assert!(v[2] < 0.0 && v[3] < 0.0, "{v:?}");
    assert_eq!(GT_Close(), 0);
}

#[test]
fn a_bad_configuration_fails_the_open() {
    let _s = Scenario::new("bad-config", Some("countz_per_m = 1.0\n"));
    assert_eq!(GT_Open(0, 1), 1);
    assert_eq!(GT_Close(), -6);
    drop(_s);
    let s = Scenario::new("missing-config", None);
    // SAFETY: LOCK is held (see Scenario::new).
    unsafe { std::env::set_var(CONFIG_ENV, s.path("no-such-file.toml")) };
    assert_eq!(GT_Open(0, 1), 1);
    assert_eq!(GT_Close(), -6);
    // SAFETY: as above.
    unsafe { std::env::remove_var(CONFIG_ENV) };
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_Close(), 0);
}

#[test]
fn an_emergency_stop_holds_until_cleared_and_turned_on() {
    let _s = Scenario::new("estop", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(dac(1, &[16384]), 0);
    sleep_ms(30);
    assert_eq!(GT_Stop(1, 1), 0);
    assert_eq!(sts(1) & SERVO_ON, 0);
    // The brake stops the trolley.
    sleep_ms(200);
    let x = pos(1);
    sleep_ms(50);
    assert!((pos(1) - x).abs() < 100.0, "{x} -> {}", pos(1));
    // On again without clearing: no force.
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(dac(1, &[16384]), 0);
    sleep_ms(50);
    assert!(vel(1).abs() < 0.1, "v = {}", vel(1));
    // Cleared and on: it moves again.
    assert_eq!(GT_ClrSts(1, 1), 0);
    assert_eq!(GT_AxisOn(1), 0);
    let x = pos(1);
    sleep_ms(50);
    assert!(pos(1) > x + 100.0 && vel(1) > 0.0);
    // A smooth stop sets the DAC to 0 and leaves the axis on.
    assert_eq!(GT_Stop(1, 0), 0);
    assert_eq!(sts(1) & SERVO_ON, SERVO_ON);
    assert_eq!(GT_Close(), 0);
}

#[test]
fn reset_clears_the_board_but_not_the_crane() {
    let _s = Scenario::new("reset", None);
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(GT_SetEncPos(3, 99), 0);
    assert_eq!(GT_AxisOn(1), 0);
    assert_eq!(dac(1, &[16384]), 0);
    sleep_ms(40);
    assert!(pos(1) > 0.0);
    assert_eq!(GT_Reset(), 0);
    assert_eq!(sts(1) & SERVO_ON, 0);
    assert_eq!(pos(3), 0.0);
    assert!(pos(1).abs() < 50.0);
    assert_eq!(GT_Close(), 0);
}

#[test]
fn load_config_needs_a_readable_file() {
    let s = Scenario::new("load-config", None);
    std::fs::write(s.path("gts.cfg"), "x").unwrap();
    assert_eq!(GT_Open(0, 1), 0);
    assert_eq!(load_config(&s.path("gts.cfg").display().to_string()), 0);
    assert_eq!(load_config(&s.path("none.cfg").display().to_string()), 1);
    assert_eq!(load_config(&s.dir.display().to_string()), 1, "a directory");
    assert_eq!(GT_Close(), 0);
}

#[test]
fn clocks_count_milliseconds_since_open() {
    let _s = Scenario::new("clock", None);
    assert_eq!(GT_Open(0, 1), 0);
    let t0 = Instant::now();
    let mut v = [0.0; 1];
    let (mut c1, mut c2, mut c3): (c_ulong, c_ulong, c_ulong) = (u64::MAX, 0, 0);
    let mut s: c_long = 0;
    // SAFETY: one value and one clock each.
    unsafe {
        assert_eq!(GT_GetEncPos(1, v.as_mut_ptr(), 1, &mut c1), 0);
        sleep_ms(25);
        assert_eq!(GT_GetEncVel(1, v.as_mut_ptr(), 1, &mut c2), 0);
        assert_eq!(GT_GetSts(1, &mut s, 1, &mut c3), 0);
    }
    let elapsed = t0.elapsed().as_millis() as c_ulong;
    // Whole milliseconds: 25 ms of sleep is at least 24 clock ticks.
    assert!(c2 >= c1 + 24, "{c1} -> {c2}");
    assert!(c2 <= elapsed + 1, "{c2} after {elapsed} ms");
    assert!(c3 >= c2);
    assert_eq!(GT_Close(), 0);
}

/// The built `libgts_fake.so`, next to the test binary.
fn built_library() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    [deps.join("libgts_fake.so"), deps.join("../libgts_fake.so")]
        .into_iter()
        .find(|p| p.exists())
        .expect("libgts_fake.so next to the test binary")
}

#[test]
fn the_shared_library_exports_every_symbol() {
    let _s = Scenario::new("dlopen", None);
    // SAFETY: the library is this crate's own cdylib; its initialisers are Rust's.
    let lib = unsafe { libloading::Library::new(built_library()) }.unwrap();
    for name in control::Func::NAMES {
        // SAFETY: only the address is looked up.
        let sym = unsafe { lib.get::<*const ()>(name.as_bytes()) };
        assert!(sym.is_ok(), "{name} missing");
    }
    type Open = unsafe extern "C" fn(c_short, c_short) -> c_short;
    type Void = unsafe extern "C" fn() -> c_short;
    type Enc = unsafe extern "C" fn(c_short, *mut c_double, c_short, *mut c_ulong) -> c_short;
    // SAFETY: the types are the C declarations of these functions.
    unsafe {
        let open = lib.get::<Open>(b"GT_Open").unwrap();
        let close = lib.get::<Void>(b"GT_Close").unwrap();
        let get_enc_pos = lib.get::<Enc>(b"GT_GetEncPos").unwrap();
        assert_eq!(close(), -6);
        assert_eq!(open(0, 1), 0);
        let mut v = [SENTINEL; 2];
        assert_eq!(get_enc_pos(1, v.as_mut_ptr(), 2, std::ptr::null_mut()), 0);
        assert_eq!(v, [0.0, 0.0]);
        assert_eq!(close(), 0);
    }
}

/// The driver's own loader resolves, from the built library, every function it needs
/// (by the driver's list, under the C names): an export the fake drops or renames fails
/// here, named by `MissingSymbol`. Then one call through the driver reaches the fake.
#[test]
fn the_driver_resolves_every_function_it_needs_from_the_shared_library() {
    let _s = Scenario::new("driver", None);
    let gts = crane_gts400::Gts::load(&built_library()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(gts.close().unwrap_err().code(), Some(OPEN_FAILED));
    gts.open(0, 1).unwrap();
    let mut v = [SENTINEL; 2];
    gts.enc_pos(1, &mut v).unwrap();
    assert_eq!(v, [0.0, 0.0]);
    gts.close().unwrap();
}
