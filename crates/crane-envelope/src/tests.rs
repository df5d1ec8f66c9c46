use super::*;
use proptest::prelude::*;

const LIMITS: Limits = Limits {
    max_swing_rad: 0.2,
    x4_margin: 0.8,
    gravity_m_per_s2: 9.8,
    rope_length_m: 0.8,
    rail_min_m: -0.1,
    rail_max_m: 0.6,
    stop_deceleration_m_per_s2: 2.0,
    max_force_n: 30.0,
    max_sensor_gap_ticks: 3,
    max_sensor_interval_ns: 50_000_000,
    max_command_age_ticks: 3,
};

fn at_rest(seq: u64) -> Observation {
    Observation {
        seq,
        stamp_ns: 1_000_000 * (seq + 1),
        wall_clock: true,
        x_m: 0.0,
        v_m_per_s: 0.0,
        theta_rad: 0.0,
        omega_rad_per_s: 0.0,
        applied_force_n: 0.0,
        command: Some((seq, 0.0)),
        hardware_stop: 0,
    }
}

fn verdict(o: Observation) -> Verdict {
    Envelope::new(LIMITS).check(&o)
}

fn tripped(o: Observation) -> Violation {
    match verdict(o) {
        Verdict::Outside(v) => v,
        Verdict::Inside => panic!("{o:?} passed"),
    }
}

#[test]
fn rest_is_inside() {
    assert_eq!(verdict(at_rest(0)), Verdict::Inside);
}

#[test]
fn x4_bound_is_the_papers_eq_17_with_the_margin() {
    // sqrt(9.8^3 / 0.8) = 34.30 rad/s^2 ... times 0.8
    assert!((LIMITS.x4_limit() - 0.8 * (9.8f64.powi(3) / 0.8).sqrt()).abs() < 1e-12);
    // At theta = 0, x4 = g omega: the limit on omega is x4_limit / g.
    let omega_max = LIMITS.x4_limit() / 9.8;
    let inside = Observation {
        omega_rad_per_s: 0.99 * omega_max,
        ..at_rest(0)
    };
    assert_eq!(verdict(inside), Verdict::Inside);
    let v = tripped(Observation {
        omega_rad_per_s: -1.01 * omega_max,
        ..at_rest(0)
    });
    assert_eq!(v.check, Check::X4);
    assert!(v.value < 0.0 && v.limit == LIMITS.x4_limit());
    // The 1 / cos^2 theta factor: the same rate trips at a larger angle.
    let at_angle = Observation {
        theta_rad: 0.19,
        omega_rad_per_s: 0.99 * omega_max,
        ..at_rest(0)
    };
    assert_eq!(tripped(at_angle).check, Check::X4);
}

#[test]
fn each_check_names_itself_with_value_and_limit() {
    let cases = [
        (
            Observation {
                theta_rad: 0.21,
                ..at_rest(0)
            },
            Check::Swing,
            0.21,
            0.2,
        ),
        (
            Observation {
                x_m: -0.11,
                ..at_rest(0)
            },
            Check::RailLow,
            -0.11,
            -0.1,
        ),
        (
            Observation {
                x_m: 0.61,
                ..at_rest(0)
            },
            Check::RailHigh,
            0.61,
            0.6,
        ),
        (
            Observation {
                applied_force_n: 31.0,
                command: Some((0, 1.0)),
                ..at_rest(0)
            },
            Check::Force,
            31.0,
            30.0,
        ),
        (
            Observation {
                command: Some((0, -30.5)),
                ..at_rest(0)
            },
            Check::Force,
            -30.5,
            30.0,
        ),
        (
            Observation {
                command: Some((6, 0.0)),
                ..at_rest(10)
            },
            Check::CommandStale,
            4.0,
            3.0,
        ),
    ];
    for (o, check, value, limit) in cases {
        let v = tripped(o);
        assert_eq!((v.check, v.value, v.limit), (check, value, limit), "{o:?}");
        assert!(v.to_string().contains(check.name()));
    }
    // Before the controller's first answer there is nothing to be stale (no force is
    // applied without a command).
    assert_eq!(
        verdict(Observation {
            command: None,
            ..at_rest(0)
        }),
        Verdict::Inside
    );
    let hw = tripped(Observation {
        hardware_stop: 1 << 4,
        ..at_rest(0)
    });
    assert_eq!(
        (hw.check, hw.value, hw.limit),
        (Check::HardwareStop, 16.0, 0.0)
    );
    // A command for a tick not yet sampled is not trusted either.
    assert_eq!(
        tripped(Observation {
            command: Some((11, 0.0)),
            ..at_rest(10)
        })
        .check,
        Check::CommandStale
    );
}

