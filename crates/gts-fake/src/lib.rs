//! # TEST FIXTURE — NOT A DRIVER, NOT FOR THE RIG
//!
//! **This crate is a fake.** It builds `libgts_fake.so`, a stand-in for the Googol
//! Technology GTS-400-PV(G)-PCI board's vendor library (`libgts.so`). It exports the
//! same C symbols with the same C types, so the real driver (`crane-gts400`, which loads
//! the vendor library at run time from a configured path) can be run and tested on a
//! machine without the board. Its "hardware" is the crane plant model (`crane_plant`)
//! running in real time. Never point a rig configuration at it: it moves no motor, and
//! it never will.
//!
//! ## The C interface
//!
//! Every function is `extern "C"`, unmangled, and returns a `short` (`c_short`), 0 on
//! success. Indices of axes, encoders and DACs start at 1. C's `long` is
//! `std::os::raw::c_long` (8 bytes on 64-bit Linux).
//!
//! The functions and their C declarations are the driver's list,
//! [`crane_gts400::Symbol`]; [`EXPORTS`] holds this library's exports as the driver's
//! table of them, so an export missing here or declared otherwise does not compile.
//!
//! Return codes: 0 ok; 1 execute failed ([`EXECUTE_FAILED`]: a bad configuration at
//! `GT_Open`, an unreadable `GT_LoadConfig` file, a panic inside the fake); 7 bad
//! parameter ([`BAD_PARAMETER`]: an index or count out of range, a null output pointer
//! other than `clock`); -6 open/close failed ([`OPEN_FAILED`]). The other vendor codes
//! (-7 DSP busy, -8 multi-thread lock busy, -10 PCIe communication failed, or any other
//! value) only come from failure injection through the control file.
//!
//! Checks are made in this order: an injected failure, then "board open", then the
//! parameters. **Calls before `GT_Open`** (and after `GT_Close`) **return -6**, all of
//! them, and so does `GT_Open` while the board is already open (it leaves the open
//! board untouched); after `GT_Close`, `GT_Open` works again and starts a fresh board.
//!
//! Ranges: axes 1..=4 ([`AXES`]), DACs 1..=4 ([`DACS`]), encoders 1..=8 ([`ENCODERS`]);
//! `first + count - 1` must stay in range and `count >= 1`.
//!
//! ## The fake hardware
//!
//! - Axis 1 drives the trolley through DAC `dac`: the DAC value `-32768..=32767` is
//!   `-10..+10 V` (`value * 10 / 32768`), the force is `volts * newton_per_volt`. The
//!   force is zero while the drive is off: axis 1 off (`GT_AxisOff`, or before
//!   `GT_AxisOn`), its servo-enable output inactive, an emergency `GT_Stop` latched, or
//!   a latched IO e-stop or drive alarm. While the drive is off the brake adds
//!   `brake_n` to the Coulomb friction. The board also withholds a force that pushes
//!   further into an active limit switch.
//! - `GT_AxisOn(a)` turns the axis on and activates its servo-enable output;
//!   `GT_AxisOff(a)` turns both off. `GT_SetDoBit(10, a, v)` sets the servo-enable output
//!   alone (outputs are active-low: `v = 0` is active). Axes 2..=4 exist but drive
//!   nothing.
//! - Encoder `position_encoder` reads `round(x * counts_per_m)`, encoder `angle_encoder`
//!   reads `round(theta * counts_per_rad)`, the others read 0; each plus an offset set
//!   by `GT_SetEncPos` (the encoder reads the given value now) or `GT_ZeroPos` (the
//!   axis's encoder reads 0 now: axis 1's is `position_encoder`, axis `k >= 2`'s is
//!   encoder `k`). `GT_GetEncVel` gives the true velocity in counts per millisecond.
//!   Values are written to `count` consecutive encoders from `encoder`.
//! - Status word (`GT_GetSts`): bit 1 drive alarm (axis 1: alarm input active or
//!   latched), bit 4 following error (axis 1: control file), bit 5 positive limit
//!   (`x >= limit_positive_m`), bit 6 negative limit (`x <= limit_negative_m`), bit 8 IO
//!   e-stop (every axis: input active or latched), bit 9 motor enabled (axis on and
//!   servo-enable output active).
//! - `GT_GetDi(type, &value)`: type 0 positive limits, 1 negative limits, 2 drive alarms
//!   (inputs, bit `axis - 1`, 1 = active), 3 home (always 0), 4 general inputs (bit 0 =
//!   the IO e-stop input). Other types return 7.
//! - `GT_SetDoBit(type, index, value)`: type 10 servo enable (index 1..=4), 11 alarm
//!   clear (1..=4, recorded only), 12 general outputs (1..=16, recorded only). Other types
//!   return 7.
//! - `GT_Stop(mask, option)`: for each axis whose bit `axis - 1` is set in `mask`, its
//!   DAC output (axis 1: DAC `dac`, axis `k`: DAC `k`) is set to 0; if the same bit of
//!   `option` is set (emergency stop) the axis is also turned off and a stop is latched
//!   until `GT_ClrSts`, so that the drive only pushes again after `GT_ClrSts` and
//!   `GT_AxisOn`.
//! - The IO e-stop input turns every axis off and latches bit 8; the drive alarm input
//!   turns axis 1 off and latches bit 1. `GT_ClrSts` clears the latches whose input is
//!   inactive (and the emergency-stop latch); the axis must then be turned on again.
//! - `GT_Reset` sets every DAC to 0, turns every axis and output off, clears the latches
//!   and makes every encoder read 0; the plant and the clock go on.
//! - `GT_LoadConfig(file)` only checks that the file exists and is readable (else 1).
//! - Real time: every call on the open board first advances the plant to the present
//!   (`std::time::Instant`, CLOCK_MONOTONIC) since `GT_Open`, exactly, not on a grid
//!   (RK4 steps of at most 0.25 ms), with the force as it was since the previous call
//!   (zero-order hold). A read a few microseconds late sees the plant a few
//!   microseconds later, as on the rig. At most 1 s is simulated per call; the rest of
//!   a longer gap (a debugger pause) is skipped. The plant starts at rest at `x = 0` on
//!   each `GT_Open`.
//! - `clock` outputs (may be null): milliseconds since `GT_Open`.
//! - The hardware lives in one process-global `std::sync::Mutex`: every call locks it
//!   (blocking, never -8). A fixture can afford it; the real library is not like that.
//!
//! ## Configuration: `GTS_FAKE_CONFIG`
//!
//! Read at each `GT_Open`: the path of a TOML file, every key optional (unset or empty:
//! all defaults); unknown keys or bad values make `GT_Open` return 1 with the reason on
//! stderr. See [`config::Config`] for the keys and their defaults:
//!
//! ```toml
//! counts_per_m = 100000.0
//! counts_per_rad = 1273.2395447351628
//! newton_per_volt = 3.0
//! position_encoder = 1
//! angle_encoder = 2
//! dac = 1
//! limit_negative_m = -0.15
//! limit_positive_m = 0.75
//! trolley_mass_kg = 1.6
//! payload_mass_kg = 1.2
//! rope_length_m = 0.8
//! gravity_m_per_s2 = 9.8
//! coulomb_n = 1.0
//! coulomb_velocity_m_per_s = 0.01
//! quadratic_n_s2_per_m2 = -0.5
//! brake_n = 10.0
//! ```
//!
//! ## Control file: `GTS_FAKE_CONTROL`
//!
//! The path is taken from the environment at `GT_Open`, at `GT_Close`, and at every
//! call while no board is open. The file is re-read when its inode, size or
//! modification time changed, and at least every 5 ms anyway; write it atomically
//! (write a temporary file, then rename it over) so that no call sees it half written.
//! Lines are `key = value`; `#` starts a comment; a bad line is reported on stderr and
//! skipped; a missing file means all off:
//!
//! ```text
//! estop = 1                  # IO e-stop input (status bit 8, GT_GetDi 4 bit 0); 0 or 1
//! alarm = 1                  # drive alarm input of axis 1 (status bit 1, GT_GetDi 2)
//! following_error = 1        # status bit 4 of axis 1
//! fail.GT_GetEncPos = -10    # that function returns -10 and does nothing; 0 clears
//! kick_omega_rad_per_s = 0.5 # add 0.5 rad/s to the swing rate once, when this changes
//! ```
//!
//! A kick is applied at the next call on the open board whose value differs from the
//! last applied one (0 at each `GT_Open`), as the horizontal impulse on the payload that
//! changes the swing rate by exactly the value (`crane_plant::Disturbance::PayloadKick`).
//!
//! ## Log: `GTS_FAKE_LOG`
//!
//! Read at each `GT_Open`: the path of a file to which the fake appends one line per
//! successful state-changing call, written at once (unbuffered). Read calls
//! (`GT_GetEncPos`, `GT_GetEncVel`, `GT_GetSts`, `GT_GetDi`) and failed calls are not
//! logged. The lines:
//!
//! ```text
//! GT_Open <channel> <param>
//! GT_Close
//! GT_Reset
//! GT_LoadConfig <path>
//! GT_ClrSts <axis> <count>
//! GT_AxisOn <axis>
//! GT_AxisOff <axis>
//! GT_SetEncPos <encoder> <value>
//! GT_ZeroPos <axis> <count>
//! GT_SetDac <dac> <value> [<value of dac + 1> ...]
//! GT_Stop <mask> <option>
//! GT_SetDoBit <type> <index> <value>
//! ```

