//! The command-line interface (clap).

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// The exit codes, as `main.rs`'s `Failure::exit_code` gives them.
const EXIT_CODES: &str = "Exit codes (every command):
  0  success
  1  the command failed at run time, or the rig refused it (a supervisor that refuses a
     reset, no controller running, a process that died, an interrupted run)
  2  bad input: a command-line argument, a configuration value (named with its file,
     field and allowed range) or a file that cannot be read";

/// Operate and study the crane-rt gantry-crane controller.
///
/// crane-rt moves a trolley to a target position on its rail while damping the swing
/// of the payload hanging from it. This tool runs the controllers on the built-in
/// simulated crane and shows what they do. Every command works without a
/// configuration file: the simulated rig of config/sim.toml is built in.
#[derive(Debug, Parser)]
#[command(
    name = "cranectl",
    version,
    propagate_version = true,
    after_help = EXIT_CODES
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one move in-process, faster than real time, and print its metrics.
    ///
    /// The plant (config table plant) is integrated with RK4 at the control period; the
    /// controller sees quantised encoder readings and estimated velocities (config table
    /// sensors). Metrics are defined in docs/metrics.md.
    ///
    /// Example: cranectl sim --controller smc --target 0.4 --duration 10 --csv run.csv
    Sim(SimArgs),
    /// Run every controller on the same simulated crane and compare with the paper.
    ///
    /// Each control law is run once on the configured plant, sensors and initial
    /// state; the baselines lqr and smc twice, without and with friction feed-forward.
    /// The table sets the metrics beside the hardware figures of the paper's
    /// Experiment 1 (Sec. V-A); with --disturbance the payload is kicked during the
    /// transport (Experiment 2, for which the paper gives plots only).
    ///
    /// Example: cranectl compare --plot figures --update-doc docs/results.md
    Compare(CompareArgs),
    /// The physical limit of a move: the shortest time in which the crane can carry the
    /// payload from rest to rest at the target with the swing and force limits.
    ///
    /// Solved numerically on the configured plant (nonlinear, with its rail friction),
    /// beside the bound 2 sqrt(D / (g tan theta_max)) of the payload's acceleration and
    /// the duration of planned-tracking's path (docs/control-law.md).
    ///
    /// Example: cranectl limit --target 0.4 --max-swing-deg 1.69
    Limit(LimitArgs),
    /// Run the offline simulation over a grid or a random sample of parameters, on
    /// every core, and write one row per run.
    ///
    /// Each --vary KEY=LO..HI:N is a grid of N points from LO to HI (every combination
    /// of the grids is run), or with --samples N --seed S, KEY=LO..HI is a range each
    /// run draws its value from, uniformly. Each run is `cranectl sim --set KEY=VALUE
    /// ...` for --duration seconds, bit for bit; the rows (the values and every metric,
    /// settled time and the ratio to the physically shortest move included) go to
    /// OUT/sweep.csv and OUT/sweep.json, and the summary (spread and worst run of each
    /// metric) to the terminal. --shard I/N runs the I-th of N disjoint slices, for
    /// machines beyond this one; `cranectl sweep merge` joins them (docs/tuning.md).
    ///
    /// Example: cranectl sweep --vary plant.payload_mass_kg=0.84..1.56:9 --vary
    /// plant.friction.coulomb_n=0.5..2.5:5 --out sweeps/mass-friction --plot sweeps/mass-friction
    Sweep(SweepArgs),
    /// Search a controller's gains for the least worst settled time over a robustness
    /// set, within constraints, and write them as a configuration layer.
    ///
    /// The set is the configured plant and each alone: payload and trolley mass -30 %
    /// and +30 %, Coulomb friction 4.4 N, sensor noise. The constraints hold on every
    /// case: the largest swing, the peak force, the final error, and with --eq15 the
    /// eq. (15) envelopes. The search, in the gains' logarithms, scans each gain across
    /// its range from the configuration's gains, then polishes with Nelder-Mead, for at
    /// most --max-evals evaluations in all; it prints its path
    /// and the table of every case before and after, and writes --out only when the
    /// result meets every constraint and passes `cranectl config check`
    /// (docs/tuning.md).
    ///
    /// Example: cranectl tune --controller lqr --max-evals 80 --out lqr-tuned.toml
    Tune(TuneArgs),
    /// Start the simulated rig as separate processes over iceoryx2 and make one move.
    ///
    /// Starts crane-sim and crane-controller as child processes on a fresh service
    /// prefix, sends the target as a set-point, lets the move run for --duration
    /// seconds, stops everything cleanly and prints the metrics of `cranectl sim` plus
    /// the timing of the tick (lateness, sensor-to-command latency, overruns, missed
    /// commands). --mode lockstep runs the same processes as fast as they answer,
    /// deterministically: the same run as `cranectl sim`, sample for sample.
    ///
    /// Example: cranectl run --controller lqr --target 0.4
    Run(RigArgs),
    /// Run the simulated rig in real time and print the timing distributions.
    ///
    /// Tick lateness, the processes' work, controller compute time and sensor-to-command
    /// latency (p50, p99, p99.9, max), the scheduling policy each process obtained, and
    /// where the time goes, stage by stage, from the samples' stamps. Beside the rig, in
    /// the same minutes, it measures the floors: cyclictest before and after (when
    /// rt-tests is installed) and the bare hop (one sample and its event between two of
    /// the rig's processes, no work), and prints each figure as a ratio to them
    /// (docs/realtime.md).
    ///
    /// It writes no run file unless --log: the logger is one more process on the
    /// machine, and a bench measures the tick, not a move worth keeping.
    ///
    /// Example: cranectl bench --duration 30 --json
    Bench(BenchArgs),
    /// Send a new target position to a running rig.
    ///
    /// Example: cranectl move 0.2
    Move(MoveArgs),
    /// Show which crane processes are running on a service prefix, their counters, the
    /// supervisor's state with its last trip, and the last samples.
    ///
    /// A snapshot: cranectl listens to the channels for 0.3 s and asks every process
    /// for its counters; the newest samples of that window are shown. --watch redraws
    /// it about every 0.5 s until Ctrl-C.
    ///
    /// Example: cranectl status --watch
    Status(StatusArgs),
    /// Watch a running rig on this terminal: x with its target x_d, the swing theta,
    /// the force u and x4 as charts over the last 10 s with the envelope's limits as
    /// lines; the supervisor's state, big and coloured, with the trip reason; the
    /// counters (ticks, overruns, late and missed commands, the gaps this monitor sees)
    /// and each process's tick-timing percentiles. Redrawn at 20 Hz.
    ///
    /// Keys: Space or e e-stop (always, even while typing a target), r reset, m move
    /// (type the target in metres, Enter; checked against the rail as `cranectl move`
    /// checks it), q or Esc quit. It only subscribes, through observer slots, and never
    /// slows the rig. --capture follows the rig for a while without a terminal and
    /// prints one frame as text.
    ///
    /// Example: cranectl monitor --prefix crane
    Monitor(MonitorArgs),
    /// Trip the supervisor at once (from any terminal): the I/O process goes to its safe
    /// state and stays there until `cranectl reset`.
    ///
    /// Example: cranectl estop
    Estop(RigSelect),
    /// Turn a run file into tables for analysis: one CSV per channel and ticks.csv (one
    /// row per tick: sensor, command and verdict, aligned by seq), with t_s from the
    /// start of the run, units in the column names, codes and flags as names and empty
    /// cells for none; run.json (run id, host, revision, controller, start, records and
    /// gaps per channel, end note) and config.toml (the effective configuration).
    /// Columns: docs/run-file.md, "Export files". With --mcap, an MCAP file with one
    /// topic per channel (JSON messages of the same columns, JSON schemas), which
    /// Foxglove and PlotJuggler open (docs/watching.md).
    ///
    /// Example: cranectl export runs/20261215T001600Z-ab12cd34.cranerun --csv out/ --mcap run.mcap
    Export(ExportArgs),
    /// The metrics, timing, gaps and supervisor trips of a run file; --plot draws x,
    /// theta, u, the eq. (15) bounds and the supervisor state.
    ///
    /// Example: cranectl report runs/20261215T001600Z-ab12cd34.cranerun --plot figs/
    Report(ReportArgs),
    /// Feed a run file's sensor samples through its controller configuration in-process
    /// and compare the forces with the recorded ones, bit for bit (exit code 1 on a
    /// divergence). With --config, a what-if: the samples through the changed controller
    /// or gains, the force difference (RMS, max and where, first tick that differs),
    /// the force figures of both, and both simulated in closed loop on the run's plant
    /// and targets for the full metrics (exit code 0).
    ///
    /// Example: cranectl replay runs/20261215T001600Z-ab12cd34.cranerun --config other-gains.toml
    Replay(ReplayArgs),
    /// The GTS-400 board (docs/rig.md).
    Gts {
        #[command(subcommand)]
        command: GtsCommand,
    },
    /// Re-arm the supervisor, if the crane is inside the envelope and at rest; otherwise
    /// say why not. With --recover, re-arm a tripped crane that is still moving or
    /// swinging into supervised recovery: the recovery law holds the trolley and damps
    /// the swing under tighter force and speed limits, and the supervisor arms by
    /// itself once the crane is at rest (docs/safety.md).
    ///
    /// Example: cranectl reset --recover --wait
    Reset(ResetArgs),
    /// Check that this machine can run the real-time processes, each line "ok" or a fix.
    ///
    /// Kernel preemption model, SCHED_FIFO and mlockall rights, real-time throttling,
    /// CPU frequency governor, isolated CPUs, PM QoS, and the iceoryx2 state
    /// directories (writable, no stale resources of dead processes).
    Doctor(DoctorArgs),
    /// Install the rig's systemd services on this machine (run as root).
    ///
    /// Copies the process binaries and cranectl from this cranectl's directory to
    /// /usr/local/bin; installs the units (crane.target, crane-sim, crane-gts400,
    /// crane-controller, crane-supervisor, crane-logger) in /etc/systemd/system with
    /// their shared drop-in; creates the system user crane (systemd-sysusers) and
    /// /run/crane/iceoryx2 (systemd-tmpfiles); a udev rule for the PM QoS device; the
    /// configuration /etc/crane/crane.toml and /etc/crane/iceoryx2.toml (a changed one
    /// is kept, the shipped one written beside it as .new); and enables the chosen I/O
    /// process as crane-io.service. Prints each step; starts nothing.
    ///
    /// Example: cargo build --release && sudo target/release/cranectl install
    Install(InstallArgs),
    /// Remove what install put on this machine (run files and the user are kept).
    Uninstall(UninstallArgs),
    /// Show or check a configuration.
    Config {
        #[command(subcommand)]
        command: ConfigCommand,
    },
}

