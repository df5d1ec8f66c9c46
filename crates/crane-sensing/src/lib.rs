//! From encoder counts to a state estimate.
//!
//! The controller never sees the true plant state, on the rig or in the simulator: it
//! sees quantised encoder positions and velocities estimated from them. This crate
//! holds both halves so the simulator shows the controller what the board would:
//!
//! - [`Encoder`]: counts per unit and the quantisation of a position to whole counts.
//! - [`VelocityEstimator`]: the filtered differentiator that turns successive positions
//!   into a velocity. [`StateEstimator`] runs one for the trolley and one for the rope
//!   angle. The GTS-400 driver uses exactly this estimator on its encoder readings.
//! - [`SensorModel`]: the simulator's sensors: seeded Gaussian noise, quantisation, then
//!   the estimator, or the true state when configured as ideal.
//!
//! ```
//! use crane_plant::State;
//! use crane_sensing::{SensorModel, SensorSpec};
//!
//! let mut sensors = SensorModel::new(&SensorSpec::DEFAULT, 0.001);
//! let m = sensors.measure(&State { x_m: 0.123456, ..State::REST });
//! assert_eq!(m.position_counts, 12346); // 100 000 counts per metre
//! assert!((m.estimate.x_m - 0.12346).abs() < 1e-12);
//! ```
//!
//! Pure: no I/O, no clocks; the caller supplies samples at the fixed period.

mod encoder;
mod estimator;
mod model;

pub use encoder::Encoder;
pub use estimator::{StateEstimator, VelocityEstimator};
pub use model::{Measurement, SensorModel, SensorSpec};
