//! The simulator's sensors.

use crate::{Encoder, StateEstimator};
use crane_plant::State;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// What the simulated sensors are like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSpec {
    /// Report the true state (no noise, no quantisation, true velocities).
    pub ideal: bool,
    /// Trolley encoder resolution, counts per metre.
    pub position_counts_per_m: f64,
    /// Rope-angle encoder resolution, counts per radian.
    pub angle_counts_per_rad: f64,
    /// Standard deviation of Gaussian noise on the trolley position before quantisation
    /// (0 for none).
    pub position_noise_std_m: f64,
    /// Standard deviation of Gaussian noise on the rope angle before quantisation.
    pub angle_noise_std_rad: f64,
    /// Seed of the noise generator (ChaCha8: the same seed gives the same noise on
    /// every platform and build).
    pub noise_seed: u64,
    /// Time constant of the trolley velocity filter ([`crate::VelocityEstimator`]).
    pub velocity_filter_tau_s: f64,
    /// Time constant of the rope angular-rate filter.
    pub angular_rate_filter_tau_s: f64,
}

impl SensorSpec {
    /// The defaults of `config/sim.toml`: a 10 µm trolley encoder, an 8000 counts/rev
    /// angle encoder, no noise, 5 ms and 10 ms velocity filters.
    pub const DEFAULT: SensorSpec = SensorSpec {
        ideal: false,
        position_counts_per_m: 100_000.0,
        angle_counts_per_rad: 8000.0 / core::f64::consts::TAU,
        position_noise_std_m: 0.0,
        angle_noise_std_rad: 0.0,
        noise_seed: 1,
        velocity_filter_tau_s: 0.005,
        angular_rate_filter_tau_s: 0.01,
    };
}

/// One sensor sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Trolley encoder count (0 for ideal sensors).
    pub position_counts: i64,
    /// Rope-angle encoder count (0 for ideal sensors).
    pub angle_counts: i64,
    /// The state estimate the controller gets.
    pub estimate: State,
}

/// Simulated sensors: noise, quantisation and the velocity estimator of the rig.
#[derive(Debug, Clone)]
pub struct SensorModel {
    spec: SensorSpec,
    position: Encoder,
    angle: Encoder,
    estimator: StateEstimator,
    rng: ChaCha8Rng,
}

impl SensorModel {
    /// Sensors sampled every `period_s`.
    pub fn new(spec: &SensorSpec, period_s: f64) -> Self {
        SensorModel {
            spec: *spec,
            position: Encoder {
                counts_per_unit: spec.position_counts_per_m,
            },
            angle: Encoder {
                counts_per_unit: spec.angle_counts_per_rad,
            },
            estimator: StateEstimator::new(
                period_s,
                spec.velocity_filter_tau_s,
                spec.angular_rate_filter_tau_s,
            ),
            rng: ChaCha8Rng::seed_from_u64(spec.noise_seed),
        }
    }

    /// Sample the true state `truth`. Call once per period.
    pub fn measure(&mut self, truth: &State) -> Measurement {
        if self.spec.ideal {
            return Measurement {
                position_counts: 0,
                angle_counts: 0,
                estimate: *truth,
            };
        }
        let x = truth.x_m + self.noise(self.spec.position_noise_std_m);
        let theta = truth.theta_rad + self.noise(self.spec.angle_noise_std_rad);
        let position_counts = self.position.count(x);
        let angle_counts = self.angle.count(theta);
        let estimate = self.estimator.update(
            self.position.value(position_counts),
            self.angle.value(angle_counts),
        );
        Measurement {
            position_counts,
            angle_counts,
            estimate,
        }
    }

    /// Back to the state at construction: estimator history cleared, noise generator
    /// re-seeded.
    pub fn reset(&mut self) {
        self.estimator.reset();
        self.rng = ChaCha8Rng::seed_from_u64(self.spec.noise_seed);
    }

    fn noise(&mut self, std: f64) -> f64 {
        if std > 0.0 {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            n * std
        } else {
            0.0
        }
    }
}
