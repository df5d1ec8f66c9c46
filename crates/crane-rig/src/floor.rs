//! The floors `cranectl bench` measures beside the rig, in the same minute: what this
//! machine's wake-up costs (cyclictest, from rt-tests, when it is installed) and what
//! one sample and its event cost between two of the rig's processes with nothing else
//! on the path (the bare hop, `crane_node::hop`); and each rig figure as a ratio to
//! them (docs/realtime.md, "The floors").

use crate::RigError;
use crate::launch::TempConfig;
use crane_config::Config;
use crane_node::hop::HopReport;
use crane_tick::Percentiles;
use serde::Serialize;
use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Histogram buckets cyclictest keeps, us: beyond is counted as overflow.
const HISTOGRAM_US: u32 = 4000;

/// One cyclictest run: a thread at the I/O process's priority and CPU, 1 ms interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cyclictest {
    /// Loops measured.
    pub loops: u64,
    /// Wake-up latency percentiles (cyclictest's 1 us resolution; `max` its own).
    #[serde(flatten)]
    pub latency: Percentiles,
}

/// The arguments of a cyclictest run like the I/O tick: `loops` 1 ms loops of one
/// thread at `priority`, pinned to `cpu` if given, memory locked, histogram to 4 ms.
pub fn cyclictest_args(loops: u64, priority: u8, cpu: Option<u32>) -> Vec<String> {
    let mut args: Vec<String> = [
        "-q",
        "-m",
        "-t",
        "1",
        "-i",
        "1000",
        "-p",
        &priority.to_string(),
        "-l",
        &loops.to_string(),
        "-h",
        &HISTOGRAM_US.to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if let Some(cpu) = cpu {
        args.extend(["-a".to_string(), cpu.to_string()]);
    }
    args
}

/// cyclictest's histogram output (`-q -h N`) as percentiles: the bucket lines
/// `USEC COUNT`, the overflows (counted at the reported maximum) and `# Max Latencies`.
pub fn parse_cyclictest(text: &str) -> Result<Cyclictest, String> {
    let mut buckets: Vec<(u64, u64)> = Vec::new();
    let (mut overflows, mut max_us) = (0u64, None);
    for line in text.lines() {
        let line = line.trim();
        if let Some(rest) = line.strip_prefix("# Max Latencies:") {
            max_us = rest.split_whitespace().next().and_then(|v| v.parse().ok());
        } else if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            overflows = rest
                .split_whitespace()
                .next()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
        } else if !line.starts_with('#') {
            let mut parts = line.split_whitespace();
            if let (Some(us), Some(n), None) = (parts.next(), parts.next(), parts.next())
                && let (Ok(us), Ok(n)) = (us.parse::<u64>(), n.parse::<u64>())
            {
                buckets.push((us, n));
            }
        }
    }
    let max_us: u64 = max_us.ok_or("no `# Max Latencies` line in cyclictest's output")?;
    let total: u64 = buckets.iter().map(|(_, n)| n).sum::<u64>() + overflows;
    if total == 0 {
        return Err("cyclictest measured no loop".into());
    }
    let at = |q: f64| -> u64 {
        let rank = ((q * total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for &(us, n) in &buckets {
            seen += n;
            if seen >= rank {
                return us * 1000;
            }
        }
        max_us * 1000
    };
    Ok(Cyclictest {
        loops: total,
        latency: Percentiles {
            count: total,
            p50_ns: at(0.50),
            p99_ns: at(0.99),
            p999_ns: at(0.999),
            max_ns: max_us * 1000,
        },
    })
}

/// Run cyclictest for `seconds` like the I/O tick of `config`; `Ok(None)` when it is
/// not installed.
pub fn cyclictest(config: &Config, seconds: f64) -> Result<Option<Cyclictest>, RigError> {
    let io = &config.runtime.io;
    let loops = (seconds * 1000.0).round().max(1.0) as u64;
    let out = match Command::new("cyclictest")
        .args(cyclictest_args(loops, io.priority, io.cpu))
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .output()
    {
        Ok(out) => out,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(RigError::Failed(format!("cyclictest: cannot start: {e}"))),
    };
    if !out.status.success() {
        return Err(RigError::Failed(format!(
            "cyclictest failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    parse_cyclictest(&String::from_utf8_lossy(&out.stdout))
        .map(Some)
        .map_err(|e| RigError::Failed(format!("cyclictest: {e}")))
}

/// Run the bare hop for `seconds` with the scheduling and placement of `config`'s I/O
/// process and controller, from the binaries in `bin_dir`, on `<prefix>-hop`.
pub fn bare_hop(
    config: &Config,
    bin_dir: Option<&Path>,
    seconds: f64,
) -> Result<HopReport, RigError> {
    let bin_dir = crate::launch::bin_dir(bin_dir)?;
    crate::launch::require(&bin_dir, "crane-sim")?;
    let bin_dir = bin_dir.as_path();
    let mut config = config.clone();
    config.runtime.service_prefix = format!("{}-hop", config.runtime.service_prefix);
    let file = TempConfig::write(&config, &config.runtime.service_prefix)?;
    let common = [
        "--config".to_string(),
        file.path_str(),
        "--prefix".to_string(),
        config.runtime.service_prefix.clone(),
    ];
    let spawn = |bin: &str, extra: &[String]| {
        Command::new(bin_dir.join(bin))
            .args(&common)
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| RigError::Failed(format!("{bin} --bare-hop: cannot start: {e}")))
    };
    let mut echo = spawn("crane-controller", &["--bare-hop".to_string()])?;
    // The echo subscribes before the first sample: give it the time a process takes to
    // join (the pinger counts any sample it missed as unanswered).
    std::thread::sleep(Duration::from_millis(500));
    let ticks = (seconds / config.control.period_s).round().max(1.0) as u64;
    let ping = spawn(
        "crane-sim",
        &[
            "--bare-hop".to_string(),
            "--ticks".to_string(),
            ticks.to_string(),
        ],
    );
    let ping = match ping {
        Ok(p) => p,
        Err(e) => {
            let _ = echo.kill();
            let _ = echo.wait();
            return Err(e);
        }
    };
    let ping_out = wait_output(ping, Duration::from_secs_f64(seconds + 20.0), "crane-sim");
    let echo_out = wait_output(echo, Duration::from_secs(5), "crane-controller");
    let (ping_out, _) = (ping_out?, echo_out);
    let line = ping_out.lines().last().unwrap_or_default();
    serde_json::from_str::<HopReport>(line)
        .map_err(|e| RigError::Failed(format!("crane-sim --bare-hop: no report ({e}): {line:?}")))
}

/// A child's stdout once it exits, killed after `timeout`.
fn wait_output(
    mut child: std::process::Child,
    timeout: Duration,
    name: &str,
) -> Result<String, RigError> {
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if start.elapsed() < timeout => std::thread::sleep(Duration::from_millis(20)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(RigError::Failed(format!(
                    "{name} --bare-hop did not end within {:.0} s",
                    timeout.as_secs_f64()
                )));
            }
        }
    };
    let (mut out, mut err) = (String::new(), String::new());
    if let Some(mut o) = child.stdout.take() {
        let _ = o.read_to_string(&mut out);
    }
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut err);
    }
    if !status.success() {
        return Err(RigError::Failed(format!(
            "{name} --bare-hop failed ({status}): {}",
            err.lines().last().unwrap_or_default()
        )));
    }
    Ok(out)
}

/// The floors measured around one bench run.
#[derive(Debug, Clone, Serialize)]
pub struct Floors {
    /// cyclictest right before the rig ran (`None`: not installed, or not asked).
    pub cyclictest_before: Option<Cyclictest>,
    /// cyclictest right after.
    pub cyclictest_after: Option<Cyclictest>,
    /// The bare hop, right before the rig ran.
    pub bare_hop: Option<HopReport>,
}

/// A figure as a ratio to a floor.
#[derive(Debug, Clone, Serialize)]
pub struct Ratio {
    /// What is compared: `sensor-to-command p99 / bare hop p99`, ...
    pub what: String,
    /// The figure, ns.
    pub figure_ns: u64,
    /// The floor, ns.
    pub floor_ns: u64,
    /// `figure / floor`.
    pub ratio: f64,
}

impl Ratio {
    fn of(what: String, figure_ns: u64, floor_ns: u64) -> Option<Ratio> {
        (floor_ns > 0).then(|| Ratio {
            what,
            figure_ns,
            floor_ns,
            ratio: figure_ns as f64 / floor_ns as f64,
        })
    }
}

/// The rig's figures that are compared with the floors.
#[derive(Debug, Clone, Copy)]
pub struct RigFigures {
    /// The I/O process's sensor stamped to command published.
    pub sensor_to_command: Percentiles,
    /// The I/O tick's wake-up lateness.
    pub tick_lateness: Percentiles,
    /// The I/O process's own work per tick.
    pub io_work: Percentiles,
    /// The supervisor's own work per sample.
    pub supervisor_work: Percentiles,
}

impl Floors {
    /// The rig's figures against the floors: sensor-to-command (p50 and p99) to the
    /// bare hop's one way; the I/O process's and the supervisor's work p50 to the bare
    /// hop's send + notify p50 (what publishing and waking one process costs); the
    /// sensor-to-command p99 and the tick lateness p99 to cyclictest's p99 before and
    /// after.
    pub fn ratios(&self, rig: &RigFigures) -> Vec<Ratio> {
        let RigFigures {
            sensor_to_command,
            tick_lateness,
            io_work,
            supervisor_work,
        } = rig;
        let mut out = Vec::new();
        if let Some(h) = &self.bare_hop {
            out.extend(Ratio::of(
                "sensor-to-command p50 / bare hop p50".into(),
                sensor_to_command.p50_ns,
                h.one_way.p50_ns,
            ));
            out.extend(Ratio::of(
                "sensor-to-command p99 / bare hop p99".into(),
                sensor_to_command.p99_ns,
                h.one_way.p99_ns,
            ));
            out.extend(Ratio::of(
                "I/O work p50 / bare hop send + notify p50".into(),
                io_work.p50_ns,
                h.publish.p50_ns,
            ));
            out.extend(Ratio::of(
                "supervisor work p50 / bare hop send + notify p50".into(),
                supervisor_work.p50_ns,
                h.publish.p50_ns,
            ));
        }
        for (when, c) in [
            ("before", &self.cyclictest_before),
            ("after", &self.cyclictest_after),
        ] {
            if let Some(c) = c {
                out.extend(Ratio::of(
                    format!("sensor-to-command p99 / cyclictest p99 {when}"),
                    sensor_to_command.p99_ns,
                    c.latency.p99_ns,
                ));
                out.extend(Ratio::of(
                    format!("tick lateness p99 / cyclictest p99 {when}"),
                    tick_lateness.p99_ns,
                    c.latency.p99_ns,
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclictests_histogram_gives_its_percentiles() {
        // 1000 loops: 500 at 10 us, 489 at 20 us, 9 at 50 us, 2 overflows (max 6000 us).
        let text = "# /dev/cpu_dma_latency set to 0us\n# Histogram\n000009 000000\n\
                    000010 000500\n000020 000489\n000050 000009\n# Total: 000000998\n\
                    # Min Latencies: 00010\n# Avg Latencies: 00016\n# Max Latencies: 06000\n\
                    # Histogram Overflows: 00002\n# Histogram Overflow at cycle number:\n\
                    # Thread 0: 00017 00400\n";
        let c = parse_cyclictest(text).unwrap();
        assert_eq!(c.loops, 1000);
        assert_eq!(c.latency.p50_ns, 10_000);
        assert_eq!(c.latency.p99_ns, 50_000);
        assert_eq!(
            c.latency.p999_ns, 6_000_000,
            "the overflows, at the maximum"
        );
        assert_eq!(c.latency.max_ns, 6_000_000);
        assert!(parse_cyclictest("# Histogram\n").is_err());
    }

    #[test]
    fn cyclictest_runs_like_the_io_tick() {
        let a = cyclictest_args(30_000, 80, Some(1));
        assert_eq!(
            a.join(" "),
            "-q -m -t 1 -i 1000 -p 80 -l 30000 -h 4000 -a 1"
        );
        assert!(!cyclictest_args(10, 80, None).contains(&"-a".to_string()));
    }

    #[test]
    fn ratios_need_a_floor() {
        let p = |p50_ns, p99_ns| Percentiles {
            count: 1,
            p50_ns,
            p99_ns,
            p999_ns: p99_ns,
            max_ns: p99_ns,
        };
        let floors = Floors {
            cyclictest_before: Some(Cyclictest {
                loops: 1,
                latency: p(10_000, 60_000),
            }),
            cyclictest_after: None,
            bare_hop: None,
        };
        let r = floors.ratios(&RigFigures {
            sensor_to_command: p(40_000, 90_000),
            tick_lateness: p(20_000, 63_000),
            io_work: p(5_000, 9_000),
            supervisor_work: p(4_000, 8_000),
        });
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].what, "sensor-to-command p99 / cyclictest p99 before");
        assert!((r[0].ratio - 1.5).abs() < 1e-12);
        assert!((r[1].ratio - 1.05).abs() < 1e-12);
    }
}