// The crate is a C library: its exports dereference the raw pointers they are given
// and must be `unsafe extern "C"` functions with unmangled names. There is no way to
// write that without `unsafe`; each unsafe block states its safety argument.
#![allow(unsafe_code)]
// The exports keep the vendor's names (`GT_Open`, ...): the C ABI is the point.
#![allow(non_snake_case)]

pub mod board;
pub mod config;
pub mod control;

use std::ffi::{CStr, OsStr, c_char, c_double, c_long, c_short, c_ulong};
use std::fmt::Write as _;
use std::fs::File;
use std::io::Write as _;
use std::os::unix::ffi::OsStrExt;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::Instant;

use board::Board;
use config::Config;
use control::{Control, Func};
use crane_gts400::Functions;

// The exports are for 64-bit Linux, where C's `long` is 64 bits like the `i64` inside.
const _: () = assert!(size_of::<c_long>() == 8 && size_of::<c_ulong>() == 8);

/// Axes of the board.
pub const AXES: usize = 4;
/// DAC outputs of the board.
pub const DACS: usize = 4;
/// Encoder inputs of the board.
pub const ENCODERS: usize = 8;
/// General outputs of the board.
pub const GENERAL_OUTPUTS: usize = 16;

/// Environment variable naming the configuration file.
pub const CONFIG_ENV: &str = "GTS_FAKE_CONFIG";
/// Environment variable naming the control file.
pub const CONTROL_ENV: &str = "GTS_FAKE_CONTROL";
/// Environment variable naming the log file.
pub const LOG_ENV: &str = "GTS_FAKE_LOG";