#[derive(Debug, Subcommand)]
pub enum ConfigCommand {
    /// Print the effective configuration (the file laid over the built-in default).
    Show {
        /// Configuration file (default: the built-in config/sim.toml).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        #[command(flatten)]
        settings: Settings,
    },
    /// Check a configuration, including the controller design; exit code 2 if bad.
    ///
    /// Example: cranectl config check --config my-scenario.toml
    Check {
        /// Configuration file to check (default: the file named by CRANE_CONFIG, else the
        /// built-in config/sim.toml).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        #[command(flatten)]
        settings: Settings,
        /// Deprecated: the file as a positional argument (`config check FILE`); use
        /// --config FILE, as every other command does.
        #[arg(value_name = "FILE", hide = true, conflicts_with = "config")]
        file: Option<PathBuf>,
    },
}

/// The control laws selectable on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerArg {
    /// Linear-quadratic regulator (paper eq. 44).
    Lqr,
    /// Sliding-mode control (paper eq. 45, corrected).
    Smc,
    /// The paper's adaptive controller (Section III, typos corrected).
    Adaptive,
    /// The default: a swing-limited, near time-optimal path tracked in a funnel, with
    /// on-line estimates of mass and friction (docs/control-law.md).
    PlannedTracking,
}

impl ControllerArg {
    pub fn config_name(self) -> &'static str {
        match self {
            ControllerArg::Lqr => "lqr",
            ControllerArg::Smc => "smc",
            ControllerArg::Adaptive => "adaptive",
            ControllerArg::PlannedTracking => "planned-tracking",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// What every simulated move needs: the configuration, the target, the duration.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// Configuration file the runs vary (default: the built-in config/sim.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub settings: Settings,
    /// A varied key: KEY=LO..HI:N, a grid of N points (LO and HI included), or
    /// KEY=LO..HI with --samples, a range. Repeatable.
    #[arg(long, value_name = "KEY=LO..HI[:N]")]
    pub vary: Vec<String>,
    /// Random sample: this many runs, each value uniform in its --vary range.
    #[arg(long, value_name = "N")]
    pub samples: Option<usize>,
    /// Seed of the random sample (the same seed, the same runs, on any machine).
    #[arg(long, value_name = "S", default_value_t = 1, requires = "samples")]
    pub seed: u64,
    /// Simulated time of each run, seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 10.0)]
    pub duration: f64,
    /// Worker threads (default: one per CPU).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Run only the I-th of N disjoint slices of the runs (run r is in slice r % N + 1).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Directory for sweep.csv and sweep.json (created; existing files are not
    /// overwritten).
    #[arg(long, value_name = "DIR", default_value = "sweep")]
    pub out: PathBuf,
    /// Also draw each metric against each varied key, and settled time against the
    /// largest swing for all runs, as PNG and SVG into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct TuneArgs {
    /// Configuration file whose gains are the start (default: the built-in
    /// config/sim.toml); the written layer holds it, the --set values and the gains.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub settings: Settings,
    /// The controller whose gains are searched (default: control.controller).
    #[arg(long, value_enum)]
    pub controller: Option<ControllerArg>,
    /// Simulated time of each case, seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 6.0)]
    pub duration: f64,
    /// Most evaluations of the robustness set (each one move per case).
    #[arg(long, value_name = "N", default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub max_evals: u32,
    /// Initial simplex: each gain multiplied by this.
    #[arg(long, value_name = "FACTOR", default_value_t = 2.0)]
    pub step: f64,
    /// Largest swing allowed on every case, degrees (default: planned-tracking
    /// control.planner.max_swing_deg + 0.06; the baselines supervisor.max_swing_deg).
    #[arg(long, value_name = "DEG")]
    pub max_swing_deg: Option<f64>,
    /// Largest force allowed, N (default: control.max_force_n).
    #[arg(long, value_name = "N")]
    pub max_force_n: Option<f64>,
    /// Largest final position error allowed, mm.
    #[arg(long, value_name = "MM", default_value_t = 1.0)]
    pub max_final_error_mm: f64,
    /// Also require every case to stay inside the eq. (15) envelopes of `[metrics]` (off
    /// by default: the near time-optimal default leaves the start later than the
    /// envelope's exponential, docs/tuning.md).
    #[arg(long)]
    pub eq15: bool,
    /// Worker threads for the cases of an evaluation (default: one per CPU).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// The configuration layer to write (not overwritten if it exists).
    #[arg(long, value_name = "FILE", default_value = "tuned.toml")]
    pub out: PathBuf,
    /// Print the search and the result as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Join the shards of one sweep (their sweep.json, or the directories holding it)
    /// into the result the unsharded sweep gives: the same rows, the same summary.
    ///
    /// Example: cranectl sweep merge shards/*/ --out sweeps/whole
    Merge(SweepMergeArgs),
}

#[derive(Debug, Args)]
pub struct SweepMergeArgs {
    /// The shards' sweep.json files, or the directories that hold them.
    #[arg(value_name = "SHARD", required = true)]
    pub shards: Vec<PathBuf>,
    /// Directory for the merged sweep.csv and sweep.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also draw the plots of the whole sweep into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `--set KEY=VALUE`: settings laid over the configuration, after `--config`.
#[derive(Debug, Args, Clone, Default)]
pub struct Settings {
    /// One setting laid over the configuration, as section.key=value (a TOML value; a
    /// bare word is a string), checked like the file; repeatable, the last one wins.
    /// Example: --set plant.payload_mass_kg=1.2 --set control.controller=lqr
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Configuration file (default: the built-in config/sim.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub settings: Settings,
    /// Target trolley position in metres (default: control.target_m in the config).
    #[arg(long, value_name = "METRES", allow_negative_numbers = true)]
    pub target: Option<f64>,
    /// Simulated time of each run in seconds.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 10.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
}

#[derive(Debug, Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Control law (default: control.controller in the config).
    #[arg(long, value_enum)]
    pub controller: Option<ControllerArg>,
    /// Compensate rail friction with the identified parameters (baselines only;
    /// default: control.friction_feedforward in the config).
    #[arg(long, value_enum, value_name = "on|off")]
    pub friction_ff: Option<OnOff>,
    /// Write the trajectory, one row per tick, to this CSV file (`-`: standard output,
    /// the metrics then on standard error). Its columns are those of `cranectl export`.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Print the metrics as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Experiment 2: the payload is kicked during the transport (the config's
    /// plant.disturbance if it has one, else config/scenarios/experiment2-kick.toml).
    /// Without it, Experiment 1 runs with no disturbance, whatever the config says.
    #[arg(long)]
    pub disturbance: bool,
    /// Print the runs as one JSON object instead of a table.
    #[arg(long, conflicts_with = "update_doc")]
    pub json: bool,
    /// Write the figures (PNG and SVG) into this directory, created if missing.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Run both experiments and rewrite the text between the markers
    /// compare:begin and compare:end (HTML comments) of this Markdown file with their
    /// tables and links to the figures; needs --plot.
    #[arg(long, value_name = "FILE", requires = "plot")]
    pub update_doc: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct LimitArgs {
    /// Configuration file (default: the built-in config/sim.toml): the plant, its
    /// initial position and the force limit control.max_force_n.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub settings: Settings,
    /// Target trolley position in metres (default: control.target_m); the move starts
    /// at plant.initial.x_m.
    #[arg(long, value_name = "METRES", allow_negative_numbers = true)]
    pub target: Option<f64>,
    /// The swing bound in degrees (default: control.planner.max_swing_deg).
    #[arg(long, value_name = "DEGREES")]
    pub max_swing_deg: Option<f64>,
    /// Print the result as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// How `run` and `bench` start the simulated rig.
#[derive(Debug, Args)]
pub struct RigStart {
    #[command(flatten)]
    pub run: RunArgs,
    /// Control law (default: control.controller in the config).
    #[arg(long, value_enum)]
    pub controller: Option<ControllerArg>,
    /// real-time: the simulator owns the 1 ms clock; lockstep: it advances as soon as
    /// the controller has answered, as fast as the processes go (deterministic).
    #[arg(long, value_enum, default_value_t = ModeArg::Realtime)]
    pub mode: ModeArg,
    /// iceoryx2 service prefix (default: runtime.service_prefix in the config). Only one
    /// rig runs per prefix.
    #[arg(long, value_name = "NAME")]
    pub prefix: Option<String>,
    /// Write the trajectory, one row per tick, to this CSV file (the columns of
    /// `cranectl sim --csv`).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Directory holding the crane-sim and crane-controller binaries (default: the
    /// directory of this cranectl).
    #[arg(long, value_name = "DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Print the result as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Leave the supervisor tripped after start-up, as on the rig: nothing moves until
    /// `cranectl reset` from another terminal. By default `run` (simulation only) arms
    /// it once the simulated crane is seen at rest.
    #[arg(long)]
    pub no_arm: bool,
    /// With runtime.io_process = "crane-gts400": arm the supervisor like in simulation
    /// instead of waiting for an operator's `cranectl reset` (for the fake board).
    #[arg(long, conflicts_with = "no_arm")]
    pub arm: bool,
}

/// `cranectl run`: a move, recorded by the logger unless --no-log.
#[derive(Debug, Args)]
pub struct RigArgs {
    #[command(flatten)]
    pub rig: RigStart,
    /// Do not start the logger: no run file.
    #[arg(long)]
    pub no_log: bool,
    /// Directory of the run file (default: logger.dir in the config, `runs`).
    #[arg(long, value_name = "DIR", conflicts_with = "no_log")]
    pub log_dir: Option<PathBuf>,
}

/// `cranectl bench`: the tick measured, with no run file unless --log.
#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub rig: RigStart,
    /// Also start the logger and write a run file (its load is then part of what is
    /// measured).
    #[arg(long)]
    pub log: bool,
    /// Directory of the run file (default: logger.dir in the config, `runs`).
    #[arg(long, value_name = "DIR", requires = "log")]
    pub log_dir: Option<PathBuf>,
    /// Leave out the floors: cyclictest before and after the rig (when installed) and
    /// the bare hop before it, each for --floor-duration.
    #[arg(long)]
    pub no_floors: bool,
    /// Seconds of each floor measurement (default: --duration).
    #[arg(long, value_name = "SECONDS", conflicts_with = "no_floors")]
    pub floor_duration: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    Realtime,
    Lockstep,
}

#[derive(Debug, Args)]
pub struct MoveArgs {
    /// Target trolley position in metres.
    #[arg(value_name = "METRES", allow_negative_numbers = true)]
    pub target: f64,
    #[command(flatten)]
    pub rig: RigSelect,
}

#[derive(Debug, Args)]
pub struct ResetArgs {
    #[command(flatten)]
    pub rig: RigSelect,
    /// Re-arm into supervised recovery if the crane is not at rest (a reset that the
    /// state allows arms at once).
    #[arg(long)]
    pub recover: bool,
    /// Wait until the supervisor is armed: through the recovery with --recover; without
    /// it, retry while the only refusal is that the crane is not at rest yet. Ends
    /// with an error if it trips again, is refused for another reason, or --timeout
    /// passes.
    #[arg(long)]
    pub wait: bool,
    /// How long --wait waits, seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 60, requires = "wait",
          value_parser = clap::value_parser!(u64).range(1..=3600))]
    pub timeout: u64,
}

#[derive(Debug, Args)]
pub struct StatusArgs {
    #[command(flatten)]
    pub rig: RigSelect,
    /// Print the status as one JSON object (with --watch: one per line, each a
    /// snapshot).
    #[arg(long)]
    pub json: bool,
    /// Redraw the status about every 0.5 s until Ctrl-C (on a terminal, in place; into a
    /// pipe or file, each snapshot after the last, below a separator line).
    #[arg(long)]
    pub watch: bool,
}

#[derive(Debug, Args)]
pub struct MonitorArgs {
    #[command(flatten)]
    pub rig: RigSelect,
    /// Headless: follow the rig for this many seconds without a terminal, then print
    /// the frame it would show, as plain text, and exit.
    #[arg(long, value_name = "SECONDS",
          value_parser = clap::value_parser!(u64).range(1..=3600))]
    pub capture: Option<u64>,
    /// The size of the --capture frame, columns x rows.
    #[arg(long, value_name = "COLSxROWS", default_value = "120x36", requires = "capture",
          value_parser = frame_size)]
    pub size: (u16, u16),
}

