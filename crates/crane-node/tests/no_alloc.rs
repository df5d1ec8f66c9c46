//! What the per-tick path of the process loops allocates: the I/O loop, the supervisor
//! loop and the controller loop run in lockstep over real iceoryx2 in this process, and
//! the process's allocations are counted between the sensor reads of tick 200 and tick
//! 1200.
//!
//! Our code allocates nothing per tick. iceoryx2 0.10 does, once per published sample:
//! `Publisher::loan_uninit` (which `send_copy` uses too) puts a small reference-counted
//! handle on the heap (`ChunkMutSharedState::new`). The test pins exactly that: one
//! allocation per tick in the I/O loop (the sensor sample), one in the supervisor (the
//! verdict), one per step in the controller (the command), and nothing else;
//! docs/realtime.md discusses it.

use crane_config::Config;
use crane_ipc::{ProcessKind, RequestKind, RequestSample, Rig};
use crane_node::{
    IoDevice, IoOptions, Mode, Reading, SimDevice, run_controller, run_io, run_supervisor,
};
use crane_simulator::SimulatedCrane;
use crane_tick::Shutdown;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

#[global_allocator]
static GLOBAL: crane_alloc_count::Counting = crane_alloc_count::Counting;

/// The simulated crane, noting the process's allocation count when the loop reads the
/// sensors of tick `FROM` and of tick `TO`.
struct CountingDevice {
    inner: SimDevice,
    tick: u64,
    marks: Arc<[AtomicU64; 3]>,
}

const FROM: u64 = 200;
const TO: u64 = 1200;

impl IoDevice for CountingDevice {
    type Error = <SimDevice as IoDevice>::Error;
    fn read(&mut self) -> Result<Reading, Self::Error> {
        let now = crane_alloc_count::total();
        match self.tick {
            0 => self.marks[0].store(1, Ordering::SeqCst),
            FROM => self.marks[1].store(now, Ordering::SeqCst),
            TO => self.marks[2].store(now, Ordering::SeqCst),
            _ => {}
        }
        self.tick += 1;
        self.inner.read()
    }
    fn apply(&mut self, force_n: f64) -> Result<(), Self::Error> {
        self.inner.apply(force_n)
    }
    fn safe_state(&mut self) -> Result<(), Self::Error> {
        self.inner.safe_state()
    }
    fn enable(&mut self) -> Result<(), Self::Error> {
        self.inner.enable()
    }
    fn process_kind(&self) -> ProcessKind {
        self.inner.process_kind()
    }
}

fn config(prefix: &str) -> Config {
    let layer: toml::Table = format!(
        "[runtime]\nservice_prefix = \"{prefix}\"\n[control]\ncontroller = \"planned-tracking\""
    )
    .parse()
    .unwrap();
    Config::default_sim().with_overrides(layer, "test").unwrap()
}

#[test]
fn the_process_loops_allocate_only_what_iceoryx2_allocates_per_sample() {
    let prefix = format!("test-noalloc-{}", std::process::id());
    let config = config(&prefix);
    // The services exist before either loop opens them, so neither races to create.
    let (rig, _) = Rig::open(&prefix, "test").unwrap();
    let request_channel = rig.request().unwrap();
    let command_channel = rig.command().unwrap();
    let verdict_channel = rig.supervisor().unwrap();
    let _others = (
        rig.sensor().unwrap(),
        rig.setpoint().unwrap(),
        rig.status().unwrap(),
        rig.sensor_ready().unwrap(),
        rig.answer().unwrap(),
    );
    let requests = request_channel.publisher(&rig).unwrap();
    let controller_stop = Shutdown::manual();
    let controller = {
        let config = config.clone();
        let stop = controller_stop.clone();
        std::thread::spawn(move || run_controller(&config, &stop).unwrap().ticks)
    };
    let supervisor_stop = Shutdown::manual();
    let supervisor = {
        let config = config.clone();
        let stop = supervisor_stop.clone();
        std::thread::spawn(move || run_supervisor(&config, &stop).unwrap().ticks)
    };
    let marks: Arc<[AtomicU64; 3]> = Arc::new([const { AtomicU64::new(0) }; 3]);
    let io = {
        let config = config.clone();
        let marks = marks.clone();
        std::thread::spawn(move || {
            let mut device = CountingDevice {
                inner: SimDevice::new(SimulatedCrane::new(
                    config.plant_model(),
                    config.plant.initial,
                    &config.sensors,
                )),
                tick: 0,
                marks,
            };
            let opts = IoOptions {
                mode: Mode::Lockstep,
                ticks: Some(TO + 100),
            };
            run_io(&mut device, &config, opts, &Shutdown::manual())
                .unwrap()
                .ticks
        })
    };
    // Both loops up; start, and then stay quiet (this thread allocates nothing more
    // until the loops are done).
    while request_channel.subscribers() < 3
        || command_channel.publishers() < 1
        || verdict_channel.publishers() < 1
    {
        std::thread::sleep(Duration::from_millis(1));
    }
    // Armed on sample 0, so the loops run their normal path (force applied).
    requests
        .send(RequestSample::new(
            RequestKind::Reset,
            Some(ProcessKind::Supervisor),
            0,
        ))
        .unwrap();
    while marks[0].load(Ordering::SeqCst) == 0 {
        requests
            .send(RequestSample::new(
                RequestKind::Start,
                Some(ProcessKind::Simulator),
                0,
            ))
            .unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(io.join().unwrap(), TO + 100);
    controller_stop.request();
    supervisor_stop.request();
    assert!(controller.join().unwrap() >= TO + 100);
    assert!(supervisor.join().unwrap() >= TO + 100);
    let during = marks[2].load(Ordering::SeqCst) - marks[1].load(Ordering::SeqCst);
    // Per tick: the sensor sample the I/O loop publishes, the verdict of the supervisor
    // and the command of the controller, one iceoryx2 loan each; nothing else.
    assert_eq!(
        during,
        3 * (TO - FROM),
        "allocations in {} ticks of both loops",
        TO - FROM
    );
}