/// Success.
pub const OK: c_short = 0;
/// Execute failed.
pub const EXECUTE_FAILED: c_short = 1;
/// Bad parameter: an index or count out of range, a null pointer.
pub const BAD_PARAMETER: c_short = 7;
/// Open or close failed: the board is not open (or already open, for `GT_Open`).
pub const OPEN_FAILED: c_short = -6;

/// `GT_GetDi` type: positive limit switches.
const DI_LIMIT_POSITIVE: c_short = 0;
/// `GT_GetDi` type: negative limit switches.
const DI_LIMIT_NEGATIVE: c_short = 1;
/// `GT_GetDi` type: drive alarms.
const DI_ALARM: c_short = 2;
/// `GT_GetDi` type: home switches.
const DI_HOME: c_short = 3;
/// `GT_GetDi` type: general inputs.
const DI_GENERAL: c_short = 4;
/// `GT_SetDoBit` type: servo enable.
const DO_SERVO_ENABLE: c_short = 10;
/// `GT_SetDoBit` type: alarm clear.
const DO_ALARM_CLEAR: c_short = 11;
/// `GT_SetDoBit` type: general outputs.
const DO_GENERAL: c_short = 12;

/// This library's exports as the driver's table of the vendor functions. Nothing calls
/// through it: it is there so that the compiler checks every function the driver
/// resolves against the export of that name here, field by field and type by type (the
/// tests load the built library with the driver to check the exported names).
pub const EXPORTS: Functions = Functions {
    open: GT_Open,
    close: GT_Close,
    reset: GT_Reset,
    load_config: GT_LoadConfig,
    clr_sts: GT_ClrSts,
    axis_on: GT_AxisOn,
    axis_off: GT_AxisOff,
    get_enc_pos: GT_GetEncPos,
    get_enc_vel: GT_GetEncVel,
    set_enc_pos: GT_SetEncPos,
    zero_pos: GT_ZeroPos,
    set_dac: GT_SetDac,
    get_sts: GT_GetSts,
    stop: GT_Stop,
    get_di: GT_GetDi,
    set_do_bit: GT_SetDoBit,
};

