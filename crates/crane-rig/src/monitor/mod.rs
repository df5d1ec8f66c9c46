//! `cranectl monitor`: a terminal view of a running rig (ratatui), and its operator keys.
//!
//! Three parts, each testable alone:
//! - [`state`]: what the monitor knows ([`MonitorState`]): the last seconds of x, x_d,
//!   theta, u and x4 as chart series, the newest verdict, the counters, the `seq` gaps
//!   the monitor itself sees, the processes' timing percentiles; pure, no I/O;
//! - [`ui`]: one frame drawn from that state ([`ui::draw`]; [`ui::render_text`] renders
//!   it headless, with ratatui's test backend);
//! - this module: the wiring. [`Attached`] joins the rig on a prefix as an observer and
//!   feeds the state; [`on_key`] turns a key into a [`Step`]; [`Actions`] carries out
//!   the operator's requests (e-stop, reset, move) with [`crate::operator`]'s own
//!   functions on worker threads, so the view never waits for an answer; [`interactive`]
//!   is the terminal's event loop and [`capture`] the headless one.
//!
//! It never slows the rig: it only subscribes, through observer slots (the safety
//! chain's stay reserved), with the channels' safe overflow (a monitor that falls behind
//! loses samples, counted as gaps, and the publisher never waits); it asks for the
//! processes' reports about once a second, as `status --watch` does; it runs at the
//! priority it was started with (SCHED_OTHER from a shell). The operator's requests go
//! the way `cranectl estop`, `reset` and `move` send them.
//!
//! ```
//! use crane_rig::monitor::{MonitorSettings, MonitorState, ui};
//! let config = crane_config::Config::load_or_default(None).unwrap();
//! let state = MonitorState::new("crane".into(), MonitorSettings::from_config(&config));
//! let frame = ui::render_text(&state, 120, 36);
//! assert!(frame.contains("NO VERDICT"));
//! ```

pub mod state;
pub mod ui;

pub use state::{MonitorSettings, MonitorState, Tone};

use crate::RigError;
use crate::operator::{self, Rail, ResetRequest, Resetting};
use crate::status::Observed;
use crane_ipc::SupervisorState;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use state::{ReportClock, TargetInput};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Between two frames: 20 Hz.
pub const FRAME: Duration = Duration::from_millis(50);
/// Between two reads of the channels (a 1 kHz channel fills 10 of the 2048 samples of
/// the monitor's buffer in that time).
pub const POLL: Duration = Duration::from_millis(10);

/// The rig on a prefix, joined as an observer: its channels read into a
/// [`MonitorState`].
pub struct Attached {
    rig: Observed,
    reports: ReportClock,
}

impl Attached {
    /// Join the rig on `prefix` through observer slots (refused while only the safety
    /// chain's reserved slots are free).
    pub fn open(prefix: &str) -> Result<Self, RigError> {
        Ok(Attached {
            rig: Observed::open(prefix, "cranectl-monitor", crane_ipc::channels::TICK_BUFFER)?,
            reports: ReportClock::new(Instant::now()),
        })
    }

    /// Read what the channels hold into `state`, and ask for the processes' reports if
    /// one is due at `now`.
    pub fn poll(&mut self, state: &mut MonitorState, now: Instant) -> Result<(), RigError> {
        let r = &self.rig;
        let sensors = r.sensor.drain(|s| state.on_sensor(s))?;
        r.command.drain(|c| state.on_command(c))?;
        r.verdict.drain(|v| state.on_verdict(v))?;
        r.status.drain(|s| state.on_status(s))?;
        state.on_poll(sensors, now);
        state.trim();
        if self.reports.due(now) {
            r.ask_for_reports()?;
        }
        Ok(())
    }
}

/// An operator's request from a key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    /// Trip the supervisor (`cranectl estop`).
    Estop,
    /// Re-arm it (`cranectl reset`).
    Reset,
    /// A new target, m (`cranectl move`).
    Move(f64),
}

/// What a key asks the loop to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// Nothing beyond what the key changed in the state (a character typed, the input
    /// line opened or closed).
    Stay,
    /// Send a request.
    Send(Request),
    /// Leave the monitor.
    Quit,
}

