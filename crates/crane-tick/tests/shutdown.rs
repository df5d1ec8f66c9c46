//! `Shutdown::install` with a real signal. Its own test binary: the handler is per
//! process, and the test sends SIGTERM to its own process.

use std::time::{Duration, Instant};

use crane_tick::Shutdown;
use nix::sys::signal::{Signal, raise};

#[test]
fn sigterm_sets_the_flag_and_install_is_idempotent() {
    let a = Shutdown::install().expect("first install");
    let b = Shutdown::install().expect("second install returns the same flag");
    assert!(!a.requested() && !b.requested());

    raise(Signal::SIGTERM).unwrap();
    // The handler runs on ctrlc's thread: wait for it (bounded, not a timing assertion).
    let give_up = Instant::now() + Duration::from_secs(10);
    while !a.requested() && Instant::now() < give_up {
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(a.requested(), "SIGTERM did not set the flag");
    assert!(b.requested());
    assert!(Shutdown::install().unwrap().requested());
}