#[test]
fn stopping_distance_is_checked_in_the_direction_of_motion() {
    // 1 m/s needs 1 / (2 * 2) = 0.25 m to stop.
    let toward_high = |x| Observation {
        x_m: x,
        v_m_per_s: 1.0,
        ..at_rest(0)
    };
    assert_eq!(verdict(toward_high(0.34)), Verdict::Inside);
    let v = tripped(toward_high(0.36));
    assert_eq!(v.check, Check::StoppingDistance);
    assert!((v.value - 0.25).abs() < 1e-12 && (v.limit - 0.24).abs() < 1e-12);
    // Moving away from the near end is fine.
    let away = Observation {
        x_m: 0.55,
        v_m_per_s: -1.0,
        ..at_rest(0)
    };
    assert_eq!(verdict(away), Verdict::Inside);
    let toward_low = Observation {
        x_m: 0.1,
        v_m_per_s: -1.0,
        ..at_rest(0)
    };
    assert_eq!(tripped(toward_low).check, Check::StoppingDistance);
}

#[test]
fn freshness_of_the_sensor_samples() {
    let mut e = Envelope::new(LIMITS);
    assert_eq!(e.check(&at_rest(0)), Verdict::Inside);
    assert_eq!(
        e.check(&at_rest(3)),
        Verdict::Inside,
        "a gap of 3 is allowed"
    );
    let v = match e.check(&at_rest(7)) {
        Verdict::Outside(v) => v,
        Verdict::Inside => panic!("a gap of 4 passed"),
    };
    assert_eq!((v.check, v.value, v.limit), (Check::SensorGap, 4.0, 3.0));
    // The same seq twice, or a clock that does not advance.
    let mut e = Envelope::new(LIMITS);
    e.check(&at_rest(5));
    assert!(matches!(e.check(&at_rest(5)), Verdict::Outside(v) if v.check == Check::SensorGap));
    let mut e = Envelope::new(LIMITS);
    e.check(&at_rest(5));
    let stale_clock = Observation {
        stamp_ns: 1,
        ..at_rest(6)
    };
    assert!(matches!(e.check(&stale_clock), Verdict::Outside(v) if v.check == Check::SensorClock));
}

/// An I/O process that restarted (seq back to 0) and one that stalled (stamps 680 ms
/// apart, seq one more) trip with their own reasons; a lockstep run's stamps are not
/// judged by their spacing.
#[test]
fn a_restart_and_a_stall_of_the_io_process_are_named() {
    let mut e = Envelope::new(LIMITS);
    e.check(&at_rest(500));
    let v = match e.check(&at_rest(0)) {
        Verdict::Outside(v) => v,
        Verdict::Inside => panic!("a restart passed"),
    };
    assert_eq!(
        (v.check, v.value, v.limit),
        (Check::SensorRestart, 0.0, 500.0)
    );

    let mut e = Envelope::new(LIMITS);
    e.check(&at_rest(10));
    let resumed = Observation {
        stamp_ns: at_rest(10).stamp_ns + 680_000_000,
        ..at_rest(11)
    };
    let v = match e.check(&resumed) {
        Verdict::Outside(v) => v,
        Verdict::Inside => panic!("a stall passed"),
    };
    assert_eq!(
        (v.check, v.value, v.limit),
        (Check::SensorStall, 680.0, 50.0)
    );
    // 50 ms apart is still allowed.
    let mut e = Envelope::new(LIMITS);
    e.check(&at_rest(10));
    let slow = Observation {
        stamp_ns: at_rest(10).stamp_ns + 50_000_000,
        ..at_rest(11)
    };
    assert_eq!(e.check(&slow), Verdict::Inside);

    let mut e = Envelope::new(LIMITS);
    e.check(&Observation {
        wall_clock: false,
        ..at_rest(10)
    });
    let lockstep = Observation {
        wall_clock: false,
        ..resumed
    };
    assert_eq!(e.check(&lockstep), Verdict::Inside);
}

#[test]
fn codes_round_trip() {
    for c in ALL {
        assert_eq!(Check::from_code(c.code()), Some(c));
    }
    assert_eq!(Check::from_code(0), None);
}