/// What `key` does in `state`. The e-stop keys (Space and `e`) send an e-stop whatever
/// the monitor shows, the target input included (and close it); Ctrl-C always quits.
/// Otherwise, while the `m` input line is open: digits, `.`, `-` and `+` are typed,
/// Backspace deletes, Enter sends the target (a number; the rail is checked as `cranectl
/// move` checks it) and Esc closes the line; else `r` resets, `m` opens the input line,
/// and `q` or Esc quits.
pub fn on_key(state: &mut MonitorState, key: KeyEvent) -> Step {
    if key.kind != KeyEventKind::Press {
        return Step::Stay;
    }
    if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
        return Step::Quit;
    }
    if matches!(key.code, KeyCode::Char(' ' | 'e' | 'E')) {
        state.input = None;
        return Step::Send(Request::Estop);
    }
    if let Some(input) = &mut state.input {
        match key.code {
            KeyCode::Esc => state.input = None,
            KeyCode::Backspace => {
                input.text.pop();
            }
            KeyCode::Char(c @ ('0'..='9' | '.' | '-' | '+')) if input.text.len() < 24 => {
                input.text.push(c)
            }
            KeyCode::Enter => {
                let typed = input.text.trim().to_string();
                state.input = None;
                return match typed.parse::<f64>() {
                    Ok(target_m) => Step::Send(Request::Move(target_m)),
                    Err(_) => {
                        state.say(
                            Tone::Refused,
                            format!("move: {typed:?} is not a target in metres; nothing sent"),
                        );
                        Step::Stay
                    }
                };
            }
            _ => {}
        }
        return Step::Stay;
    }
    match key.code {
        KeyCode::Char('q' | 'Q') | KeyCode::Esc => Step::Quit,
        KeyCode::Char('r' | 'R') => Step::Send(Request::Reset),
        KeyCode::Char('m' | 'M') => {
            state.input = Some(TargetInput::default());
            Step::Stay
        }
        _ => Step::Stay,
    }
}

/// An answer to a [`Request`], in the message line's words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Answer {
    /// Accepted or refused.
    pub tone: Tone,
    /// What came of it.
    pub text: String,
}

/// The operator's requests of one monitor, each carried out on a worker thread with
/// [`crate::operator`]'s functions (they wait for the rig's answer: the view goes on
/// meanwhile, and an e-stop is never queued behind a move waiting for its answer).
pub struct Actions {
    prefix: String,
    rail: Rail,
    sent: mpsc::Sender<Answer>,
    answers: mpsc::Receiver<Answer>,
}

impl Actions {
    /// Requests to the rig on `prefix`; a move's target must lie within `rail`.
    pub fn new(prefix: String, rail: Rail) -> Self {
        let (sent, answers) = mpsc::channel();
        Actions {
            prefix,
            rail,
            sent,
            answers,
        }
    }

    /// Start `request`; its answer comes with [`Actions::collect`].
    pub fn send(&self, state: &mut MonitorState, request: Request) {
        state.pending += 1;
        state.say(Tone::Info, format!("{} sent", request_name(request)));
        let (prefix, rail, answer) = (self.prefix.clone(), self.rail, self.sent.clone());
        let started = std::thread::Builder::new()
            .name("monitor-request".into())
            .spawn(move || {
                let _ = answer.send(perform(&prefix, rail, request));
            });
        if let Err(e) = started {
            state.pending -= 1;
            state.say(
                Tone::Refused,
                format!("{}: cannot start: {e}", request_name(request)),
            );
        }
    }

    /// Put the answers that have come into `state`'s message line.
    pub fn collect(&self, state: &mut MonitorState) {
        while let Ok(a) = self.answers.try_recv() {
            state.answered(a.tone, a.text);
        }
    }

    /// Wait up to `timeout` for the answers still on their way (a monitor that quits
    /// right after an e-stop still says how it went), then put them into `state`.
    pub fn finish(&self, state: &mut MonitorState, timeout: Duration) {
        let until = Instant::now() + timeout;
        while state.pending > 0 {
            let left = until.saturating_duration_since(Instant::now());
            match self.answers.recv_timeout(left) {
                Ok(a) => state.answered(a.tone, a.text),
                Err(_) => break,
            }
        }
    }
}

