//! Checks of the sensor model and the velocity estimator.

use crane_plant::State;
use crane_sensing::{Encoder, SensorModel, SensorSpec, VelocityEstimator};
use proptest::prelude::*;

const T: f64 = 0.001;

#[test]
fn estimator_tracks_a_ramp_with_the_filter_lag() {
    // For p = v t the estimate converges to v exactly (the backward difference of a
    // ramp is exact); the lag shows up as an offset of tau in position, not velocity.
    let mut est = VelocityEstimator::new(T, 0.005);
    let mut v = 0.0;
    for k in 0..200 {
        v = est.update(0.3 * k as f64 * T);
    }
    assert!((v - 0.3).abs() < 1e-9, "estimate {v}");
}

#[test]
fn estimator_step_response_is_first_order_with_tau() {
    // A velocity step from 0 to 1 m/s: after tau the estimate is at 1 - 1/e.
    let tau = 0.01;
    let mut est = VelocityEstimator::new(T, tau);
    est.update(0.0);
    let mut v = 0.0;
    for k in 1..=10 {
        v = est.update(k as f64 * T);
    }
    let expected = 1.0 - (-1.0_f64).exp();
    assert!(
        (v - expected).abs() < 1e-12,
        "after tau: {v}, expected {expected}"
    );
}

#[test]
fn estimated_velocity_of_a_sine_is_close_and_lags_by_about_tau() {
    // The swing: theta = A sin(w t) at the crane's swing frequency, 8000 counts/rev.
    let spec = SensorSpec::DEFAULT;
    let mut sensors = SensorModel::new(&spec, T);
    let (a, w) = (0.05, 4.63);
    let tau = spec.angular_rate_filter_tau_s;
    let mut worst = 0.0_f64;
    let mut sum_sq = 0.0;
    let mut n = 0.0;
    for k in 0..5000 {
        let t = k as f64 * T;
        let truth = State {
            theta_rad: a * (w * t).sin(),
            omega_rad_per_s: a * w * (w * t).cos(),
            ..State::REST
        };
        let m = sensors.measure(&truth);
        if t > 0.2 {
            // Compare with the true rate delayed by the filter lag tau + T/2.
            let lagged = a * w * (w * (t - tau - T / 2.0)).cos();
            let err = m.estimate.omega_rad_per_s - lagged;
            worst = worst.max(err.abs());
            sum_sq += err * err;
            n += 1.0;
        }
    }
    // Peak rate 0.23 rad/s. What is left is quantisation: one count (0.79 mrad) seen by
    // the backward difference as a jump of q/T, of which the filter passes (1 - a).
    let q = 1.0 / spec.angle_counts_per_rad;
    let one_count = q / T * (1.0 - (-T / tau).exp());
    let rms = (sum_sq / n).sqrt();
    assert!(
        worst < one_count,
        "worst deviation {worst} rad/s, one filtered count {one_count}"
    );
    assert!(rms < 0.5 * one_count, "rms deviation {rms} rad/s");
}

#[test]
fn ideal_sensors_report_the_truth() {
    let spec = SensorSpec {
        ideal: true,
        ..SensorSpec::DEFAULT
    };
    let mut sensors = SensorModel::new(&spec, T);
    let truth = State {
        x_m: 0.1234567,
        v_m_per_s: 0.3,
        theta_rad: 0.01,
        omega_rad_per_s: -0.2,
    };
    assert_eq!(sensors.measure(&truth).estimate, truth);
}

#[test]
fn noise_is_reproducible_from_the_seed() {
    let spec = SensorSpec {
        position_noise_std_m: 1e-4,
        angle_noise_std_rad: 1e-3,
        noise_seed: 42,
        ..SensorSpec::DEFAULT
    };
    let run = |spec: &SensorSpec| {
        let mut s = SensorModel::new(spec, T);
        (0..100)
            .map(|_| s.measure(&State::REST).position_counts)
            .collect::<Vec<_>>()
    };
    let a = run(&spec);
    assert_eq!(a, run(&spec));
    assert_ne!(
        a,
        run(&SensorSpec {
            noise_seed: 43,
            ..spec
        })
    );
    assert!(
        a.iter().any(|&c| c != 0),
        "noise of 10 counts std must show"
    );
}

proptest! {
    #[test]
    fn quantisation_error_is_at_most_half_a_count(x in -5.0..5.0_f64, cpu in 10.0..1e6_f64) {
        let e = Encoder { counts_per_unit: cpu };
        prop_assert!((e.value(e.count(x)) - x).abs() <= 0.5 / cpu + 1e-12);
    }
}