/// The process-global fake: control file, board (when open) and log.
struct Fake {
    control: Control,
    board: Option<Board>,
    log: Option<File>,
}

static FAKE: Mutex<Fake> = Mutex::new(Fake {
    control: Control::NONE,
    board: None,
    log: None,
});

fn lock() -> MutexGuard<'static, Fake> {
    // A panic is caught at the export and leaves the state consistent enough for a
    // fixture; go on after it.
    FAKE.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Append one line to the log, if there is one.
fn log(log: &mut Option<File>, line: std::fmt::Arguments<'_>) {
    if let Some(file) = log {
        let mut text = line.to_string();
        text.push('\n');
        if let Err(e) = file.write_all(text.as_bytes()) {
            eprintln!("gts-fake: cannot write the log ({LOG_ENV}): {e}");
        }
    }
}

/// Run an export: control file, failure injection, and no panic across the C ABI.
fn entry(func: Func, body: impl FnOnce(&mut Fake, Instant) -> c_short) -> c_short {
    catch_unwind(AssertUnwindSafe(|| {
        let mut guard = lock();
        let fake = &mut *guard;
        let now = Instant::now();
        if matches!(func, Func::Open | Func::Close) || fake.board.is_none() {
            fake.control.path_from_env();
        }
        fake.control.refresh(now);
        let code = fake.control.fail(func);
        if code != OK {
            return code;
        }
        body(fake, now)
    }))
    .unwrap_or_else(|_| {
        eprintln!("gts-fake: {} panicked", func.name());
        EXECUTE_FAILED
    })
}

/// Run an export that needs the open board, advanced to now.
fn with_board(
    func: Func,
    body: impl FnOnce(&mut Board, &Control, &mut Option<File>, Instant) -> c_short,
) -> c_short {
    entry(func, |fake, now| {
        let Some(board) = fake.board.as_mut() else {
            return OPEN_FAILED;
        };
        board.advance(&fake.control, now);
        body(board, &fake.control, &mut fake.log, now)
    })
}

/// The 0-based indices `first - 1 .. first - 1 + count`, if inside `1..=max`.
fn indices(first: c_short, count: c_short, max: usize) -> Option<std::ops::Range<usize>> {
    let start = usize::try_from(first).ok()?.checked_sub(1)?;
    let count = usize::try_from(count).ok().filter(|&c| c >= 1)?;
    let end = start + count;
    (end <= max).then_some(start..end)
}

/// The 0-based index of `index` if inside `1..=max`.
fn single(index: c_short, max: usize) -> Option<usize> {
    indices(index, 1, max).map(|r| r.start)
}

/// Write `clock` (milliseconds since `GT_Open`) if it is not null.
///
/// # Safety
///
/// `clock` is null or valid for one write.
unsafe fn write_clock(clock: *mut c_ulong, board: &Board, now: Instant) {
    if !clock.is_null() {
        // SAFETY: not null, and valid for a write by the caller's contract.
        unsafe { clock.write(board.clock_ms(now) as c_ulong) };
    }
}