proptest! {
    /// NaN or infinity in any field trips, whatever the rest is.
    #[test]
    fn non_finite_values_always_trip(field in 0usize..6, bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]) {
        let mut o = at_rest(0);
        match field {
            0 => o.x_m = bad,
            1 => o.v_m_per_s = bad,
            2 => o.theta_rad = bad,
            3 => o.omega_rad_per_s = bad,
            4 => o.applied_force_n = bad,
            _ => o.command = Some((0, bad)),
        }
        let v = tripped(o);
        prop_assert_eq!(v.check, Check::NonFinite);
        prop_assert_eq!(v.value, field as f64);
    }

    /// Inside means every limit holds.
    #[test]
    fn inside_implies_every_limit(
        x in -0.2f64..0.7, v in -2.0f64..2.0, theta in -0.3f64..0.3, omega in -4.0f64..4.0,
        u in -40.0f64..40.0,
    ) {
        let o = Observation { x_m: x, v_m_per_s: v, theta_rad: theta, omega_rad_per_s: omega, applied_force_n: u, command: Some((0, u)), ..at_rest(0) };
        if verdict(o) == Verdict::Inside {
            prop_assert!(theta.abs() <= LIMITS.max_swing_rad);
            prop_assert!((9.8 * omega / theta.cos().powi(2)).abs() < LIMITS.x4_limit());
            prop_assert!((LIMITS.rail_min_m..=LIMITS.rail_max_m).contains(&x));
            prop_assert!(u.abs() <= LIMITS.max_force_n);
            let room = if v > 0.0 { LIMITS.rail_max_m - x } else { x - LIMITS.rail_min_m };
            prop_assert!(v == 0.0 || v * v / 4.0 < room);
        }
    }
}

const RESET: ResetLimits = ResetLimits {
    max_speed_m_per_s: 0.01,
    max_swing_rad: 0.01,
    max_swing_rate_rad_per_s: 0.02,
};

#[test]
fn the_latch_starts_tripped_and_needs_a_reset_at_rest() {
    let mut latch = Latch::new(Envelope::new(LIMITS), RESET);
    assert_eq!(latch.state(), LatchState::Tripped(TripCause::StartUp));
    assert_eq!(latch.reset(), Err(ResetRefusal::NoObservation));
    latch.observe(&at_rest(0));
    assert_eq!(
        latch.state(),
        LatchState::Tripped(TripCause::StartUp),
        "observing does not arm"
    );
    assert_eq!(latch.reset(), Ok(()));
    assert_eq!(latch.state(), LatchState::Armed);
    assert_eq!(latch.trips(), 0);
}

#[test]
fn a_violation_latches_until_a_reset_the_state_allows() {
    let mut latch = Latch::new(Envelope::new(LIMITS), RESET);
    latch.observe(&at_rest(0));
    latch.reset().unwrap();
    let swinging = Observation {
        theta_rad: 0.25,
        ..at_rest(1)
    };
    let LatchState::Tripped(TripCause::Envelope(v)) = latch.observe(&swinging) else {
        panic!("no trip");
    };
    assert_eq!((v.check, v.value, v.limit), (Check::Swing, 0.25, 0.2));
    // Back inside but still swinging: refused, and says why.
    let settling = Observation {
        theta_rad: 0.05,
        omega_rad_per_s: 0.3,
        ..at_rest(2)
    };
    assert_eq!(
        latch.observe(&settling),
        LatchState::Tripped(TripCause::Envelope(v)),
        "latched: inside again is not armed"
    );
    let refusal = latch.reset().unwrap_err();
    assert_eq!(refusal, ResetRefusal::NotAtRest("swing", 0.05, 0.01));
    assert!(refusal.to_string().contains("not at rest: swing"));
    // Outside: refused naming the check.
    latch.observe(&Observation {
        theta_rad: 0.3,
        ..at_rest(3)
    });
    assert!(matches!(latch.reset(), Err(ResetRefusal::Outside(v)) if v.check == Check::Swing));
    // At rest: accepted.
    latch.observe(&at_rest(4));
    assert_eq!(latch.reset(), Ok(()));
    assert_eq!(latch.trips(), 1);
}

#[test]
fn an_estop_trips_at_once_and_a_nan_reset_is_refused() {
    let mut latch = Latch::new(Envelope::new(LIMITS), RESET);
    latch.observe(&at_rest(0));
    latch.reset().unwrap();
    latch.estop();
    assert_eq!(latch.state(), LatchState::Tripped(TripCause::EStop));
    assert_eq!(latch.trips(), 1);
    assert_eq!(latch.last_trip(), Some((TripCause::EStop, 0)));
    latch.observe(&Observation {
        v_m_per_s: f64::NAN,
        ..at_rest(1)
    });
    assert!(matches!(latch.reset(), Err(ResetRefusal::Outside(v)) if v.check == Check::NonFinite));
    assert_eq!(latch.state(), LatchState::Tripped(TripCause::EStop));
}

