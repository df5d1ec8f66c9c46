//! systemd integration of the process loops: readiness and the watchdog
//! (docs/operations.md). Outside systemd (no `NOTIFY_SOCKET`) all of it does nothing.
//!
//! - **Readiness** (`Type=notify`): each loop calls [`ready`] once it is really ready
//!   (channels open, its first tick, step, verdict or batch done); the first call sends
//!   `READY=1`, later calls are one atomic load.
//! - **Watchdog** (`WatchdogSec=`): [`start_watchdog`], called before the real-time
//!   set-up so that its thread stays SCHED_OTHER, pings `WATCHDOG=1` at half the
//!   interval systemd asks for, but only while the loop's heartbeat ([`beat`], one
//!   relaxed atomic add per iteration: no lock, no allocation) has moved since the last
//!   ping. A loop stuck in a tick stops the pings, and systemd kills and restarts the
//!   process; a restarted supervisor starts tripped, so a restart never re-arms.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

static HEARTBEAT: AtomicU64 = AtomicU64::new(0);
static READY: AtomicBool = AtomicBool::new(false);

/// The loop is alive: call once per iteration.
#[inline]
pub fn beat() {
    HEARTBEAT.fetch_add(1, Ordering::Relaxed);
}

/// The loop is ready; the first call tells systemd (if it is listening).
#[inline]
pub fn ready() {
    if !READY.swap(true, Ordering::Relaxed) {
        match sd_notify::notify(&[sd_notify::NotifyState::Ready]) {
            Ok(()) => {}
            Err(e) => tracing::warn!("could not tell systemd the process is ready: {e}"),
        }
    }
}

/// Whether the watchdog should ping: the heartbeat moved since the last ping.
pub fn alive(last_seen: u64, now: u64) -> bool {
    now != last_seen
}

/// Under systemd with `WatchdogSec=`, start the thread that pings while the loop beats.
/// Call before the real-time set-up (the thread inherits the caller's scheduling).
pub fn start_watchdog(process: &'static str) {
    let Some(interval) = sd_notify::watchdog_enabled() else {
        return;
    };
    let period = (interval / 2).max(Duration::from_millis(10));
    let spawned = std::thread::Builder::new()
        .name("watchdog".into())
        .spawn(move || {
            let mut last = HEARTBEAT.load(Ordering::Relaxed);
            loop {
                std::thread::sleep(period);
                let now = HEARTBEAT.load(Ordering::Relaxed);
                if alive(last, now) {
                    let _ = sd_notify::notify(&[sd_notify::NotifyState::Watchdog]);
                    last = now;
                } else {
                    tracing::error!(
                        "{process}: the loop has not moved for {period:?}: no watchdog ping"
                    );
                }
            }
        });
    match spawned {
        Ok(_) => tracing::info!(?interval, "systemd watchdog on, pinged every {period:?}"),
        Err(e) => tracing::error!("could not start the watchdog thread: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stuck_loop_stops_the_pings() {
        assert!(alive(10, 11));
        assert!(!alive(11, 11), "no beat since the last ping: no ping");
        let before = HEARTBEAT.load(Ordering::Relaxed);
        beat();
        assert!(alive(before, HEARTBEAT.load(Ordering::Relaxed)));
    }
}