/// Open the board (the `channel` and `param` are only logged).
///
/// Reads `GTS_FAKE_CONFIG` and `GTS_FAKE_LOG`; returns 1 on a bad configuration or an
/// unopenable log (reason on stderr), -6 if already open.
#[unsafe(no_mangle)]
pub extern "C" fn GT_Open(channel: c_short, param: c_short) -> c_short {
    entry(Func::Open, |fake, now| {
        if fake.board.is_some() {
            return OPEN_FAILED;
        }
        let cfg = match Config::from_env() {
            Ok(cfg) => cfg,
            Err(e) => {
                eprintln!("gts-fake: GT_Open: bad configuration: {e}");
                return EXECUTE_FAILED;
            }
        };
        fake.log = match std::env::var_os(LOG_ENV).filter(|p| !p.is_empty()) {
            None => None,
            Some(path) => match File::options().create(true).append(true).open(&path) {
                Ok(file) => Some(file),
                Err(e) => {
                    eprintln!(
                        "gts-fake: GT_Open: cannot open {LOG_ENV} = {}: {e}",
                        path.display()
                    );
                    return EXECUTE_FAILED;
                }
            },
        };
        fake.board = Some(Board::new(cfg, now));
        log(&mut fake.log, format_args!("GT_Open {channel} {param}"));
        OK
    })
}

/// Close the board; -6 if it is not open.
#[unsafe(no_mangle)]
pub extern "C" fn GT_Close() -> c_short {
    entry(Func::Close, |fake, _| {
        if fake.board.take().is_none() {
            return OPEN_FAILED;
        }
        log(&mut fake.log, format_args!("GT_Close"));
        OK
    })
}

/// Reset the board: DACs 0, axes and outputs off, latches cleared, encoders read 0.
#[unsafe(no_mangle)]
pub extern "C" fn GT_Reset() -> c_short {
    with_board(Func::Reset, |board, _, lg, _| {
        board.reset();
        log(lg, format_args!("GT_Reset"));
        OK
    })
}

/// Load a board configuration file: the fake only checks that it can be read (else 1).
///
/// # Safety
///
/// `file` is null or points to a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn GT_LoadConfig(file: *mut c_char) -> c_short {
    with_board(Func::LoadConfig, |_, _, lg, _| {
        if file.is_null() {
            return BAD_PARAMETER;
        }
        // SAFETY: not null, and NUL-terminated by the caller's contract.
        let name = unsafe { CStr::from_ptr(file) };
        let path = Path::new(OsStr::from_bytes(name.to_bytes()));
        if std::fs::read(path).is_err() {
            return EXECUTE_FAILED;
        }
        log(lg, format_args!("GT_LoadConfig {}", path.display()));
        OK
    })
}

/// Clear the latched status of `count` axes from `axis`.
#[unsafe(no_mangle)]
pub extern "C" fn GT_ClrSts(axis: c_short, count: c_short) -> c_short {
    with_board(Func::ClrSts, |board, control, lg, _| {
        let Some(axes) = indices(axis, count, AXES) else {
            return BAD_PARAMETER;
        };
        for a in axes {
            board.clear_status(control, a);
        }
        log(lg, format_args!("GT_ClrSts {axis} {count}"));
        OK
    })
}

/// Turn an axis on, with its servo-enable output.
#[unsafe(no_mangle)]
pub extern "C" fn GT_AxisOn(axis: c_short) -> c_short {
    with_board(Func::AxisOn, |board, _, lg, _| {
        let Some(a) = single(axis, AXES) else {
            return BAD_PARAMETER;
        };
        board.axis_on[a] = true;
        board.servo_do[a] = true;
        log(lg, format_args!("GT_AxisOn {axis}"));
        OK
    })
}

