//! Validation of the raw file into checked types.

use crate::echo::{bound, string, value};
use crate::raw::{
    RawAdaptive, RawConfig, RawCrane, RawDisturbance, RawFaults, RawFriction, RawPlanner,
    RawRealtime, RawRuntime, RawSupervisor, RawTracking,
};
use crate::{ConfigError, FieldError, cross};
use crane_control::{
    Adaptive, AdaptiveFunnels, AdaptiveGains, AdaptiveParams, AdaptiveStart, AnyController,
    FilterStart, ForceLimit, FrictionFeedForward, FunnelSpec, Limited, Lqr, LqrGain,
    PlannedTracking, PlannerSpec, ReplanSpec, Smc, SmcGains, TrackingParams,
    observer::ObserverGains,
};
use crane_metrics::{MetricsSpec, PerformanceEnvelope};
use crane_plant::transform::RopeGeometry;
use crane_plant::{CraneParams, Disturbance, Friction, Plant, State};
use crane_sensing::SensorSpec;
use std::f64::consts::FRAC_PI_2;
use std::fmt;

/// A checked configuration. Every field holds a value inside its documented range.
#[derive(Debug, Clone)]
pub struct Config {
    /// The simulated plant (the truth).
    pub plant: PlantConfig,
    /// Integrator settings.
    pub simulation: SimulationConfig,
    /// The simulated sensors.
    pub sensors: SensorSpec,
    /// The controller.
    pub control: ControlConfig,
    /// How moves are scored.
    pub metrics: MetricsConfig,
    /// The processes, channels and tick.
    pub runtime: RuntimeConfig,
    /// The supervisor: its safety envelope (gravity and rope length from
    /// `[control.model]`: the supervisor, like the controllers, does not know the truth)
    /// and when it accepts a reset.
    pub supervisor: SupervisorConfig,
    /// Where and how the logger writes run files.
    pub logger: LoggerConfig,
    /// The GTS-400 board (`crane-gts400`; docs/rig.md).
    pub gts400: Gts400Config,
    /// Faults the simulator injects (none by default).
    pub faults: Faults,
    /// Where it came from (for error messages of later stages).
    pub source_name: String,
    pub(crate) raw: RawConfig,
}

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

/// `[metrics]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsConfig {
    /// The thresholds of `crane-metrics`.
    pub spec: MetricsSpec,
    /// The eq. (15) envelope drawn beside the runs.
    pub envelope: PerformanceEnvelope,
}

/// `[supervisor]`: the envelope and the reset rule (docs/safety.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorConfig {
    /// The envelope's limits.
    pub limits: crane_envelope::Limits,
    /// When an operator's reset is accepted.
    pub reset: crane_envelope::ResetLimits,
    /// The restricted mode of a supervised recovery (`cranectl reset --recover`).
    pub recovery: crane_envelope::RecoveryLimits,
    /// The optional eq. (15) check (bounds from `[metrics]`): off, warn or trip.
    pub eq15: crane_envelope::Eq15Mode,
}

/// `[gts400]`: the board and its wiring (docs/rig.md). Encoder resolutions and the
/// velocity filters are those of `[sensors]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gts400Config {
    /// The vendor library, an explicit path (Debian's `libgts.so` is another library).
    pub library: std::path::PathBuf,
    /// `GT_Open(channel, param)`.
    pub channel: i16,
    /// See `channel`.
    pub param: i16,
    /// A board configuration file for `GT_LoadConfig` (`None`: not loaded).
    pub board_config: Option<std::path::PathBuf>,
    /// The trolley's axis, `1..=8`.
    pub axis: i16,
    /// The DAC driving the servo in force (torque) mode, `1..=8`.
    pub dac: i16,
    /// The encoder of the trolley position (the servo motor's), `1..=8`.
    pub position_encoder: i16,
    /// The encoder of the swing-angle sensor, `1..=8` (not public: docs/rig.md).
    pub angle_encoder: i16,
    /// `+1` or `-1`: the sign that makes positive x toward the far rail end.
    pub position_sign: f64,
    /// `+1` or `-1`: the sign that makes theta positive as the paper defines it.
    pub angle_sign: f64,
    /// Force per volt of DAC output, N/V.
    pub newton_per_volt: f64,
    /// The largest DAC output allowed, V, `(0, 10]`.
    pub max_volts: f64,
    /// Zero both encoders at start-up (the trolley at the rail's origin, the payload
    /// hanging still).
    pub zero_encoders_at_start: bool,
    /// The servo-enable output index for `GT_SetDoBit` (`None`: `GT_AxisOn`/`Off` only).
    pub servo_enable_output: Option<i16>,
    /// The general output of the brake (`None`: no brake).
    pub brake_output: Option<i16>,
}

/// `[logger]`: the run files (docs/run-file.md).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggerConfig {
    /// The directory of the run files (relative: to the working directory).
    pub dir: std::path::PathBuf,
    /// The longest a record waits in memory before it is written, ms, `1..=1000`.
    pub flush_interval_ms: u32,
    /// The logger refuses to start, and stops writing, below this much free space, MiB,
    /// `0..=1_000_000`.
    pub min_free_mib: u64,
}

/// `[faults]`: what the simulator injects, for the fault tests and for trying the
/// supervisor (docs/safety.md). Only `crane-sim` honours it; tick numbers count from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Faults {
    /// The angle in this tick's sensor sample is NaN (a failed read).
    pub nan_angle_at_tick: Option<u64>,
    /// The hardware e-stop input reads active from this tick, for this many ticks
    /// (`None`: until the process stops).
    pub estop_input: Option<(u64, Option<u64>)>,
    /// From this tick the plant receives minus the applied force: an actuator wired
    /// the wrong way round, against which the controller's force diverges.
    pub invert_force_from_tick: Option<u64>,
}

impl Faults {
    /// No fault is configured.
    pub fn is_none(&self) -> bool {
        *self == Faults::default()
    }
}

