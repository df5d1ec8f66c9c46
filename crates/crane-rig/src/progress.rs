//! The progress line of `cranectl run` and `bench` on a terminal: elapsed and total
//! time of the move, x with its target, theta, u and the supervisor's state, refreshed
//! a few times a second on stderr (indicatif). Off with `--json` or when stderr is not
//! a terminal ([`crate::RigOptions::progress`]); cleared before the summary prints.

use crane_ipc::{CommandSample, SensorSample, SupervisorSample, SupervisorState};
use crane_runs::codes;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::{Duration, Instant};

/// How often the line is redrawn: 5 Hz.
const REFRESH: Duration = Duration::from_millis(200);

/// The newest samples the line shows.
#[derive(Debug, Clone, Copy, Default)]
pub struct Latest {
    /// The newest sensor sample.
    pub sensor: Option<SensorSample>,
    /// The newest command.
    pub command: Option<CommandSample>,
    /// The newest verdict.
    pub verdict: Option<SupervisorSample>,
}

/// The line's text for the newest samples, `total_s` seconds of move, ticks of
/// `period_s`: `t 3.20 / 10.00 s  x 0.3121 m -> 0.4000 m  theta -1.23 deg  u +4.56 N
/// ARMED`.
pub fn line(latest: &Latest, total_s: f64, period_s: f64, first_seq: Option<u64>) -> String {
    let Some(s) = latest.sensor else {
        return format!("t 0.00 / {total_s:.2} s  waiting for the first tick");
    };
    let t = (s.seq - first_seq.unwrap_or(s.seq).min(s.seq)) as f64 * period_s;
    let target = latest
        .command
        .map_or_else(|| "-".to_string(), |c| format!("{:.4} m", c.target_m));
    let force = latest
        .command
        .map_or_else(|| "-".to_string(), |c| format!("{:+.2} N", c.force_n));
    let state = latest.verdict.map_or_else(
        || "no verdict yet".to_string(),
        |v| {
            let word = codes::state(v.state).to_uppercase();
            if v.state == SupervisorState::Tripped.code() {
                let why = codes::reason(v.last_reason);
                if why.is_empty() {
                    word
                } else {
                    format!("{word} ({why})")
                }
            } else {
                word
            }
        },
    );
    format!(
        "t {t:.2} / {total_s:.2} s  x {:.4} m -> {target}  theta {:+.2} deg  u {force}  {state}",
        s.x_m,
        s.theta_rad.to_degrees(),
    )
}

/// The progress line of one run (hidden when not enabled).
pub struct Progress {
    bar: ProgressBar,
    enabled: bool,
    total_ticks: u64,
    period_s: f64,
    first_seq: Option<u64>,
    drawn: Option<Instant>,
}

impl Progress {
    /// A line for a move of `total_ticks` ticks of `period_s`, drawn on stderr if
    /// `enabled`.
    pub fn new(enabled: bool, total_ticks: u64, period_s: f64) -> Self {
        let bar = if enabled {
            ProgressBar::with_draw_target(Some(total_ticks), ProgressDrawTarget::stderr())
        } else {
            ProgressBar::hidden()
        };
        if let Ok(style) =
            ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:20} {msg}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        Progress {
            bar,
            enabled,
            total_ticks,
            period_s,
            first_seq: None,
            drawn: None,
        }
    }

    /// Show the newest samples, at most every 200 ms (five times a second).
    pub fn update(&mut self, latest: &Latest) {
        if !self.enabled {
            return;
        }
        if self.first_seq.is_none() {
            self.first_seq = latest.sensor.map(|s| s.seq);
        }
        if self.drawn.is_some_and(|d| d.elapsed() < REFRESH) {
            return;
        }
        self.drawn = Some(Instant::now());
        let total_s = self.total_ticks as f64 * self.period_s;
        if let (Some(s), Some(first)) = (latest.sensor, self.first_seq) {
            self.bar
                .set_position((s.seq.saturating_sub(first)).min(self.total_ticks));
        }
        self.bar
            .set_message(line(latest, total_s, self.period_s, self.first_seq));
    }

    /// Clear the line (the summary follows).
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crane_ipc::Reason;

    #[test]
    fn the_line_shows_time_position_target_swing_force_and_state() {
        let mut latest = Latest::default();
        assert_eq!(
            line(&latest, 10.0, 0.001, None),
            "t 0.00 / 10.00 s  waiting for the first tick"
        );
        latest.sensor = Some(SensorSample {
            seq: 3200,
            x_m: 0.31234,
            theta_rad: (-1.5f64).to_radians(),
            ..SensorSample::default()
        });
        latest.command = Some(CommandSample {
            target_m: 0.4,
            force_n: 4.567,
            ..CommandSample::default()
        });
        latest.verdict = Some(SupervisorSample {
            state: SupervisorState::Armed.code(),
            ..SupervisorSample::default()
        });
        assert_eq!(
            line(&latest, 10.0, 0.001, Some(0)),
            "t 3.20 / 10.00 s  x 0.3123 m -> 0.4000 m  theta -1.50 deg  u +4.57 N  ARMED"
        );
        latest.verdict = Some(SupervisorSample {
            state: SupervisorState::Tripped.code(),
            last_reason: Reason::EStop.code(),
            ..SupervisorSample::default()
        });
        assert_eq!(
            line(&latest, 10.0, 0.001, Some(200)),
            "t 3.00 / 10.00 s  x 0.3123 m -> 0.4000 m  theta -1.50 deg  u +4.57 N  TRIPPED (e-stop)"
        );
    }
}