fn request_name(request: Request) -> String {
    match request {
        Request::Estop => "e-stop".into(),
        Request::Reset => "reset".into(),
        Request::Move(t) => format!("move to {t} m"),
    }
}

/// Carry out `request` on the rig on `prefix` as `cranectl estop`, `reset` and `move`
/// do, and word the answer.
pub fn perform(prefix: &str, rail: Rail, request: Request) -> Answer {
    let done = match request {
        Request::Estop => operator::estop(prefix).map(|v| {
            format!(
                "e-stop confirmed: the supervisor is TRIPPED from tick {}",
                v.seq
            )
        }),
        Request::Reset => Resetting::open(prefix.to_string()).and_then(|mut r| {
            let ask = ResetRequest {
                recover: false,
                wait: false,
                timeout_s: 0,
            };
            r.ask(ask, Instant::now()).map(|v| {
                let state = v.state().map_or("unknown", SupervisorState::name);
                format!(
                    "reset accepted at tick {}: the supervisor is {}",
                    v.seq,
                    state.to_uppercase()
                )
            })
        }),
        Request::Move(target_m) => operator::move_to(prefix, target_m, rail).map(|taken| {
            let waits = if taken.state == Some(SupervisorState::Recovering) {
                " (recovering: the move begins once armed)"
            } else {
                ""
            };
            format!(
                "target {target_m} m taken by the controller at tick {}{waits}",
                taken.tick
            )
        }),
    };
    match done {
        Ok(text) => Answer {
            tone: Tone::Info,
            text,
        },
        Err(e) => Answer {
            tone: Tone::Refused,
            text: format!("{}: {e}", request_name(request)),
        },
    }
}

/// The headless monitor (`cranectl monitor --capture`): attach to the rig on `prefix`,
/// follow it for `duration` (or until `stop`), and return the frame it would show on a
/// `width` x `height` terminal, as text.
pub fn capture(
    prefix: String,
    settings: MonitorSettings,
    duration: Duration,
    (width, height): (u16, u16),
    stop: impl Fn() -> bool,
) -> Result<String, RigError> {
    let mut attached = Attached::open(&prefix)?;
    let mut state = MonitorState::new(prefix, settings);
    let until = Instant::now() + duration;
    while Instant::now() < until && !stop() {
        attached.poll(&mut state, Instant::now())?;
        std::thread::sleep(POLL);
    }
    attached.poll(&mut state, Instant::now())?;
    Ok(ui::render_text(&state, width, height))
}

/// The terminal as the monitor uses it: raw mode and the alternate screen, restored
/// when dropped (a return, an error) and by ratatui's panic hook on a panic.
struct Screen(ratatui::DefaultTerminal);

impl Screen {
    fn enter() -> Result<Self, RigError> {
        ratatui::try_init().map(Screen).map_err(RigError::Terminal)
    }
}

