//! The Googol Technology GTS-400-PV(G)-PCI motion board, as crane-rt uses it: the
//! vendor library loaded at run time from a configured path, every symbol resolved at
//! start-up (a missing one is named and refuses the start), and every call's return code
//! a typed error with its meaning (docs/rig.md).
//!
//! The C interface as the public headers show it (verify against the header shipped
//! with the board's SDK): every function returns `short`, 0 on success; Linux builds
//! declare them `extern "C"`; indices of axes, encoders and DACs start at 1; `long` is C's
//! `long` (8 bytes on 64-bit Linux), so the binding uses `c_long`/`c_ulong`, never `i32`.
//!
//! Debian's unrelated GNU Triangulated Surface library is also called `libgts.so`:
//! [`Gts::load`] checks that `GT_Open` and every other symbol exist, so loading the
//! wrong one is a clear error, not a crash. It takes a path, or a bare file name looked
//! up beside the running executable first, then by the dynamic loader ([`locate`]); a
//! library found nowhere is named with every place looked at.
//!
//! The functions the driver uses are listed once, in [`symbols`], with their C
//! declarations and Rust signatures.
//!
//! The project builds and its tests run without the board: `crates/gts-fake` exports the
//! same symbols (a test fixture whose "hardware" is the plant model), checked against
//! that same list.

// Calling into a C library through function pointers is unsafe by nature; it is
// confined to this crate, each call with its safety argument.
#![allow(unsafe_code)]

use std::ffi::CString;
use std::os::raw::{c_long, c_short, c_ulong};
use std::path::{Path, PathBuf};

pub mod locate;
pub mod symbols;
pub use symbols::{Functions, Symbol};

/// Bits of the axis status word (`GT_GetSts`).
pub mod status {
    /// The servo drive reports an alarm.
    pub const DRIVE_ALARM: i64 = 1 << 1;
    /// Following error beyond its limit.
    pub const FOLLOWING_ERROR: i64 = 1 << 4;
    /// Positive limit switch.
    pub const LIMIT_POSITIVE: i64 = 1 << 5;
    /// Negative limit switch.
    pub const LIMIT_NEGATIVE: i64 = 1 << 6;
    /// The IO e-stop input.
    pub const ESTOP: i64 = 1 << 8;
    /// The motor (servo) is enabled.
    pub const ENABLED: i64 = 1 << 9;
}

/// `GT_GetDi` input types.
pub mod di {
    /// Positive limit switches (bit `axis - 1`).
    pub const LIMIT_POSITIVE: i16 = 0;
    /// Negative limit switches.
    pub const LIMIT_NEGATIVE: i16 = 1;
    /// Drive alarms.
    pub const ALARM: i16 = 2;
    /// Home switches.
    pub const HOME: i16 = 3;
    /// General-purpose inputs.
    pub const GENERAL: i16 = 4;
}

/// `GT_SetDoBit` output types (outputs are active-low in the vendor's examples).
pub mod dout {
    /// Servo enable.
    pub const SERVO_ENABLE: i16 = 10;
    /// Alarm clear.
    pub const ALARM_CLEAR: i16 = 11;
    /// General-purpose outputs (a brake, for instance).
    pub const GENERAL: i16 = 12;
}

/// The full scale of the DAC: -32768..=32767 is -10..=+10 V.
pub const DAC_VOLTS_FULL_SCALE: f64 = 10.0;

/// The meaning of a vendor return code, as the newer headers document them.
pub fn meaning(code: i16) -> &'static str {
    match code {
        0 => "success",
        1 => "execute failed",
        7 => "bad parameter",
        -6 => "open or close failed (is the board open, and the driver loaded?)",
        -7 => "DSP busy",
        -8 => "multi-thread lock busy (retryable)",
        -10 => "PCIe communication failed",
        _ => "unknown code (not in the public headers)",
    }
}

