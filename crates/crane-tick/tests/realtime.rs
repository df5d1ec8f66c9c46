//! `enter_realtime` on a real thread. Its own test binary: `mlockall` is per process.
//!
//! The thread that goes `SCHED_FIFO` uses priority 1 and only sleeps, so it never
//! competes with the rest of the machine for the CPU.

use std::time::Duration;

use crane_tick::{RealtimeConfig, SchedPolicy, current_policy, enter_realtime};

fn is_root() -> bool {
    nix::unistd::geteuid().is_root()
}

#[test]
fn fifo_priority_1_in_a_spawned_thread() {
    let handle = std::thread::Builder::new()
        .name("rt-test".into())
        .stack_size(1 << 20)
        .spawn(|| {
            assert_eq!(current_policy(), SchedPolicy::Other);
            let cfg = RealtimeConfig {
                priority: 1,
                // As root every step must succeed, and if one does not the error says why.
                require_realtime: is_root(),
                lock_memory: true,
                prefault_stack_bytes: 256 << 10,
                cpu: Some(0),
                pm_qos: std::path::Path::new(crane_tick::PM_QOS_DEVICE).exists(),
            };
            let guard = match enter_realtime("rt-test", &cfg) {
                Ok(guard) => guard,
                Err(e) => panic!("{e}"),
            };
            let grant = guard.grant().clone();
            let after = current_policy();
            std::thread::sleep(Duration::from_millis(5));
            drop(guard);
            (cfg, grant, after)
        })
        .unwrap();
    let (cfg, grant, after) = handle.join().unwrap();
    // Honest: the grant is what the kernel reports.
    assert_eq!(grant.policy, after);
    if is_root() {
        assert_eq!(after, SchedPolicy::Fifo { priority: 1 });
        assert!(grant.memory_locked);
        assert_eq!(grant.cpu, Some(0));
        assert_eq!(grant.pm_qos_held, cfg.pm_qos);
        assert!(
            grant
                .to_string()
                .starts_with("SCHED_FIFO 1, memory locked, cpu 0"),
            "{grant}"
        );
    }
    // Other threads are untouched.
    assert_eq!(current_policy(), SchedPolicy::Other);
}

#[test]
fn nothing_requested_gives_sched_fifo_or_other_and_no_lock() {
    let grant = std::thread::spawn(|| {
        let cfg = RealtimeConfig {
            priority: 1,
            require_realtime: false,
            lock_memory: false,
            prefault_stack_bytes: 0,
            cpu: None,
            pm_qos: false,
        };
        let guard = enter_realtime("rt-test", &cfg).unwrap();
        guard.grant().clone()
    })
    .join()
    .unwrap();
    assert!(!grant.memory_locked && !grant.pm_qos_held && grant.cpu.is_none());
    if is_root() {
        assert_eq!(grant.policy, SchedPolicy::Fifo { priority: 1 });
    }
}
