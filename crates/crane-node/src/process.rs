//! What the thin process binaries share: command-line flags, logging, configuration,
//! exit codes.

use crate::error::NodeError;
use crate::report::ProcessReport;
use crane_config::Config;
use crane_tick::Shutdown;
use std::path::PathBuf;
use std::process::ExitCode;

/// Flags every crane process takes.
#[derive(Debug, Clone, clap::Args)]
pub struct CommonArgs {
    /// Configuration file (default: the built-in config/sim.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// One setting laid over the configuration, as section.key=value (a TOML value; a
    /// bare word is a string), checked like the file; repeatable, the last one wins.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// iceoryx2 service prefix (default: runtime.service_prefix in the config).
    #[arg(long, value_name = "NAME")]
    pub prefix: Option<String>,
}

/// Log through `tracing` (level from `RUST_LOG`, default `info`): to stderr, or, when
/// systemd connected stderr to the journal (`JOURNAL_STREAM`), to the journal directly,
/// with each event's level as its priority and its fields as journal fields
/// (`journalctl -u crane-sim -p warning`, `-o verbose`).
pub fn init_logging() {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    let filter = || {
        tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"))
    };
    let journal = if stderr_is_journal() {
        tracing_journald::layer().ok()
    } else {
        None
    };
    let _ = match journal {
        Some(journal) => tracing_subscriber::registry()
            .with(filter())
            .with(journal)
            .try_init(),
        None => tracing_subscriber::fmt()
            .with_env_filter(filter())
            .with_writer(std::io::stderr)
            .with_target(false)
            .finish()
            .try_init(),
    };
    quiet_iceoryx2();
}

/// iceoryx2 warns on every start that it found no config file and uses its defaults,
/// which are what the crane processes want; only its errors are worth the log.
pub fn quiet_iceoryx2() {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
}

/// The configuration named by the flags (`--config`, else `CRANE_CONFIG`, else the
/// built-in one), with `--prefix` laid over it (checked like the file: an error names
/// the flag, the value and the allowed form).
pub fn load_config(args: &CommonArgs) -> Result<Config, String> {
    let config = Config::load_or_default(args.config.as_deref())
        .and_then(|c| c.with_settings(&args.set))
        .map_err(|e| e.to_string())?;
    if let Some(path) = &config.runtime.iceoryx2_config {
        crane_ipc::use_iceoryx2_config(path).map_err(|e| e.to_string())?;
    }
    match &args.prefix {
        None => Ok(config),
        Some(prefix) => config
            .with_service_prefix(prefix)
            .map_err(|e| e.to_string()),
    }
}

/// Start a process: logging, configuration, SIGINT/SIGTERM handling (installed before
/// any real-time set-up, so the handler's thread stays SCHED_OTHER), and, when started
/// by `cranectl run` ([`PARENT_PID_ENV`]), SIGTERM on the parent's death. On failure,
/// the exit code to return (2 for bad input, 1 otherwise).
pub fn start(process: &str, args: &CommonArgs) -> Result<(Config, Shutdown), ExitCode> {
    init_logging();
    let config = load_config(args).map_err(|e| bad_input(process, &e))?;
    let shutdown = Shutdown::install().map_err(|e| failed(process, &e.to_string()))?;
    stop_with_parent(&shutdown);
    crate::service::start_watchdog(process_name(process));
    Ok((config, shutdown))
}

/// The environment variable `cranectl run` sets, to its own pid, in the processes it
/// starts. A process that finds it asks the kernel for SIGTERM when that parent dies
/// (`prctl(PR_SET_PDEATHSIG)`), so that it stops through the same path as on any
/// SIGTERM (the I/O process: the last tick with a closing sample, then its safe state)
/// instead of running on, armed and at SCHED_FIFO, with nobody left to stop it. Under
/// systemd (no such variable) nothing changes.
pub const PARENT_PID_ENV: &str = "CRANE_PARENT_PID";

