//! The I/O process's fail-safe decision for one tick, pure: what the actuator does,
//! given the tick, the clock, the hardware inputs, the newest verdict and the newest
//! command (docs/safety.md, "The fail-safe rules").
//!
//! The rules, each of which alone stops the force:
//!
//! 1. **hardware stop**: an e-stop input, a limit switch or a drive alarm in this tick's
//!    reading puts the output into its safe state in this same tick;
//! 2. **the dead-man**: so does a supervisor verdict that is neither "armed" nor
//!    "recovering", is missing, answers a tick `verdict_staleness_ticks` or more ago, or
//!    (on the wall clock) was published more than `max_answer_age` ago;
//! 3. **a late tick**: on the wall clock, a tick decided more than `max_tick_lateness`
//!    after its deadline applies no force (a stalled I/O process must not resume with
//!    the force of before the stall);
//! 4. **the command**: otherwise the newest command is applied if it answers one of the
//!    last `staleness_ticks` ticks, was published at most `max_answer_age` ago (wall
//!    clock), and its force is finite and within the limit ([`CommandGate`]), which
//!    while the supervisor is "recovering" is the recovery's lower one; if not, zero
//!    force.
//!
//! Lockstep runs have no wall clock to speak of ([`Clock`] is `None`): only the tick
//! counts apply there.

use crate::gate::CommandGate;

/// Time of the tick being decided (real time only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clock {
    /// The tick's grid deadline, CLOCK_MONOTONIC ns.
    pub deadline_ns: u64,
    /// Now, as the decision is made (just before the force is applied).
    pub now_ns: u64,
}

/// What a supervisor verdict allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Permit {
    /// Tripped (or a state this build does not know): no force.
    None,
    /// Armed: force within the limit.
    Armed,
    /// A supervised recovery: force within the recovery's limit.
    Recovering,
}

/// The newest supervisor verdict seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VerdictSeen {
    /// The tick it judged.
    pub seq: u64,
    /// When it was published, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
    /// What its state allows.
    pub permit: Permit,
}

/// The newest command seen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandSeen {
    /// The tick it answers.
    pub seq: u64,
    /// When it was published, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
    /// The force asked for, N.
    pub force_n: f64,
}

/// Everything the decision of one tick depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickInputs {
    /// The tick.
    pub tick: u64,
    /// The wall clock; `None` in lockstep.
    pub clock: Option<Clock>,
    /// A hardware stop input is active in this tick's reading.
    pub hardware_stop: bool,
    /// The newest verdict.
    pub verdict: Option<VerdictSeen>,
    /// The newest command.
    pub command: Option<CommandSeen>,
}

/// Why the output is in its safe state this tick (the first rule that says so).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafeBecause {
    /// A hardware stop input is active.
    HardwareStop,
    /// No verdict has been seen.
    NoVerdict,
    /// The supervisor's verdict is not "armed".
    Tripped,
    /// The newest verdict answers a tick too long ago.
    VerdictStaleTicks,
    /// The newest verdict was published too long ago on the wall clock.
    VerdictStaleTime,
}

/// Why no force (other than zero) is applied this tick, when not in the safe state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeldZeroBecause {
    /// The tick is decided more than the allowed lateness after its deadline.
    LateTick,
    /// No command, or none answering a recent tick.
    NoFreshCommand,
    /// The newest command was published too long ago on the wall clock.
    CommandStaleTime,
    /// The command's force is not finite or beyond the limit.
    Rejected,
    /// Recovering: the command's force is beyond the recovery's limit.
    BeyondRecoveryLimit,
}

/// The decision of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickDecision {
    /// The force to hold over the tick, N: finite, within the limit, zero unless every
    /// rule allows it.
    pub force_n: f64,
    /// `Some` when the output is in its safe state (zero force, servo off).
    pub safe: Option<SafeBecause>,
    /// `Some` when the command was not applied (whether or not in the safe state).
    pub held_zero: Option<HeldZeroBecause>,
}

impl TickDecision {
    /// A fresh, valid command was applied (or would have been, but for the safe state).
    pub fn fresh(&self) -> bool {
        self.held_zero.is_none()
    }
}

/// The rule, with its limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailSafe {
    gate: CommandGate,
    verdict_staleness_ticks: u64,
    max_answer_age_ns: u64,
    max_tick_lateness_ns: u64,
    recovery_max_force_n: f64,
}

impl FailSafe {
    /// The rule with commands accepted `staleness_ticks` ticks, verdicts
    /// `verdict_staleness_ticks` ticks, both `max_answer_age_ns` on the wall clock; ticks
    /// decided up to `max_tick_lateness_ns` after their deadline; forces up to
    /// `max_force_n`.
    pub fn new(
        staleness_ticks: u32,
        verdict_staleness_ticks: u32,
        max_answer_age_ns: u64,
        max_tick_lateness_ns: u64,
        max_force_n: f64,
    ) -> Self {
        FailSafe {
            gate: CommandGate::new(staleness_ticks, max_force_n),
            verdict_staleness_ticks: u64::from(verdict_staleness_ticks.max(1)),
            max_answer_age_ns,
            max_tick_lateness_ns,
            recovery_max_force_n: 0.0,
        }
    }

