//! The controller process loop: wake on a new sensor sample, run the configured law
//! (wrapped in its force limit), publish `command[seq]`, wake the I/O process.
//!
//! Two ways to wake (config `runtime.controller_wake`, measured in docs/realtime.md):
//! - `event`: block on the `sensor-ready` event the I/O process sends after each sample;
//! - `poll`: an own absolute schedule on the I/O process's tick grid, `poll_offset_us`
//!   behind it, reading whatever sample is there.
//!
//! What it works to follows the supervisor's verdicts ([`crate::intent`]): until an
//! operator sends a set-point the law holds the trolley where the first sample found
//! it; a trip cancels the move; while the supervisor is "recovering" the recovery law
//! (`[control.recovery]`, limited to `supervisor.recovery_max_force_n`) holds where the
//! recovery began and damps the swing. Each sample's `seq` is checked: samples it never
//! saw are counted.

use crate::common::{
    Counters, NodeError, ProcessReport, Requests, join, realtime_config, requests, scheduling,
    status_sample,
};
use crate::intent::{Intent, Law, Supervision, SupervisorMode};
use crane_config::{Config, WakeMode};
use crane_control::Setpoint;
use crane_ipc::{
    CommandSample, ProcessKind, RequestSample, SensorSample, SupervisorSample, SupervisorState,
    command_flags,
};
use crane_plant::State;
use crane_tick::{Shutdown, Ticker, TimingStats, enter_realtime, monotonic_ns};
use std::time::Duration;

/// How long one wait for a sample lasts before the loop looks at the shutdown flag.
const IDLE_WAIT: Duration = Duration::from_millis(50);

