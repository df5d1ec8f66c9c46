//! `cranectl move` and `cranectl status`: talking to a running rig.

use crate::Failure;
use crate::cli::{MoveArgs, RigSelect, StatusArgs};
use crane_ipc::{
    CommandSample, RequestKind, Rig, SensorSample, SetpointSample, StatusSample, policy,
};
use crane_tick::{DisplayNs, monotonic_ns};
use serde::Serialize;
use std::time::{Duration, Instant};

/// How long `status` listens for samples and answers.
const LISTEN: Duration = Duration::from_millis(300);
/// How long `move` waits for the controller to take the target.
const ACK_TIMEOUT: Duration = Duration::from_secs(5);

pub fn prefix(rig: &RigSelect) -> Result<String, Failure> {
    let config = crate::load(rig.config.as_deref())?;
    let prefix = rig
        .prefix
        .clone()
        .unwrap_or_else(|| config.runtime.service_prefix.clone());
    // Checked as the configuration checks it.
    config.with_service_prefix(&prefix)?;
    Ok(prefix)
}

pub fn move_to(args: &MoveArgs) -> Result<(), Failure> {
    if !args.target.is_finite() || args.target.abs() > 1.0e3 {
        return Err(Failure::Input(format!(
            "target {} m is not allowed: -1000 <= metres <= 1000 (finite)",
            args.target
        )));
    }
    let prefix = prefix(&args.rig)?;
    let (rig, _) = Rig::open(&prefix, "cranectl-move")?;
    let setpoint = rig.setpoint()?;
    if setpoint.subscribers() == 0 {
        return Err(Failure::Runtime(format!(
            "no controller is running on prefix {prefix:?}: nothing would follow the set-point"
        )));
    }
    let commands = rig.command()?.subscriber(64)?;
    let publisher = setpoint.publisher(&rig)?;
    publisher.send(SetpointSample {
        seq: 0,
        stamp_ns: monotonic_ns(),
        target_m: args.target,
    })?;
    // The sample lives in this publisher's memory: stay until the controller has taken
    // it, which its commands show.
    let until = Instant::now() + ACK_TIMEOUT;
    while Instant::now() < until {
        let mut taken = None;
        commands.drain(|c| {
            if c.target_m == args.target {
                taken = Some(c.seq);
            }
        })?;
        if let Some(seq) = taken {
            println!(
                "target {} m taken by the controller on prefix {prefix} at tick {seq}",
                args.target
            );
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Err(Failure::Runtime(format!(
        "the controller on prefix {prefix:?} did not take the target within {} s (is the I/O process ticking?)",
        ACK_TIMEOUT.as_secs()
    )))
}

#[derive(Debug, Serialize)]
struct Status {
    prefix: String,
    processes: Vec<ProcessStatus>,
    supervisor: Option<crate::safety::SupervisorView>,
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

pub fn status(args: &StatusArgs) -> Result<(), Failure> {
    let prefix = prefix(&args.rig)?;
    let (rig, _) = Rig::open(&prefix, "cranectl-status")?;
    let sensor_sub = rig.sensor()?.observer(4)?;
    let command_sub = rig.command()?.observer(4)?;
    let verdict_sub = rig.supervisor()?.observer(4)?;
    let status_sub = rig.status()?.observer(64)?;
    let request_pub = rig.request()?.observer_publisher(&rig)?;
    request_pub.send(crane_ipc::RequestSample::new(
        RequestKind::Report,
        None,
        monotonic_ns(),
    ))?;
    let mut last_sensor: Option<SensorSample> = None;
    let mut last_command: Option<CommandSample> = None;
    let mut last_verdict: Option<crane_ipc::SupervisorSample> = None;
    let mut answers: Vec<StatusSample> = Vec::new();
    let until = Instant::now() + LISTEN;
    while Instant::now() < until {
        sensor_sub.drain(|s| last_sensor = Some(s))?;
        command_sub.drain(|c| last_command = Some(c))?;
        verdict_sub.drain(|v| last_verdict = Some(v))?;
        status_sub.drain(|s| answers.push(s))?;
        std::thread::sleep(Duration::from_millis(5));
    }
    let processes = rig
        .alive_processes()
        .into_iter()
        .filter(|(name, _)| name.starts_with("crane-"))
        .map(|(process, pid)| {
            let report = answers
                .iter()
                .rev()
                .find(|a| a.pid as i32 == pid && a.process().is_ok_and(|k| k.binary() == process))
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
    let status = Status {
        prefix,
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
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&status).map_err(Failure::runtime)?
        );
    } else {
        print!("{}", status_text(&status));
    }
    Ok(())
}

fn status_text(s: &Status) -> String {
    let mut out = format!("rig on prefix {}\n", s.prefix);
    if s.processes.is_empty() {
        out.push_str("  no crane process is running\n");
    }
    for p in &s.processes {
        match &p.report {
            Some(r) => out.push_str(&format!(
                "  {:17} pid {:>7}  {}  {} ticks, {} overruns, {} missed; lateness p99 {}, compute p99 {}\n",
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
                "  {:17} pid {:>7}  (did not answer the report request)\n",
                p.process, p.pid
            )),
        }
    }
    out.push_str(&crate::safety::supervisor_text(s.supervisor.as_ref()));
    match &s.last_sensor {
        Some(x) => out.push_str(&format!(
            "  sensor[{}]: x {:.4} m, v {:.4} m/s, theta {:.3} deg, force applied {:.2} N\n",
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
            "  command[{}]: {:.2} N toward {:.4} m\n",
            c.seq, c.force_n, c.target_m
        )),
        None => out.push_str("  no command sample (no controller answering)\n"),
    }
    out
}
