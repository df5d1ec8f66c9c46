//! Timing histograms that are allocated once and recorded into without allocating.
//!
//! A tick thread must not call the allocator: `malloc` takes locks, may `mmap`, and
//! page-faults on fresh memory, each an unbounded delay. [`LatencyHistogram`] allocates
//! its whole count array at construction (HdrHistogram, 1 ns to 10 s, 3 significant
//! figures, auto-resize off) and records with `saturating_record`, which clamps values
//! outside the range instead of growing the array. The summaries ([`Percentiles`]) are
//! for the end of a run or a periodic report from a non-real-time thread.

use std::fmt;

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// Lowest value a histogram distinguishes, ns.
pub const HISTOGRAM_LOW_NS: u64 = 1;
/// Highest value a histogram records; larger values are clamped to it, ns (10 s).
pub const HISTOGRAM_HIGH_NS: u64 = 10_000_000_000;
/// Significant decimal figures kept by a histogram.
pub const HISTOGRAM_SIGFIG: u8 = 3;

/// A pre-allocated nanosecond histogram (1 ns .. 10 s, 3 significant figures).
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    hist: Histogram<u64>,
}

impl LatencyHistogram {
    /// Allocates the whole histogram (about 200 KiB); nothing is allocated later.
    pub fn new() -> Self {
        let mut hist =
            Histogram::new_with_bounds(HISTOGRAM_LOW_NS, HISTOGRAM_HIGH_NS, HISTOGRAM_SIGFIG)
                .expect("constant histogram bounds are valid");
        // Already the default of `new_with_bounds`; the allocation-free guarantee
        // depends on it, so state it.
        hist.auto(false);
        Self { hist }
    }

    /// Records one value. Values above 10 s are recorded as 10 s. Never allocates.
    #[inline]
    pub fn record_ns(&mut self, value_ns: u64) {
        self.hist.saturating_record(value_ns);
    }

    /// Number of values recorded.
    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    /// Forgets all values, keeping the allocation.
    pub fn reset(&mut self) {
        self.hist.reset();
    }

    /// The underlying HdrHistogram, e.g. to merge histograms or export one.
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.hist
    }

    /// Count, median, tail percentiles and maximum (all 0 if nothing was recorded).
    pub fn summary(&self) -> Percentiles {
        let h = &self.hist;
        if h.is_empty() {
            return Percentiles::default();
        }
        Percentiles {
            count: h.len(),
            p50_ns: h.value_at_quantile(0.5),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
        }
    }
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

/// Summary of a [`LatencyHistogram`], to 3 significant figures.
///
/// Displays as `p50 12.3 us  p99 35.0 us  p99.9 80.1 us  max 1.20 ms  (n = 10000)`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Percentiles {
    /// Number of values.
    pub count: u64,
    /// Median, ns.
    pub p50_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// 99.9th percentile, ns.
    pub p999_ns: u64,
    /// Largest value (to the histogram's precision), ns.
    pub max_ns: u64,
}

impl fmt::Display for Percentiles {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "p50 {}  p99 {}  p99.9 {}  max {}  (n = {})",
            DisplayNs(self.p50_ns),
            DisplayNs(self.p99_ns),
            DisplayNs(self.p999_ns),
            DisplayNs(self.max_ns),
            self.count
        )
    }
}

/// Displays a nanosecond count with a unit and 3 significant figures:
/// `850 ns`, `12.3 us`, `1.20 ms`, `2.50 s`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DisplayNs(pub u64);

impl fmt::Display for DisplayNs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ns = self.0;
        if ns < 1_000 {
            return write!(f, "{ns} ns");
        }
        const UNITS: [(f64, &str); 3] = [(1e3, "us"), (1e6, "ms"), (1e9, "s")];
        let v = ns as f64;
        for (i, (scale, unit)) in UNITS.iter().enumerate() {
            let x = v / scale;
            // Move up a unit when rounding to 3 figures would print 1000.
            if x >= 999.5 && i + 1 < UNITS.len() {
                continue;
            }
            return if x < 9.995 {
                write!(f, "{x:.2} {unit}")
            } else if x < 99.95 {
                write!(f, "{x:.1} {unit}")
            } else {
                write!(f, "{x:.0} {unit}")
            };
        }
        unreachable!("the last unit always returns")
    }
}