/// Run the controller of `config` until stopped (SIGINT/SIGTERM or a `stop` request).
pub fn run_controller(config: &Config, shutdown: &Shutdown) -> Result<ProcessReport, NodeError> {
    let rt = &config.runtime;
    let process = ProcessKind::Controller.binary();
    let mut law = config
        .control
        .build(&config.source_name)
        .map_err(|e| NodeError::Config(e.to_string()))?;
    let mut recovery_law = config
        .control
        .build_recovery(&config.source_name, config.supervisor.recovery.max_force_n)
        .map_err(|e| NodeError::Config(e.to_string()))?;
    let (rig, cleanup) = join(&rt.service_prefix, process)?;
    let command_pub = rig.command()?.publisher(&rig)?;
    let sensor_sub = rig.sensor()?.subscriber(4)?;
    let ready = rig.sensor_ready()?.listener()?;
    let answer = rig.answer()?.notifier()?;
    let setpoint_sub = rig.setpoint()?.subscriber(16)?;
    let verdict_sub = rig.supervisor()?.subscriber(16)?;
    let request_sub = rig.request()?.subscriber(16)?;
    let status_pub = rig.status()?.publisher(&rig)?;

    let guard = enter_realtime(process, &realtime_config(&rt.controller))?;
    let (policy_now, sched) = scheduling(Some(guard.grant()));
    tracing::info!(
        prefix = rt.service_prefix,
        controller = config.control.kind.name(),
        wake = rt.controller_wake.name(),
        scheduling = sched,
        "{process} running"
    );

    let period_ns = (config.control.period_s * 1e9).round() as u64;
    let offset_ns = u64::from(rt.poll_offset_us) * 1000;
    let mut ticker: Option<Ticker> = None;
    let mut stats = TimingStats::new();
    let mut steps: u64 = 0;
    let mut lost: u64 = 0;
    let mut last: Option<SensorSample> = None;
    let mut intent = Intent::new();
    let mut verdict: Option<Supervision> = None;

    crate::service::ready();
    while !shutdown.requested() {
        crate::service::beat();
        // Wake.
        match rt.controller_wake {
            WakeMode::Event => {
                if !ready.wait(IDLE_WAIT)? {
                    if handle_requests(&request_sub, &status_pub, policy_now, steps, &stats, lost)?
                    {
                        break;
                    }
                    continue;
                }
            }
            WakeMode::Poll => match ticker.as_mut() {
                Some(t) => {
                    t.wait();
                }
                None => {
                    // Learn the I/O process's grid from its first sample.
                    if !ready.wait(IDLE_WAIT)? {
                        continue;
                    }
                }
            },
        }
        let woke_ns = monotonic_ns();

        // The newest sample; anything older that was waiting is skipped (and counted).
        let mut newest: Option<SensorSample> = None;
        sensor_sub.drain(|s| newest = Some(s))?;
        let Some(sample) = newest else { continue };
        if let Some(l) = last
            && sample.seq <= l.seq
        {
            if sample.seq < l.seq && sample.stamp_ns > l.stamp_ns {
                // The I/O process restarted (its seq began again): a new plant lifetime,
                // which the law starts afresh.
                tracing::warn!(
                    from = l.seq,
                    to = sample.seq,
                    "the I/O process restarted: the law starts afresh"
                );
                law.reset();
                last = None;
                intent.restart();
            } else {
                continue; // poll mode: no new sample this period
            }
        }
        if let Some(l) = &last {
            lost += sample.seq - l.seq - 1;
            // The law's clock follows the plant's: the ticks it did not see passed too,
            // and so did the time a stalled I/O process left the board's plant alone.
            law.skip(sample.periods_since(l, period_ns).saturating_sub(1));
        }
        last = Some(sample);
        if rt.controller_wake == WakeMode::Poll && ticker.is_none() && sample.deadline_ns > 0 {
            let mut first = sample.deadline_ns + offset_ns;
            while first <= woke_ns {
                first += period_ns;
            }
            ticker = Some(Ticker::new(period_ns, first));
        }
        if sample.flags & crane_ipc::sensor_flags::FINAL != 0 {
            continue; // the I/O process is closing: it waits for no answer
        }

        setpoint_sub.drain(|s| intent.set_target(s.target_m))?;
        verdict_sub.drain(|v| verdict = Some(supervision(&v)))?;
        let plan = intent.plan(sample.x_m, verdict);
        let x_d = plan.target_m;
        let measured = State {
            x_m: sample.x_m,
            v_m_per_s: sample.v_m_per_s,
            theta_rad: sample.theta_rad,
            omega_rad_per_s: sample.omega_rad_per_s,
        };
        // What the I/O process really applied over the last tick (zero while it held the
        // safe state): the model-based laws predict with it.
        law.observe_applied(sample.applied_force_n);
        let t0 = monotonic_ns();
        let setpoint = Setpoint { target_m: x_d };
        let c = match plan.law {
            Law::Configured => {
                if plan.reset_law {
                    law.reset();
                }
                law.step(&measured, &setpoint)
            }
            Law::Recovery => {
                if plan.reset_law {
                    recovery_law.reset();
                }
                recovery_law.step(&measured, &setpoint)
            }
        };
        let t1 = monotonic_ns();
        let d = &c.diagnostics;
        let mut flags = 0;
        if c.saturated {
            flags |= command_flags::SATURATED;
        }
        if c.non_finite {
            flags |= command_flags::NON_FINITE;
        }
        if d.envelope_lost {
            flags |= command_flags::ENVELOPE_LOST;
        }
        if plan.holding {
            flags |= command_flags::HOLDING;
        }
        if plan.law == Law::Recovery {
            flags |= command_flags::RECOVERING;
        }
        let compute_ns = t1 - t0;
        command_pub.send(CommandSample {
            seq: sample.seq,
            stamp_ns: monotonic_ns(),
            sensor_stamp_ns: sample.stamp_ns,
            force_n: c.force_n,
            raw_force_n: c.raw_force_n,
            target_m: x_d,
            feedforward_n: d.feedforward_n,
            sliding_surface: d.sliding_surface,
            errors: d.errors,
            estimates: d.estimates,
            performance_bound: d.performance_bound,
            compute_ns: u32::try_from(compute_ns).unwrap_or(u32::MAX),
            flags,
        })?;
        answer.notify()?;
        steps += 1;
        stats
            .lateness
            .record_ns(woke_ns.saturating_sub(sample.stamp_ns));
        stats.compute.record_ns(compute_ns);
        if handle_requests(&request_sub, &status_pub, policy_now, steps, &stats, lost)? {
            break;
        }
    }
    let overruns = ticker.as_ref().map_or(0, Ticker::overruns);
    Ok(ProcessReport::of_loop(
        process,
        (policy_now, sched),
        steps,
        overruns,
        lost,
        cleanup.removed,
        stats.summary(),
    ))
}

/// What the controller needs of a verdict.
fn supervision(v: &SupervisorSample) -> Supervision {
    Supervision {
        state: match v.state() {
            Ok(SupervisorState::Armed) => SupervisorMode::Armed,
            Ok(SupervisorState::Recovering) => SupervisorMode::Recovering,
            Ok(SupervisorState::Tripped) | Err(_) => SupervisorMode::Tripped,
        },
        trips: v.trips,
    }
}

/// Operator requests for the controller; `true` on `stop`.
fn handle_requests(
    request_sub: &crane_ipc::Sub<RequestSample>,
    status: &crane_ipc::Pub<crane_ipc::StatusSample>,
    policy_now: crane_tick::SchedPolicy,
    steps: u64,
    stats: &TimingStats,
    lost: u64,
) -> Result<bool, NodeError> {
    let Requests { stop, report, .. } = requests(request_sub, ProcessKind::Controller)?;
    if report {
        let counters = Counters {
            ticks: steps,
            overruns: 0,
            missed: lost,
        };
        status.send(status_sample(
            ProcessKind::Controller,
            policy_now,
            counters,
            stats,
        ))?;
    }
    Ok(stop)
}
