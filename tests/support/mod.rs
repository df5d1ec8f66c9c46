//! What the system tests share: the real binaries, processes killed on drop, a
//! subscriber of the rig for the test itself, and starting a whole rig (simulator,
//! supervisor, controller) armed like an operator would.

#![allow(dead_code)] // each test binary uses a different part

use crane_ipc::{CommandSample, Rig, SensorSample, SupervisorSample};
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

pub const CRANECTL: &str = env!("CARGO_BIN_EXE_cranectl");
pub const SIM: &str = env!("CARGO_BIN_EXE_crane-sim");
pub const SUPERVISOR: &str = env!("CARGO_BIN_EXE_crane-supervisor");
pub const CONTROLLER: &str = env!("CARGO_BIN_EXE_crane-controller");
pub const LOGGER: &str = env!("CARGO_BIN_EXE_crane-logger");
pub const GTS400: &str = env!("CARGO_BIN_EXE_crane-gts400");
pub const BRIDGE: &str = env!("CARGO_BIN_EXE_crane-bridge");

/// One rig at a time: on two cores, parallel rigs at SCHED_FIFO would make each
/// other's timing (and so the real-time metrics) a matter of luck.
pub fn one_rig_at_a_time() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

pub fn prefix(test: &str) -> String {
    format!("sys-{}-{test}", std::process::id())
}

pub fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("crane-rig-test-{}-{name}", std::process::id()))
}

pub fn cranectl(args: &[&str]) -> Output {
    Command::new(CRANECTL)
        .args(args)
        .output()
        .expect("cranectl runs")
}

pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Child processes killed when the test ends, pass or fail.
#[derive(Default)]
pub struct Procs(pub Vec<(&'static str, Child)>);

impl Procs {
    pub fn start(&mut self, name: &'static str, bin: &str, args: &[&str]) -> usize {
        self.start_env(name, bin, args, &[])
    }

    /// [`Procs::start`] with extra environment variables.
    pub fn start_env(
        &mut self,
        name: &'static str,
        bin: &str,
        args: &[&str],
        env: &[(&str, &str)],
    ) -> usize {
        let child = spawn_piped(Command::new(bin).args(args).envs(env.iter().copied()));
        self.0.push((name, child));
        self.0.len() - 1
    }

    /// Start a logger on `prefix` writing `<dir>/<...>-<run_id>.cranerun`.
    pub fn start_logger(&mut self, prefix: &str, dir: &std::path::Path, run_id: &str) -> usize {
        let dir = dir.to_str().expect("a UTF-8 path");
        let args = ["--prefix", prefix, "--dir", dir, "--run-id", run_id];
        self.start("crane-logger", LOGGER, &args)
    }

    pub fn child(&mut self, i: usize) -> &mut Child {
        &mut self.0[i].1
    }

    pub fn signal(&mut self, i: usize, sig: nix::sys::signal::Signal) {
        let pid = nix::unistd::Pid::from_raw(self.0[i].1.id() as i32);
        nix::sys::signal::kill(pid, sig).expect("signal sent");
    }

    /// SIGTERM process `i`, wait for it, check that it exited 0, and return the JSON
    /// line it printed on stdout (its report).
    pub fn terminate(&mut self, i: usize) -> serde_json::Value {
        self.terminate_with_stderr(i).0
    }

    /// [`Procs::terminate`], with what the process wrote on stderr.
    pub fn terminate_with_stderr(&mut self, i: usize) -> (serde_json::Value, String) {
        self.signal(i, nix::sys::signal::Signal::SIGTERM);
        let (_, child) = self.0.remove(i);
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(0), "{stderr}");
        let report = serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap();
        (report, stderr)
    }
}

impl Drop for Procs {
    /// SIGTERM first, so each process leaves the rig cleanly (no stale iceoryx2 node);
    /// SIGKILL only for one that has not stopped within 5 s.
    fn drop(&mut self) {
        for (_, c) in &mut self.0 {
            let pid = nix::unistd::Pid::from_raw(c.id() as i32);
            let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
        }
        let end = Instant::now() + Duration::from_secs(5);
        for (_, c) in &mut self.0 {
            while Instant::now() < end && matches!(c.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(5));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Wait until `f` holds, up to `timeout`.
pub fn until(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    false
}

/// A subscriber of the rig for the test itself.
pub struct Watch {
    _rig: Rig,
    sensor: crane_ipc::Sub<SensorSample>,
    command: crane_ipc::Sub<CommandSample>,
    verdict: crane_ipc::Sub<SupervisorSample>,
}

impl Watch {
    pub fn new(prefix: &str) -> Watch {
        let (rig, _) = Rig::open(prefix, "test-watch").unwrap();
        let sensor = rig.sensor().unwrap().observer(2048).unwrap();
        let command = rig.command().unwrap().observer(2048).unwrap();
        let verdict = rig.supervisor().unwrap().observer(2048).unwrap();
        Watch {
            _rig: rig,
            sensor,
            command,
            verdict,
        }
    }

    pub fn sensors(&self) -> Vec<SensorSample> {
        let mut v = Vec::new();
        self.sensor.drain(|s| v.push(s)).unwrap();
        v
    }

    pub fn commands(&self) -> Vec<CommandSample> {
        let mut v = Vec::new();
        self.command.drain(|c| v.push(c)).unwrap();
        v
    }

    pub fn verdicts(&self) -> Vec<SupervisorSample> {
        let mut v = Vec::new();
        self.verdict.drain(|s| v.push(s)).unwrap();
        v
    }
}

/// Dead iceoryx2 nodes of this name.
pub fn dead_nodes(name: &str) -> usize {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    let mut dead = 0;
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = &state
            && view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == name)
        {
            dead += 1;
        }
        CallbackProgression::Continue
    })
    .unwrap();
    dead
}

/// The indices of a whole rig's processes in [`Procs`].
pub struct RigProcs {
    pub sim: usize,
    pub supervisor: usize,
    pub controller: usize,
}

/// Start the simulator, the supervisor and the controller on `prefix` (with `config`,
/// if given), wait until the controller answers, and arm the supervisor with
/// `cranectl reset`, as an operator would.
pub fn start_rig(procs: &mut Procs, prefix: &str, config: Option<&str>) -> RigProcs {
    let mut args = vec!["--prefix", prefix];
    if let Some(c) = config {
        args.extend(["--config", c]);
    }
    let sim = procs.start("crane-sim", SIM, &args);
    let supervisor = procs.start("crane-supervisor", SUPERVISOR, &args);
    let controller = procs.start("crane-controller", CONTROLLER, &args);
    arm_once_answering(prefix);
    RigProcs {
        sim,
        supervisor,
        controller,
    }
}

/// Wait until the controller on `prefix` answers, then arm the supervisor with
/// `cranectl reset`, as an operator would.
pub fn arm_once_answering(prefix: &str) {
    let watch = Watch::new(prefix);
    assert!(
        until(Duration::from_secs(30), || watch
            .commands()
            .iter()
            .any(|c| c.seq > 0)),
        "the controller never answered"
    );
    ok(&cranectl(&["reset", "--prefix", prefix]));
}

/// The fake GTS-400 vendor library (`crates/gts-fake`) cargo built next to the test
/// binaries.
pub fn fake_library() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    [deps.join("../libgts_fake.so"), deps.join("libgts_fake.so")]
        .into_iter()
        .find(|p| p.exists())
        .expect("libgts_fake.so: `cargo test --workspace` builds it (cargo build -p gts-fake)")
}

/// Start `command` with no stdin and its stdout and stderr piped to the test.
pub fn spawn_piped(command: &mut Command) -> Child {
    command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("process starts")
}

/// `(pid, comm)` of every process whose parent is `parent`.
pub fn children_of(parent: u32) -> Vec<(u32, String)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().filter_map(Result::ok) {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Some((ppid, _state)) = stat(pid) else {
            continue;
        };
        if ppid == parent {
            let comm = std::fs::read_to_string(format!("/proc/{pid}/comm")).unwrap_or_default();
            out.push((pid, comm.trim().to_string()));
        }
    }
    out
}

/// The parent pid and the state of `pid`, from `/proc/<pid>/stat`.
pub fn stat(pid: u32) -> Option<(u32, char)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // "pid (comm) state ppid ...": the command name may hold spaces and parentheses.
    let rest = &text[text.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace();
    let state = fields.next()?.chars().next()?;
    let ppid = fields.next()?.parse().ok()?;
    Some((ppid, state))
}
