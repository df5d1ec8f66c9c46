//! The device as the I/O loop drives it: its errors ruled on by kind
//! ([`crate::fault`]), and whether it is in its safe state.
//!
//! A retryable error is ridden out where it happens: zero force goes out for the
//! tick (a second error while putting it out counts as the same tick), and the caller
//! learns that the tick's read or output did not happen. A fatal error, or a retryable
//! one on one tick too many, is returned as the [`NodeError`] that ends the loop.

use crate::device::{IoDevice, Reading};
use crate::error::NodeError;
use crate::fault::{DeviceFault, RetryBudget, Ruling};

/// The device, its safe state, and the retry budget of its errors.
pub(crate) struct Hardware<'d, D: IoDevice> {
    device: &'d mut D,
    budget: RetryBudget,
    /// Whether the device is in its safe state (it starts in it).
    safe: bool,
}

impl<'d, D: IoDevice> Hardware<'d, D> {
    pub(crate) fn new(device: &'d mut D) -> Self {
        Hardware {
            device,
            budget: RetryBudget::default(),
            // The device starts in its safe state: the first armed verdict enables it.
            safe: true,
        }
    }

    /// Whether the device is in its safe state.
    pub(crate) fn safe(&self) -> bool {
        self.safe
    }

    /// Ticks that rode out a retryable error.
    pub(crate) fn retries(&self) -> u64 {
        self.budget.total()
    }

    /// Read the sensors; `None` if a retryable error was ridden out (zero force is out).
    #[inline]
    pub(crate) fn read(&mut self) -> Result<Option<Reading>, NodeError> {
        match self.device.read() {
            Ok(r) => Ok(Some(r)),
            Err(e) => {
                self.ride_out(e)?;
                self.zero()?;
                Ok(None)
            }
        }
    }

    /// Enter (`safe`) or leave the safe state if the device is not there yet, then put
    /// out `force_n`. `false` if a retryable error was ridden out on the way: zero force
    /// is out then, and a failed change of state is tried again next tick.
    #[inline]
    pub(crate) fn output(&mut self, safe: bool, force_n: f64) -> Result<bool, NodeError> {
        if safe != self.safe {
            let changed = if safe {
                self.device.safe_state()
            } else {
                self.device.enable()
            };
            match changed {
                Ok(()) => self.safe = safe,
                Err(e) => {
                    self.ride_out(e)?;
                    self.zero()?;
                    return Ok(false);
                }
            }
        }
        match self.device.apply(force_n) {
            Ok(()) => Ok(true),
            Err(e) => {
                self.ride_out(e)?;
                self.zero()?;
                Ok(false)
            }
        }
    }

    /// The tick is over (see [`RetryBudget::end_tick`]).
    #[inline]
    pub(crate) fn end_tick(&mut self) {
        self.budget.end_tick();
    }

    /// Zero force after a ridden-out error; a retryable error here is the same tick's.
    fn zero(&mut self) -> Result<(), NodeError> {
        match self.device.apply(0.0) {
            Ok(()) => Ok(()),
            Err(e) => self.ride_out(e),
        }
    }