/// `COLSxROWS`, each at least 60 x 20 (smaller leaves no room for the charts).
fn frame_size(text: &str) -> Result<(u16, u16), String> {
    let (cols, rows) = text
        .split_once('x')
        .ok_or_else(|| format!("{text:?}: expected COLSxROWS, e.g. 120x36"))?;
    let parse = |n: &str, least: u16, what: &str| {
        n.trim()
            .parse::<u16>()
            .ok()
            .filter(|n| *n >= least)
            .ok_or_else(|| format!("{text:?}: {what} must be a whole number from {least}"))
    };
    Ok((parse(cols, 60, "columns")?, parse(rows, 20, "rows")?))
}

/// Which running rig a command talks to.
#[derive(Debug, Args)]
pub struct RigSelect {
    /// Configuration file (default: the built-in config/sim.toml); its
    /// runtime.service_prefix names the rig.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub settings: Settings,
    /// iceoryx2 service prefix (default: runtime.service_prefix in the config).
    #[arg(long, value_name = "NAME")]
    pub prefix: Option<String>,
}

#[derive(Debug, Args)]
pub struct InstallArgs {
    /// Print the plan and change nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Install into this directory as if it were / (a staging tree; absolute).
    #[arg(long, value_name = "DIR", default_value = "/")]
    pub root: PathBuf,
    /// Where the binaries to install are (default: this cranectl's directory).
    #[arg(long, value_name = "DIR")]
    pub bin_dir: Option<PathBuf>,
    /// The I/O process enabled as crane-io.service.
    #[arg(long, value_enum, default_value_t = IoArg::Sim)]
    pub io: IoArg,
}