/// `[runtime]`: the processes, their channels and their tick (docs/realtime.md).
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimeConfig {
    /// iceoryx2 service names are `<service_prefix>/<channel>`: two rigs (or two tests)
    /// on one machine use different prefixes. 1 to 64 characters of `A-Z a-z 0-9 _ -`,
    /// segments separated by `/`.
    pub service_prefix: String,
    /// The I/O process applies `command[j]` at tick `k` only if `k - j <` this, `1..=1000`;
    /// otherwise it holds zero force and counts a missed command.
    pub staleness_ticks: u32,
    /// The dead-man: the I/O process applies a force at tick `k` only while the newest
    /// supervisor verdict is armed and judged a tick `j` with `k - j <` this,
    /// `1..=1000`; otherwise the output goes to its safe state.
    pub verdict_staleness_ticks: u32,
    /// Real time: a command or verdict published more than this long ago is stale,
    /// whatever the tick count says (a stalled I/O process resumes with old answers),
    /// milliseconds, `1..=1000`.
    pub max_answer_age_ms: u32,
    /// Real time: a tick decided more than this long after its deadline applies no
    /// force (and is counted), milliseconds, `1..=1000`.
    pub max_tick_lateness_ms: u32,
    /// Real time: how long after its deadline the I/O process waits for the answers of
    /// its tick before it applies the latest fresh command, microseconds, `10..=950`.
    pub command_budget_us: u32,
    /// Lockstep: how long the simulator waits for an answer before counting a miss,
    /// milliseconds, `1..=60000`.
    pub lockstep_timeout_ms: u32,
    /// How the controller wakes for a new sensor sample.
    pub controller_wake: WakeMode,
    /// The I/O process `cranectl run` starts.
    pub io_process: IoProcess,
    /// Poll mode: the controller reads the sensor channel this long after each tick
    /// deadline, microseconds, `0..=900`.
    pub poll_offset_us: u32,
    /// The I/O process (`crane-sim`, `crane-gts400`).
    pub io: ProcessRealtime,
    /// `crane-controller`.
    pub controller: ProcessRealtime,
    /// `crane-supervisor`.
    pub supervisor: ProcessRealtime,
    /// The iceoryx2 configuration file every process of this rig loads (none: iceoryx2's
    /// own search, `config/iceoryx2.toml` under the working directory first). The
    /// installed rig names `/etc/crane/iceoryx2.toml`, which moves iceoryx2's state to
    /// `/run/crane/iceoryx2` (docs/operations.md).
    pub iceoryx2_config: Option<std::path::PathBuf>,
}

/// How `crane-controller` learns that a new sensor sample is there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeMode {
    /// Block on the iceoryx2 event the I/O process sends after each sample.
    Event,
    /// Its own absolute 1 ms schedule, `poll_offset_us` behind the I/O process's, reading
    /// whatever sample is there.
    Poll,
}

impl WakeMode {
    /// The name used in the config.
    pub fn name(self) -> &'static str {
        match self {
            WakeMode::Event => "event",
            WakeMode::Poll => "poll",
        }
    }
}

/// Which I/O process drives the rig (`runtime.io_process`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IoProcess {
    /// `crane-sim`: the simulated plant.
    Simulator,
    /// `crane-gts400`: the GTS-400 board.
    Gts400,
}

impl IoProcess {
    /// The binary's name, as the config names it.
    pub fn binary(self) -> &'static str {
        match self {
            IoProcess::Simulator => "crane-sim",
            IoProcess::Gts400 => "crane-gts400",
        }
    }

    /// The I/O process a config name means.
    pub fn from_binary(name: &str) -> Option<IoProcess> {
        [IoProcess::Simulator, IoProcess::Gts400]
            .into_iter()
            .find(|p| p.binary() == name)
    }
}

/// How a process's tick thread is scheduled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProcessRealtime {
    /// SCHED_FIFO priority, `1..=99`.
    pub priority: u8,
    /// Refuse to start without SCHED_FIFO and locked memory (otherwise: warn and run as
    /// SCHED_OTHER).
    pub require_realtime: bool,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub lock_memory: bool,
    /// Stack pre-faulted at start-up, KiB, `0..=65536`.
    pub prefault_stack_kib: u32,
    /// Hold /dev/cpu_dma_latency at 0 while running.
    pub pm_qos: bool,
    /// Pin the tick thread to this CPU (none: any CPU).
    pub cpu: Option<u32>,
}

/// Which control law runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerKind {
    /// Eq. (44).
    Lqr,
    /// Eq. (45).
    Smc,
    /// The paper's adaptive law (Section III), typos corrected.
    Adaptive,
    /// A swing-limited, near time-optimal path tracked in a funnel (the default).
    PlannedTracking,
}

impl ControllerKind {
    /// Every kind, in the order the CLI lists them.
    pub const ALL: [ControllerKind; 4] = [
        ControllerKind::Lqr,
        ControllerKind::Smc,
        ControllerKind::Adaptive,
        ControllerKind::PlannedTracking,
    ];

