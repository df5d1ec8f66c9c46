//! What the monitor knows, kept apart from where it comes from (the rig's channels) and
//! how it is drawn ([`super::ui`]): the samples of the last seconds as chart series,
//! the newest verdict, the counters and the gaps the monitor itself sees, the
//! processes' timing answers, and the operator's input line and messages.

use crate::operator::Rail;
use crane_ipc::{
    CommandSample, ProcessKind, SensorSample, StatusSample, SupervisorSample, sensor_flags,
};
use std::time::{Duration, Instant};

/// What the monitor shows besides the samples: the envelope it draws as limit lines,
/// the chart window and the tick, all from the rig's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonitorSettings {
    /// The supervisor's envelope: swing-angle bound, eq. (17) `x4` bound, rail and force
    /// limits (`[supervisor]`, gravity and rope length from `[control.model]`).
    pub limits: crane_envelope::Limits,
    /// The tick, s (`control.period_s`): the charts' time is tick time, `seq * period`.
    pub period_s: f64,
    /// Real time: a command published later than this after its sensor sample came
    /// too late for its tick (`runtime.command_budget_us`), ns.
    pub command_budget_ns: u64,
    /// How many seconds of samples the charts show.
    pub window_s: f64,
}

impl MonitorSettings {
    /// The settings of the rig `config` describes, with a 10 s chart window.
    pub fn from_config(config: &crane_config::Config) -> Self {
        MonitorSettings {
            limits: config.supervisor.limits,
            period_s: config.control.period_s,
            command_budget_ns: u64::from(config.runtime.command_budget_us) * 1_000,
            window_s: 10.0,
        }
    }

    /// The rail `move` checks a target against.
    pub fn rail(&self) -> Rail {
        Rail {
            min_m: self.limits.rail_min_m,
            max_m: self.limits.rail_max_m,
        }
    }
}

/// Points `(t_s, value)` of the last [`MonitorSettings::window_s`] seconds, at most one
/// per [`Series::SPACING_S`] of tick time, oldest first (a contiguous slice, as a
/// ratatui `Dataset` takes it).
#[derive(Debug, Clone, Default)]
pub struct Series {
    points: Vec<(f64, f64)>,
}

impl Series {
    /// Tick time between two kept points, s: 1000 points over 10 s, more than a chart
    /// on a terminal resolves.
    pub const SPACING_S: f64 = 0.01;

    /// Keep `(t_s, value)` if it is [`Series::SPACING_S`] after the newest point; a
    /// time before the newest (the rig was restarted) starts the series afresh.
    pub fn push(&mut self, t_s: f64, value: f64) {
        match self.points.last() {
            Some(&(last, _)) if t_s < last => self.points.clear(),
            // (less a rounding error: tick times are `seq * period`)
            Some(&(last, _)) if t_s - last < Self::SPACING_S - 1e-9 => return,
            _ => {}
        }
        self.points.push((t_s, value));
    }

    /// Drop the points older than `from_s`.
    pub fn trim(&mut self, from_s: f64) {
        let old = self.points.partition_point(|&(t, _)| t < from_s);
        self.points.drain(..old);
    }

    /// The points, oldest first.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }
}

/// The `seq` gaps one subscription sees: samples the rig published that this monitor
/// did not get (its buffer overflowed while it was not reading; the rig never waits
/// for an observer).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Gaps {
    last: Option<u64>,
    /// Samples missing in all.
    pub missing: u64,
    /// Places where one or more were missing.
    pub gaps: u64,
}

impl Gaps {
    /// Count what is missing between the previous sample and the one of tick `seq`;
    /// a `seq` at or before the previous one (a restarted rig) counts nothing.
    pub fn observe(&mut self, seq: u64) {
        if let Some(last) = self.last
            && seq > last.saturating_add(1)
        {
            self.missing += seq - last - 1;
            self.gaps += 1;
        }
        self.last = Some(seq);
    }
}

/// How a message line reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tone {
    /// News: a request sent, an answer that is what was asked for.
    Info,
    /// A refusal or a failure.
    Refused,
}

/// The input line of `m` (move): the target as typed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TargetInput {
    /// What was typed so far.
    pub text: String,
}

