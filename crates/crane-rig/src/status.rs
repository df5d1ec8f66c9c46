//! `cranectl status` (and `status --watch`): what the rig on a prefix is doing, from
//! what its channels carry over a short window and the processes' answers to a report
//! request. Read-only: it subscribes and asks through observer slots, never the safety
//! chain's.

use crate::RigError;
use crate::operator::{SupervisorView, supervisor_text};
use crane_ipc::{
    CommandSample, RequestKind, RequestSample, Rig, SensorSample, StatusSample, SupervisorSample,
    policy,
};
use crane_tick::{DisplayNs, monotonic_ns};
use serde::Serialize;
use std::fmt;
use std::time::{Duration, Instant, SystemTime};

/// How long one snapshot listens for samples and answers.
pub const WINDOW: Duration = Duration::from_millis(300);

/// A rig's state as `status` shows it: one snapshot; [`fmt::Display`] is its text form.
#[derive(Debug, Serialize)]
pub struct Status {
    prefix: String,
    /// When the snapshot ended (RFC 3339, UTC).
    taken_at: String,
    /// How long it listened: the samples are the newest of this window; the counters
    /// are each process's since it started.
    window_s: f64,
    processes: Vec<ProcessStatus>,
    supervisor: Option<SupervisorView>,
    last_sensor: Option<SensorView>,
    last_command: Option<CommandView>,
}

#[derive(Debug, Serialize)]
struct ProcessStatus {
    process: String,
    pid: i32,
    /// From its answer to the report request, if it answered.
    report: Option<StatusView>,
}

#[derive(Debug, Serialize)]
struct StatusView {
    ticks: u64,
    overruns: u64,
    missed: u64,
    scheduling: String,
    lateness: crane_ipc::PercentilesNs,
    compute: crane_ipc::PercentilesNs,
    latency: crane_ipc::PercentilesNs,
}

#[derive(Debug, Serialize)]
struct SensorView {
    seq: u64,
    x_m: f64,
    v_m_per_s: f64,
    theta_rad: f64,
    omega_rad_per_s: f64,
    applied_force_n: f64,
    flags: u32,
}

#[derive(Debug, Serialize)]
struct CommandView {
    seq: u64,
    force_n: f64,
    target_m: f64,
    flags: u32,
}

/// The rig on a prefix as its observers see it (`status`, the monitor): subscriptions
/// to the per-tick channels and to the processes' status answers, and a publisher of
/// report requests, all through observer slots (the safety chain's stay reserved).
pub struct Observed {
    /// `sensor`.
    pub sensor: crane_ipc::Sub<SensorSample>,
    /// `command`.
    pub command: crane_ipc::Sub<CommandSample>,
    /// `supervisor`.
    pub verdict: crane_ipc::Sub<SupervisorSample>,
    /// `status`: the answers to report requests.
    pub status: crane_ipc::Sub<StatusSample>,
    request: crane_ipc::Pub<RequestSample>,
    /// The rig's node.
    pub rig: Rig,
}

impl Observed {
    /// Join the rig on `prefix` as the observer `process`, keeping up to `tick_buffer`
    /// samples of each per-tick channel.
    pub fn open(prefix: &str, process: &str, tick_buffer: usize) -> Result<Self, RigError> {
        let (rig, _) = Rig::open(prefix, process)?;
        Ok(Observed {
            sensor: rig.sensor()?.observer(tick_buffer)?,
            command: rig.command()?.observer(tick_buffer)?,
            verdict: rig.supervisor()?.observer(tick_buffer)?,
            status: rig
                .status()?
                .observer(crane_ipc::channels::STATUS.max_buffer)?,
            request: rig.request()?.observer_publisher(&rig)?,
            rig,
        })
    }

    /// Ask every process for its counters and timing percentiles: the answers come on
    /// [`Observed::status`].
    pub fn ask_for_reports(&self) -> Result<(), RigError> {
        self.request.send(RequestSample::new(
            RequestKind::Report,
            None,
            monotonic_ns(),
        ))?;
        Ok(())
    }
}

/// The rig on a prefix, opened once for any number of snapshots (`status --watch`).
pub struct Watcher {
    prefix: String,
    rig: Observed,
}

impl Watcher {
    /// Join the rig on `prefix` as an observer.
    pub fn open(prefix: String) -> Result<Self, RigError> {
        Ok(Watcher {
            rig: Observed::open(&prefix, "cranectl-status", 4)?,
            prefix,
        })
    }