    /// The name used in the config and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Lqr => "lqr",
            ControllerKind::Smc => "smc",
            ControllerKind::Adaptive => "adaptive",
            ControllerKind::PlannedTracking => "planned-tracking",
        }
    }

    /// `true` for the model-based baselines that can use the friction feed-forward.
    pub fn is_baseline(self) -> bool {
        matches!(self, ControllerKind::Lqr | ControllerKind::Smc)
    }

    /// The kind called `name`.
    pub fn from_name(name: &str) -> Option<ControllerKind> {
        ControllerKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `[control]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlConfig {
    /// The law.
    pub kind: ControllerKind,
    /// The control period.
    pub period_s: f64,
    /// The force limit.
    pub max_force_n: f64,
    /// Default set-point.
    pub target_m: f64,
    /// Add the identified-friction feed-forward to the baselines.
    pub friction_feedforward: bool,
    /// What the model-based laws believe about the crane.
    pub model: CraneParams,
    /// Identified friction, for the feed-forward.
    pub identified_friction: Friction,
    /// LQR gain: designed or given.
    pub lqr: LqrGain,
    /// SMC gains.
    pub smc: SmcGains,
    /// The paper's adaptive law.
    pub adaptive: AdaptiveParams,
    /// `planned-tracking` (its priors are `model` and `identified_friction`).
    pub tracking: TrackingParams,
    /// The law of a supervised recovery: an LQR on `model` with these weights and the
    /// `identified_friction` feed-forward, holding where the recovery began.
    pub recovery: RecoveryLaw,
}

/// `[control.recovery]`: the LQR weights of the recovery law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveryLaw {
    /// Diagonal of `Q` for `[x - x_hold, x_dot, theta, theta_dot]`.
    pub q_diag: [f64; 4],
    /// `R`.
    pub r: f64,
}

impl ControlConfig {
    /// Build the configured controller, force limit included. An LQR design that has no
    /// stabilising solution is refused like an out-of-range value.
    pub fn build(&self, source_name: &str) -> Result<Limited<AnyController>, ConfigError> {
        let ff = self.friction_feedforward.then_some(FrictionFeedForward {
            identified: self.identified_friction,
        });
        let design = |field: &str, message: String| ConfigError::Design {
            source_name: source_name.to_string(),
            field: field.to_string(),
            message,
        };
        let law = match self.kind {
            ControllerKind::Lqr => AnyController::Lqr(
                Lqr::new(&self.model, self.lqr, ff, self.period_s)
                    .map_err(|e| design("control.lqr", e.to_string()))?,
            ),
            ControllerKind::Smc => AnyController::Smc(
                Smc::new(&self.model, self.smc, ff, self.period_s)
                    .map_err(|e| design("control.smc", e.to_string()))?,
            ),
            ControllerKind::Adaptive => AnyController::Adaptive(
                Adaptive::new(self.adaptive, self.period_s)
                    .map_err(|e| design("control.adaptive", e.to_string()))?,
            ),
            ControllerKind::PlannedTracking => AnyController::Tracking(
                PlannedTracking::new(self.tracking, self.period_s)
                    .map_err(|e| design("control.planner", e.to_string()))?,
            ),
        };
        Ok(Limited::new(law, ForceLimit::new(self.max_force_n)))
    }

    /// Build the law of a supervised recovery, limited to `max_force_n` (the
    /// supervisor's `recovery_max_force_n`): the LQR of `[control.recovery]` on the
    /// model, with the identified-friction feed-forward (without it the rail's Coulomb
    /// friction swallows the small forces that damp the swing).
    pub fn build_recovery(
        &self,
        source_name: &str,
        max_force_n: f64,
    ) -> Result<Limited<Lqr>, ConfigError> {
        let gain = LqrGain::Riccati {
            q_diag: self.recovery.q_diag,
            r: self.recovery.r,
        };
        let ff = FrictionFeedForward {
            identified: self.identified_friction,
        };
        let law = Lqr::new(&self.model, gain, Some(ff), self.period_s).map_err(|e| {
            ConfigError::Design {
                source_name: source_name.to_string(),
                field: "control.recovery".to_string(),
                message: e.to_string(),
            }
        })?;
        Ok(Limited::new(law, ForceLimit::new(max_force_n)))
    }
}

impl Config {
    /// The simulated plant at the control period.
    pub fn plant_model(&self) -> Plant {
        Plant::new(
            self.plant.params,
            self.plant.friction,
            self.plant.disturbance,
            self.control.period_s,
            self.simulation.rk4_substeps,
        )
        .with_pivot_damping(self.plant.pivot_damping_n_m_s)
    }

    /// The configuration with `overrides` (same schema, e.g. from command-line flags)
    /// laid over it and validated again; errors name `source_name`.
    pub fn with_overrides(
        &self,
        overrides: toml::Table,
        source_name: &str,
    ) -> Result<Config, ConfigError> {
        let mut base = match toml::Value::try_from(&self.raw) {
            Ok(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        for (k, v) in overrides {
            match (base.get_mut(&k), v) {
                (Some(toml::Value::Table(b)), toml::Value::Table(u)) => b.extend(u),
                (_, v) => {
                    base.insert(k, v);
                }
            }
        }
        let mut cfg = Config::from_table(base, source_name)?;
        cfg.source_name = self.source_name.clone();
        Ok(cfg)
    }
}

/// An interval, open or closed at each end. `contains` is written as "inside", so a
/// NaN is never contained.
#[derive(Clone, Copy)]
struct Range {
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
}

const fn closed(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: false,
        hi,
        hi_open: false,
    }
}
const fn open_closed(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: true,
        hi,
        hi_open: false,
    }
}
const fn open(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: true,
        hi,
        hi_open: true,
    }
}

impl Range {
    fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        above && below
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let lo = if self.lo_open { "<" } else { "<=" };
        let hi = if self.hi_open { "<" } else { "<=" };
        write!(
            f,
            "{} {lo} value {hi} {} (finite)",
            bound(self.lo),
            bound(self.hi)
        )
    }
}

// Ranges: wide enough for any lab or industrial crane, narrow enough to catch a unit
// error (grams for kilograms, degrees for radians) or a missing minus sign.
const MASS: Range = open_closed(0.0, 1.0e4);
const LENGTH: Range = open_closed(0.0, 100.0);
const GRAVITY: Range = open_closed(0.0, 100.0);
const COULOMB: Range = closed(0.0, 1.0e4);
const COULOMB_VELOCITY: Range = open_closed(0.0, 10.0);
const QUADRATIC: Range = closed(-1.0e4, 0.0);
const POSITION: Range = closed(-1.0e3, 1.0e3);
const VELOCITY: Range = closed(-100.0, 100.0);
const ANGLE: Range = open(-FRAC_PI_2, FRAC_PI_2);
const RATE: Range = closed(-100.0, 100.0);
const TIME: Range = closed(0.0, 1.0e6);
const DURATION: Range = open_closed(0.0, 1.0e6);
const FORCE: Range = closed(-1.0e5, 1.0e5);
const FREQUENCY: Range = open_closed(0.0, 1.0e3);
const PHASE: Range = closed(-1.0e3, 1.0e3);
const COUNTS: Range = open_closed(0.0, 1.0e12);
const NOISE_M: Range = closed(0.0, 1.0);
const NOISE_RAD: Range = closed(0.0, 1.0);
const TAU: Range = closed(0.0, 10.0);
const PERIOD: Range = closed(1.0e-5, 1.0);
const MAX_FORCE: Range = open_closed(0.0, 1.0e5);
const WEIGHT: Range = closed(0.0, 1.0e9);
const R_WEIGHT: Range = open_closed(0.0, 1.0e9);
const GAIN: Range = closed(-1.0e9, 1.0e9);
const SMC_GAIN: Range = closed(-1.0e4, 1.0e4);
const POSITIVE_SMC_GAIN: Range = open_closed(0.0, 1.0e4);
const TANH_GAIN: Range = open_closed(0.0, 1.0e6);
const TOLERANCE: Range = open_closed(0.0, 1.0);

/// Collects every problem of a file, so that all are reported together.
pub(crate) struct Checker {
    problems: Vec<FieldError>,
}

impl Checker {
    /// Whether a problem was reported for any of `fields` or inside them
    /// (`simulation.limit_switches_m` covers `simulation.limit_switches_m[0]`). A
    /// cross-check is only made on values that passed their own checks: one bad value
    /// is one message.
    pub(crate) fn reported(&self, fields: &[&str]) -> bool {
        self.problems
            .iter()
            .any(|p| fields.iter().any(|f| p.field.starts_with(f)))
    }

    fn f(&mut self, field: &str, v: f64, range: Range) -> f64 {
        if !range.contains(v) {
            self.problems.push(FieldError {
                field: field.to_string(),
                value: value(v),
                allowed: range.to_string(),
            });
        }
        v
    }

    fn int(&mut self, field: &str, v: i64, lo: i64, hi: i64) -> i64 {
        if !(lo..=hi).contains(&v) {
            self.problems.push(FieldError {
                field: field.to_string(),
                value: v.to_string(),
                allowed: format!("{lo} <= value <= {hi} (whole number)"),
            });
        }
        v.clamp(lo, hi)
    }

    /// `value` (already formatted by [`crate::echo`]) of `field` is not allowed.
    pub(crate) fn other(&mut self, field: &str, value: String, allowed: &str) {
        self.problems.push(FieldError {
            field: field.to_string(),
            value,
            allowed: allowed.to_string(),
        });
    }

    fn runtime(&mut self, r: &RawRuntime) -> RuntimeConfig {
        if !valid_prefix(&r.service_prefix) {
            self.other(
                "runtime.service_prefix",
                string(&r.service_prefix),
                "1 to 64 characters of A-Z a-z 0-9 _ -, segments separated by /",
            );
        }
        let controller_wake = match r.controller_wake.as_str() {
            "event" => WakeMode::Event,
            "poll" => WakeMode::Poll,
            other => {
                self.other(
                    "runtime.controller_wake",
                    string(other),
                    "\"event\" or \"poll\"",
                );
                WakeMode::Event
            }
        };
        let io_process = IoProcess::from_binary(&r.io_process).unwrap_or_else(|| {
            self.other(
                "runtime.io_process",
                string(&r.io_process),
                "\"crane-sim\" or \"crane-gts400\"",
            );
            IoProcess::Simulator
        });
        RuntimeConfig {
            io_process,
            service_prefix: r.service_prefix.clone(),
            staleness_ticks: self.int("runtime.staleness_ticks", r.staleness_ticks, 1, 1000) as u32,
            verdict_staleness_ticks: self.int(
                "runtime.verdict_staleness_ticks",
                r.verdict_staleness_ticks,
                1,
                1000,
            ) as u32,
            max_answer_age_ms: self.int("runtime.max_answer_age_ms", r.max_answer_age_ms, 1, 1000)
                as u32,
            max_tick_lateness_ms: self.int(
                "runtime.max_tick_lateness_ms",
                r.max_tick_lateness_ms,
                1,
                1000,
            ) as u32,
            command_budget_us: self.int("runtime.command_budget_us", r.command_budget_us, 10, 950)
                as u32,
            lockstep_timeout_ms: self.int(
                "runtime.lockstep_timeout_ms",
                r.lockstep_timeout_ms,
                1,
                60_000,
            ) as u32,
            controller_wake,
            poll_offset_us: self.int("runtime.poll_offset_us", r.poll_offset_us, 0, 900) as u32,
            io: self.realtime("runtime.io", &r.io),
            controller: self.realtime("runtime.controller", &r.controller),
            supervisor: self.realtime("runtime.supervisor", &r.supervisor),
            iceoryx2_config: self.iceoryx2_config(&r.iceoryx2_config),
        }
    }

    fn supervisor(
        &mut self,
        r: &RawSupervisor,
        model: &CraneParams,
        max_force_n: f64,
        period_s: f64,
    ) -> SupervisorConfig {
        let rail_min_m = self.f("supervisor.rail_min_m", r.rail_min_m, POSITION);
        let rail_max_m = self.f("supervisor.rail_max_m", r.rail_max_m, POSITION);
        if rail_min_m >= rail_max_m {
            self.other(
                "supervisor.rail_max_m",
                value(rail_max_m),
                &format!("> supervisor.rail_min_m = {}", bound(rail_min_m)),
            );
        }
        let limits = crane_envelope::Limits {
            max_swing_rad: self
                .f(
                    "supervisor.max_swing_deg",
                    r.max_swing_deg,
                    open_closed(0.0, 80.0),
                )
                .to_radians(),
            x4_margin: self.f("supervisor.x4_margin", r.x4_margin, open_closed(0.0, 1.0)),
            gravity_m_per_s2: model.gravity_m_per_s2,
            rope_length_m: model.rope_length_m,
            rail_min_m,
            rail_max_m,
            stop_deceleration_m_per_s2: self.f(
                "supervisor.stop_deceleration_m_per_s2",
                r.stop_deceleration_m_per_s2,
                open_closed(0.0, 1.0e3),
            ),
            max_force_n,
            max_sensor_gap_ticks: self.int(
                "supervisor.max_sensor_gap_ticks",
                r.max_sensor_gap_ticks,
                1,
                1000,
            ) as u64,
            max_sensor_interval_ns: self.int(
                "supervisor.max_sensor_interval_ms",
                r.max_sensor_interval_ms,
                1,
                10_000,
            ) as u64
                * 1_000_000,
            max_command_age_ticks: self.int(
                "supervisor.max_command_age_ticks",
                r.max_command_age_ticks,
                0,
                1000,
            ) as u64,
        };
        let reset = crane_envelope::ResetLimits {
            max_speed_m_per_s: self.f(
                "supervisor.reset_max_speed_m_per_s",
                r.reset_max_speed_m_per_s,
                open_closed(0.0, 1.0),
            ),
            max_swing_rad: self
                .f(
                    "supervisor.reset_max_swing_deg",
                    r.reset_max_swing_deg,
                    open_closed(0.0, 10.0),
                )
                .to_radians(),
            max_swing_rate_rad_per_s: self
                .f(
                    "supervisor.reset_max_swing_rate_deg_per_s",
                    r.reset_max_swing_rate_deg_per_s,
                    open_closed(0.0, 100.0),
                )
                .to_radians(),
        };
        let recovery = crane_envelope::RecoveryLimits {
            max_force_n: self.f(
                "supervisor.recovery_max_force_n",
                r.recovery_max_force_n,
                open_closed(0.0, 1.0e4),
            ),
            max_speed_m_per_s: self.f(
                "supervisor.recovery_max_speed_m_per_s",
                r.recovery_max_speed_m_per_s,
                open_closed(0.0, 10.0),
            ),
            settle_ticks: (self.int(
                "supervisor.recovery_settle_ms",
                r.recovery_settle_ms,
                1,
                60_000,
            ) as f64
                * 1e-3
                / period_s)
                .round()
                .max(1.0) as u64,
            swing_margin_rad: self
                .f(
                    "supervisor.recovery_swing_margin_deg",
                    r.recovery_swing_margin_deg,
                    closed(0.0, 10.0),
                )
                .to_radians(),
        };
        // Against a valid force limit only (an invalid one is reported already).
        if max_force_n > 0.0 && max_force_n.is_finite() && recovery.max_force_n > max_force_n {
            self.other(
                "supervisor.recovery_max_force_n",
                value(recovery.max_force_n),
                &format!("<= control.max_force_n = {}", bound(max_force_n)),
            );
        }
        let eq15 = match r.eq15.as_str() {
            "off" => crane_envelope::Eq15Mode::Off,
            "warn" => crane_envelope::Eq15Mode::Warn,
            "trip" => crane_envelope::Eq15Mode::Trip,
            other => {
                self.other(
                    "supervisor.eq15",
                    string(other),
                    "\"off\", \"warn\" or \"trip\"",
                );
                crane_envelope::Eq15Mode::Off
            }
        };
        SupervisorConfig {
            limits,
            reset,
            recovery,
            eq15,
        }
    }

    fn faults(&mut self, r: &RawFaults) -> Faults {
        let mut tick = |field: &str, v: Option<i64>| {
            v.map(|v| self.int(&format!("faults.{field}"), v, 0, i64::MAX) as u64)
        };
        let nan_angle_at_tick = tick("nan_angle_at_tick", r.nan_angle_at_tick);
        let from = tick("estop_input_from_tick", r.estop_input_from_tick);
        let ticks = tick("estop_input_ticks", r.estop_input_ticks);
        let invert_force_from_tick = tick("invert_force_from_tick", r.invert_force_from_tick);
        if let (Some(ticks), None) = (ticks, from) {
            self.other(
                "faults.estop_input_ticks",
                ticks.to_string(),
                "only with faults.estop_input_from_tick",
            );
        }
        Faults {
            nan_angle_at_tick,
            estop_input: from.map(|f| (f, ticks.filter(|&t| t > 0))),
            invert_force_from_tick,
        }
    }

    fn iceoryx2_config(&mut self, path: &str) -> Option<std::path::PathBuf> {
        if path.is_empty() {
            return None;
        }
        if !path.starts_with('/') || path.len() > 255 {
            self.other(
                "runtime.iceoryx2_config",
                string(path),
                "\"\" (iceoryx2's own search) or an absolute path of at most 255 bytes",
            );
            return None;
        }
        Some(std::path::PathBuf::from(path))
    }

    fn realtime(&mut self, at: &str, r: &RawRealtime) -> ProcessRealtime {
        ProcessRealtime {
            priority: self.int(&format!("{at}.priority"), r.priority, 1, 99) as u8,
            require_realtime: r.require_realtime,
            lock_memory: r.lock_memory,
            prefault_stack_kib: self.int(
                &format!("{at}.prefault_stack_kib"),
                r.prefault_stack_kib,
                0,
                65_536,
            ) as u32,
            pm_qos: r.pm_qos,
            cpu: r
                .cpu
                .map(|cpu| self.int(&format!("{at}.cpu"), cpu, 0, 1023) as u32),
        }
    }

    fn crane(&mut self, at: &str, c: &RawCrane) -> CraneParams {
        CraneParams {
            trolley_mass_kg: self.f(&format!("{at}.trolley_mass_kg"), c.trolley_mass_kg, MASS),
            payload_mass_kg: self.f(&format!("{at}.payload_mass_kg"), c.payload_mass_kg, MASS),
            rope_length_m: self.f(&format!("{at}.rope_length_m"), c.rope_length_m, LENGTH),
            gravity_m_per_s2: self.f(
                &format!("{at}.gravity_m_per_s2"),
                c.gravity_m_per_s2,
                GRAVITY,
            ),
        }
    }

    fn friction(&mut self, at: &str, r: &RawFriction) -> Friction {
        Friction {
            coulomb_n: self.f(&format!("{at}.coulomb_n"), r.coulomb_n, COULOMB),
            coulomb_velocity_m_per_s: self.f(
                &format!("{at}.coulomb_velocity_m_per_s"),
                r.coulomb_velocity_m_per_s,
                COULOMB_VELOCITY,
            ),
            quadratic_n_s2_per_m2: self.f(
                &format!("{at}.quadratic_n_s2_per_m2"),
                r.quadratic_n_s2_per_m2,
                QUADRATIC,
            ),
        }
    }

    fn disturbance(&mut self, d: &RawDisturbance) -> Disturbance {
        const AT: &str = "plant.disturbance";
        match *d {
            RawDisturbance::None => Disturbance::None,
            RawDisturbance::TrolleyPulse {
                start_s,
                duration_s,
                force_n,
            } => Disturbance::TrolleyPulse {
                start_s: self.f(&format!("{AT}.start_s"), start_s, TIME),
                duration_s: self.f(&format!("{AT}.duration_s"), duration_s, DURATION),
                force_n: self.f(&format!("{AT}.force_n"), force_n, FORCE),
            },
            RawDisturbance::PayloadKick {
                time_s,
                delta_omega_rad_per_s,
            } => Disturbance::PayloadKick {
                time_s: self.f(&format!("{AT}.time_s"), time_s, TIME),
                delta_omega_rad_per_s: self.f(
                    &format!("{AT}.delta_omega_rad_per_s"),
                    delta_omega_rad_per_s,
                    RATE,
                ),
            },
            RawDisturbance::Sinusoid {
                start_s,
                amplitude_n,
                frequency_hz,
                phase_rad,
            } => Disturbance::Sinusoid {
                start_s: self.f(&format!("{AT}.start_s"), start_s, TIME),
                amplitude_n: self.f(&format!("{AT}.amplitude_n"), amplitude_n, FORCE),
                frequency_hz: self.f(&format!("{AT}.frequency_hz"), frequency_hz, FREQUENCY),
                phase_rad: self.f(&format!("{AT}.phase_rad"), phase_rad, PHASE),
            },
        }
    }

    fn lqr(&mut self, raw: &crate::raw::RawLqr) -> LqrGain {
        const AT: &str = "control.lqr";
        match (raw.q_diag, raw.r, raw.gain) {
            (None, None, Some(k)) => {
                for (i, &ki) in k.iter().enumerate() {
                    self.f(&format!("{AT}.gain[{i}]"), ki, GAIN);
                }
                LqrGain::Direct { k }
            }
            (Some(q), Some(r), None) => {
                for (i, &qi) in q.iter().enumerate() {
                    self.f(&format!("{AT}.q_diag[{i}]"), qi, WEIGHT);
                }
                LqrGain::Riccati {
                    q_diag: q,
                    r: self.f(&format!("{AT}.r"), r, R_WEIGHT),
                }
            }
            _ => {
                self.other(
                    AT,
                    format!(
                        "{{ q_diag: {}, r: {}, gain: {} }}",
                        given(raw.q_diag.is_some()),
                        given(raw.r.is_some()),
                        given(raw.gain.is_some())
                    ),
                    "either both q_diag and r (design K by LQR), or gain alone (use K as given)",
                );
                LqrGain::Direct { k: [0.0; 4] }
            }
        }
    }
}

const POSITIVE_GAIN: Range = open_closed(0.0, 1.0e6);
const LEAKAGE: Range = closed(0.0, 1.0e6);
const FILTER_EPS: Range = closed(1.0e-4, 10.0);
const KAPPA: Range = open_closed(0.0, 1.0e3);
const FUNNEL: Range = open_closed(0.0, 1.0e3);
const FRACTION: Range = open_closed(0.0, 1.0);
const ESTIMATE: Range = closed(-1.0e6, 1.0e6);

impl Checker {
    fn array<const N: usize>(&mut self, field: &str, v: [f64; N], range: Range) -> [f64; N] {
        for (i, &x) in v.iter().enumerate() {
            self.f(&format!("{field}[{i}]"), x, range);
        }
        v
    }

    /// The performance function and funnels of either adaptive table at `at`;
    /// `kappa = [kappa0, kappa_inf, rate]` with the first two already checked.
    fn funnels(
        &mut self,
        at: &str,
        kappa: [f64; 3],
        s1: [f64; 2],
        s2: [f64; 2],
        x4_fraction: f64,
    ) -> AdaptiveFunnels {
        AdaptiveFunnels {
            kappa0: kappa[0],
            kappa_inf: kappa[1],
            kappa_rate_per_s: self.f(&format!("{at}.kappa_rate_per_s"), kappa[2], LEAKAGE),
            s1: self.array(&format!("{at}.s1"), s1, FUNNEL),
            s2: self.array(&format!("{at}.s2"), s2, FUNNEL),
            x4_fraction: self.f(&format!("{at}.x4_fraction"), x4_fraction, FRACTION),
        }
    }

    fn adaptive(&mut self, a: &RawAdaptive, rope: RopeGeometry) -> AdaptiveParams {
        const AT: &str = "control.adaptive";
        let filters = match a.filter_start.as_str() {
            "steady" => FilterStart::Steady,
            "zero" => FilterStart::Zero,
            other => {
                self.other(
                    &format!("{AT}.filter_start"),
                    string(other),
                    "one of steady, zero",
                );
                FilterStart::Steady
            }
        };
        let kappa_inf = self.f(&format!("{AT}.kappa_inf"), a.kappa_inf, KAPPA);
        let kappa0 = self.f(&format!("{AT}.kappa0"), a.kappa0, KAPPA);
        if kappa0 < kappa_inf {
            self.other(
                &format!("{AT}.kappa0"),
                value(kappa0),
                &format!("kappa0 >= kappa_inf = {}", bound(kappa_inf)),
            );
        }
        AdaptiveParams {
            rope,
            gains: AdaptiveGains {
                k: self.array(&format!("{AT}.k"), a.k, POSITIVE_GAIN),
                kd: self.f(&format!("{AT}.kd"), a.kd, LEAKAGE),
                ktheta: self.f(&format!("{AT}.ktheta"), a.ktheta, LEAKAGE),
                kp: self.f(&format!("{AT}.kp"), a.kp, LEAKAGE),
                filter_eps_s: self.array(&format!("{AT}.filter_eps_s"), a.filter_eps_s, FILTER_EPS),
                chi_rate_per_s: self.f(&format!("{AT}.chi_rate_per_s"), a.chi_rate_per_s, LEAKAGE),
            },
            funnels: self.funnels(
                AT,
                [kappa0, kappa_inf, a.kappa_rate_per_s],
                a.s1,
                a.s2,
                a.x4_fraction,
            ),
            start: AdaptiveStart {
                theta_hat: self.f(&format!("{AT}.theta_hat0"), a.theta_hat0, ESTIMATE),
                d_hat: self.f(&format!("{AT}.d_hat0"), a.d_hat0, ESTIMATE),
                p_hat: self.f(&format!("{AT}.p_hat0"), a.p_hat0, ESTIMATE),
                filters,
            },
        }
    }
}

impl Checker {
    /// `[control.planner]` and `[control.tracking]`; the priors are the nominal model and
    /// the identified friction, the force limit the actuator's.
    fn tracking(
        &mut self,
        p: &RawPlanner,
        t: &RawTracking,
        model: CraneParams,
        friction: Friction,
        actuator_limit_n: f64,
    ) -> TrackingParams {
        const P: &str = "control.planner";
        const T: &str = "control.tracking";
        let swing = open_closed(0.0, 30.0);
        let max_swing_deg = self.f(&format!("{P}.max_swing_deg"), p.max_swing_deg, swing);
        let margin_deg = self.f(
            &format!("{P}.swing_margin_deg"),
            p.swing_margin_deg,
            closed(0.0, 30.0),
        );
        if margin_deg >= max_swing_deg {
            self.other(
                &format!("{P}.swing_margin_deg"),
                value(margin_deg),
                &format!("0 <= value < {P}.max_swing_deg = {}", bound(max_swing_deg)),
            );
        }
        let max_force_n = self.f(&format!("{P}.max_force_n"), p.max_force_n, MAX_FORCE);
        // Against a valid actuator limit only (a bad one is reported by itself).
        if actuator_limit_n > 0.0 && max_force_n > actuator_limit_n {
            self.other(
                &format!("{P}.max_force_n"),
                value(max_force_n),
                &format!(
                    "0 < value <= control.max_force_n = {}",
                    bound(actuator_limit_n)
                ),
            );
        }
        let funnel_end_m = self.f(
            &format!("{T}.funnel_end_m"),
            t.funnel_end_m,
            open_closed(0.0, 10.0),
        );
        let funnel_start_m = self.f(
            &format!("{T}.funnel_start_m"),
            t.funnel_start_m,
            open_closed(0.0, 10.0),
        );
        if funnel_start_m < funnel_end_m {
            self.other(
                &format!("{T}.funnel_start_m"),
                value(funnel_start_m),
                &format!("{T}.funnel_end_m = {} <= value <= 10", bound(funnel_end_m)),
            );
        }
        TrackingParams {
            model,
            friction,
            planner: PlannerSpec {
                max_swing_rad: max_swing_deg.to_radians(),
                swing_margin_rad: margin_deg.to_radians(),
                max_speed_m_per_s: self.f(
                    &format!("{P}.max_speed_m_per_s"),
                    p.max_speed_m_per_s,
                    open_closed(0.0, 10.0),
                ),
                ramp_s: self.f(&format!("{P}.ramp_s"), p.ramp_s, closed(0.01, 2.0)),
                max_force_n,
                recovery_swing_rad: self
                    .f(
                        &format!("{P}.recovery_swing_deg"),
                        p.recovery_swing_deg,
                        swing,
                    )
                    .to_radians(),
            },
            poles_rad_per_s: self.array(
                &format!("{T}.poles_rad_per_s"),
                t.poles_rad_per_s,
                open_closed(0.0, 200.0),
            ),
            observer: ObserverGains {
                trolley_rad_per_s: self.f(
                    &format!("{T}.trolley_observer_rad_per_s"),
                    t.trolley_observer_rad_per_s,
                    open_closed(0.0, 2000.0),
                ),
                swing_rad_per_s: self.f(
                    &format!("{T}.swing_observer_rad_per_s"),
                    t.swing_observer_rad_per_s,
                    open_closed(0.0, 500.0),
                ),
                swing_fast_rad_per_s: self.f(
                    &format!("{T}.swing_observer_fast_rad_per_s"),
                    t.swing_observer_fast_rad_per_s,
                    open_closed(0.0, 500.0),
                ),
                swing_fast_above_rad: self
                    .f(
                        &format!("{T}.swing_observer_fast_above_deg"),
                        t.swing_observer_fast_above_deg,
                        open_closed(0.0, 90.0),
                    )
                    .to_radians(),
                mass_adaptation: self.f(
                    &format!("{T}.mass_adaptation"),
                    t.mass_adaptation,
                    closed(0.0, 1.0e3),
                ),
                friction_adaptation: self.f(
                    &format!("{T}.friction_adaptation"),
                    t.friction_adaptation,
                    closed(0.0, 1.0e3),
                ),
            },
            funnel: FunnelSpec {
                start_m: funnel_start_m,
                end_m: funnel_end_m,
                rate_per_s: self.f(
                    &format!("{T}.funnel_rate_per_s"),
                    t.funnel_rate_per_s,
                    closed(0.0, 100.0),
                ),
            },
            replan: ReplanSpec {
                swing_error_rad: self
                    .f(
                        &format!("{T}.replan_swing_error_deg"),
                        t.replan_swing_error_deg,
                        open(0.0, 90.0),
                    )
                    .to_radians(),
                position_error_m: self.f(
                    &format!("{T}.replan_position_error_m"),
                    t.replan_position_error_m,
                    open_closed(0.0, 100.0),
                ),
                delay_s: self.f(
                    &format!("{T}.replan_delay_s"),
                    t.replan_delay_s,
                    closed(0.0, 10.0),
                ),
                holdoff_s: self.f(
                    &format!("{T}.replan_holdoff_s"),
                    t.replan_holdoff_s,
                    closed(0.0, 100.0),
                ),
            },
            force_limit_n: actuator_limit_n,
        }
    }
}

fn given(b: bool) -> &'static str {
    if b { "given" } else { "missing" }
}

pub(crate) fn validate(raw: &RawConfig, source_name: &str) -> Result<Config, ConfigError> {
    let mut c = Checker {
        problems: Vec::new(),
    };
    let p = &raw.plant;
    let params = c.crane(
        "plant",
        &RawCrane {
            trolley_mass_kg: p.trolley_mass_kg,
            payload_mass_kg: p.payload_mass_kg,
            rope_length_m: p.rope_length_m,
            gravity_m_per_s2: p.gravity_m_per_s2,
        },
    );
    let plant = PlantConfig {
        params,
        friction: c.friction("plant.friction", &p.friction),
        pivot_damping_n_m_s: c.f(
            "plant.pivot_damping_n_m_s_per_rad",
            p.pivot_damping_n_m_s_per_rad,
            closed(0.0, 100.0),
        ),
        initial: State {
            x_m: c.f("plant.initial.position_m", p.initial.position_m, POSITION),
            v_m_per_s: c.f(
                "plant.initial.velocity_m_per_s",
                p.initial.velocity_m_per_s,
                VELOCITY,
            ),
            theta_rad: c.f("plant.initial.angle_rad", p.initial.angle_rad, ANGLE),
            omega_rad_per_s: c.f(
                "plant.initial.angular_rate_rad_per_s",
                p.initial.angular_rate_rad_per_s,
                RATE,
            ),
        },
        disturbance: c.disturbance(&p.disturbance),
    };
    let switches = raw.simulation.limit_switches_m;
    let negative = c.f("simulation.limit_switches_m[0]", switches[0], POSITION);
    let positive = c.f("simulation.limit_switches_m[1]", switches[1], POSITION);
    if negative >= positive {
        c.other(
            "simulation.limit_switches_m",
            format!("[{}, {}]", value(switches[0]), value(switches[1])),
            "[negative, positive] with negative < positive",
        );
    }
    let simulation = SimulationConfig {
        limit_switches_m: (negative, positive),
        safe_state_brake_n: c.f(
            "simulation.safe_state_brake_n",
            raw.simulation.safe_state_brake_n,
            closed(0.0, 1000.0),
        ),
        rk4_substeps: c.int(
            "simulation.rk4_substeps",
            raw.simulation.rk4_substeps,
            1,
            1000,
        ) as u32,
    };
    let s = &raw.sensors;
    let sensors = SensorSpec {
        ideal: s.ideal,
        position_counts_per_m: c.f(
            "sensors.position_counts_per_m",
            s.position_counts_per_m,
            COUNTS,
        ),
        angle_counts_per_rad: c.f(
            "sensors.angle_counts_per_rad",
            s.angle_counts_per_rad,
            COUNTS,
        ),
        position_noise_std_m: c.f(
            "sensors.position_noise_std_m",
            s.position_noise_std_m,
            NOISE_M,
        ),
        angle_noise_std_rad: c.f(
            "sensors.angle_noise_std_rad",
            s.angle_noise_std_rad,
            NOISE_RAD,
        ),
        noise_seed: c.int("sensors.noise_seed", s.noise_seed, 0, i64::MAX) as u64,
        velocity_filter_tau_s: c.f(
            "sensors.velocity_filter_tau_s",
            s.velocity_filter_tau_s,
            TAU,
        ),
        angular_rate_filter_tau_s: c.f(
            "sensors.angular_rate_filter_tau_s",
            s.angular_rate_filter_tau_s,
            TAU,
        ),
    };
    let k = &raw.control;
    let kind = ControllerKind::from_name(&k.controller).unwrap_or_else(|| {
        let names: Vec<_> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        c.other(
            "control.controller",
            string(&k.controller),
            &format!("one of {}", names.join(", ")),
        );
        ControllerKind::Lqr
    });
    let model = c.crane("control.model", &k.model);
    let smc = SmcGains {
        lambda11: c.f("control.smc.lambda11", k.smc.lambda11, POSITIVE_SMC_GAIN),
        lambda21: c.f("control.smc.lambda21", k.smc.lambda21, SMC_GAIN),
        alpha21: c.f("control.smc.alpha21", k.smc.alpha21, SMC_GAIN),
        ks: c.f("control.smc.ks", k.smc.ks, closed(0.0, 1.0e4)),
        tanh_gain: c.f("control.smc.tanh_gain", k.smc.tanh_gain, TANH_GAIN),
    };
    // The SMC law divides by l - alpha21 cos(theta): it must not vanish.
    if smc.alpha21.is_finite()
        && model.rope_length_m.is_finite()
        && smc.alpha21.abs() >= model.rope_length_m
    {
        c.other(
            "control.smc.alpha21",
            value(smc.alpha21),
            &format!(
                "|alpha21| < control.model.rope_length_m = {} (the law divides by l - alpha21 cos theta)",
                bound(model.rope_length_m)
            ),
        );
    }
    // The adaptive laws know the rope length and gravity, nothing else of the crane.
    let rope = RopeGeometry::from(&model);
    let adaptive = c.adaptive(&k.adaptive, rope);
    let max_force_n = c.f("control.max_force_n", k.max_force_n, MAX_FORCE);
    let identified_friction = c.friction("control.identified_friction", &k.identified_friction);
    let tracking = c.tracking(
        &k.planner,
        &k.tracking,
        model,
        identified_friction,
        max_force_n,
    );
    let control = ControlConfig {
        kind,
        period_s: c.f("control.period_s", k.period_s, PERIOD),
        max_force_n,
        target_m: c.f("control.target_m", k.target_m, POSITION),
        friction_feedforward: k.friction_feedforward,
        model,
        identified_friction,
        lqr: c.lqr(&k.lqr),
        smc,
        adaptive,
        tracking,
        recovery: RecoveryLaw {
            q_diag: std::array::from_fn(|i| {
                c.f(
                    &format!("control.recovery.q_diag[{i}]"),
                    k.recovery.q_diag[i],
                    WEIGHT,
                )
            }),
            r: c.f("control.recovery.r", k.recovery.r, R_WEIGHT),
        },
    };
    let rm = &raw.metrics;
    let metrics = MetricsConfig {
        spec: MetricsSpec {
            position_tolerance_m: c.f(
                "metrics.position_tolerance_m",
                rm.position_tolerance_m,
                TOLERANCE,
            ),
            settle_swing_rad: c
                .f(
                    "metrics.settle_swing_deg",
                    rm.settle_swing_deg,
                    open_closed(0.0, 10.0),
                )
                .to_radians(),
        },
        envelope: PerformanceEnvelope {
            alpha_per_s: c.f(
                "metrics.eq15_alpha_per_s",
                rm.eq15_alpha_per_s,
                closed(0.0, 100.0),
            ),
            x0_m: c.f("metrics.eq15_x0_m", rm.eq15_x0_m, open_closed(0.0, 1.0e3)),
            beta_x_m: c.f(
                "metrics.eq15_beta_x_m",
                rm.eq15_beta_x_m,
                open_closed(0.0, 1.0e3),
            ),
            theta0_rad: c
                .f(
                    "metrics.eq15_theta0_deg",
                    rm.eq15_theta0_deg,
                    open(0.0, 90.0),
                )
                .to_radians(),
            beta_theta_rad: c
                .f(
                    "metrics.eq15_beta_theta_deg",
                    rm.eq15_beta_theta_deg,
                    open(0.0, 90.0),
                )
                .to_radians(),
        },
    };
    let runtime = c.runtime(&raw.runtime);
    let supervisor = c.supervisor(
        &raw.supervisor,
        &control.model,
        control.max_force_n,
        control.period_s,
    );
    let faults = c.faults(&raw.faults);
    let g = &raw.gts400;
    let index =
        |c: &mut Checker, field: &str, v: i64| c.int(&format!("gts400.{field}"), v, 1, 8) as i16;
    let sign = |c: &mut Checker, field: &str, v: i64| {
        if v != 1 && v != -1 {
            c.other(&format!("gts400.{field}"), v.to_string(), "1 or -1");
        }
        if v < 0 { -1.0 } else { 1.0 }
    };
    let optional_index = |c: &mut Checker, field: &str, v: i64| {
        (c.int(&format!("gts400.{field}"), v, 0, 64) > 0).then_some(v as i16)
    };
    let gts400 = Gts400Config {
        library: std::path::PathBuf::from(&g.library),
        channel: c.int("gts400.channel", g.channel, 0, 16) as i16,
        param: c.int("gts400.param", g.param, 0, 16) as i16,
        board_config: (!g.board_config.is_empty())
            .then(|| std::path::PathBuf::from(&g.board_config)),
        axis: index(&mut c, "axis", g.axis),
        dac: index(&mut c, "dac", g.dac),
        position_encoder: index(&mut c, "position_encoder", g.position_encoder),
        angle_encoder: index(&mut c, "angle_encoder", g.angle_encoder),
        position_sign: sign(&mut c, "position_sign", g.position_sign),
        angle_sign: sign(&mut c, "angle_sign", g.angle_sign),
        newton_per_volt: c.f(
            "gts400.newton_per_volt",
            g.newton_per_volt,
            open_closed(0.0, 1.0e4),
        ),
        max_volts: c.f("gts400.max_volts", g.max_volts, open_closed(0.0, 10.0)),
        zero_encoders_at_start: g.zero_encoders_at_start,
        servo_enable_output: optional_index(&mut c, "servo_enable_output", g.servo_enable_output),
        brake_output: optional_index(&mut c, "brake_output", g.brake_output),
    };
    if gts400.position_encoder == gts400.angle_encoder {
        c.other(
            "gts400.angle_encoder",
            gts400.angle_encoder.to_string(),
            "an encoder other than gts400.position_encoder",
        );
    }
    let logger = LoggerConfig {
        dir: {
            if raw.logger.dir.trim().is_empty() {
                c.other("logger.dir", string(&raw.logger.dir), "a directory path");
            }
            std::path::PathBuf::from(&raw.logger.dir)
        },
        flush_interval_ms: c.int(
            "logger.flush_interval_ms",
            raw.logger.flush_interval_ms,
            1,
            1000,
        ) as u32,
        min_free_mib: c.int("logger.min_free_mib", raw.logger.min_free_mib, 0, 1_000_000) as u64,
    };
    cross::check(
        &mut c,
        cross::Checked {
            raw,
            plant: &plant,
            simulation: &simulation,
            control: &control,
            supervisor: &supervisor,
        },
    );
    if !c.problems.is_empty() {
        return Err(ConfigError::Invalid {
            source_name: source_name.to_string(),
            problems: c.problems,
        });
    }
    Ok(Config {
        plant,
        simulation,
        sensors,
        control,
        metrics,
        runtime,
        supervisor,
        logger,
        gts400,
        faults,
        source_name: source_name.to_string(),
        raw: raw.clone(),
    })
}

/// `A-Z a-z 0-9 _ -` segments separated by single `/`, 1 to 64 characters in all.
fn valid_prefix(p: &str) -> bool {
    (1..=64).contains(&p.len())
        && p.split('/').all(|seg| {
            !seg.is_empty()
                && seg
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
        })
}