/// What can go wrong with the board.
#[derive(Debug, thiserror::Error)]
pub enum GtsError {
    /// The library could not be loaded at all.
    #[error(
        "{}{}: cannot load the GTS-400 vendor library: {reason}",
        path.display(),
        relative_to.as_ref().map(|d| format!(" (in {})", d.display())).unwrap_or_default()
    )]
    Load {
        /// The configured path.
        path: PathBuf,
        /// The working directory a relative `path` was taken from.
        relative_to: Option<PathBuf>,
        /// The loader's words.
        reason: String,
    },
    /// A bare library name found nowhere ([`locate::places`]).
    #[error(
        "{name}: the GTS-400 vendor library is not there; looked for {}; set gts400.library \
         to its path, or put it beside the binaries",
        looked.join(", then ")
    )]
    NotFound {
        /// The configured name.
        name: PathBuf,
        /// Each place looked at, with what the loader said there.
        looked: Vec<String>,
    },
    /// The library lacks a function the driver needs: not the vendor's library, or a
    /// version without it.
    #[error(
        "{path} has no {symbol}: not the GTS-400 vendor library (Debian's libgts.so is the \
         unrelated GNU Triangulated Surface library), or a version without it; set \
         gts400.library to the vendor's libgts.so"
    )]
    MissingSymbol {
        /// The configured path.
        path: PathBuf,
        /// The missing function.
        symbol: &'static str,
    },
    /// A call returned an error code.
    #[error("{call} returned {code}: {}", meaning(*code))]
    Call {
        /// The function.
        call: &'static str,
        /// Its return code.
        code: i16,
    },
    /// An argument the binding refuses before calling (the value and what is allowed).
    #[error("{call}: {what}")]
    Argument {
        /// The function.
        call: &'static str,
        /// What is wrong.
        what: String,
    },
}

impl GtsError {
    /// A busy board (-7 DSP busy, -8 lock busy): the call may be retried.
    pub fn retryable(&self) -> bool {
        matches!(self, GtsError::Call { code: -7 | -8, .. })
    }

    /// The return code, for a failed call.
    pub fn code(&self) -> Option<i16> {
        match self {
            GtsError::Call { code, .. } => Some(*code),
            _ => None,
        }
    }
}

// The binding is for 64-bit Linux, where C's `long` is 64 bits (the vendor's header
// uses `long` for status words and encoder positions).
const _: () = assert!(size_of::<c_long>() == 8 && size_of::<c_ulong>() == 8);

/// Every function the driver uses, resolved at start-up (the names of [`Symbol::ALL`]).
pub const SYMBOLS: [&str; Symbol::COUNT] = Symbol::NAMES;

/// The loaded vendor library with every function resolved.
pub struct Gts {
    path: PathBuf,
    fns: Functions,
    // Last: the function pointers above are valid only while the library is loaded.
    _library: libloading::Library,
}

impl std::fmt::Debug for Gts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gts").field("path", &self.path).finish()
    }
}

fn check(call: Symbol, code: c_short) -> Result<(), GtsError> {
    if code == 0 {
        Ok(())
    } else {
        Err(GtsError::Call {
            call: call.name(),
            code,
        })
    }
}

fn count(call: Symbol, n: usize) -> Result<c_short, GtsError> {
    match c_short::try_from(n) {
        Ok(c) if c >= 1 => Ok(c),
        _ => Err(GtsError::Argument {
            call: call.name(),
            what: format!("count {n} is not allowed: 1..=32767"),
        }),
    }
}