const EQ15: PerformanceEnvelope = PerformanceEnvelope {
    alpha_per_s: 0.4,
    x0_m: 0.4,
    beta_x_m: 0.05,
    theta0_rad: 0.05,
    beta_theta_rad: 0.001,
};

fn armed(mode: Eq15Mode) -> Latch {
    // A 1 s tick, so that a few samples span seconds of eq. (15) time, and room for
    // the jumps of `seq` below.
    let limits = Limits {
        max_sensor_gap_ticks: 100,
        max_sensor_interval_ns: u64::MAX,
        ..LIMITS
    };
    let mut latch =
        Latch::new(Envelope::new(limits), RESET).with_eq15(Transient::new(EQ15, 1.0), mode);
    latch.observe(&at_rest(0));
    latch.reset().unwrap();
    latch
}

#[test]
fn eq15_is_timed_from_the_set_point_and_scaled_to_the_move() {
    let mut t = Transient::new(EQ15, 0.001);
    let at = |seq, x_m, theta_rad| Observation {
        x_m,
        theta_rad,
        ..at_rest(seq)
    };
    assert_eq!(t.check(&at(5, 9.0, 0.0)), None, "no set-point, no check");
    // A 0.5 m move: longer than x0 = 0.4, so it starts inside a bound of 0.5.
    t.set_target(100, 0.5, 0.0);
    assert_eq!(t.check(&at(100, 0.0, 0.0)), None);
    // After 5 s: (0.5 - 0.05) e^-2 + 0.05 = 0.1109 m.
    let v = t.check(&at(5100, 0.5 - 0.12, 0.0)).unwrap();
    assert_eq!(v.check, Check::Eq15Position);
    assert!((v.limit - (0.45 * (-2f64).exp() + 0.05)).abs() < 1e-12);
    assert_eq!(t.check(&at(5100, 0.5 - 0.11, 0.0)), None);
    // The swing bound: (0.05 - 0.001) e^-2 + 0.001 = 0.00763 rad at 5 s.
    assert_eq!(t.check(&at(5100, 0.5, 0.007)), None);
    assert_eq!(
        t.check(&at(5100, 0.5, -0.008)).map(|v| v.check),
        Some(Check::Eq15Swing)
    );
    assert_eq!(
        t.check(&at(5100, f64::NAN, 0.0)).map(|v| v.check),
        Some(Check::Eq15Position)
    );
}

#[test]
fn eq15_warns_or_trips_as_configured_and_restarts_on_reset() {
    let far = |seq| Observation {
        x_m: 0.3,
        ..at_rest(seq)
    };
    let mut warn = armed(Eq15Mode::Warn);
    warn.set_target(0.0);
    // At t = 10 s the bound is 0.35 e^-4 + 0.05 = 0.056 m; 0.3 m off warns, no trip.
    assert_eq!(warn.observe(&far(10)), LatchState::Armed);
    assert_eq!(warn.warnings().0, 1);
    assert_eq!(warn.warnings().1.unwrap().check, Check::Eq15Position);

    let mut trip = armed(Eq15Mode::Trip);
    trip.set_target(0.0);
    let LatchState::Tripped(TripCause::Envelope(v)) = trip.observe(&far(10)) else {
        panic!("no trip");
    };
    assert_eq!(v.check, Check::Eq15Position);
    // The reset (at rest, 0.3 m from the target) restarts the clock from here: armed.
    trip.observe(&far(11));
    assert_eq!(trip.reset(), Ok(()));
    // One second after the reset the bound is 0.35 e^-0.4 + 0.05 = 0.285 m.
    let closer = Observation {
        x_m: 0.28,
        ..at_rest(12)
    };
    assert_eq!(trip.observe(&closer), LatchState::Armed);

    let mut off = armed(Eq15Mode::Off);
    off.set_target(0.0);
    assert_eq!(off.observe(&far(10)), LatchState::Armed);
    assert_eq!(off.warnings().0, 0);
}

const RECOVERY: RecoveryLimits = RecoveryLimits {
    max_force_n: 5.0,
    max_speed_m_per_s: 0.25,
    settle_ticks: 3,
    swing_margin_rad: 0.02,
};

