//! The per-tick path allocates nothing: sensor sample, every controller's step, plant
//! advance. Checked with a counting global allocator.

use crane_config::{Config, ControllerKind};
use crane_control::Setpoint;
use crane_simulator::SimulatedCrane;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: delegates to the system allocator unchanged; only counts calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_tick_allocates_nothing_for_any_controller() {
    for kind in ControllerKind::ALL {
        let mut cfg = Config::default_sim();
        cfg.control.kind = kind;
        cfg.control.friction_feedforward = kind.is_baseline();
        let mut crane = SimulatedCrane::new(cfg.plant_model(), cfg.plant.initial, &cfg.sensors);
        let mut ctl = cfg.control.build("test").expect("design");
        let setpoint = Setpoint { target_m: 0.4 };
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        for _ in 0..3000 {
            let m = crane.sample();
            let cmd = ctl.step(&m.estimate, &setpoint);
            crane.advance(cmd.force_n);
        }
        let allocated = ALLOCATIONS.load(Ordering::Relaxed) - before;
        assert_eq!(
            allocated, 0,
            "{kind}: {allocated} allocations in 3000 ticks"
        );
    }
}
