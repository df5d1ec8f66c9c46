//! A shutdown flag set by SIGINT / SIGTERM (and SIGHUP), polled by the tick loop.
//!
//! The signal handler does not run in the tick thread and does nothing but set an
//! atomic flag (`ctrlc` runs it on its own thread); the loop checks
//! [`Shutdown::requested`] once per tick (one atomic load) and leaves at a tick
//! boundary, so outputs can be brought to a safe state before the process exits.
//!
//! A process can hold only one `ctrlc` handler. [`Shutdown::install`] is therefore
//! idempotent: the first call installs the handler, later calls return a handle to the
//! same flag. It fails only if something other than this crate already installed a
//! `ctrlc` handler, or the kernel refused the signal handler.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

static INSTALLED: Mutex<Option<Arc<AtomicBool>>> = Mutex::new(None);

/// A cloneable shutdown flag: see the [module docs](self).
#[derive(Debug, Clone)]
pub struct Shutdown {
    flag: Arc<AtomicBool>,
}

/// Why [`Shutdown::install`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ShutdownError {
    /// Another `ctrlc` handler was installed in this process outside this crate.
    #[error(
        "cannot install the SIGINT/SIGTERM handler: another ctrlc handler is already installed in this process (install it only through crane_tick::Shutdown::install)"
    )]
    AlreadyInstalled,
    /// The kernel refused the signal handler.
    #[error("cannot install the SIGINT/SIGTERM handler: {0}")]
    Handler(ctrlc::Error),
}

impl Shutdown {
    /// Installs the SIGINT / SIGTERM / SIGHUP handler (once per process) and returns a
    /// handle to the flag it sets. Later calls return a handle to the same flag.
    pub fn install() -> Result<Self, ShutdownError> {
        let mut slot = INSTALLED.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(flag) = slot.as_ref() {
            return Ok(Self { flag: flag.clone() });
        }
        let flag = Arc::new(AtomicBool::new(false));
        let in_handler = flag.clone();
        ctrlc::set_handler(move || in_handler.store(true, Ordering::Release)).map_err(
            |e| match e {
                ctrlc::Error::MultipleHandlers => ShutdownError::AlreadyInstalled,
                e => ShutdownError::Handler(e),
            },
        )?;
        *slot = Some(flag.clone());
        Ok(Self { flag })
    }

    /// A flag that no signal sets, only [`request`](Self::request) (tests, and
    /// processes that are stopped by their parent).
    pub fn manual() -> Self {
        Self {
            flag: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Whether shutdown was requested. One atomic load; allocation-free.
    #[inline]
    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::Acquire)
    }

    /// Requests shutdown, as the signal would (seen by every clone).
    pub fn request(&self) {
        self.flag.store(true, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_flag_is_shared_by_clones() {
        let a = Shutdown::manual();
        let b = a.clone();
        assert!(!a.requested() && !b.requested());
        b.request();
        assert!(a.requested());
        assert!(!Shutdown::manual().requested());
    }
}