/// A latch tripped by an e-stop at tick 1, the payload swinging through zero at
/// `omega` rad/s at tick 2.
fn tripped_swinging(omega: f64) -> Latch {
    let mut latch = Latch::new(Envelope::new(LIMITS), RESET).with_recovery(RECOVERY);
    latch.observe(&at_rest(0));
    latch.reset().unwrap();
    latch.observe(&at_rest(1));
    latch.estop();
    latch.observe(&Observation {
        omega_rad_per_s: omega,
        ..at_rest(2)
    });
    latch
}

#[test]
fn a_recovery_allows_force_within_its_limits_and_arms_after_settling() {
    let mut latch = tripped_swinging(0.3);
    assert!(matches!(
        latch.reset(),
        Err(ResetRefusal::NotAtRest("swing rate", ..))
    ));
    assert_eq!(latch.recover(), Ok(()));
    assert_eq!(latch.state(), LatchState::Recovering);
    assert_eq!(latch.recovery(), Some((2, LIMITS.max_swing_rad)));
    // Damping: force within the recovery's limit, still swinging.
    let damping = Observation {
        omega_rad_per_s: 0.1,
        applied_force_n: 4.0,
        command: Some((3, 4.5)),
        v_m_per_s: 0.1,
        ..at_rest(3)
    };
    assert_eq!(latch.observe(&damping), LatchState::Recovering);
    // At rest for settle_ticks = 3 ticks in a row: armed on the third, not before.
    assert_eq!(latch.observe(&at_rest(4)), LatchState::Recovering);
    assert_eq!(latch.observe(&at_rest(5)), LatchState::Recovering);
    assert_eq!(latch.observe(&at_rest(6)), LatchState::Armed);
    assert_eq!(
        (latch.recoveries(), latch.trips(), latch.recovery()),
        (1, 1, None)
    );
}

#[test]
fn a_tick_away_from_rest_restarts_the_settling_count() {
    let mut latch = tripped_swinging(0.3);
    latch.recover().unwrap();
    latch.observe(&at_rest(3));
    latch.observe(&at_rest(4));
    let moving = Observation {
        v_m_per_s: 0.05,
        ..at_rest(5)
    };
    assert_eq!(latch.observe(&moving), LatchState::Recovering);
    assert_eq!(latch.observe(&at_rest(6)), LatchState::Recovering);
    assert_eq!(latch.observe(&at_rest(7)), LatchState::Recovering);
    assert_eq!(latch.observe(&at_rest(8)), LatchState::Armed);
}

#[test]
fn a_recovery_trips_beyond_its_force_or_speed_limit_and_on_the_envelope() {
    let cases: [(Observation, Check); 4] = [
        (
            Observation {
                applied_force_n: 5.5,
                ..at_rest(3)
            },
            Check::RecoveryForce,
        ),
        (
            Observation {
                command: Some((6, -6.0)),
                ..at_rest(6)
            },
            Check::RecoveryForce,
        ),
        (
            Observation {
                v_m_per_s: -0.3,
                ..at_rest(3)
            },
            Check::RecoverySpeed,
        ),
        (
            Observation {
                x_m: 0.65,
                ..at_rest(3)
            },
            Check::RailHigh,
        ),
    ];
    for (o, check) in cases {
        let mut latch = tripped_swinging(0.3);
        latch.recover().unwrap();
        for seq in 3..o.seq {
            latch.observe(&Observation {
                v_m_per_s: 0.1,
                ..at_rest(seq)
            });
        }
        let LatchState::Tripped(TripCause::Envelope(v)) = latch.observe(&o) else {
            panic!("{o:?} did not trip the recovery");
        };
        assert_eq!(v.check, check, "{o:?}");
        assert_eq!((latch.trips(), latch.recovery()), (2, None));
    }
    // A command of before the controller could know of the recovery is not held to its
    // limit (the I/O process does not apply it); its applied force would be.
    let mut latch = tripped_swinging(0.3);
    latch.recover().unwrap();
    let early = Observation {
        command: Some((2 + COMMAND_GRACE_TICKS, -6.0)),
        ..at_rest(2 + COMMAND_GRACE_TICKS)
    };
    assert_eq!(latch.observe(&early), LatchState::Recovering);
    // An e-stop ends a recovery too.
    let mut latch = tripped_swinging(0.3);
    latch.recover().unwrap();
    latch.estop();
    assert_eq!(latch.state(), LatchState::Tripped(TripCause::EStop));
    assert_eq!(latch.recovery(), None);
}

