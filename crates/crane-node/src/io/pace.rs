//! Lockstep keeps its loggers: the decision to hold the next tick until the slowest
//! live logger has caught up (pure logic; the loop feeds it what `logged` said).
//!
//! A lockstep run ticks as fast as its processes answer, tens of kHz on this machine,
//! and a logger drains its 2048-sample buffers every 10 ms: a logger that is not
//! scheduled for some 50 ms (a host that stalls one virtual CPU, a loaded machine)
//! would lose the oldest samples to the overflow. So before each tick the simulator
//! asks [`LoggerPace::must_wait`]: hold while tick `k` is more than `max_lag` ahead of
//! a logger heard from within `give_up_ns`. A logger that says nothing for that long
//! (stopped, killed) no longer holds the run: a lockstep run never waits forever for
//! what is not in its safety chain.

/// Loggers tracked at once; a further one replaces the one heard from longest ago.
const SLOTS: usize = 4;

/// One logger's last word.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Heard {
    pid: u32,
    sensor_seq: u64,
    at_ns: u64,
}

/// The loggers a lockstep simulator keeps pace with.
#[derive(Debug, Clone)]
pub struct LoggerPace {
    loggers: [Option<Heard>; SLOTS],
    max_lag: u64,
    give_up_ns: u64,
}

impl LoggerPace {
    /// Pace to within `max_lag` ticks of every logger heard from in the last
    /// `give_up_ns`.
    pub fn new(max_lag: u64, give_up_ns: u64) -> Self {
        LoggerPace {
            loggers: [None; SLOTS],
            max_lag,
            give_up_ns,
        }
    }

    /// Logger `pid` said at `now_ns` that it has drained up to `sensor_seq`.
    pub fn heard(&mut self, pid: u32, sensor_seq: u64, now_ns: u64) {
        let word = Heard {
            pid,
            sensor_seq,
            at_ns: now_ns,
        };
        let slot = match self
            .loggers
            .iter()
            .position(|l| l.is_some_and(|l| l.pid == pid))
        {
            Some(i) => i,
            None => match self.loggers.iter().position(Option::is_none) {
                Some(i) => i,
                None => (0..SLOTS)
                    .min_by_key(|&i| self.loggers[i].map_or(0, |l| l.at_ns))
                    .unwrap_or(0),
            },
        };
        self.loggers[slot] = Some(match self.loggers[slot] {
            // Samples of one logger can be read out of order only across a restart of
            // it under the same pid: never step back.
            Some(old) if old.pid == pid => Heard {
                sensor_seq: old.sensor_seq.max(sensor_seq),
                ..word
            },
            _ => word,
        });
    }

    /// Whether tick `k` must wait at `now_ns`. Loggers silent for longer than the
    /// give-up time are forgotten here.
    pub fn must_wait(&mut self, k: u64, now_ns: u64) -> bool {
        let mut wait = false;
        for slot in &mut self.loggers {
            if let Some(l) = *slot {
                if now_ns.saturating_sub(l.at_ns) > self.give_up_ns {
                    *slot = None;
                } else if k > l.sensor_seq.saturating_add(self.max_lag) {
                    wait = true;
                }
            }
        }
        wait
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn with_no_logger_heard_nothing_waits() {
        let mut p = LoggerPace::new(1024, 500 * MS);
        assert!(!p.must_wait(1_000_000, 0));
    }

    #[test]
    fn a_tick_more_than_the_lag_ahead_of_a_logger_waits_until_it_catches_up() {
        let mut p = LoggerPace::new(1024, 500 * MS);
        p.heard(7, 100, 0);
        assert!(!p.must_wait(1124, MS), "exactly the lag ahead: go");
        assert!(p.must_wait(1125, MS), "one more: hold");
        p.heard(7, 101, 2 * MS);
        assert!(!p.must_wait(1125, 2 * MS));
    }

    #[test]
    fn the_slowest_of_several_loggers_sets_the_pace() {
        let mut p = LoggerPace::new(10, 500 * MS);
        p.heard(1, 1000, 0);
        p.heard(2, 50, 0);
        assert!(p.must_wait(61, MS));
        p.heard(2, 990, MS);
        assert!(!p.must_wait(1000, MS));
    }

    #[test]
    fn a_silent_logger_stops_holding_the_run_after_the_give_up_time() {
        let mut p = LoggerPace::new(10, 500 * MS);
        p.heard(3, 0, 0);
        assert!(
            p.must_wait(100, 500 * MS),
            "silent for exactly the give-up time"
        );
        assert!(!p.must_wait(100, 501 * MS), "silent for longer: forgotten");
        assert!(!p.must_wait(100, 502 * MS), "and stays forgotten");
        p.heard(3, 0, 503 * MS);
        assert!(p.must_wait(100, 503 * MS), "heard again: paced again");
    }

    #[test]
    fn an_older_word_never_steps_a_logger_back() {
        let mut p = LoggerPace::new(10, 500 * MS);
        p.heard(4, 500, 0);
        p.heard(4, 20, MS);
        assert!(!p.must_wait(510, MS));
    }

    #[test]
    fn a_fifth_logger_replaces_the_one_heard_from_longest_ago() {
        let mut p = LoggerPace::new(10, 500 * MS);
        p.heard(1, 0, 0); // the oldest word: replaced
        for pid in 2..=4 {
            p.heard(pid, 1000, MS);
        }
        p.heard(5, 1000, 2 * MS);
        assert!(!p.must_wait(1010, 2 * MS), "logger 1 is no longer tracked");
    }
}