/// The monitor's model of the rig: everything a frame shows.
#[derive(Debug, Clone)]
pub struct MonitorState {
    /// The rig's prefix.
    pub prefix: String,
    /// The envelope, window and tick.
    pub settings: MonitorSettings,
    /// Trolley position x, m.
    pub x: Series,
    /// The target the controller follows (the command's `target_m`), m.
    pub x_d: Series,
    /// Swing angle theta, deg.
    pub theta_deg: Series,
    /// Force the I/O process applied, N.
    pub u: Series,
    /// The paper's `x4`, m/s^3, against its eq. (17) bound.
    pub x4: Series,
    /// The newest sensor sample.
    pub sensor: Option<SensorSample>,
    /// The newest command.
    pub command: Option<CommandSample>,
    /// The newest verdict.
    pub verdict: Option<SupervisorSample>,
    /// Gaps on `sensor`, `command` and `supervisor`, as this monitor sees them.
    pub gaps: [Gaps; 3],
    /// Real time: commands published later than the command budget after their sensor
    /// sample (too late for their tick), among those this monitor saw.
    pub late_commands: u64,
    /// Each process's newest answer to a report request, in the order first heard.
    pub processes: Vec<StatusSample>,
    /// The `m` input line, while it is open.
    pub input: Option<TargetInput>,
    /// The newest message: an action's answer, a refusal.
    pub message: Option<(Tone, String)>,
    /// Actions sent whose answer has not come yet.
    pub pending: usize,
    /// The answers to this monitor's requests, oldest first (the newest
    /// [`ANSWERS_KEPT`]): what the operator did, printed when the monitor ends.
    pub answers: Vec<(Tone, String)>,
    /// When the newest sensor sample came (the monitor's clock).
    sensor_at: Option<Instant>,
    /// How long no sensor sample has come, once it is longer than [`SILENCE`].
    pub silent: Option<Duration>,
}

/// How many answers [`MonitorState::answers`] keeps.
pub const ANSWERS_KEPT: usize = 50;

/// No sensor sample for this long: the frame says the rig has gone quiet (stopped, or
/// the I/O process stalled), as the values shown are that old.
pub const SILENCE: Duration = Duration::from_millis(500);

/// The channels in [`MonitorState::gaps`]' order.
pub const GAP_CHANNELS: [&str; 3] = ["sensor", "command", "supervisor"];

impl MonitorState {
    /// Nothing seen yet of the rig on `prefix`.
    pub fn new(prefix: String, settings: MonitorSettings) -> Self {
        MonitorState {
            prefix,
            settings,
            x: Series::default(),
            x_d: Series::default(),
            theta_deg: Series::default(),
            u: Series::default(),
            x4: Series::default(),
            sensor: None,
            command: None,
            verdict: None,
            gaps: [Gaps::default(); 3],
            late_commands: 0,
            processes: Vec::new(),
            input: None,
            message: None,
            pending: 0,
            answers: Vec::new(),
            sensor_at: None,
            silent: None,
        }
    }

    /// A read of the channels at `now` ended; `sensors` samples came on `sensor`. (A rig
    /// never heard is not silent: the frame says no sample has come yet.)
    pub fn on_poll(&mut self, sensors: usize, now: Instant) {
        if sensors > 0 {
            self.sensor_at = Some(now);
        }
        self.silent = self
            .sensor_at
            .map(|at| now.saturating_duration_since(at))
            .filter(|quiet| *quiet > SILENCE);
    }

    /// Tick time of `seq`, s.
    fn t_s(&self, seq: u64) -> f64 {
        seq as f64 * self.settings.period_s
    }

    /// The newest tick time seen, s (the right edge of the charts).
    pub fn now_s(&self) -> f64 {
        let sensor = self.sensor.map_or(0.0, |s| self.t_s(s.seq));
        let command = self.command.map_or(0.0, |c| self.t_s(c.seq));
        sensor.max(command)
    }

    /// The chart window `[from, to]` in tick time, s.
    pub fn window(&self) -> [f64; 2] {
        let to = self.now_s().max(self.settings.window_s);
        [to - self.settings.window_s, to]
    }

    /// A sensor sample: x, theta, u and x4.
    pub fn on_sensor(&mut self, s: SensorSample) {
        self.gaps[0].observe(s.seq);
        let t = self.t_s(s.seq);
        self.x.push(t, s.x_m);
        self.theta_deg.push(t, s.theta_rad.to_degrees());
        self.u.push(t, s.applied_force_n);
        let x4 = self.settings.limits.x4(s.theta_rad, s.omega_rad_per_s);
        self.x4.push(t, x4);
        self.sensor = Some(s);
    }

    /// A command: the target x_d, and whether it came too late for its tick (only on
    /// the wall clock: in lockstep the simulator waits for it).
    pub fn on_command(&mut self, c: CommandSample) {
        self.gaps[1].observe(c.seq);
        let lockstep = self
            .sensor
            .is_some_and(|s| s.flags & sensor_flags::LOCKSTEP != 0);
        if !lockstep
            && c.stamp_ns.saturating_sub(c.sensor_stamp_ns) > self.settings.command_budget_ns
        {
            self.late_commands += 1;
        }
        self.x_d.push(self.t_s(c.seq), c.target_m);
        self.command = Some(c);
    }