    /// One snapshot: what is left from before is dropped, every process is asked for
    /// its counters, and the channels are listened to for [`WINDOW`].
    pub fn snapshot(&self) -> Result<Status, RigError> {
        let r = &self.rig;
        r.sensor.drain(|_| ())?;
        r.command.drain(|_| ())?;
        r.verdict.drain(|_| ())?;
        r.status.drain(|_| ())?;
        r.ask_for_reports()?;
        let mut last_sensor: Option<SensorSample> = None;
        let mut last_command: Option<CommandSample> = None;
        let mut last_verdict: Option<SupervisorSample> = None;
        let mut answers: Vec<StatusSample> = Vec::new();
        let until = Instant::now() + WINDOW;
        while Instant::now() < until {
            r.sensor.drain(|s| last_sensor = Some(s))?;
            r.command.drain(|c| last_command = Some(c))?;
            r.verdict.drain(|v| last_verdict = Some(v))?;
            r.status.drain(|s| answers.push(s))?;
            std::thread::sleep(Duration::from_millis(5));
        }
        let processes = r
            .rig
            .alive_processes()
            .into_iter()
            .filter(|(name, _)| name.starts_with("crane-"))
            .map(|(process, pid)| {
                let report = answers
                    .iter()
                    .rev()
                    .find(|a| {
                        a.pid as i32 == pid && a.process().is_ok_and(|k| k.binary() == process)
                    })
                    .map(|a| StatusView {
                        ticks: a.ticks,
                        overruns: a.overruns,
                        missed: a.missed,
                        scheduling: if a.policy == policy::FIFO {
                            format!("SCHED_FIFO {}", a.priority)
                        } else {
                            "SCHED_OTHER".into()
                        },
                        lateness: a.lateness,
                        compute: a.compute,
                        latency: a.latency,
                    });
                ProcessStatus {
                    process,
                    pid,
                    report,
                }
            })
            .collect();
        Ok(Status {
            prefix: self.prefix.clone(),
            taken_at: humantime::format_rfc3339_seconds(SystemTime::now()).to_string(),
            window_s: WINDOW.as_secs_f64(),
            processes,
            supervisor: last_verdict.as_ref().map(Into::into),
            last_sensor: last_sensor.map(|s| SensorView {
                seq: s.seq,
                x_m: s.x_m,
                v_m_per_s: s.v_m_per_s,
                theta_rad: s.theta_rad,
                omega_rad_per_s: s.omega_rad_per_s,
                applied_force_n: s.applied_force_n,
                flags: s.flags,
            }),
            last_command: last_command.map(|c| CommandView {
                seq: c.seq,
                force_n: c.force_n,
                target_m: c.target_m,
                flags: c.flags,
            }),
        })
    }
}

/// `cranectl status`: one snapshot of the rig on `prefix`.
pub fn status(prefix: String) -> Result<Status, RigError> {
    Watcher::open(prefix)?.snapshot()
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&status_text(self))
    }
}

fn status_text(s: &Status) -> String {
    let mut out = format!(
        "rig on prefix {} at {}: the newest samples of a {:.1} s snapshot; each process's \
         counters since it started\n",
        s.prefix, s.taken_at, s.window_s
    );
    if s.processes.is_empty() {
        out.push_str("  no crane process is running\n");
    }
    for p in &s.processes {
        match &p.report {
            Some(r) => out.push_str(&format!(
                "  {:17} pid {:<7}  {}  {} ticks, {} overruns, {} missed; lateness p99 {}, compute p99 {}\n",
                p.process,
                p.pid,
                r.scheduling,
                r.ticks,
                r.overruns,
                r.missed,
                DisplayNs(r.lateness.p99_ns),
                DisplayNs(r.compute.p99_ns)
            )),
            None => out.push_str(&format!(
                "  {:17} pid {:<7}  (did not answer the report request)\n",
                p.process, p.pid
            )),
        }
    }
    out.push_str(&supervisor_text(s.supervisor.as_ref()));
    match &s.last_sensor {
        Some(x) => out.push_str(&format!(
            "  sensor at tick {}: x {:.4} m, v {:.4} m/s, theta {:.3} deg, force applied {:.2} N\n",
            x.seq,
            x.x_m,
            x.v_m_per_s,
            x.theta_rad.to_degrees(),
            x.applied_force_n
        )),
        None => out.push_str("  no sensor sample (no I/O process ticking)\n"),
    }
    match &s.last_command {
        Some(c) => out.push_str(&format!(
            "  command at tick {}: {:.2} N toward {:.4} m\n",
            c.seq, c.force_n, c.target_m
        )),
        None => out.push_str("  no command sample (no controller answering)\n"),
    }
    out
}
