//! Which force the I/O process applies: the fail-safe rule of the actuator, pure.
//!
//! `command[j]` is applied at tick `k` only if it answers a recent tick,
//! `k - staleness < j <= k`; otherwise the output holds zero force and the miss is
//! counted. Whatever is applied is finite and within the force limit: a NaN, an
//! infinity or an out-of-range value from any process becomes zero (not the limit: a
//! broken controller gets no force at all).

/// The outcome of one tick's choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The force to hold over the tick, N.
    pub force_n: f64,
    /// A fresh command was applied.
    pub fresh: bool,
    /// The command was refused because its force was not finite or beyond the limit.
    pub rejected: bool,
}

/// The actuator's fail-safe rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandGate {
    staleness_ticks: u64,
    max_force_n: f64,
}

impl CommandGate {
    /// A gate accepting commands at most `staleness_ticks - 1` ticks old, with forces up
    /// to `max_force_n` in magnitude.
    pub fn new(staleness_ticks: u32, max_force_n: f64) -> Self {
        CommandGate {
            staleness_ticks: u64::from(staleness_ticks.max(1)),
            max_force_n,
        }
    }

    /// The force for tick `tick`, given the newest command seen so far as
    /// `(answers_tick, force_n)`.
    #[inline]
    pub fn choose(&self, tick: u64, newest: Option<(u64, f64)>) -> Decision {
        let Some((answers, force_n)) = newest else {
            return Decision {
                force_n: 0.0,
                fresh: false,
                rejected: false,
            };
        };
        let fresh = answers <= tick && tick - answers < self.staleness_ticks;
        if !fresh {
            return Decision {
                force_n: 0.0,
                fresh: false,
                rejected: false,
            };
        }
        // Written as "inside the range", so NaN falls out.
        if force_n.abs() <= self.max_force_n {
            Decision {
                force_n,
                fresh: true,
                rejected: false,
            }
        } else {
            Decision {
                force_n: 0.0,
                fresh: false,
                rejected: true,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn only_recent_commands_are_applied() {
        let g = CommandGate::new(3, 30.0);
        assert_eq!(g.choose(10, None).force_n, 0.0);
        assert_eq!(g.choose(10, Some((10, 5.0))).force_n, 5.0);
        assert_eq!(g.choose(10, Some((8, 5.0))).force_n, 5.0);
        let stale = g.choose(10, Some((7, 5.0)));
        assert_eq!((stale.force_n, stale.fresh), (0.0, false));
        // An answer to a tick that has not happened yet is not trusted either.
        assert!(!g.choose(10, Some((11, 5.0))).fresh);
    }

    #[test]
    fn non_finite_or_excessive_forces_become_zero() {
        let g = CommandGate::new(3, 30.0);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 30.000001, -1e9] {
            let d = g.choose(5, Some((5, bad)));
            assert_eq!(d.force_n, 0.0, "{bad}");
            assert!(d.rejected, "{bad}");
        }
        assert_eq!(g.choose(5, Some((5, -30.0))).force_n, -30.0);
    }

    proptest! {
        #[test]
        fn the_applied_force_is_always_finite_and_limited(
            tick in 0u64..1000, answers in 0u64..1000, bits in any::<u64>(), staleness in 1u32..10,
        ) {
            let g = CommandGate::new(staleness, 30.0);
            let d = g.choose(tick, Some((answers, f64::from_bits(bits))));
            prop_assert!(d.force_n.is_finite());
            prop_assert!(d.force_n.abs() <= 30.0);
            if d.fresh {
                prop_assert!(answers <= tick && tick - answers < u64::from(staleness));
            } else {
                prop_assert_eq!(d.force_n, 0.0);
            }
        }
    }
}
