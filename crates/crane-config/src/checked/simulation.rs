//! `[simulation]`: the integrator and the simulated rig's safety hardware.

use super::checker::{At, Checker, at};
use super::range::{POSITION, closed};
use crate::echo::value;
use crate::raw::RawSimulation;

/// `[simulation]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationConfig {
    /// RK4 steps per control period, `1..=1000`.
    pub rk4_substeps: u32,
    /// The simulated trolley brake in the I/O device's safe state: Coulomb friction
    /// added to the rail's, N, `0..=1000`.
    pub safe_state_brake_n: f64,
    /// crane-sim's limit switches: active at or beyond `(negative, positive)`, m.
    pub limit_switches_m: (f64, f64),
}

/// The checked `[simulation]`.
pub(super) fn check(c: &mut Checker, sim: At<&RawSimulation>) -> SimulationConfig {
    let switches = at!(sim.limit_switches_m);
    let negative = c.f(&switches.index(0), POSITION);
    let positive = c.f(&switches.index(1), POSITION);
    if negative >= positive {
        c.other(
            &switches.path,
            format!(
                "[{}, {}]",
                value(switches.value[0]),
                value(switches.value[1])
            ),
            "[negative, positive] with negative < positive",
        );
    }
    SimulationConfig {
        limit_switches_m: (negative, positive),
        safe_state_brake_n: c.f(&at!(sim.safe_state_brake_n), closed(0.0, 1000.0)),
        rk4_substeps: c.int(&at!(sim.rk4_substeps), 1, 1000) as u32,
    }
}