    /// The same rule with forces up to `max_force_n` while the supervisor is
    /// "recovering" (without it, a recovering verdict allows no force).
    pub fn with_recovery_limit(mut self, max_force_n: f64) -> Self {
        self.recovery_max_force_n = max_force_n;
        self
    }

    /// The decision for `i`.
    #[inline]
    pub fn decide(&self, i: &TickInputs) -> TickDecision {
        let too_old = |stamp_ns: u64| {
            i.clock
                .is_some_and(|c| c.now_ns.saturating_sub(stamp_ns) > self.max_answer_age_ns)
        };
        let safe = if i.hardware_stop {
            Some(SafeBecause::HardwareStop)
        } else {
            match i.verdict {
                None => Some(SafeBecause::NoVerdict),
                Some(v) if v.permit == Permit::None => Some(SafeBecause::Tripped),
                Some(v) if v.seq > i.tick || i.tick - v.seq >= self.verdict_staleness_ticks => {
                    Some(SafeBecause::VerdictStaleTicks)
                }
                Some(v) if too_old(v.stamp_ns) => Some(SafeBecause::VerdictStaleTime),
                Some(_) => None,
            }
        };
        let late = i
            .clock
            .is_some_and(|c| c.now_ns.saturating_sub(c.deadline_ns) > self.max_tick_lateness_ns);
        let gated = self
            .gate
            .choose(i.tick, i.command.map(|c| (c.seq, c.force_n)));
        let recovering = i.verdict.is_some_and(|v| v.permit == Permit::Recovering);
        let held_zero = if late {
            Some(HeldZeroBecause::LateTick)
        } else if gated.rejected {
            Some(HeldZeroBecause::Rejected)
        } else if recovering && gated.force_n.abs() > self.recovery_max_force_n {
            Some(HeldZeroBecause::BeyondRecoveryLimit)
        } else if !gated.fresh {
            Some(HeldZeroBecause::NoFreshCommand)
        } else if i.command.is_some_and(|c| too_old(c.stamp_ns)) {
            Some(HeldZeroBecause::CommandStaleTime)
        } else {
            None
        };
        let force_n = if safe.is_none() && held_zero.is_none() {
            gated.force_n
        } else {
            0.0
        };
        TickDecision {
            force_n,
            safe,
            held_zero,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const MS: u64 = 1_000_000;

    fn rule() -> FailSafe {
        FailSafe::new(3, 3, 10 * MS, 10 * MS, 30.0).with_recovery_limit(5.0)
    }

    /// Tick 100 on time, armed, with a fresh command of 5 N.
    fn nominal() -> TickInputs {
        TickInputs {
            tick: 100,
            clock: Some(Clock {
                deadline_ns: 100 * MS,
                now_ns: 100 * MS + 200_000,
            }),
            hardware_stop: false,
            verdict: Some(VerdictSeen {
                seq: 100,
                stamp_ns: 100 * MS + 100_000,
                permit: Permit::Armed,
            }),
            command: Some(CommandSeen {
                seq: 100,
                stamp_ns: 100 * MS + 80_000,
                force_n: 5.0,
            }),
        }
    }

    #[test]
    fn an_armed_tick_on_time_applies_the_fresh_command() {
        let d = rule().decide(&nominal());
        assert_eq!((d.force_n, d.safe, d.held_zero), (5.0, None, None));
    }

    #[test]
    fn each_rule_alone_stops_the_force() {
        let r = rule();
        type Edit = fn(&mut TickInputs);
        let cases: [(&str, Edit); 9] = [
            ("hardware stop", |i| i.hardware_stop = true),
            ("no verdict", |i| i.verdict = None),
            ("tripped", |i| {
                i.verdict.as_mut().unwrap().permit = Permit::None
            }),
            ("verdict 3 ticks old", |i| {
                i.verdict.as_mut().unwrap().seq = 97
            }),
            ("verdict from the future", |i| {
                i.verdict.as_mut().unwrap().seq = 101
            }),
            ("verdict 680 ms old, tick count fresh", |i| {
                let c = i.clock.as_mut().unwrap();
                c.now_ns += 680 * MS;
                c.deadline_ns += 680 * MS;
            }),
            ("tick decided 680 ms late", |i| {
                i.clock.as_mut().unwrap().now_ns += 680 * MS
            }),
            ("command 3 ticks old", |i| {
                i.command.as_mut().unwrap().seq = 97
            }),
            ("NaN force", |i| {
                i.command.as_mut().unwrap().force_n = f64::NAN
            }),
        ];
        for (what, edit) in cases {
            let mut i = nominal();
            edit(&mut i);
            let d = r.decide(&i);
            assert_eq!(d.force_n, 0.0, "{what}: {d:?}");
        }
        // A command published long ago, with a verdict that is fresh.
        let mut i = nominal();
        i.command.as_mut().unwrap().stamp_ns = 80 * MS;
        let d = r.decide(&i);
        assert_eq!(d.held_zero, Some(HeldZeroBecause::CommandStaleTime));
        assert_eq!((d.force_n, d.safe), (0.0, None));
    }

    #[test]
    fn recovering_applies_only_forces_within_the_recovery_limit() {
        let mut i = nominal();
        i.verdict.as_mut().unwrap().permit = Permit::Recovering;
        let d = rule().decide(&i);
        assert_eq!((d.force_n, d.safe, d.held_zero), (5.0, None, None));
        i.command.as_mut().unwrap().force_n = -5.5;
        let d = rule().decide(&i);
        assert_eq!(d.held_zero, Some(HeldZeroBecause::BeyondRecoveryLimit));
        assert_eq!((d.force_n, d.safe), (0.0, None));
        // A rule built without a recovery limit applies nothing while recovering.
        let plain = FailSafe::new(3, 3, 10 * MS, 10 * MS, 30.0);
        i.command.as_mut().unwrap().force_n = 0.5;
        assert_eq!(plain.decide(&i).force_n, 0.0);
    }

    #[test]
    fn a_stall_names_its_rule() {
        let mut i = nominal();
        i.clock = Some(Clock {
            deadline_ns: 100 * MS,
            now_ns: 780 * MS,
        });
        let d = rule().decide(&i);
        assert_eq!(d.safe, Some(SafeBecause::VerdictStaleTime));
        assert_eq!(d.held_zero, Some(HeldZeroBecause::LateTick));
    }

    #[test]
    fn lockstep_counts_ticks_only() {
        let mut i = nominal();
        i.clock = None;
        i.verdict.as_mut().unwrap().stamp_ns = 0;
        i.command.as_mut().unwrap().stamp_ns = 0;
        assert_eq!(rule().decide(&i).force_n, 5.0);
    }

    fn inputs() -> impl Strategy<Value = TickInputs> {
        let permit = prop_oneof![
            Just(Permit::None),
            Just(Permit::Armed),
            Just(Permit::Recovering)
        ];
        let verdict = proptest::option::of((90u64..110, 0u64..2_000, permit));
        let command = proptest::option::of((90u64..110, 0u64..2_000, any::<u64>()));
        (
            95u64..105,
            proptest::option::of((0u64..2_000, 0u64..2_000)),
            any::<bool>(),
            verdict,
            command,
        )
            .prop_map(
                |(tick, clock, hardware_stop, verdict, command)| TickInputs {
                    tick,
                    clock: clock.map(|(d, late)| Clock {
                        deadline_ns: d * MS / 10,
                        now_ns: (d + late) * MS / 10,
                    }),
                    hardware_stop,
                    verdict: verdict.map(|(seq, stamp, permit)| VerdictSeen {
                        seq,
                        stamp_ns: stamp * MS / 10,
                        permit,
                    }),
                    command: command.map(|(seq, stamp, bits)| CommandSeen {
                        seq,
                        stamp_ns: stamp * MS / 10,
                        force_n: if bits % 3 == 0 {
                            f64::from_bits(bits)
                        } else {
                            (bits % 80) as f64 - 40.0
                        },
                    }),
                },
            )
    }

    proptest! {
        /// No input applies a force when any rule says stop, and what is applied is
        /// finite and within the limit.
        #[test]
        fn no_input_applies_a_force_that_a_rule_forbids(i in inputs()) {
            let r = rule();
            let d = r.decide(&i);
            prop_assert!(d.force_n.is_finite() && d.force_n.abs() <= 30.0);
            if i.verdict.is_some_and(|v| v.permit == Permit::Recovering) {
                prop_assert!(d.force_n.abs() <= 5.0);
            }
            let now = i.clock.map(|c| c.now_ns);
            let old = |stamp: u64| now.is_some_and(|n| n.saturating_sub(stamp) > 10 * MS);
            let limit = match i.verdict.map(|v| v.permit) {
                Some(Permit::Recovering) => 5.0,
                _ => 30.0,
            };
            let stop = i.hardware_stop
                || i.verdict.is_none_or(|v| {
                    v.permit == Permit::None
                        || v.seq > i.tick
                        || i.tick - v.seq >= 3
                        || old(v.stamp_ns)
                })
                || i.clock.is_some_and(|c| c.now_ns.saturating_sub(c.deadline_ns) > 10 * MS)
                || i.command.is_none_or(|c| {
                    c.seq > i.tick
                        || i.tick - c.seq >= 3
                        || old(c.stamp_ns)
                        || c.force_n.is_nan()
                        || c.force_n.abs() > limit
                });
            if stop {
                prop_assert_eq!(d.force_n, 0.0, "{:?}", d);
            } else {
                prop_assert_eq!(d.force_n, i.command.unwrap().force_n);
            }
            prop_assert_eq!(d.safe.is_some(), i.hardware_stop || i.verdict.is_none_or(|v| {
                v.permit == Permit::None || v.seq > i.tick || i.tick - v.seq >= 3 || old(v.stamp_ns)
            }));
        }
    }
}