    /// `Ok` if the loop rides `e` out; the error that ends it if not (only then is it
    /// boxed: the ridden-out path allocates nothing).
    fn ride_out(&mut self, e: D::Error) -> Result<(), NodeError> {
        match self.budget.rule(e.kind()) {
            Ruling::RideOut => Ok(()),
            Ruling::Fatal => Err(NodeError::device(e)),
            Ruling::TooMany { in_a_row } => Err(NodeError::DeviceRetries {
                in_a_row,
                last: Box::new(e),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fault::{FaultKind, MAX_RETRYABLE_IN_A_ROW};
    use std::collections::VecDeque;

    #[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
    #[error("{0} board error")]
    struct FakeError(FaultKind);

    impl DeviceFault for FakeError {
        fn kind(&self) -> FaultKind {
            self.0
        }
    }

    /// A device whose accesses fail as scripted (in call order; then all succeed), and
    /// which remembers what it was asked.
    struct Fake {
        failures: VecDeque<Option<FaultKind>>,
        forces: Vec<f64>,
        enabled: bool,
    }

    impl Fake {
        fn failing(failures: impl IntoIterator<Item = Option<FaultKind>>) -> Self {
            Fake {
                failures: failures.into_iter().collect(),
                forces: Vec::new(),
                enabled: false,
            }
        }

        fn next(&mut self) -> Result<(), FakeError> {
            match self.failures.pop_front().flatten() {
                Some(kind) => Err(FakeError(kind)),
                None => Ok(()),
            }
        }
    }

    impl IoDevice for Fake {
        type Error = FakeError;
        fn read(&mut self) -> Result<Reading, FakeError> {
            self.next()?;
            Ok(Reading {
                measurement: crane_sensing::Measurement {
                    position_counts: 0,
                    angle_counts: 0,
                    estimate: crane_plant::State::REST,
                },
                truth: None,
                flags: 0,
            })
        }
        fn apply(&mut self, force_n: f64) -> Result<(), FakeError> {
            self.next()?;
            self.forces.push(force_n);
            Ok(())
        }
        fn safe_state(&mut self) -> Result<(), FakeError> {
            self.next()?;
            self.enabled = false;
            Ok(())
        }
        fn enable(&mut self) -> Result<(), FakeError> {
            self.next()?;
            self.enabled = true;
            Ok(())
        }
        fn process_kind(&self) -> crane_ipc::ProcessKind {
            crane_ipc::ProcessKind::Gts400
        }
    }

    const OK: Option<FaultKind> = None;
    const RETRY: Option<FaultKind> = Some(FaultKind::Retryable);
    const FATAL: Option<FaultKind> = Some(FaultKind::Fatal);

    /// One tick as the loop runs it: read, then (if read) the output.
    fn tick(hw: &mut Hardware<'_, Fake>, force_n: f64) -> Result<bool, NodeError> {
        let out = match hw.read()? {
            Some(_) => hw.output(false, force_n)?,
            None => false,
        };
        hw.end_tick();
        Ok(out)
    }

    #[test]
    fn a_retryable_error_holds_zero_force_for_its_tick_and_a_fatal_one_stops() {
        // Tick 0: the read fails (zero goes out); tick 1: enable fails (zero goes
        // out); tick 2: the force fails and so does the zero after it; tick 3: all
        // well; tick 4: a fatal read.
        let mut fake = Fake::failing([
            RETRY, OK, OK, RETRY, OK, OK, OK, RETRY, RETRY, OK, OK, FATAL,
        ]);
        let mut hw = Hardware::new(&mut fake);
        assert!(!tick(&mut hw, 5.0).unwrap(), "tick 0");
        assert!(hw.safe(), "still safe");
        assert!(!tick(&mut hw, 5.0).unwrap(), "tick 1");
        assert!(hw.safe(), "the failed enable is tried again");
        assert!(!tick(&mut hw, 5.0).unwrap(), "tick 2");
        assert!(!hw.safe());
        assert!(tick(&mut hw, 5.0).unwrap(), "tick 3");
        assert_eq!(hw.retries(), 3);
        let e = tick(&mut hw, 5.0).unwrap_err();
        assert!(
            matches!(
                e,
                NodeError::Device {
                    kind: FaultKind::Fatal,
                    ..
                }
            ),
            "{e:?}"
        );
        let source = std::error::Error::source(&e).unwrap();
        assert_eq!(source.to_string(), "fatal board error");
        assert_eq!(hw.retries(), 3);
        assert!(fake.enabled);
        assert_eq!(fake.forces, [0.0, 0.0, 5.0]);
    }

    #[test]
    fn retryable_errors_on_too_many_ticks_in_a_row_stop() {
        let mut fake = Fake::failing(std::iter::repeat_n(
            RETRY,
            2 * MAX_RETRYABLE_IN_A_ROW as usize + 2,
        ));
        let mut hw = Hardware::new(&mut fake);
        for _ in 0..MAX_RETRYABLE_IN_A_ROW {
            assert!(!tick(&mut hw, 5.0).unwrap());
        }
        match tick(&mut hw, 5.0) {
            Err(NodeError::DeviceRetries { in_a_row, last }) => {
                assert_eq!(in_a_row, MAX_RETRYABLE_IN_A_ROW + 1);
                assert_eq!(last.to_string(), "retryable board error");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(hw.retries(), u64::from(MAX_RETRYABLE_IN_A_ROW) + 1);
        assert!(fake.forces.is_empty(), "no force went out, not even zero");
    }
}