impl Gts {
    /// Load the vendor library `configured` (a path, or a bare name looked up beside the
    /// running executable, then by the dynamic loader: [`locate`]) and resolve every
    /// function in [`Symbol::ALL`].
    pub fn load(configured: &Path) -> Result<Gts, GtsError> {
        let places = locate::places(configured, locate::exe_dir().as_deref());
        let mut looked = Vec::new();
        for place in &places {
            match place {
                locate::Place::File(path) if places.len() == 1 || path.exists() => {
                    let library = open(path).map_err(|reason| GtsError::Load {
                        path: path.clone(),
                        relative_to: path
                            .is_relative()
                            .then(|| std::env::current_dir().ok())
                            .flatten(),
                        reason,
                    })?;
                    return Gts::resolve(library, path.clone());
                }
                locate::Place::File(_) => looked.push(format!("{place} (no such file)")),
                locate::Place::Loader(name) => match open(name) {
                    Ok(library) => return Gts::resolve(library, name.clone()),
                    Err(reason) => looked.push(format!("{place} ({reason})")),
                },
            }
        }
        Err(GtsError::NotFound {
            name: configured.to_path_buf(),
            looked,
        })
    }

    /// Every function of `library` (loaded from `path`) resolved.
    fn resolve(library: libloading::Library, path: PathBuf) -> Result<Gts, GtsError> {
        // SAFETY: the library at the configured path is the vendor's, whose header
        // gives each function the type `Functions` has for it; the pointers are used
        // only while `library` is alive (it is kept in the same `Gts`).
        match unsafe { Functions::resolve(&library) } {
            Ok(fns) => Ok(Gts {
                path,
                fns,
                _library: library,
            }),
            Err(symbol) => Err(GtsError::MissingSymbol {
                path,
                symbol: symbol.name(),
            }),
        }
    }

    /// The library's path (as found; a bare name if the dynamic loader found it).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `GT_Open(channel, param)`; usually `(0, 1)`.
    pub fn open(&self, channel: i16, param: i16) -> Result<(), GtsError> {
        // SAFETY: plain values in, a code out.
        check(Symbol::Open, unsafe { (self.fns.open)(channel, param) })
    }

    /// `GT_Close()`.
    pub fn close(&self) -> Result<(), GtsError> {
        // SAFETY: no arguments.
        check(Symbol::Close, unsafe { (self.fns.close)() })
    }

    /// `GT_Reset()`.
    pub fn reset(&self) -> Result<(), GtsError> {
        // SAFETY: no arguments.
        check(Symbol::Reset, unsafe { (self.fns.reset)() })
    }

    /// `GT_LoadConfig(file)`: the board configuration written by the vendor's tool.
    pub fn load_config(&self, file: &Path) -> Result<(), GtsError> {
        let c =
            CString::new(file.as_os_str().as_encoded_bytes()).map_err(|_| GtsError::Argument {
                call: Symbol::LoadConfig.name(),
                what: format!("{} contains a NUL byte", file.display()),
            })?;
        let raw = c.into_raw();
        // SAFETY: `raw` is a NUL-terminated string owned here for the call; the header
        // declares `char *` but the library only reads it.
        let code = unsafe { (self.fns.load_config)(raw) };
        // SAFETY: `raw` came from `CString::into_raw` above and is reclaimed once.
        drop(unsafe { CString::from_raw(raw) });
        check(Symbol::LoadConfig, code)
    }

    /// `GT_ClrSts(axis, count)`.
    pub fn clr_sts(&self, axis: i16, count: i16) -> Result<(), GtsError> {
        // SAFETY: plain values.
        check(Symbol::ClrSts, unsafe { (self.fns.clr_sts)(axis, count) })
    }

    /// `GT_AxisOn(axis)`: servo on.
    pub fn axis_on(&self, axis: i16) -> Result<(), GtsError> {
        // SAFETY: plain values.
        check(Symbol::AxisOn, unsafe { (self.fns.axis_on)(axis) })
    }

    /// `GT_AxisOff(axis)`: servo off.
    pub fn axis_off(&self, axis: i16) -> Result<(), GtsError> {
        // SAFETY: plain values.
        check(Symbol::AxisOff, unsafe { (self.fns.axis_off)(axis) })
    }