#[test]
fn a_recovery_is_refused_outside_the_envelope_too_fast_or_unconfigured() {
    let mut latch = tripped_swinging(0.3);
    latch.observe(&Observation {
        hardware_stop: 1,
        ..at_rest(3)
    });
    assert!(
        matches!(latch.recover(), Err(ResetRefusal::Outside(v)) if v.check == Check::HardwareStop)
    );
    latch.observe(&Observation {
        v_m_per_s: 0.3,
        ..at_rest(4)
    });
    assert_eq!(
        latch.recover(),
        Err(ResetRefusal::NotAtRest("speed", 0.3, 0.25))
    );
    assert!(matches!(latch.state(), LatchState::Tripped(_)));
    let mut plain = Latch::new(Envelope::new(LIMITS), RESET);
    plain.observe(&at_rest(0));
    assert_eq!(plain.recover(), Err(ResetRefusal::NoRecovery));
}

#[test]
fn a_swing_beyond_the_limit_is_recovered_within_the_amplitude_it_began_with() {
    // Tripped on the swing, which goes on (an undamped payload): 0.25 rad against the
    // 0.2 rad limit, caught on the way down.
    let mut latch = Latch::new(Envelope::new(LIMITS), RESET).with_recovery(RECOVERY);
    latch.observe(&at_rest(0));
    latch.reset().unwrap();
    let wide = |seq, theta_rad, omega_rad_per_s| Observation {
        theta_rad,
        omega_rad_per_s,
        ..at_rest(seq)
    };
    assert!(matches!(
        latch.observe(&wide(1, 0.25, 0.0)),
        LatchState::Tripped(_)
    ));
    latch.observe(&wide(2, 0.22, -0.5));
    let amplitude = Envelope::new(LIMITS).swing_amplitude_rad(0.22, -0.5);
    assert!(amplitude > 0.22 && amplitude < 0.3, "{amplitude}");
    assert_eq!(latch.recover(), Ok(()));
    let (_, limit) = latch.recovery().unwrap();
    assert!((limit - (amplitude + 0.02)).abs() < 1e-12);
    // Swinging beyond the envelope's limit but within the recovery's: on it goes.
    assert_eq!(latch.observe(&wide(3, -0.21, 0.0)), LatchState::Recovering);
    // Wider than it began: trips.
    let LatchState::Tripped(TripCause::Envelope(v)) = latch.observe(&wide(4, limit + 0.01, 0.0))
    else {
        panic!("a growing swing did not trip");
    };
    assert_eq!((v.check, v.limit), (Check::Swing, limit));
    // A swing beyond the limit with a rail violation as well: refused on the rail.
    let mut latch = Latch::new(Envelope::new(LIMITS), RESET).with_recovery(RECOVERY);
    latch.observe(&Observation {
        x_m: 0.65,
        ..wide(0, 0.22, -0.5)
    });
    assert!(matches!(latch.recover(), Err(ResetRefusal::Outside(v)) if v.check == Check::RailHigh));
}

proptest! {
    /// Whatever a recovery sees, the latch is never armed or recovering on a tick whose
    /// state the recovery's limits or the envelope forbid.
    #[test]
    fn a_recovery_never_passes_a_state_its_limits_forbid(
        steps in proptest::collection::vec(
            (-0.3f64..0.3, -0.5f64..0.5, -0.3f64..0.3, -1.0f64..1.0, -8.0f64..8.0), 1..40),
    ) {
        let mut latch = tripped_swinging(0.3);
        latch.recover().unwrap();
        for (i, (x, v, theta, omega, u)) in steps.into_iter().enumerate() {
            let o = Observation {
                x_m: x, v_m_per_s: v, theta_rad: theta, omega_rad_per_s: omega,
                applied_force_n: u, command: Some((3 + i as u64, u)),
                ..at_rest(3 + i as u64)
            };
            let state = latch.observe(&o);
            if !matches!(state, LatchState::Tripped(_)) {
                prop_assert!(v.abs() <= RECOVERY.max_speed_m_per_s);
                prop_assert!(u.abs() <= RECOVERY.max_force_n);
                prop_assert!(theta.abs() <= LIMITS.max_swing_rad);
                prop_assert!((LIMITS.rail_min_m..=LIMITS.rail_max_m).contains(&x));
            }
            if matches!(state, LatchState::Tripped(_)) {
                prop_assert_eq!(latch.recovery(), None);
                break;
            }
        }
    }
}
