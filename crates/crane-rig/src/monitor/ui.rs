//! One frame of the monitor, drawn from a [`MonitorState`] and nothing else: the
//! header with the newest values, the supervisor's state big and coloured, the
//! counters and timing percentiles, four charts (x with x_d, theta, u, x4) with the
//! envelope's limits as lines, the message or input line, and the keys.

use super::state::{GAP_CHANNELS, MonitorState, Series, Tone};
use crate::operator::SupervisorView;
use crane_ipc::{SupervisorSample, SupervisorState, policy};
use crane_runs::reason_text;
use crane_tick::DisplayNs;
use ratatui::Frame;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph, Row, Table, Wrap};

/// The e-stop key, first on the bottom line (white on red).
pub const ESTOP_HELP: &str = " Space/e E-STOP (always) ";
/// The other keys, after it.
pub const KEYS_HELP: &str = " r reset │ m move (type the target, Enter) │ q/Esc quit";

/// The counters panel's width with its whole table.
const COUNTERS_WIDTH: u16 = 70;

/// Draw `state` over the whole frame.
pub fn draw(frame: &mut Frame, state: &MonitorState) {
    let [header, top, charts, message, keys] = ratatui::layout::Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(8),
        Constraint::Min(8),
        Constraint::Length(1),
        Constraint::Length(1),
    ])
    .areas(frame.area());
    frame.render_widget(Paragraph::new(header_line(state)), header);
    // The counters' table needs COUNTERS_WIDTH; the supervisor has the rest, up to 44.
    let verdict_width = top.width.saturating_sub(COUNTERS_WIDTH).clamp(30, 44);
    let [verdict, counters] = ratatui::layout::Layout::horizontal([
        Constraint::Length(verdict_width),
        Constraint::Min(30),
    ])
    .areas(top);
    draw_verdict(frame, verdict, state);
    draw_counters(frame, counters, state);
    draw_charts(frame, charts, state);
    frame.render_widget(Paragraph::new(message_line(state)), message);
    frame.render_widget(
        Paragraph::new(Line::from(vec![
            Span::styled(
                ESTOP_HELP,
                Style::new().fg(Color::White).bg(Color::Red).bold(),
            ),
            Span::raw(KEYS_HELP),
        ])),
        keys,
    );
}

/// The frame `draw` makes of `state` on a `width` x `height` terminal, as plain text
/// (one line per row, trailing blanks cut): the monitor's `--capture` output, and
/// what the tests read.
pub fn render_text(state: &MonitorState, width: u16, height: u16) -> String {
    let backend = ratatui::backend::TestBackend::new(width, height);
    let Ok(mut terminal) = ratatui::Terminal::new(backend);
    let Ok(_) = terminal.draw(|frame| draw(frame, state));
    buffer_text(terminal.backend().buffer())
}

