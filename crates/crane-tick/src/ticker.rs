//! A periodic schedule of absolute deadlines, with overruns counted, not absorbed.
//!
//! Deadline `n` is `first_deadline + n * period` on `CLOCK_MONOTONIC`: the grid is
//! fixed when the [`Ticker`] is made and every wake-up aims at a grid point, so a late
//! wake-up does not push the following ones back (no drift, unlike a relative sleep
//! of one period after the work).
//!
//! **Overrun rule.** When [`Ticker::wait`] is called and the next deadline has already
//! passed by a whole period or more, the previous tick's work has run through at least
//! one whole period. Firing the skipped ticks back to back would hand the controller a
//! burst of ticks with stale inputs and no time between them; skipping them silently
//! would hide the overrun. So the skipped deadlines are counted ([`Tick::missed`] and
//! the running total [`Ticker::overruns`]) and the schedule is resynchronised to the
//! first grid point still in the future. A tick that is late by less than one period
//! is merely late: it fires at once and its lateness is recorded in
//! [`Tick::lateness_ns`].
//!
//! The decision is the pure function [`schedule`]; [`Ticker`] only adds the clock.

use crate::clock::{monotonic_ns, sleep_until_ns};

/// One tick returned by [`Ticker::wait`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// How many ticks [`Ticker::wait`] returned before this one: 0, 1, 2, ... with no
    /// gaps, even across overruns (the skipped deadlines are in [`Tick::missed`]).
    pub index: u64,
    /// The grid deadline this tick was scheduled for (`CLOCK_MONOTONIC` ns).
    pub deadline_ns: u64,
    /// When the thread was running again after the sleep (`CLOCK_MONOTONIC` ns).
    pub woke_ns: u64,
    /// `woke_ns - deadline_ns`: timer slack, wake-up latency, and any lateness of a
    /// tick whose deadline had already passed (by less than a period).
    pub lateness_ns: u64,
    /// Grid deadlines skipped, without a tick, just before this one because the
    /// previous tick overran by a whole period or more. 0 on a tick that kept time.
    pub missed: u64,
}

/// The scheduling decision of [`Ticker::wait`], as a pure function.
///
/// `next_deadline_ns` is the deadline the schedule aims at next, a point of the grid
/// `grid_origin_ns + n * period_ns`; `now_ns` is the time at which the wait begins.
/// Returns `(deadline_ns, missed)`:
///
/// - `now_ns < next_deadline_ns + period_ns`: `(next_deadline_ns, 0)`: the tick keeps
///   its deadline (it is late if `now_ns > next_deadline_ns`, by less than a period).
/// - otherwise the deadline has passed by a whole period or more: the result is the
///   first grid point strictly after `now_ns`, and `missed` counts the grid deadlines
///   from `next_deadline_ns` up to (excluding) that point, all of which are in the past.
///
/// The result is always on the grid, never before `next_deadline_ns`, and never more
/// than a period in the past (in the resynchronised case it is in the future).
///
/// # Panics
///
/// If `period_ns` is 0 (debug assertion; a [`Ticker`] refuses such a period).
pub fn schedule(
    now_ns: u64,
    next_deadline_ns: u64,
    period_ns: u64,
    grid_origin_ns: u64,
) -> (u64, u64) {
    debug_assert!(period_ns > 0, "period must be positive");
    if now_ns < next_deadline_ns.saturating_add(period_ns) {
        return (next_deadline_ns, 0);
    }
    // now >= next_deadline + period > grid_origin: the subtraction cannot wrap.
    let periods_elapsed = (now_ns - grid_origin_ns) / period_ns;
    let deadline = grid_origin_ns.saturating_add((periods_elapsed + 1).saturating_mul(period_ns));
    let missed = (deadline - next_deadline_ns) / period_ns;
    (deadline, missed)
}

