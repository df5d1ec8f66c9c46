//! Device faults: what kind a device error is, and how many the I/O loop rides out.
//!
//! A device error is *retryable* when the same access may well succeed on the next
//! tick (the GTS-400's "busy" and "multi-thread lock busy" return codes), and *fatal*
//! otherwise (the board is gone, a call is refused, the library is broken). The I/O
//! loop ([`crate::io`]) rides out a retryable error: that tick publishes no sample if
//! the read failed, puts out zero force, and is counted; the next tick tries again.
//! Only [`MAX_RETRYABLE_IN_A_ROW`] ticks in a row may fail that way: a device that
//! keeps failing is treated as failed. A fatal error, or one retryable error too many,
//! ends the loop through its safe path (the device's safe state), as every error did
//! before the kinds were told apart.

/// What a device error means for the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The access may succeed if tried again on the next tick.
    Retryable,
    /// The device cannot go on.
    Fatal,
}

impl std::fmt::Display for FaultKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FaultKind::Retryable => "retryable",
            FaultKind::Fatal => "fatal",
        })
    }
}

/// The kind of a device error: implemented by every [`crate::IoDevice::Error`].
pub trait DeviceFault {
    /// Whether trying again on the next tick may succeed.
    fn kind(&self) -> FaultKind;
}

/// Ticks in a row on which the I/O loop rides out a retryable device error; the next
/// one ends the loop. Three ticks (3 ms at 1 kHz) of zero force are within what the
/// fail-safe rules allow a stalled controller anyway, and a board that is busy for
/// longer than that is not answering.
pub const MAX_RETRYABLE_IN_A_ROW: u32 = 3;

/// What the loop does about one device error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ruling {
    /// Ride it out: zero force this tick, try again on the next.
    RideOut,
    /// A fatal error: stop.
    Fatal,
    /// Retryable, but on the tick after [`MAX_RETRYABLE_IN_A_ROW`] failed ones: stop.
    TooMany {
        /// Ticks in a row with a retryable error, this one included.
        in_a_row: u32,
    },
}

/// The I/O loop's count of retryable device errors, pure: a tick with any number of
/// them counts once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RetryBudget {
    in_a_row: u32,
    total: u64,
    this_tick: bool,
}

impl RetryBudget {
    /// Rule on an error of `kind` in the current tick.
    pub fn rule(&mut self, kind: FaultKind) -> Ruling {
        if kind == FaultKind::Fatal {
            return Ruling::Fatal;
        }
        if !self.this_tick {
            self.this_tick = true;
            self.in_a_row += 1;
            self.total += 1;
        }
        if self.in_a_row > MAX_RETRYABLE_IN_A_ROW {
            Ruling::TooMany {
                in_a_row: self.in_a_row,
            }
        } else {
            Ruling::RideOut
        }
    }

    /// The tick is over: one without an error ends a run of failed ones.
    pub fn end_tick(&mut self) {
        if !self.this_tick {
            self.in_a_row = 0;
        }
        self.this_tick = false;
    }

    /// Ticks that rode out a retryable error, in all.
    pub fn total(&self) -> u64 {
        self.total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retryable_errors_are_ridden_out_up_to_the_limit_in_a_row() {
        let mut b = RetryBudget::default();
        for _ in 0..MAX_RETRYABLE_IN_A_ROW {
            assert_eq!(b.rule(FaultKind::Retryable), Ruling::RideOut);
            assert_eq!(
                b.rule(FaultKind::Retryable),
                Ruling::RideOut,
                "a second error in the same tick counts as the same tick"
            );
            b.end_tick();
        }
        assert_eq!(
            b.rule(FaultKind::Retryable),
            Ruling::TooMany {
                in_a_row: MAX_RETRYABLE_IN_A_ROW + 1
            }
        );
        assert_eq!(b.total(), u64::from(MAX_RETRYABLE_IN_A_ROW) + 1);
    }

    #[test]
    fn a_good_tick_ends_the_run_and_a_fatal_error_stops_at_once() {
        let mut b = RetryBudget::default();
        for _ in 0..10 {
            assert_eq!(b.rule(FaultKind::Retryable), Ruling::RideOut);
            b.end_tick();
            b.end_tick(); // a tick without an error
        }
        assert_eq!(b.total(), 10);
        assert_eq!(b.rule(FaultKind::Fatal), Ruling::Fatal);
        assert_eq!(RetryBudget::default().rule(FaultKind::Fatal), Ruling::Fatal);
    }
}