    /// A verdict.
    pub fn on_verdict(&mut self, v: SupervisorSample) {
        self.gaps[2].observe(v.seq);
        self.verdict = Some(v);
    }

    /// A process's answer to a report request: replaces its previous one.
    pub fn on_status(&mut self, s: StatusSample) {
        match self
            .processes
            .iter_mut()
            .find(|p| p.process == s.process && p.pid == s.pid)
        {
            Some(p) => *p = s,
            None => self.processes.push(s),
        }
    }

    /// Drop what is older than the chart window.
    pub fn trim(&mut self) {
        let [from, _] = self.window();
        for series in [
            &mut self.x,
            &mut self.x_d,
            &mut self.theta_deg,
            &mut self.u,
            &mut self.x4,
        ] {
            series.trim(from);
        }
    }

    /// The I/O process's newest report (the simulator's or the board's): its ticks,
    /// overruns and missed commands are the rig's.
    pub fn io_process(&self) -> Option<&StatusSample> {
        self.processes.iter().rev().find(|p| {
            matches!(
                p.process(),
                Ok(ProcessKind::Simulator | ProcessKind::Gts400)
            )
        })
    }

    /// Ticks so far: the I/O process's count, else the newest sensor sample's tick.
    pub fn ticks(&self) -> Option<u64> {
        self.io_process()
            .map(|p| p.ticks)
            .or(self.sensor.map(|s| s.seq))
    }

    /// Show `text` in the message line.
    pub fn say(&mut self, tone: Tone, text: impl Into<String>) {
        self.message = Some((tone, text.into()));
    }

    /// The answer to one of the requests on their way: shown, and kept.
    pub fn answered(&mut self, tone: Tone, text: String) {
        self.pending = self.pending.saturating_sub(1);
        if self.answers.len() == ANSWERS_KEPT {
            self.answers.remove(0);
        }
        self.answers.push((tone, text.clone()));
        self.say(tone, text);
    }
}

/// How often the monitor asks the processes for their counters and percentiles.
pub const REPORT_INTERVAL: Duration = Duration::from_secs(1);

/// When to ask again for the processes' reports (about once a second, as
/// `status --watch` does).
#[derive(Debug, Clone, Copy)]
pub struct ReportClock {
    next: Instant,
}

impl ReportClock {
    /// Due at once.
    pub fn new(now: Instant) -> Self {
        ReportClock { next: now }
    }