/// A periodic schedule on `CLOCK_MONOTONIC` with absolute deadlines.
///
/// Construction is the only place that does work beyond integer arithmetic; [`wait`]
/// reads the clock, sleeps with `clock_nanosleep(TIMER_ABSTIME)`, reads the clock again
/// and allocates nothing.
///
/// ```
/// use crane_tick::{Ticker, monotonic_ns};
///
/// let mut ticker = Ticker::new(1_000_000, monotonic_ns() + 1_000_000); // 1 kHz
/// for _ in 0..3 {
///     let tick = ticker.wait();
///     assert!(tick.woke_ns >= tick.deadline_ns);
/// }
/// assert_eq!(ticker.wait().index, 3);
/// ```
///
/// [`wait`]: Ticker::wait
#[derive(Debug, Clone)]
pub struct Ticker {
    period_ns: u64,
    grid_origin_ns: u64,
    next_deadline_ns: u64,
    index: u64,
    overruns: u64,
}

impl Ticker {
    /// A schedule with deadlines `first_deadline_ns + n * period_ns`.
    ///
    /// # Panics
    ///
    /// If `period_ns` is 0.
    pub fn new(period_ns: u64, first_deadline_ns: u64) -> Self {
        assert!(period_ns > 0, "Ticker period must be positive");
        Self {
            period_ns,
            grid_origin_ns: first_deadline_ns,
            next_deadline_ns: first_deadline_ns,
            index: 0,
            overruns: 0,
        }
    }

    /// A schedule whose first deadline is one period from now.
    ///
    /// # Panics
    ///
    /// If `period_ns` is 0.
    pub fn starting_now(period_ns: u64) -> Self {
        Self::new(period_ns, monotonic_ns().saturating_add(period_ns))
    }

    /// Sleeps until the next deadline (see the overrun rule in the [module
    /// docs](self)) and returns the tick.
    pub fn wait(&mut self) -> Tick {
        self.wait_with(monotonic_ns, sleep_until_ns)
    }

