//! `[plant]`: the simulated crane (the truth).

use super::checker::{At, Checker, at};
use super::crane;
use super::range::{POSITION, RATE, Range, closed, open, open_closed};
use crate::raw::{RawDisturbance, RawInitial, RawPlant};
use crane_plant::{CraneParams, Disturbance, Friction, State};
use std::f64::consts::FRAC_PI_2;

/// `[plant]`: the simulated crane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConfig {
    /// Masses, rope length, gravity.
    pub params: CraneParams,
    /// Rail friction, eq. (3).
    pub friction: Friction,
    /// Viscous damping of the swing at the rope's pivot, N m s/rad, `0..=100`.
    pub pivot_damping_n_m_s: f64,
    /// State at the start of a run.
    pub initial: State,
    /// External disturbance.
    pub disturbance: Disturbance,
}

const VELOCITY: Range = closed(-100.0, 100.0);
/// Strictly inside a quarter turn: the model's `cos(theta)` must not vanish.
const ANGLE: Range = open(-FRAC_PI_2, FRAC_PI_2);
const TIME: Range = closed(0.0, 1.0e6);
const DURATION: Range = open_closed(0.0, 1.0e6);
const FORCE: Range = closed(-1.0e5, 1.0e5);
const FREQUENCY: Range = open_closed(0.0, 1.0e3);
const PHASE: Range = closed(-1.0e3, 1.0e3);

/// The checked `[plant]`.
pub(super) fn check(c: &mut Checker, plant: At<&RawPlant>) -> PlantConfig {
    PlantConfig {
        params: crane::params!(c, plant),
        friction: crane::friction(c, at!(plant.friction)),
        pivot_damping_n_m_s: c.f(&at!(plant.pivot_damping_n_m_s_per_rad), closed(0.0, 100.0)),
        initial: initial(c, at!(plant.initial)),
        disturbance: disturbance(c, at!(plant.disturbance)),
    }
}

/// `[plant.initial]`.
fn initial(c: &mut Checker, initial: At<RawInitial>) -> State {
    State {
        x_m: c.f(&at!(initial.position_m), POSITION),
        v_m_per_s: c.f(&at!(initial.velocity_m_per_s), VELOCITY),
        theta_rad: c.f(&at!(initial.angle_rad), ANGLE),
        omega_rad_per_s: c.f(&at!(initial.angular_rate_rad_per_s), RATE),
    }
}

/// `[plant.disturbance]`, whichever `kind` it is.
fn disturbance(c: &mut Checker, d: At<RawDisturbance>) -> Disturbance {
    match d.value {
        RawDisturbance::None => Disturbance::None,
        RawDisturbance::TrolleyPulse {
            start_s,
            duration_s,
            force_n,
        } => Disturbance::TrolleyPulse {
            start_s: c.f(&at!(d, start_s), TIME),
            duration_s: c.f(&at!(d, duration_s), DURATION),
            force_n: c.f(&at!(d, force_n), FORCE),
        },
        RawDisturbance::PayloadKick {
            time_s,
            delta_omega_rad_per_s,
        } => Disturbance::PayloadKick {
            time_s: c.f(&at!(d, time_s), TIME),
            delta_omega_rad_per_s: c.f(&at!(d, delta_omega_rad_per_s), RATE),
        },
        RawDisturbance::Sinusoid {
            start_s,
            amplitude_n,
            frequency_hz,
            phase_rad,
        } => Disturbance::Sinusoid {
            start_s: c.f(&at!(d, start_s), TIME),
            amplitude_n: c.f(&at!(d, amplitude_n), FORCE),
            frequency_hz: c.f(&at!(d, frequency_hz), FREQUENCY),
            phase_rad: c.f(&at!(d, phase_rad), PHASE),
        },
    }
}