/// Turn an axis off, with its servo-enable output.
#[unsafe(no_mangle)]
pub extern "C" fn GT_AxisOff(axis: c_short) -> c_short {
    with_board(Func::AxisOff, |board, _, lg, _| {
        let Some(a) = single(axis, AXES) else {
            return BAD_PARAMETER;
        };
        board.axis_off(a);
        log(lg, format_args!("GT_AxisOff {axis}"));
        OK
    })
}

/// Read `count` encoder positions (counts) from `encoder`.
///
/// # Safety
///
/// `value` is null or valid for `count` writes; `clock` is null or valid for one.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn GT_GetEncPos(
    encoder: c_short,
    value: *mut c_double,
    count: c_short,
    clock: *mut c_ulong,
) -> c_short {
    with_board(Func::GetEncPos, |board, _, _, now| {
        let Some(encoders) = indices(encoder, count, ENCODERS) else {
            return BAD_PARAMETER;
        };
        if value.is_null() {
            return BAD_PARAMETER;
        }
        for (i, e) in encoders.enumerate() {
            // SAFETY: not null, valid for `count` writes by the caller's contract, and
            // `i < count`.
            unsafe { value.add(i).write(board.enc_pos(e) as c_double) };
        }
        // SAFETY: the caller's contract.
        unsafe { write_clock(clock, board, now) };
        OK
    })
}

/// Read `count` encoder velocities (counts per millisecond) from `encoder`.
///
/// # Safety
///
/// `value` is null or valid for `count` writes; `clock` is null or valid for one.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn GT_GetEncVel(
    encoder: c_short,
    value: *mut c_double,
    count: c_short,
    clock: *mut c_ulong,
) -> c_short {
    with_board(Func::GetEncVel, |board, _, _, now| {
        let Some(encoders) = indices(encoder, count, ENCODERS) else {
            return BAD_PARAMETER;
        };
        if value.is_null() {
            return BAD_PARAMETER;
        }
        for (i, e) in encoders.enumerate() {
            // SAFETY: not null, valid for `count` writes by the caller's contract, and
            // `i < count`.
            unsafe { value.add(i).write(board.enc_vel(e)) };
        }
        // SAFETY: the caller's contract.
        unsafe { write_clock(clock, board, now) };
        OK
    })
}

/// Make an encoder read `value` now.
#[unsafe(no_mangle)]
pub extern "C" fn GT_SetEncPos(encoder: c_short, value: c_long) -> c_short {
    with_board(Func::SetEncPos, |board, _, lg, _| {
        let Some(e) = single(encoder, ENCODERS) else {
            return BAD_PARAMETER;
        };
        board.set_enc_pos(e, value);
        log(lg, format_args!("GT_SetEncPos {encoder} {value}"));
        OK
    })
}

/// Make the encoders of `count` axes from `axis` read 0 now.
#[unsafe(no_mangle)]
pub extern "C" fn GT_ZeroPos(axis: c_short, count: c_short) -> c_short {
    with_board(Func::ZeroPos, |board, _, lg, _| {
        let Some(axes) = indices(axis, count, AXES) else {
            return BAD_PARAMETER;
        };
        for a in axes {
            board.set_enc_pos(board.axis_encoder(a), 0);
        }
        log(lg, format_args!("GT_ZeroPos {axis} {count}"));
        OK
    })
}

/// Set `count` DAC outputs from `dac` (`-32768..=32767` is -10..+10 V).
///
/// # Safety
///
/// `value` is null or valid for `count` reads.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn GT_SetDac(dac: c_short, value: *mut c_short, count: c_short) -> c_short {
    with_board(Func::SetDac, |board, _, lg, _| {
        let Some(dacs) = indices(dac, count, DACS) else {
            return BAD_PARAMETER;
        };
        if value.is_null() {
            return BAD_PARAMETER;
        }
        let mut line = format!("GT_SetDac {dac}");
        for (i, d) in dacs.enumerate() {
            // SAFETY: not null, valid for `count` reads by the caller's contract, and
            // `i < count`.
            let v = unsafe { value.add(i).read() };
            board.dac[d] = v;
            let _ = write!(line, " {v}");
        }
        log(lg, format_args!("{line}"));
        OK
    })
}