/// The timing histograms of one real-time loop, all pre-allocated.
#[derive(Debug, Clone, Default)]
pub struct TimingStats {
    /// Wake-up lateness: [`Tick::lateness_ns`](crate::Tick::lateness_ns).
    pub lateness: LatencyHistogram,
    /// Time spent in the tick's work, from wake-up to done.
    pub compute: LatencyHistogram,
    /// End-to-end latency as the loop defines it (e.g. sample taken to command sent).
    pub latency: LatencyHistogram,
}

impl TimingStats {
    /// Allocates all histograms.
    pub fn new() -> Self {
        Self::default()
    }

    /// Summaries of all histograms.
    pub fn summary(&self) -> TimingSummary {
        TimingSummary {
            lateness: self.lateness.summary(),
            compute: self.compute.summary(),
            latency: self.latency.summary(),
        }
    }

    /// Forgets all values, keeping the allocations.
    pub fn reset(&mut self) {
        self.lateness.reset();
        self.compute.reset();
        self.latency.reset();
    }
}

/// [`TimingStats::summary`]: one [`Percentiles`] per quantity.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct TimingSummary {
    /// See [`TimingStats::lateness`].
    pub lateness: Percentiles,
    /// See [`TimingStats::compute`].
    pub compute: Percentiles,
    /// See [`TimingStats::latency`].
    pub latency: Percentiles,
}

impl fmt::Display for TimingSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "lateness  {}", self.lateness)?;
        writeln!(f, "compute   {}", self.compute)?;
        write!(f, "latency   {}", self.latency)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_ns_three_figures() {
        let cases = [
            (0, "0 ns"),
            (850, "850 ns"),
            (999, "999 ns"),
            (1_000, "1.00 us"),
            (12_340, "12.3 us"),
            (35_000, "35.0 us"),
            (80_149, "80.1 us"),
            (123_456, "123 us"),
            (999_499, "999 us"),
            (999_600, "1.00 ms"),
            (1_200_000, "1.20 ms"),
            (2_500_000_000, "2.50 s"),
            (10_000_000_000, "10.0 s"),
            (5_000_000_000_000, "5000 s"),
        ];
        for (ns, s) in cases {
            assert_eq!(DisplayNs(ns).to_string(), s, "{ns} ns");
        }
    }

    #[test]
    fn percentiles_display_format() {
        let p = Percentiles {
            count: 10_000,
            p50_ns: 12_300,
            p99_ns: 35_000,
            p999_ns: 80_100,
            max_ns: 1_200_000,
        };
        assert_eq!(
            p.to_string(),
            "p50 12.3 us  p99 35.0 us  p99.9 80.1 us  max 1.20 ms  (n = 10000)"
        );
    }

    #[test]
    fn summary_of_a_known_distribution() {
        let mut h = LatencyHistogram::new();
        assert_eq!(h.summary(), Percentiles::default());
        for v in 1..=10_000u64 {
            h.record_ns(v * 1_000);
        }
        let s = h.summary();
        assert_eq!(s.count, 10_000);
        // 3 significant figures: within 0.1 %.
        let close = |a: u64, b: u64| (a as f64 - b as f64).abs() <= b as f64 * 1e-3;
        assert!(close(s.p50_ns, 5_000_000), "{s:?}");
        assert!(close(s.p99_ns, 9_900_000), "{s:?}");
        assert!(close(s.p999_ns, 9_990_000), "{s:?}");
        assert!(close(s.max_ns, 10_000_000), "{s:?}");
    }

    #[test]
    fn out_of_range_values_are_clamped_not_grown() {
        let mut h = LatencyHistogram::new();
        let before = h.histogram().distinct_values();
        h.record_ns(0);
        h.record_ns(u64::MAX);
        h.record_ns(100 * HISTOGRAM_HIGH_NS);
        assert_eq!(h.count(), 3);
        assert_eq!(h.histogram().distinct_values(), before);
        assert!(!h.histogram().is_auto_resize());
        assert!(h.summary().max_ns <= h.histogram().high() * 2);
        h.reset();
        assert_eq!(h.count(), 0);
    }

    #[test]
    fn timing_summary_serde_round_trip() {
        let mut stats = TimingStats::new();
        stats.lateness.record_ns(5_000);
        stats.compute.record_ns(20_000);
        stats.latency.record_ns(40_000);
        let sum = stats.summary();
        let json = serde_json::to_string(&sum).unwrap();
        let back: TimingSummary = serde_json::from_str(&json).unwrap();
        assert_eq!(back, sum);
        assert!(sum.to_string().contains("compute   p50 20.0 us"));
        stats.reset();
        assert_eq!(stats.summary(), TimingSummary::default());
    }
}