    /// `GT_GetEncPos(first, out, out.len(), &clock)`: counts of `out.len()` encoders
    /// from `first`, and the board's clock.
    pub fn enc_pos(&self, first: i16, out: &mut [f64]) -> Result<u64, GtsError> {
        let n = count(Symbol::GetEncPos, out.len())?;
        let mut clock: c_ulong = 0;
        // SAFETY: `out` holds `n` doubles and `clock` one unsigned long, both writable
        // for the call.
        check(Symbol::GetEncPos, unsafe {
            (self.fns.get_enc_pos)(first, out.as_mut_ptr(), n, &mut clock)
        })?;
        Ok(clock)
    }

    /// `GT_GetEncVel(first, out, out.len(), &clock)`: counts per millisecond.
    pub fn enc_vel(&self, first: i16, out: &mut [f64]) -> Result<u64, GtsError> {
        let n = count(Symbol::GetEncVel, out.len())?;
        let mut clock: c_ulong = 0;
        // SAFETY: as in `enc_pos`.
        check(Symbol::GetEncVel, unsafe {
            (self.fns.get_enc_vel)(first, out.as_mut_ptr(), n, &mut clock)
        })?;
        Ok(clock)
    }

    /// `GT_SetEncPos(encoder, value)`.
    pub fn set_enc_pos(&self, encoder: i16, value: i64) -> Result<(), GtsError> {
        // SAFETY: plain values (`c_long` is 64 bits on the 64-bit Linux we build for).
        check(Symbol::SetEncPos, unsafe {
            (self.fns.set_enc_pos)(encoder, value)
        })
    }

    /// `GT_ZeroPos(axis, count)`.
    pub fn zero_pos(&self, axis: i16, count: i16) -> Result<(), GtsError> {
        // SAFETY: plain values.
        check(Symbol::ZeroPos, unsafe { (self.fns.zero_pos)(axis, count) })
    }

    /// `GT_SetDac(first, values, values.len())`.
    pub fn set_dac(&self, first: i16, values: &[i16]) -> Result<(), GtsError> {
        let n = count(Symbol::SetDac, values.len())?;
        let mut buf = [0 as c_short; 8];
        let Some(dst) = buf.get_mut(..values.len()) else {
            return Err(GtsError::Argument {
                call: Symbol::SetDac.name(),
                what: format!("{} DACs at once is not allowed: 1..=8", values.len()),
            });
        };
        dst.copy_from_slice(values);
        // SAFETY: `buf` holds at least `n` shorts; the header declares `short *` but
        // the library only reads them.
        check(Symbol::SetDac, unsafe {
            (self.fns.set_dac)(first, buf.as_mut_ptr(), n)
        })
    }

    /// `GT_GetSts(first, out, out.len(), &clock)`: status words ([`status`]).
    pub fn sts(&self, first: i16, out: &mut [i64]) -> Result<u64, GtsError> {
        let n = count(Symbol::GetSts, out.len())?;
        let mut buf = [0 as c_long; 8];
        let Some(dst) = buf.get_mut(..out.len()) else {
            return Err(GtsError::Argument {
                call: Symbol::GetSts.name(),
                what: format!("{} axes at once is not allowed: 1..=8", out.len()),
            });
        };
        let mut clock: c_ulong = 0;
        // SAFETY: `dst` holds `n` longs and `clock` one unsigned long, writable.
        check(Symbol::GetSts, unsafe {
            (self.fns.get_sts)(first, dst.as_mut_ptr(), n, &mut clock)
        })?;
        for (o, v) in out.iter_mut().zip(dst.iter()) {
            *o = *v;
        }
        Ok(clock)
    }

    /// `GT_Stop(mask, option)`: stop the axes in `mask` (bit `axis - 1`); `emergency`
    /// sets the option bits of the same axes.
    pub fn stop(&self, mask: i64, emergency: bool) -> Result<(), GtsError> {
        let option = if emergency { mask } else { 0 };
        // SAFETY: plain values.
        check(Symbol::Stop, unsafe { (self.fns.stop)(mask, option) })
    }

