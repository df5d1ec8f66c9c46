//! The simulated crane and the offline (in-process) closed loop.
//!
//! - [`SimulatedCrane`]: the plant of `crane-plant` plus the sensors of
//!   `crane-sensing`, advanced one control period at a time. It is what the simulated
//!   I/O process and the fake GTS-400 board run, tick by tick.
//! - [`run_closed_loop`]: sensor sample → controller → force held over the period →
//!   plant, at the control period, as fast as the CPU allows, reporting every tick to
//!   an observer and returning the [`Metrics`]. No IPC, no threads, no clock.
//!
//! Within tick `k` (time `t_k = k T`): the sensors sample the state at `t_k`, the
//! controller computes `u_k` from that sample, and the plant integrates
//! `[t_k, t_k + T]` with `u_k` held. This is the order of the real-time pipeline, with
//! the compute delay inside the tick neglected.
//!
//! ```
//! use crane_control::{AnyController, ForceLimit, Limited, Lqr, LqrGain, Setpoint};
//! use crane_metrics::MetricsSpec;
//! use crane_plant::{CraneParams, Disturbance, Friction, Plant, State};
//! use crane_sensing::SensorSpec;
//! use crane_simulator::{run_closed_loop, SimulatedCrane};
//!
//! let plant = Plant::new(CraneParams::PAPER, Friction::NONE, Disturbance::None, 0.001, 10);
//! let mut crane = SimulatedCrane::new(plant, State::REST, &SensorSpec::DEFAULT);
//! let lqr = Lqr::new(&CraneParams::PAPER, LqrGain::Direct { k: [3.1623, 4.3898, -5.7902, -2.7238] }, None, 0.001)?;
//! let mut ctl = Limited::new(AnyController::Lqr(lqr), ForceLimit::new(30.0));
//! let m = run_closed_loop(&mut crane, &mut ctl, Setpoint { target_m: 0.4 }, 10_000, MetricsSpec::PAPER, |_| {});
//! assert!(m.transport_time_s.is_some());
//! # Ok::<(), crane_control::LqrDesignError>(())
//! ```

use crane_control::{AnyController, Command, Limited, Setpoint};
use crane_metrics::{MetricSample, Metrics, MetricsAccumulator, MetricsSpec};
use crane_plant::{Plant, State};
use crane_sensing::{Measurement, SensorModel, SensorSpec};

/// The plant and its sensors, advanced one control period at a time.
#[derive(Debug, Clone)]
pub struct SimulatedCrane {
    plant: Plant,
    initial: State,
    state: State,
    sensors: SensorModel,
    tick: u64,
}

impl SimulatedCrane {
    /// A crane in `initial` at tick 0.
    pub fn new(plant: Plant, initial: State, sensors: &SensorSpec) -> Self {
        SimulatedCrane {
            plant,
            initial,
            state: initial,
            sensors: SensorModel::new(sensors, plant.period_s()),
            tick: 0,
        }
    }

    /// Sample the sensors at the current tick. Call once per tick, before
    /// [`SimulatedCrane::advance`].
    #[inline]
    pub fn sample(&mut self) -> Measurement {
        self.sensors.measure(&self.state)
    }

    /// Apply `force_n` over the current period and move to the next tick.
    #[inline]
    pub fn advance(&mut self, force_n: f64) {
        self.state = self.plant.advance(self.state, self.time_s(), force_n);
        self.tick += 1;
    }

    /// The true state at the current tick.
    pub fn state(&self) -> State {
        self.state
    }

    /// The current tick number.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Plant time of the current tick, `tick * T` (computed from the tick count, so it
    /// does not drift by accumulated rounding).
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.plant.period_s()
    }

    /// The plant model.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, to change what the hardware around it does (the I/O device's brake).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// Back to the initial state at tick 0 (sensors reset and re-seeded).
    pub fn reset(&mut self) {
        self.state = self.initial;
        self.sensors.reset();
        self.tick = 0;
    }
}

/// Everything that happened in one tick of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickRecord {
    /// Tick number.
    pub tick: u64,
    /// Plant time at the start of the tick.
    pub t_s: f64,
    /// True state at the start of the tick.
    pub truth: State,
    /// The sensor sample the controller got.
    pub measurement: Measurement,
    /// The limited command applied over the tick.
    pub command: Command,
    /// The external disturbance force on the trolley at the start of the tick.
    pub disturbance_n: f64,
}

impl TickRecord {
    /// What the metrics score of this tick: the true state and the applied force. Every
    /// run, offline or over the processes, is scored through this one function.
    pub fn metric_sample(&self) -> MetricSample {
        MetricSample {
            t_s: self.t_s,
            x_m: self.truth.x_m,
            theta_rad: self.truth.theta_rad,
            force_n: self.command.force_n,
        }
    }
}

/// Run `ticks` control periods of the closed loop from the crane's current state,
/// calling `observe` once per tick, and score the run on the true state.
///
/// Allocation-free apart from what `observe` does.
pub fn run_closed_loop(
    crane: &mut SimulatedCrane,
    controller: &mut Limited<AnyController>,
    setpoint: Setpoint,
    ticks: u64,
    spec: MetricsSpec,
    observe: impl FnMut(&TickRecord),
) -> Metrics {
    run_closed_loop_with(
        crane,
        controller,
        |_| setpoint,
        setpoint.target_m,
        ticks,
        spec,
        observe,
    )
}

/// [`run_closed_loop`] with the set-point of each tick given by `setpoint_at(tick)` (a
/// run with several moves, replayed from its record), the metrics scored against
/// `score_target_m`.
///
/// Allocation-free apart from what `setpoint_at` and `observe` do.
pub fn run_closed_loop_with(
    crane: &mut SimulatedCrane,
    controller: &mut Limited<AnyController>,
    mut setpoint_at: impl FnMut(u64) -> Setpoint,
    score_target_m: f64,
    ticks: u64,
    spec: MetricsSpec,
    mut observe: impl FnMut(&TickRecord),
) -> Metrics {
    let period = crane.plant().period_s();
    let mut metrics = MetricsAccumulator::new(spec, score_target_m, period);
    for _ in 0..ticks {
        let t_s = crane.time_s();
        let truth = crane.state();
        let measurement = crane.sample();
        let command = controller.step(&measurement.estimate, &setpoint_at(crane.tick()));
        // What the actuator applies is the limited force: the model-based laws predict
        // with it, as they do with the I/O process's `applied_force_n` on the rig.
        controller.observe_applied(command.force_n);
        let record = TickRecord {
            tick: crane.tick(),
            t_s,
            truth,
            measurement,
            command,
            disturbance_n: crane.plant().disturbance.force_n(t_s),
        };
        metrics.push(&record.metric_sample());
        observe(&record);
        crane.advance(command.force_n);
    }
    metrics.finish()
}