    /// Whether a request is due at `now`; if so, the next one is a
    /// [`REPORT_INTERVAL`] later.
    pub fn due(&mut self, now: Instant) -> bool {
        if now < self.next {
            return false;
        }
        self.next = now + REPORT_INTERVAL;
        true
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn settings() -> MonitorSettings {
        MonitorSettings {
            limits: crane_envelope::Limits {
                max_swing_rad: 10f64.to_radians(),
                x4_margin: 0.8,
                gravity_m_per_s2: 9.81,
                rope_length_m: 0.5,
                rail_min_m: -0.1,
                rail_max_m: 0.7,
                stop_deceleration_m_per_s2: 2.0,
                max_force_n: 30.0,
                max_sensor_gap_ticks: 2,
                max_sensor_interval_ns: 5_000_000,
                max_command_age_ticks: 3,
            },
            period_s: 0.001,
            command_budget_ns: 500_000,
            window_s: 10.0,
        }
    }

    fn sensor(seq: u64, x_m: f64) -> SensorSample {
        SensorSample {
            seq,
            x_m,
            ..Default::default()
        }
    }

    #[test]
    fn gaps_count_the_samples_missing_between_two_seen_and_where() {
        let mut g = Gaps::default();
        for seq in [5, 6, 7, 10, 11, 20] {
            g.observe(seq);
        }
        assert_eq!((g.missing, g.gaps), (2 + 8, 2));
        // A restarted rig begins again from tick 0: nothing is missing.
        g.observe(0);
        g.observe(1);
        assert_eq!((g.missing, g.gaps), (10, 2));
    }

    #[test]
    fn the_first_sample_seen_is_no_gap_whatever_its_tick() {
        let mut state = MonitorState::new("p".into(), settings());
        state.on_sensor(sensor(123_456, 0.1));
        state.on_sensor(sensor(123_457, 0.1));
        state.on_sensor(sensor(123_460, 0.1));
        assert_eq!(state.gaps[0].missing, 2);
        assert_eq!(state.gaps[1], Gaps::default());
    }

    #[test]
    fn a_series_keeps_one_point_per_spacing_and_trims_to_the_window() {
        let mut state = MonitorState::new("p".into(), settings());
        // 15 s of ticks at 1 kHz.
        for seq in 0..15_000 {
            state.on_sensor(sensor(seq, seq as f64 * 1e-4));
        }
        state.trim();
        let [from, to] = state.window();
        assert!((to - 14.999).abs() < 1e-9 && (from - 4.999).abs() < 1e-9);
        let points = state.x.points();
        assert!(points.first().unwrap().0 >= from, "{:?}", points.first());
        assert_eq!(points.last().unwrap().0, 14.99);
        // One point per 10 ms of the 10 s window.
        assert!((999..=1001).contains(&points.len()), "{}", points.len());
        assert!(
            points
                .windows(2)
                .all(|w| w[1].0 - w[0].0 >= Series::SPACING_S - 1e-9)
        );
    }

    #[test]
    fn a_series_starts_afresh_when_time_goes_back() {
        let mut s = Series::default();
        s.push(5.0, 1.0);
        s.push(5.5, 2.0);
        s.push(0.0, 3.0);
        assert_eq!(s.points(), &[(0.0, 3.0)]);
    }

    #[test]
    fn the_window_begins_at_zero_until_it_is_full() {
        let mut state = MonitorState::new("p".into(), settings());
        state.on_sensor(sensor(2_000, 0.0));
        assert_eq!(state.window(), [0.0, 10.0]);
    }

    #[test]
    fn a_command_beyond_the_budget_on_the_wall_clock_is_late_but_not_in_lockstep() {
        let mut state = MonitorState::new("p".into(), settings());
        let command = |seq, latency_ns: u64| CommandSample {
            seq,
            sensor_stamp_ns: 1_000_000,
            stamp_ns: 1_000_000 + latency_ns,
            target_m: 0.4,
            ..Default::default()
        };
        state.on_sensor(sensor(1, 0.0));
        state.on_command(command(1, 100_000));
        state.on_command(command(2, 600_000));
        assert_eq!(state.late_commands, 1);
        state.on_sensor(SensorSample {
            flags: sensor_flags::LOCKSTEP,
            ..sensor(3, 0.0)
        });
        state.on_command(command(3, 5_000_000));
        assert_eq!(state.late_commands, 1);
        assert_eq!(state.x_d.points(), &[(0.001, 0.4)], "one point per 10 ms");
    }

    #[test]
    fn a_report_replaces_the_same_process_s_previous_one_and_the_io_process_counts_ticks() {
        let mut state = MonitorState::new("p".into(), settings());
        state.on_sensor(sensor(77, 0.0));
        assert_eq!(
            state.ticks(),
            Some(77),
            "before any report: the newest tick"
        );
        let report = |process: ProcessKind, ticks| StatusSample {
            process: process.code(),
            pid: 10 + process.code(),
            ticks,
            ..Default::default()
        };
        state.on_status(report(ProcessKind::Simulator, 100));
        state.on_status(report(ProcessKind::Controller, 90));
        state.on_status(report(ProcessKind::Simulator, 200));
        assert_eq!(state.processes.len(), 2);
        assert_eq!(state.ticks(), Some(200));
    }

    #[test]
    fn silence_is_shown_only_after_half_a_second_without_a_sensor_sample() {
        let mut state = MonitorState::new("p".into(), settings());
        let t0 = Instant::now();
        state.on_poll(0, t0);
        state.on_poll(0, t0 + Duration::from_secs(5));
        assert_eq!(state.silent, None, "never heard: not silent");
        state.on_poll(1, t0 + Duration::from_secs(5));
        state.on_poll(0, t0 + Duration::from_millis(5400));
        assert_eq!(state.silent, None);
        state.on_poll(0, t0 + Duration::from_millis(5700));
        assert_eq!(state.silent, Some(Duration::from_millis(700)));
        state.on_poll(3, t0 + Duration::from_millis(5800));
        assert_eq!(state.silent, None);
    }

    #[test]
    fn answers_are_shown_and_the_newest_are_kept() {
        let mut state = MonitorState::new("p".into(), settings());
        state.pending = 2;
        for n in 0..ANSWERS_KEPT + 2 {
            state.answered(Tone::Info, format!("answer {n}"));
        }
        assert_eq!(state.pending, 0);
        assert_eq!(state.answers.len(), ANSWERS_KEPT);
        assert_eq!(state.answers[0].1, "answer 2");
        let newest = format!("answer {}", ANSWERS_KEPT + 1);
        assert_eq!(state.message, Some((Tone::Info, newest)));
    }

    #[test]
    fn reports_are_due_once_a_second() {
        let t0 = Instant::now();
        let mut clock = ReportClock::new(t0);
        assert!(clock.due(t0));
        assert!(!clock.due(t0 + Duration::from_millis(500)));
        assert!(clock.due(t0 + Duration::from_millis(1000)));
    }
}
