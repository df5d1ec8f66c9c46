//! CLOCK_MONOTONIC in integer nanoseconds, and an absolute sleep on it.
//!
//! Everything in this crate counts time as `u64` nanoseconds of `CLOCK_MONOTONIC`:
//! it never jumps (NTP slews it, never steps it), it is what `clock_nanosleep` sleeps
//! against, and `u64` nanoseconds last 584 years from boot, so the arithmetic needs
//! no floating point and no `Duration` conversions in the tick path.

use nix::errno::Errno;
use nix::sys::time::TimeSpec;
use nix::time::{ClockId, ClockNanosleepFlags, clock_gettime, clock_nanosleep};

const NS_PER_S: u64 = 1_000_000_000;

/// `CLOCK_MONOTONIC` now, in nanoseconds since an arbitrary origin (boot on Linux).
///
/// One `clock_gettime` through the vDSO: no system call, no allocation.
///
/// # Panics
///
/// If `clock_gettime(CLOCK_MONOTONIC)` fails, which Linux never does.
pub fn monotonic_ns() -> u64 {
    let ts = clock_gettime(ClockId::CLOCK_MONOTONIC)
        .expect("clock_gettime(CLOCK_MONOTONIC) cannot fail on Linux");
    timespec_to_ns(&ts)
}

/// Sleeps until `CLOCK_MONOTONIC` reaches `deadline_ns`.
///
/// `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`: the deadline is absolute, so a
/// signal that interrupts the sleep (`EINTR`) is answered by sleeping again to the same
/// deadline, and the wake-up never drifts by the time spent between computing and
/// requesting the sleep. Never returns before the deadline; returns at once if the
/// deadline has already passed.
///
/// # Panics
///
/// If the kernel rejects the request with anything but `EINTR` (`EINVAL` would mean
/// a malformed `timespec`, which the conversion here cannot produce).
pub fn sleep_until_ns(deadline_ns: u64) {
    let request = ns_to_timespec(deadline_ns);
    loop {
        match clock_nanosleep(
            ClockId::CLOCK_MONOTONIC,
            ClockNanosleepFlags::TIMER_ABSTIME,
            &request,
        ) {
            Ok(_) => return,
            Err(Errno::EINTR) => continue,
            Err(e) => panic!("clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) failed: {e}"),
        }
    }
}

fn timespec_to_ns(ts: &TimeSpec) -> u64 {
    // CLOCK_MONOTONIC is never negative.
    let s = u64::try_from(ts.tv_sec()).unwrap_or(0);
    let ns = u64::try_from(ts.tv_nsec()).unwrap_or(0);
    s.saturating_mul(NS_PER_S).saturating_add(ns)
}

/// A `timespec` for `ns` nanoseconds: `tv_nsec` always in `0..1e9`.
fn ns_to_timespec(ns: u64) -> TimeSpec {
    let secs = i64::try_from(ns / NS_PER_S).unwrap_or(i64::MAX);
    // < 1e9, fits every `c_long`.
    let nanos = (ns % NS_PER_S) as i64;
    TimeSpec::new(secs, nanos as _)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_never_goes_back() {
        let mut last = monotonic_ns();
        for _ in 0..1000 {
            let now = monotonic_ns();
            assert!(now >= last);
            last = now;
        }
    }

    #[test]
    fn timespec_round_trip() {
        for ns in [0, 1, 999_999_999, 1_000_000_000, 1_234_567_890_123] {
            assert_eq!(timespec_to_ns(&ns_to_timespec(ns)), ns);
        }
    }

    #[test]
    fn sleep_until_never_returns_early() {
        let deadline = monotonic_ns() + 2_000_000;
        sleep_until_ns(deadline);
        assert!(monotonic_ns() >= deadline);
    }

    #[test]
    fn sleep_until_past_deadline_returns() {
        sleep_until_ns(0);
        sleep_until_ns(monotonic_ns().saturating_sub(1_000_000));
    }
}
