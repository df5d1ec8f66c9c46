//! A process's `[runtime.*]` table as `crane-tick` real-time settings, and the
//! scheduling it obtained as a report describes it.

use crane_config::ProcessRealtime;
use crane_tick::{RealtimeConfig, RealtimeGrant, SchedPolicy};

/// The `crane-tick` settings of a process's `[runtime.*]` table.
pub fn realtime_config(p: &ProcessRealtime) -> RealtimeConfig {
    RealtimeConfig {
        priority: p.priority,
        require_realtime: p.require_realtime,
        lock_memory: p.lock_memory,
        prefault_stack_bytes: p.prefault_stack_kib as usize * 1024,
        cpu: p.cpu.map(|c| c as usize),
        pm_qos: p.pm_qos,
    }
}

/// The policy and its description for a report: the grant of a real-time loop, or
/// the kernel's word for a lockstep one (no grant).
pub fn scheduling(grant: Option<&RealtimeGrant>) -> (SchedPolicy, String) {
    match grant {
        Some(g) => (g.policy, g.to_string()),
        None => (
            crane_tick::current_policy(),
            "lockstep: SCHED_OTHER, not real time".to_string(),
        ),
    }
}
