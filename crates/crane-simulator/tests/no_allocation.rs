//! The per-tick path allocates nothing: sensor sample, every controller's step, plant
//! advance. Checked with a counting global allocator, on this thread only: the test
//! harness's own threads allocate when they like (CI once saw 4 such allocations land in
//! the window), and the tick runs entirely on the test's thread.

use crane_config::{Config, ControllerKind};
use crane_control::Setpoint;
use crane_simulator::SimulatedCrane;
#[global_allocator]
static GLOBAL: crane_alloc_count::Counting = crane_alloc_count::Counting;

#[test]
fn a_tick_allocates_nothing_for_any_controller() {
    for kind in ControllerKind::ALL {
        let mut cfg = Config::default_sim();
        cfg.control.kind = kind;
        cfg.control.friction_feedforward = kind.is_baseline();
        let mut crane = SimulatedCrane::new(cfg.plant_model(), cfg.plant.initial, &cfg.sensors);
        let mut ctl = cfg.control.build("test").expect("design");
        let setpoint = Setpoint { target_m: 0.4 };
        let before = crane_alloc_count::this_thread();
        for _ in 0..3000 {
            let m = crane.sample();
            let cmd = ctl.step(&m.estimate, &setpoint);
            crane.advance(cmd.force_n);
        }
        let allocated = crane_alloc_count::this_thread() - before;
        assert_eq!(
            allocated, 0,
            "{kind}: {allocated} allocations in 3000 ticks"
        );
    }
}