impl Drop for Screen {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// The monitor on this terminal until `q`, Esc, Ctrl-C or `stop` (a signal): attach to
/// the rig on `prefix`, redraw at 20 Hz, and carry out the keys' requests. When it ends
/// (the terminal restored), the answers to its requests are printed on stderr, one
/// `monitor: ...` line each.
pub fn interactive(
    prefix: String,
    settings: MonitorSettings,
    stop: impl Fn() -> bool,
) -> Result<(), RigError> {
    // Attached before the screen is taken, so a refusal prints as any error does.
    let mut attached = Attached::open(&prefix)?;
    let actions = Actions::new(prefix.clone(), settings.rail());
    let mut state = MonitorState::new(prefix, settings);
    let mut screen = Screen::enter()?;
    let terminal = RigError::Terminal;
    let mut next_frame = Instant::now();
    loop {
        if stop() {
            break;
        }
        let now = Instant::now();
        attached.poll(&mut state, now)?;
        actions.collect(&mut state);
        if now >= next_frame {
            screen.0.draw(|f| ui::draw(f, &state)).map_err(terminal)?;
            next_frame = (next_frame + FRAME).max(now);
        }
        if !event::poll(POLL).map_err(terminal)? {
            continue;
        }
        if let Event::Key(key) = event::read().map_err(terminal)? {
            match on_key(&mut state, key) {
                Step::Quit => break,
                Step::Send(request) => actions.send(&mut state, request),
                Step::Stay => {}
            }
            // The key's effect shows at once, not at the next frame.
            next_frame = Instant::now();
        }
    }
    actions.finish(&mut state, operator::ANSWER_TIMEOUT);
    drop(screen);
    // What the operator did, now that the screen that showed it is gone.
    for (_, text) in &state.answers {
        eprintln!("monitor: {text}");
    }
    if state.pending > 0 {
        eprintln!(
            "monitor: {} request(s) had no answer yet when it ended: check the rig \
             (`cranectl status`)",
            state.pending
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::state::tests::settings;

    fn press(state: &mut MonitorState, code: KeyCode) -> Step {
        on_key(state, KeyEvent::new(code, KeyModifiers::NONE))
    }

    fn typed(state: &mut MonitorState, text: &str) -> Vec<Step> {
        text.chars()
            .map(|c| press(state, KeyCode::Char(c)))
            .collect()
    }

    #[test]
    fn the_e_stop_keys_send_an_e_stop_whatever_is_shown_and_close_the_input() {
        let mut state = MonitorState::new("p".into(), settings());
        assert_eq!(
            press(&mut state, KeyCode::Char(' ')),
            Step::Send(Request::Estop)
        );
        assert_eq!(press(&mut state, KeyCode::Char('m')), Step::Stay);
        typed(&mut state, "0.");
        assert_eq!(
            press(&mut state, KeyCode::Char('e')),
            Step::Send(Request::Estop)
        );
        assert_eq!(state.input, None, "the move was not sent");
        assert_eq!(
            press(&mut state, KeyCode::Char('E')),
            Step::Send(Request::Estop)
        );
    }

    #[test]
    fn m_asks_for_the_target_and_enter_sends_it() {
        let mut state = MonitorState::new("p".into(), settings());
        press(&mut state, KeyCode::Char('m'));
        // Letters are not typed (q does not quit while typing).
        assert!(
            typed(&mut state, "-0.35xq")
                .iter()
                .all(|s| *s == Step::Stay)
        );
        press(&mut state, KeyCode::Backspace);
        assert_eq!(state.input.as_ref().unwrap().text, "-0.3");
        assert_eq!(
            press(&mut state, KeyCode::Enter),
            Step::Send(Request::Move(-0.3))
        );
        assert_eq!(state.input, None);
    }

    #[test]
    fn a_target_that_is_no_number_is_refused_in_the_message_line_and_not_sent() {
        let mut state = MonitorState::new("p".into(), settings());
        press(&mut state, KeyCode::Char('m'));
        typed(&mut state, "1.2.3");
        assert_eq!(press(&mut state, KeyCode::Enter), Step::Stay);
        let (tone, text) = state.message.clone().unwrap();
        assert_eq!(tone, Tone::Refused);
        assert!(text.contains("\"1.2.3\" is not a target"), "{text}");
    }

    #[test]
    fn esc_closes_the_input_first_then_quits_and_so_do_q_and_ctrl_c() {
        let mut state = MonitorState::new("p".into(), settings());
        press(&mut state, KeyCode::Char('m'));
        assert_eq!(press(&mut state, KeyCode::Esc), Step::Stay);
        assert_eq!(state.input, None);
        assert_eq!(press(&mut state, KeyCode::Esc), Step::Quit);
        assert_eq!(press(&mut state, KeyCode::Char('q')), Step::Quit);
        press(&mut state, KeyCode::Char('m'));
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(on_key(&mut state, ctrl_c), Step::Quit);
        press(&mut state, KeyCode::Esc);
        assert_eq!(
            press(&mut state, KeyCode::Char('r')),
            Step::Send(Request::Reset)
        );
    }

    #[test]
    fn a_move_outside_the_rail_is_refused_before_anything_is_sent() {
        // No rig on this prefix: the rail check comes first, as in `cranectl move`.
        let rail = settings().rail();
        let answer = perform("monitor-unit-no-rig", rail, Request::Move(5.0));
        assert_eq!(answer.tone, Tone::Refused);
        assert!(
            answer.text.contains("supervisor.rail_max_m = 0.7"),
            "{}",
            answer.text
        );
    }
}