    /// [`wait`](Self::wait) with the clock and the sleep injected (for tests).
    fn wait_with(&mut self, mut now: impl FnMut() -> u64, sleep: impl FnOnce(u64)) -> Tick {
        let (deadline_ns, missed) = schedule(
            now(),
            self.next_deadline_ns,
            self.period_ns,
            self.grid_origin_ns,
        );
        sleep(deadline_ns);
        let woke_ns = now();
        let tick = Tick {
            index: self.index,
            deadline_ns,
            woke_ns,
            lateness_ns: woke_ns.saturating_sub(deadline_ns),
            missed,
        };
        self.index += 1;
        self.overruns += missed;
        self.next_deadline_ns = deadline_ns.saturating_add(self.period_ns);
        tick
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The deadline the next [`wait`](Self::wait) aims at, unless it finds it passed by
    /// a whole period or more (`CLOCK_MONOTONIC` ns).
    pub fn next_deadline_ns(&self) -> u64 {
        self.next_deadline_ns
    }

    /// Total grid deadlines skipped so far (the sum of [`Tick::missed`]).
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// How many ticks [`wait`](Self::wait) has returned.
    pub fn ticks(&self) -> u64 {
        self.index
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::cell::Cell;

    #[test]
    fn on_time_keeps_deadline() {
        assert_eq!(schedule(90, 100, 10, 0), (100, 0));
        assert_eq!(schedule(100, 100, 10, 0), (100, 0));
    }

    #[test]
    fn late_by_less_than_a_period_is_just_late() {
        assert_eq!(schedule(101, 100, 10, 0), (100, 0));
        assert_eq!(schedule(109, 100, 10, 0), (100, 0));
    }

    #[test]
    fn late_by_a_whole_period_resynchronises() {
        // Deadlines 100 and 110 have passed; 110 == now is not in the future.
        assert_eq!(schedule(110, 100, 10, 0), (120, 2));
        assert_eq!(schedule(115, 100, 10, 0), (120, 2));
        assert_eq!(schedule(1_000_005, 100, 10, 0), (1_000_010, 99_991));
    }

    #[test]
    fn resync_stays_on_the_original_grid() {
        // Grid 3 + 7n.
        let (d, missed) = schedule(100, 10, 7, 3);
        assert_eq!((d - 3) % 7, 0);
        assert!(d > 100);
        assert_eq!(d, 101);
        assert_eq!(missed, (101 - 10) / 7);
    }

    /// A fake clock: `now` reads `t`, `sleep` advances `t` to the deadline plus `slack`.
    fn fake_wait(ticker: &mut Ticker, t: &Cell<u64>, work_ns: u64, slack_ns: u64) -> Tick {
        t.set(t.get() + work_ns);
        ticker.wait_with(
            || t.get(),
            |d| {
                if t.get() < d {
                    t.set(d);
                }
                t.set(t.get() + slack_ns);
            },
        )
    }

    #[test]
    fn ticker_counts_overruns_and_keeps_index_contiguous() {
        let t = Cell::new(0);
        let mut ticker = Ticker::new(1_000, 1_000);
        let a = fake_wait(&mut ticker, &t, 0, 5);
        assert_eq!(
            (a.index, a.deadline_ns, a.woke_ns, a.lateness_ns, a.missed),
            (0, 1_000, 1_005, 5, 0)
        );
        // Work of 500 ns: on time.
        let b = fake_wait(&mut ticker, &t, 500, 5);
        assert_eq!((b.index, b.deadline_ns, b.missed), (1, 2_000, 0));
        // Work of 1_500 ns: next deadline 3_000 passed by 505 < period: just late.
        let c = fake_wait(&mut ticker, &t, 1_500, 0);
        assert_eq!(
            (c.index, c.deadline_ns, c.lateness_ns, c.missed),
            (2, 3_000, 505, 0)
        );
        // Work of 2_600 ns from 3_505: now 6_105, next deadline 4_000 passed by 2_105.
        let d = fake_wait(&mut ticker, &t, 2_600, 0);
        assert_eq!(
            (d.index, d.deadline_ns, d.lateness_ns, d.missed),
            (3, 7_000, 0, 3)
        );
        assert_eq!(ticker.overruns(), 3);
        assert_eq!(ticker.next_deadline_ns(), 8_000);
        assert_eq!(ticker.ticks(), 4);
        assert_eq!(ticker.period_ns(), 1_000);
    }

    #[test]
    fn real_ticker_sleeps_to_its_deadlines() {
        let mut ticker = Ticker::starting_now(200_000);
        let origin = ticker.next_deadline_ns();
        let mut last_deadline = 0;
        for i in 0..5 {
            let tick = ticker.wait();
            assert_eq!(tick.index, i);
            assert!(tick.woke_ns >= tick.deadline_ns);
            assert!(tick.deadline_ns > last_deadline);
            assert_eq!((tick.deadline_ns - origin) % 200_000, 0);
            last_deadline = tick.deadline_ns;
        }
    }

    #[test]
    #[should_panic(expected = "period must be positive")]
    fn zero_period_is_refused() {
        let _ = Ticker::new(0, 0);
    }

    proptest! {
        #[test]
        fn schedule_properties(
            origin in 0u64..1_000_000_000,
            period in 1u64..10_000_000,
            k in 0u64..10_000,
            offset in 0u64..100_000_000_000,
        ) {
            let next = origin + k * period;
            let now = next.saturating_sub(period) + offset;
            let (d, missed) = schedule(now, next, period, origin);
            // On the grid, never before the aimed deadline.
            prop_assert_eq!((d - origin) % period, 0);
            prop_assert!(d >= next);
            prop_assert_eq!(d, next + missed * period);
            if now < next + period {
                prop_assert_eq!((d, missed), (next, 0));
            } else {
                // Resynchronised: in the future, and the first such grid point.
                prop_assert!(d > now);
                prop_assert!(d - period <= now);
                prop_assert!(missed >= 1);
            }
            // Never more than a period in the past.
            prop_assert!(now < d + period);
        }

        #[test]
        fn ticker_index_and_overrun_total(works in proptest::collection::vec(0u64..5_000, 1..50)) {
            let t = Cell::new(0);
            let mut ticker = Ticker::new(1_000, 1_000);
            let mut missed_sum = 0;
            for (i, w) in works.iter().enumerate() {
                let tick = fake_wait(&mut ticker, &t, *w, 3);
                prop_assert_eq!(tick.index, i as u64);
                prop_assert_eq!(tick.deadline_ns % 1_000, 0);
                prop_assert!(tick.lateness_ns < 1_000 + 3);
                missed_sum += tick.missed;
            }
            prop_assert_eq!(ticker.overruns(), missed_sum);
        }
    }
}