/// A buffer's symbols as text, one line per row.
pub fn buffer_text(buffer: &Buffer) -> String {
    let area = buffer.area;
    let mut out = String::new();
    for y in area.top()..area.bottom() {
        let line: String = (area.left()..area.right())
            .map(|x| buffer[(x, y)].symbol())
            .collect();
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

fn header_line(state: &MonitorState) -> Line<'static> {
    let mut spans = vec![Span::styled(
        format!(" crane-rt monitor · {} ", state.prefix),
        Style::new().bold(),
    )];
    if let Some(quiet) = state.silent {
        spans.push(Span::styled(
            format!(
                "│ NO SAMPLES for {:.1} s: stopped or stalled? ",
                quiet.as_secs_f64()
            ),
            Style::new().fg(Color::Red).bold(),
        ));
    }
    let target = state
        .command
        .map_or(String::new(), |c| format!(" → x_d {:.4} m", c.target_m));
    match state.sensor {
        Some(s) => spans.push(Span::raw(format!(
            "│ tick {} │ x {:.4} m{target} │ θ {:.3}° │ u {:.2} N │ v {:.3} m/s",
            s.seq,
            s.x_m,
            s.theta_rad.to_degrees(),
            s.applied_force_n,
            s.v_m_per_s,
        ))),
        None => spans.push(Span::raw(format!(
            "│ no sensor sample yet (is the I/O process ticking?){target}"
        ))),
    }
    Line::from(spans)
}

/// The state word, its colours, and the line under it: the words of `status`.
fn verdict_words(v: Option<&SupervisorSample>) -> (&'static str, Color, String) {
    let Some(v) = v else {
        return (
            "NO VERDICT",
            Color::DarkGray,
            "no supervisor: the I/O process holds its safe state".into(),
        );
    };
    match v.state() {
        Ok(SupervisorState::Armed) => ("ARMED", Color::Green, "force permitted".into()),
        Ok(SupervisorState::Recovering) => (
            "RECOVERING",
            Color::Yellow,
            "holding the trolley, damping the swing".into(),
        ),
        Ok(SupervisorState::Tripped) => (
            "TRIPPED",
            Color::Red,
            reason_text(v.reason, v.value, v.limit),
        ),
        Err(_) => ("UNKNOWN", Color::Magenta, format!("state code {}", v.state)),
    }
}

fn draw_verdict(frame: &mut Frame, area: Rect, state: &MonitorState) {
    let (word, mut colour, mut why) = verdict_words(state.verdict.as_ref());
    if let (Some(quiet), Some(_)) = (state.silent, &state.verdict) {
        // Not green (nor red) for a rig that has gone quiet: it is news no more.
        colour = Color::DarkGray;
        why = format!("{:.1} s old: nothing heard since", quiet.as_secs_f64());
    }
    let view = state.verdict.as_ref().map(SupervisorView::from);
    let title = match &state.verdict {
        Some(v) => format!(" supervisor · verdict on tick {} ", v.seq),
        None => " supervisor ".into(),
    };
    let block = Block::bordered().title(title);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let [word_area, rest] =
        ratatui::layout::Layout::vertical([Constraint::Length(3), Constraint::Min(0)]).areas(inner);
    let banner = Style::new().bg(colour).fg(Color::Black);
    frame.render_widget(
        Paragraph::new(vec![
            Line::from(Span::styled(
                word,
                Style::new().add_modifier(Modifier::BOLD),
            )),
            Line::from(why),
        ])
        .style(banner)
        .centered()
        .wrap(Wrap { trim: true }),
        word_area,
    );
    let mut lines = Vec::new();
    if let Some(v) = &view {
        lines.push(Line::from(format!(
            "trips {} · resets {} (refused {}) · e-stops {}",
            v.trips, v.resets, v.refusals, v.estops
        )));
        if let (Some(t), Some(k)) = (&v.last_trip, v.last_trip_tick) {
            lines.push(Line::from(format!("last trip, tick {k}: {t}")));
        }
    }
    frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: true }), rest);
}

fn scheduling(p: &crane_ipc::StatusSample) -> String {
    if p.policy == policy::FIFO {
        format!("FIFO {}", p.priority)
    } else {
        "OTHER".into()
    }
}

fn draw_counters(frame: &mut Frame, area: Rect, state: &MonitorState) {
    let block = Block::bordered().title(" counters · tick timing per process, since it started ");
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let [lines_area, table_area] =
        ratatui::layout::Layout::vertical([Constraint::Length(2), Constraint::Min(0)]).areas(inner);
    let shown = |n: Option<u64>| n.map_or("-".to_string(), |n| n.to_string());
    let io = state.io_process();
    let gaps: Vec<String> = GAP_CHANNELS
        .iter()
        .zip(&state.gaps)
        .map(|(name, g)| format!("{name} {}", g.missing))
        .collect();
    let lines = vec![
        Line::from(format!(
            "I/O ticks {} · overruns {} · missed cmds {} · late cmds {}",
            shown(state.ticks()),
            shown(io.map(|p| p.overruns)),
            shown(io.map(|p| p.missed)),
            state.late_commands
        )),
        Line::from(format!("gaps seen here: {}", gaps.join(" · "))),
    ];
    frame.render_widget(Paragraph::new(lines), lines_area);
    let header = Row::new([
        "process", "sched", "p50", "p99", "p99.9", "max", "cmp p99", "lat p99",
    ])
    .style(Style::new().add_modifier(Modifier::BOLD));
    let rows = state.processes.iter().map(|p| {
        let name = p
            .process()
            .map_or_else(|_| format!("#{}", p.process), |k| k.binary().to_string());
        let ns = |n: u64| DisplayNs(n).to_string();
        let latency = if p.latency.count > 0 {
            ns(p.latency.p99_ns)
        } else {
            "-".into()
        };
        Row::new([
            name.trim_start_matches("crane-").to_string(),
            scheduling(p),
            ns(p.lateness.p50_ns),
            ns(p.lateness.p99_ns),
            ns(p.lateness.p999_ns),
            ns(p.lateness.max_ns),
            ns(p.compute.p99_ns),
            latency,
        ])
    });
    let widths = [
        Constraint::Length(10),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(7),
    ];
    frame.render_widget(Table::new(rows, widths).header(header), table_area);
}