    /// `GT_GetDi(kind, &value)` ([`di`]): one bit per axis or input.
    pub fn di(&self, kind: i16) -> Result<i64, GtsError> {
        let mut value: c_long = 0;
        // SAFETY: `value` is one writable long.
        check(Symbol::GetDi, unsafe {
            (self.fns.get_di)(kind, &mut value)
        })?;
        Ok(value)
    }

    /// `GT_SetDoBit(kind, index, value)` ([`dout`]).
    pub fn set_do_bit(&self, kind: i16, index: i16, value: i16) -> Result<(), GtsError> {
        // SAFETY: plain values.
        check(Symbol::SetDoBit, unsafe {
            (self.fns.set_do_bit)(kind, index, value)
        })
    }
}

/// Load the library at `path` (a bare name: the dynamic loader's search), the loader's
/// words if it cannot.
fn open(path: &Path) -> Result<libloading::Library, String> {
    // SAFETY: loading runs the library's initialisers; the path is the one the operator
    // configured for the vendor library, which is what this crate is for.
    unsafe { libloading::Library::new(path) }.map_err(|e| e.to_string())
}

/// The DAC value for `volts`, clamped to the DAC's range (NaN gives 0).
pub fn dac_value(volts: f64) -> i16 {
    if !volts.is_finite() {
        return 0;
    }
    let v = (volts / DAC_VOLTS_FULL_SCALE * 32768.0).round();
    v.clamp(-32768.0, 32767.0) as i16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_documented_code_has_its_meaning() {
        for (code, words) in [
            (1, "execute failed"),
            (7, "bad parameter"),
            (-6, "open or close failed"),
            (-7, "DSP busy"),
            (-8, "multi-thread lock busy"),
            (-10, "PCIe communication failed"),
        ] {
            assert!(meaning(code).starts_with(words), "{code}");
            let e = GtsError::Call {
                call: Symbol::GetSts.name(),
                code,
            };
            assert!(
                e.to_string()
                    .contains(&format!("GT_GetSts returned {code}: {words}"))
            );
            assert_eq!(e.retryable(), code == -7 || code == -8);
        }
        assert!(meaning(42).contains("unknown"));
    }

    #[test]
    fn volts_become_dac_values_clamped() {
        assert_eq!(dac_value(0.0), 0);
        assert_eq!(dac_value(10.0), 32767);
        assert_eq!(dac_value(-10.0), -32768);
        assert_eq!(dac_value(5.0), 16384);
        assert_eq!(dac_value(99.0), 32767);
        assert_eq!(dac_value(f64::NAN), 0);
        assert_eq!(dac_value(f64::NEG_INFINITY), 0);
    }

    #[test]
    fn a_missing_library_is_named() {
        let e = Gts::load(Path::new("/nonexistent/libgts.so")).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("/nonexistent/libgts.so"), "{text}");
        assert!(text.contains("cannot load"), "{text}");
        // A relative path names the directory it is relative to.
        let e = Gts::load(Path::new("nowhere/libgts.so")).unwrap_err();
        let cwd = std::env::current_dir().unwrap();
        let text = e.to_string();
        assert!(
            text.contains(&format!("nowhere/libgts.so (in {})", cwd.display())),
            "{text}"
        );
    }

    #[test]
    fn a_bare_name_found_nowhere_names_every_place_looked_at() {
        let e = Gts::load(Path::new("libcrane_no_such_board.so")).unwrap_err();
        let beside = locate::exe_dir().unwrap().join("libcrane_no_such_board.so");
        let text = e.to_string();
        assert!(matches!(e, GtsError::NotFound { .. }), "{e:?}");
        assert!(
            text.starts_with("libcrane_no_such_board.so: the GTS-400 vendor library is not there"),
            "{text}"
        );
        assert!(
            text.contains(&format!("{} (no such file)", beside.display())),
            "{text}"
        );
        assert!(text.contains(locate::LOADER_SEARCH), "{text}");
        assert!(text.contains("put it beside the binaries"), "{text}");
    }
}
