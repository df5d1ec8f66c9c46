//! Allowed ranges of real values, and those several tables share.

use crate::echo::bound;
use std::fmt;

/// An interval, open or closed at each end. `contains` is written as "inside", so a
/// NaN is never contained.
#[derive(Clone, Copy)]
pub(crate) struct Range {
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
}

/// `lo <= value <= hi`.
pub(crate) const fn closed(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: false,
        hi,
        hi_open: false,
    }
}

/// `lo < value <= hi`.
pub(crate) const fn open_closed(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: true,
        hi,
        hi_open: false,
    }
}

/// `lo < value < hi`.
pub(crate) const fn open(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: true,
        hi,
        hi_open: true,
    }
}

impl Range {
    /// `v` is inside (never for NaN).
    pub(crate) fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        above && below
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let lo = if self.lo_open { "<" } else { "<=" };
        let hi = if self.hi_open { "<" } else { "<=" };
        write!(
            f,
            "{} {lo} value {hi} {} (finite)",
            bound(self.lo),
            bound(self.hi)
        )
    }
}

// Ranges: wide enough for any lab or industrial crane, narrow enough to catch a unit
// error (grams for kilograms, degrees for radians) or a missing minus sign. Only those
// used by more than one table are here; the others sit beside their table's checker.

/// A trolley position (initial, target, rail ends, limit switches), m.
pub(crate) const POSITION: Range = closed(-1.0e3, 1.0e3);
/// An angular rate (initial, a kick), rad/s.
pub(crate) const RATE: Range = closed(-100.0, 100.0);
/// A force limit (the actuator's, the planner's), N.
pub(crate) const MAX_FORCE: Range = open_closed(0.0, 1.0e5);
/// A diagonal entry of an LQR state weight `Q`.
pub(crate) const WEIGHT: Range = closed(0.0, 1.0e9);
/// An LQR input weight `R`.
pub(crate) const R_WEIGHT: Range = open_closed(0.0, 1.0e9);
