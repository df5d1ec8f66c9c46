//! A sweep's run allocates at its set-up only (its configuration, layered and checked),
//! never per tick: a move of 4000 ticks makes as many allocations as one of 2000
//! (docs/tuning.md, "On every core").

#[global_allocator]
static GLOBAL: crane_alloc_count::Counting = crane_alloc_count::Counting;

use crane_config::Config;

fn allocations_of_a_move(ticks: u64) -> u64 {
    let config = Config::default_sim();
    let before = crane_alloc_count::this_thread();
    let metrics = crane_experiments::simulate(&config, ticks, |_| {}).expect("simulates");
    let after = crane_alloc_count::this_thread();
    assert_eq!(metrics.samples, ticks, "{metrics:?}");
    after - before
}

#[test]
fn a_simulated_move_allocates_nothing_per_tick() {
    let short = allocations_of_a_move(2000);
    let long = allocations_of_a_move(4000);
    println!("allocations of a move: {short} for 2000 ticks, {long} for 4000");
    assert_eq!(short, long);
    // The counter counts here: a run's set-up (its `--set` layered and checked) does
    // allocate.
    let before = crane_alloc_count::this_thread();
    let c = Config::default_sim().with_settings(&["plant.payload_mass_kg=1.3".to_string()]);
    assert!(c.is_ok());
    assert!(crane_alloc_count::this_thread() > before);
}