/// A horizontal line at `y` across the window, as a chart's two points.
fn level(window: [f64; 2], y: f64) -> [(f64, f64); 2] {
    [(window[0], y), (window[1], y)]
}

/// The axis bounds that hold the limits `lo..hi` with a margin.
fn around(lo: f64, hi: f64) -> [f64; 2] {
    let margin = 0.1 * (hi - lo).abs().max(1e-9);
    [lo - margin, hi + margin]
}

fn line_of<'a>(series: &'a Series, colour: Color) -> Dataset<'a> {
    Dataset::default()
        .marker(Marker::Braille)
        .graph_type(GraphType::Line)
        .style(Style::new().fg(colour))
        .data(series.points())
}

fn limit_line(points: &[(f64, f64)]) -> Dataset<'_> {
    Dataset::default()
        .marker(Marker::Dot)
        .graph_type(GraphType::Line)
        .style(Style::new().fg(Color::Red))
        .data(points)
}

/// One chart over `window`: `series` with their colours, and the limits `lo` and `hi`
/// as red lines (the axis holds them with a margin).
fn draw_chart(
    frame: &mut Frame,
    area: Rect,
    title: String,
    series: &[(&Series, Color)],
    [lo, hi]: [f64; 2],
    window: [f64; 2],
) {
    let limits = [level(window, lo), level(window, hi)];
    let mut datasets = vec![limit_line(&limits[0]), limit_line(&limits[1])];
    datasets.extend(series.iter().map(|(s, colour)| line_of(s, *colour)));
    let y = around(lo, hi);
    let span = window[1] - window[0];
    let y_label = |v: f64| format!("{v:.2}");
    let chart = Chart::new(datasets)
        .block(Block::bordered().title(title))
        .x_axis(Axis::default().bounds(window).labels([
            format!("-{span:.0} s"),
            format!("-{:.0} s", span / 2.0),
            "now".into(),
        ]))
        .y_axis(Axis::default().bounds(y).labels([
            y_label(y[0]),
            y_label(0.5 * (y[0] + y[1])),
            y_label(y[1]),
        ]));
    frame.render_widget(chart, area);
}

fn draw_charts(frame: &mut Frame, area: Rect, state: &MonitorState) {
    let l = &state.settings.limits;
    let window = state.window();
    let [top, bottom] =
        ratatui::layout::Layout::vertical([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)])
            .areas(area);
    let halves =
        ratatui::layout::Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)]);
    let [x_area, theta_area] = halves.areas(top);
    let [u_area, x4_area] = halves.areas(bottom);
    let (swing, force, x4) = (l.max_swing_rad.to_degrees(), l.max_force_n, l.x4_limit());
    let charts = [
        (
            x_area,
            format!(
                " x (cyan), x_d (yellow) [m] · rail {:.3} .. {:.3} m ",
                l.rail_min_m, l.rail_max_m
            ),
            vec![(&state.x_d, Color::Yellow), (&state.x, Color::Cyan)],
            [l.rail_min_m, l.rail_max_m],
        ),
        (
            theta_area,
            format!(" θ swing [deg] · limit ±{swing:.2}° "),
            vec![(&state.theta_deg, Color::Cyan)],
            [-swing, swing],
        ),
        (
            u_area,
            format!(" u applied force [N] · limit ±{force:.1} N "),
            vec![(&state.u, Color::Cyan)],
            [-force, force],
        ),
        (
            x4_area,
            format!(" x4 [m/s³] · eq. (17) bound ±{x4:.2} "),
            vec![(&state.x4, Color::Cyan)],
            [-x4, x4],
        ),
    ];
    for (area, title, series, limits) in charts {
        draw_chart(frame, area, title, &series, limits, window);
    }
}