/// See [`PARENT_PID_ENV`]. Called after the SIGTERM handler is installed, so the signal
/// always finds it; a parent that died before the request (no signal will come) is
/// caught by comparing the parent pid, and the process stops at once the same way.
fn stop_with_parent(shutdown: &Shutdown) {
    let Some(value) = std::env::var(PARENT_PID_ENV).ok().filter(|v| !v.is_empty()) else {
        return;
    };
    let Ok(parent) = value.parse::<i32>() else {
        tracing::warn!(value, "{PARENT_PID_ENV} is not a process id: ignored");
        return;
    };
    if let Err(e) = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM) {
        tracing::warn!("cannot ask for SIGTERM when the parent dies: {e}");
        return;
    }
    if nix::unistd::getppid().as_raw() != parent {
        tracing::warn!(
            parent,
            "the process that started this one (pid {parent}) is gone: stopping"
        );
        shutdown.request();
    }
}

/// End a process loop's run: its report as one JSON line on stdout and exit code 0;
/// or the error, with exit code 2 for bad input (the configuration) and 1 otherwise.
pub fn finish(process: &str, result: Result<ProcessReport, NodeError>) -> ExitCode {
    match result {
        Ok(report) => {
            println!("{}", report.to_json_line());
            tracing::info!(
                ticks = report.ticks,
                overruns = report.overruns,
                missed = report.missed,
                device_retries = report.device_retries,
                "stopped"
            );
            ExitCode::SUCCESS
        }
        Err(
            e @ (NodeError::Config(_)
            | NodeError::Realtime(crane_tick::RealtimeError::InvalidConfig { .. })),
        ) => bad_input(process, &e.to_string()),
        Err(e) => failed(process, &e.to_string()),
    }
}

/// End a bare-hop process (`--bare-hop`, [`crate::hop`]): its report as one JSON
/// line on stdout, or the error and its exit code.
pub fn finish_hop(process: &str, result: Result<crate::hop::HopReport, NodeError>) -> ExitCode {
    match result.map(|r| serde_json::to_string(&r)) {
        Ok(Ok(line)) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Ok(Err(e)) => failed(process, &e.to_string()),
        Err(
            e @ (NodeError::Config(_)
            | NodeError::Realtime(crane_tick::RealtimeError::InvalidConfig { .. })),
        ) => bad_input(process, &e.to_string()),
        Err(e) => failed(process, &e.to_string()),
    }
}

/// Exit code 2: bad input (configuration, flags).
pub fn bad_input(process: &str, message: &str) -> ExitCode {
    print_error(process, message);
    ExitCode::from(2)
}

/// Exit code 1: the process could not do its work.
pub fn failed(process: &str, message: &str) -> ExitCode {
    print_error(process, message);
    ExitCode::from(1)
}

/// Whether stderr is the journal stream systemd connected (`JOURNAL_STREAM` names its
/// device and inode; a child of a service inherits the variable but not always the
/// stream).
fn stderr_is_journal() -> bool {
    let Some(stream) = std::env::var_os("JOURNAL_STREAM") else {
        return false;
    };
    let Some((dev, ino)) = stream.to_str().and_then(|s| s.split_once(':')) else {
        return false;
    };
    match nix::sys::stat::fstat(std::io::stderr()) {
        Ok(st) => dev.parse() == Ok(st.st_dev) && ino.parse() == Ok(st.st_ino),
        Err(_) => false,
    }
}

/// The error that ends a process, on stderr; in the journal at priority "err" (`<3>`,
/// which journald reads as the line's priority).
fn print_error(process: &str, message: &str) {
    let priority = if stderr_is_journal() { "<3>" } else { "" };
    eprintln!("{priority}{process}: error: {message}");
}

/// The process name as a `'static` string for the watchdog thread's messages.
fn process_name(process: &str) -> &'static str {
    match process {
        "crane-sim" => "crane-sim",
        "crane-gts400" => "crane-gts400",
        "crane-controller" => "crane-controller",
        "crane-supervisor" => "crane-supervisor",
        "crane-logger" => "crane-logger",
        _ => "crane process",
    }
}