/// Read the status words of `count` axes from `axis`.
///
/// # Safety
///
/// `status` is null or valid for `count` writes; `clock` is null or valid for one.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn GT_GetSts(
    axis: c_short,
    status: *mut c_long,
    count: c_short,
    clock: *mut c_ulong,
) -> c_short {
    with_board(Func::GetSts, |board, control, _, now| {
        let Some(axes) = indices(axis, count, AXES) else {
            return BAD_PARAMETER;
        };
        if status.is_null() {
            return BAD_PARAMETER;
        }
        for (i, a) in axes.enumerate() {
            // SAFETY: not null, valid for `count` writes by the caller's contract, and
            // `i < count`.
            unsafe { status.add(i).write(board.status(control, a) as c_long) };
        }
        // SAFETY: the caller's contract.
        unsafe { write_clock(clock, board, now) };
        OK
    })
}

/// Stop the axes in `mask` (bit `axis - 1`): their DACs to 0; with the same bit of
/// `option` set, an emergency stop (axis off, latched until `GT_ClrSts`).
#[unsafe(no_mangle)]
pub extern "C" fn GT_Stop(mask: c_long, option: c_long) -> c_short {
    with_board(Func::Stop, |board, _, lg, _| {
        for a in 0..AXES {
            if mask & (1 << a) == 0 {
                continue;
            }
            let dac = if a == 0 {
                board.cfg.dac as usize - 1
            } else {
                a
            };
            board.dac[dac] = 0;
            if option & (1 << a) != 0 {
                board.halted[a] = true;
                board.axis_off(a);
            }
        }
        log(lg, format_args!("GT_Stop {mask} {option}"));
        OK
    })
}

/// Read a group of digital inputs (bit `axis - 1`, 1 = active).
///
/// # Safety
///
/// `value` is null or valid for one write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn GT_GetDi(kind: c_short, value: *mut c_long) -> c_short {
    with_board(Func::GetDi, |board, control, _, _| {
        let bits = match kind {
            DI_LIMIT_POSITIVE => board.limit_positive(),
            DI_LIMIT_NEGATIVE => board.limit_negative(),
            DI_ALARM => control.alarm,
            DI_HOME => false,
            DI_GENERAL => control.estop,
            _ => return BAD_PARAMETER,
        };
        if value.is_null() {
            return BAD_PARAMETER;
        }
        // SAFETY: not null, and valid for a write by the caller's contract.
        unsafe { value.write(c_long::from(bits)) };
        OK
    })
}

/// Set one digital output (active-low: `value == 0` is active).
#[unsafe(no_mangle)]
pub extern "C" fn GT_SetDoBit(kind: c_short, index: c_short, value: c_short) -> c_short {
    with_board(Func::SetDoBit, |board, _, lg, _| {
        let active = value == 0;
        match kind {
            DO_SERVO_ENABLE | DO_ALARM_CLEAR => {
                let Some(a) = single(index, AXES) else {
                    return BAD_PARAMETER;
                };
                if kind == DO_SERVO_ENABLE {
                    board.servo_do[a] = active;
                } else {
                    board.alarm_clear_do[a] = active;
                }
            }
            DO_GENERAL => {
                let Some(i) = single(index, GENERAL_OUTPUTS) else {
                    return BAD_PARAMETER;
                };
                board.general_do = (board.general_do & !(1 << i)) | (u16::from(active) << i);
            }
            _ => return BAD_PARAMETER,
        }
        log(lg, format_args!("GT_SetDoBit {kind} {index} {value}"));
        OK
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_stay_in_range() {
        assert_eq!(indices(1, 1, 8), Some(0..1));
        assert_eq!(indices(7, 2, 8), Some(6..8));
        assert_eq!(indices(8, 2, 8), None);
        assert_eq!(indices(0, 1, 8), None);
        assert_eq!(indices(-1, 1, 8), None);
        assert_eq!(indices(1, 0, 8), None);
        assert_eq!(indices(1, -3, 8), None);
        assert_eq!(single(4, AXES), Some(3));
        assert_eq!(single(5, AXES), None);
    }
}