/// The I/O process of the installed rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IoArg {
    /// crane-sim.service: the simulated crane.
    Sim,
    /// crane-gts400.service: the GTS-400 board (docs/rig.md).
    Gts400,
}

#[derive(Debug, Args)]
pub struct UninstallArgs {
    /// Print the plan and change nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Uninstall from this directory as if it were / (absolute).
    #[arg(long, value_name = "DIR", default_value = "/")]
    pub root: PathBuf,
    /// Also remove the configuration in /etc/crane.
    #[arg(long)]
    pub purge: bool,
}

#[derive(Debug, Args)]
pub struct DoctorArgs {
    /// Configuration file whose runtime.* priorities are checked (default: built in).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub settings: Settings,
    /// Remove the iceoryx2 resources left by dead processes.
    #[arg(long)]
    pub clean: bool,
    /// Print the checks as one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("format").required(true).multiple(true).args(["csv", "mcap"])))]
pub struct ExportArgs {
    /// The run file.
    #[arg(value_name = "RUN")]
    pub run: PathBuf,
    /// Directory for the CSV files (created if missing); `-`: only the merged per-tick
    /// table, on standard output.
    #[arg(long, value_name = "DIR")]
    pub csv: Option<PathBuf>,
    /// An MCAP file for Foxglove and PlotJuggler, with the live view's topics and
    /// schemas (docs/watching.md); an existing file is refused.
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The run file.
    #[arg(value_name = "RUN")]
    pub run: PathBuf,
    /// Also draw the run as PNG and SVG into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The run file.
    #[arg(value_name = "RUN")]
    pub run: PathBuf,
    /// A configuration layer laid over the recorded one (other gains or another
    /// controller): a what-if instead of the bit-for-bit check.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub settings: Settings,
    /// Print the outcome as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Subcommand)]
pub enum GtsCommand {
    /// Open the board and print its status, every encoder's count and velocity and the
    /// inputs, live, without enabling the servo: the first thing to run on a new rig.
    ///
    /// Example: cranectl gts probe --config rig.toml
    Probe(ProbeArgs),
}

#[derive(Debug, Args)]
pub struct ProbeArgs {
    /// Configuration with the `[gts400]` table (library path, axis, encoders).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub settings: Settings,
    /// Print this many readings, then stop (default: until Ctrl-C).
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    /// Time between readings, ms.
    #[arg(long, value_name = "MS", default_value_t = 200, value_parser = clap::value_parser!(u64).range(10..=10_000))]
    pub interval_ms: u64,
}