fn message_line(state: &MonitorState) -> Line<'static> {
    if let Some(input) = &state.input {
        return Line::from(vec![
            Span::styled(" move to (m): ", Style::new().fg(Color::Yellow).bold()),
            Span::raw(format!("{}▏", input.text)),
            Span::styled(
                format!(
                    "  Enter sends, Esc cancels; the rail is {} .. {} m",
                    state.settings.limits.rail_min_m, state.settings.limits.rail_max_m
                ),
                Style::new().fg(Color::DarkGray),
            ),
        ]);
    }
    let pending = match state.pending {
        0 => String::new(),
        1 => " (1 request waiting for its answer)".into(),
        n => format!(" ({n} requests waiting for their answers)"),
    };
    match &state.message {
        Some((tone, text)) => {
            let colour = match tone {
                Tone::Info => Color::Green,
                Tone::Refused => Color::Red,
            };
            Line::from(vec![
                Span::styled(format!(" {text}"), Style::new().fg(colour)),
                Span::raw(pending),
            ])
        }
        None => Line::from(pending),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::state::tests::settings;
    use crane_envelope::Check;
    use crane_ipc::{
        CommandSample, PercentilesNs, ProcessKind, Reason, SensorSample, StatusSample,
    };

    fn verdict(seq: u64, state: SupervisorState, reason: Reason) -> SupervisorSample {
        SupervisorSample {
            seq,
            state: state.code(),
            reason: reason.code(),
            trip_seq: crane_ipc::NO_TICK,
            resets: 1,
            ..Default::default()
        }
    }

    /// Assert that `frame` shows each of `all`.
    fn shows(frame: &str, all: &[&str]) {
        for shown in all {
            assert!(frame.contains(shown), "{shown:?} is not in\n{frame}");
        }
    }

    /// A rig at tick 5000 of a move to 0.4 m, seen for 5 s.
    fn moving() -> MonitorState {
        let mut state = MonitorState::new("crane-test".into(), settings());
        for seq in 0..=5000u64 {
            let t = seq as f64 / 5000.0;
            state.on_sensor(SensorSample {
                seq,
                x_m: 0.2345 * t,
                theta_rad: (0.5f64 * t).to_radians(),
                applied_force_n: 3.25,
                ..Default::default()
            });
            state.on_command(CommandSample {
                seq,
                target_m: 0.4,
                ..Default::default()
            });
            // The monitor lost tick 4000's verdict, and three before it.
            if !(3997..=4000).contains(&seq) {
                state.on_verdict(verdict(seq, SupervisorState::Armed, Reason::None));
            }
        }
        let p = |p50_ns, p99_ns| PercentilesNs {
            count: 5000,
            p50_ns,
            p99_ns,
            p999_ns: 2 * p99_ns,
            max_ns: 3 * p99_ns,
        };
        state.on_status(StatusSample {
            process: ProcessKind::Simulator.code(),
            pid: 11,
            ticks: 5001,
            overruns: 2,
            missed: 7,
            policy: policy::FIFO,
            priority: 80,
            lateness: p(12_000, 48_000),
            compute: p(3_000, 9_000),
            latency: p(20_000, 61_000),
            ..Default::default()
        });
        state.trim();
        state
    }

    #[test]
    fn an_armed_rig_shows_the_state_the_values_the_counters_and_the_limits() {
        let frame = render_text(&moving(), 120, 36);
        shows(
            &frame,
            &[
                "ARMED",
                "force permitted",
                "monitor · crane-test",
                "tick 5000",
                "verdict on tick 5000",
                "x 0.2345 m → x_d 0.4000 m",
                "θ 0.500°",
                "u 3.25 N",
                // The I/O process's counters, the monitor's own.
                "I/O ticks 5001 · overruns 2 · missed cmds 7 · late cmds 0",
                "gaps seen here: sensor 0 · command 0 · supervisor 4",
                // Its percentiles.
                "sim",
                "FIFO 80",
                "12.0 us",
                "48.0 us",
                "96.0 us",
                "144 us",
                "9.00 us",
                "61.0 us",
                // The limit lines, named.
                "rail -0.100 .. 0.700 m",
                "limit ±10.00°",
                "limit ±30.0 N",
                "eq. (17) bound ±",
                ESTOP_HELP.trim(),
                KEYS_HELP.trim(),
            ],
        );
        let bound = format!("±{:.2}", settings().limits.x4_limit());
        assert!(frame.contains(&bound), "{bound}\n{frame}");
    }

    #[test]
    fn the_state_is_drawn_on_its_colour() {
        let state = moving();
        let backend = ratatui::backend::TestBackend::new(120, 36);
        let Ok(mut terminal) = ratatui::Terminal::new(backend);
        let Ok(_) = terminal.draw(|f| draw(f, &state));
        let buffer = terminal.backend().buffer();
        let text = buffer_text(buffer);
        let (y, line) = text
            .lines()
            .enumerate()
            .find(|(_, l)| l.contains("ARMED"))
            .unwrap();
        let x = line.find("ARMED").unwrap();
        let cell = &buffer[(x as u16, y as u16)];
        assert_eq!(cell.bg, Color::Green);
        assert!(cell.modifier.contains(Modifier::BOLD));
    }

    #[test]
    fn a_trip_shows_tripped_with_its_reason_and_the_last_trip() {
        let mut state = moving();
        let mut v = verdict(
            5001,
            SupervisorState::Tripped,
            Reason::Check(Check::Swing.code()),
        );
        v.value = 11f64.to_radians();
        v.limit = 10f64.to_radians();
        v.trips = 1;
        v.trip_seq = 5001;
        v.last_reason = v.reason;
        v.last_value = v.value;
        v.last_limit = v.limit;
        state.on_verdict(v);
        let frame = render_text(&state, 120, 36);
        let reason = reason_text(v.reason, v.value, v.limit);
        assert!(frame.contains("TRIPPED"), "{frame}");
        assert!(frame.contains(&reason[..20]), "{reason}\n{frame}");
        assert!(frame.contains("trips 1"), "{frame}");
        assert!(frame.contains("last trip, tick 5001"), "{frame}");

        state.on_verdict(verdict(5002, SupervisorState::Tripped, Reason::EStop));
        let frame = render_text(&state, 120, 36);
        assert!(frame.contains("operator e-stop"), "{frame}");
    }

    #[test]
    fn a_rig_gone_quiet_says_since_when() {
        let mut state = moving();
        state.silent = Some(std::time::Duration::from_millis(2500));
        let frame = render_text(&state, 120, 36);
        shows(
            &frame,
            &[
                "NO SAMPLES for 2.5 s",
                "ARMED",
                "2.5 s old: nothing heard since",
            ],
        );
    }

    #[test]
    fn a_terminal_of_100_columns_still_shows_the_whole_table_and_the_state() {
        let frame = render_text(&moving(), 100, 30);
        shows(
            &frame,
            &[
                "ARMED",
                "late cmds 0",
                "cmp p99 lat p99",
                "96.0 us 144 us",
                "61.0 us",
                "limit ±10.00°",
                ESTOP_HELP.trim(),
            ],
        );
    }

    #[test]
    fn a_tiny_terminal_is_drawn_as_far_as_it_goes() {
        for (w, h) in [(60, 20), (20, 5), (1, 1), (0, 0)] {
            let frame = render_text(&moving(), w, h);
            assert_eq!(frame.lines().count(), usize::from(h));
        }
    }

    #[test]
    fn no_verdict_says_so() {
        let state = MonitorState::new("p".into(), settings());
        let frame = render_text(&state, 100, 30);
        assert!(frame.contains("NO VERDICT"), "{frame}");
        assert!(frame.contains("no sensor sample yet"), "{frame}");
    }

    #[test]
    fn the_input_line_and_messages_show_where_the_messages_go() {
        let mut state = moving();
        state.input = Some(crate::monitor::state::TargetInput { text: "0.3".into() });
        let frame = render_text(&state, 120, 36);
        assert!(frame.contains("move to (m): 0.3"), "{frame}");
        state.input = None;
        state.say(Tone::Refused, "move to 5 m: target 5 m is outside the rail");
        state.pending = 1;
        let frame = render_text(&state, 120, 36);
        assert!(
            frame.contains("outside the rail (1 request waiting"),
            "{frame}"
        );
    }
}
