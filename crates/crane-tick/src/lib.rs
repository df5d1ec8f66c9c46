//! The tick runtime of the real-time processes: when to run, how late it ran, and
//! how to get the thread the kernel's attention. It knows nothing of the crane and
//! nothing of IPC.
//!
//! # Absolute deadlines on `CLOCK_MONOTONIC`
//!
//! A [`Ticker`] wakes at `first_deadline + n * period` with
//! `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` ([`sleep_until_ns`]). A relative
//! sleep of one period after the work would add the work time, the wake-up latency and
//! every preemption to the period and drift; an absolute deadline does not. Nor is the
//! tick an iceoryx2 `WaitSet` timeout: that rounds to whole milliseconds, coarser than
//! the control period's jitter budget. Time is `u64` nanoseconds throughout
//! ([`monotonic_ns`]).
//!
//! # Overrun rule
//!
//! If, when [`Ticker::wait`] is called, the next deadline has already passed by a whole
//! period or more, the previous tick overran. No burst of catch-up ticks is fired: the
//! skipped deadlines are counted ([`Tick::missed`], [`Ticker::overruns`]) and the
//! schedule is resynchronised to the first deadline of the original grid still in the
//! future. A late tick is thus always counted and the schedule resynchronised, never
//! silently absorbed. A tick late by less than a period simply fires late, and its
//! lateness is in [`Tick::lateness_ns`]. The decision is the pure function [`schedule`].
//!
//! # Real-time set-up
//!
//! [`enter_realtime`] makes the calling thread the tick thread: CPU affinity,
//! `mlockall`, a stack pre-fault, `SCHED_FIFO`, and a PM QoS request. `mlockall` plus
//! the pre-fault mean the tick path takes no page fault: pages mapped now or later
//! stay resident, and the stack pages the loop will use are already mapped (a first
//! touch costs a minor fault, microseconds, in the middle of a tick). The PM QoS request
//! (`/dev/cpu_dma_latency` = 0, held open as `cyclictest` does) keeps idle CPUs out of
//! deep C-states: on the development VM it cuts the p99 of a cross-core wake-up from
//! about 150 µs to about 30 µs. A step refused for lack of privilege is an error when
//! the configuration requires real time and a warning otherwise; the
//! [`RealtimeGrant`] reports what was actually obtained.
//!
//! # Timing statistics and shutdown
//!
//! [`TimingStats`] holds pre-allocated HdrHistograms ([`LatencyHistogram`]) that the
//! loop records into without allocating. [`Shutdown`] is the flag SIGINT / SIGTERM set
//! and the loop polls once per tick.
//!
//! ```no_run
//! use crane_tick::{RealtimeConfig, Shutdown, Ticker, TimingStats, enter_realtime, monotonic_ns};
//!
//! let shutdown = Shutdown::install()?;
//! let _rt = enter_realtime("crane-control", &RealtimeConfig::default())?;
//! let mut stats = TimingStats::new();
//! let mut ticker = Ticker::starting_now(1_000_000); // 1 kHz
//! while !shutdown.requested() {
//!     let tick = ticker.wait();
//!     stats.lateness.record_ns(tick.lateness_ns);
//!     // ... the tick's work ...
//!     stats.compute.record_ns(monotonic_ns() - tick.woke_ns);
//! }
//! println!("{}\noverruns: {}", stats.summary(), ticker.overruns());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod clock;
pub mod realtime;
pub mod shutdown;
pub mod stats;
pub mod ticker;

pub use clock::{monotonic_ns, sleep_until_ns};
pub use realtime::{
    MAX_PREFAULT_STACK_BYTES, PM_QOS_DEVICE, PM_QOS_TARGET_US, RealtimeConfig, RealtimeError,
    RealtimeGrant, RealtimeGuard, RealtimeStep, SchedPolicy, current_policy, enter_realtime,
    format_cpu_list, parse_cpu_list,
};
pub use shutdown::{Shutdown, ShutdownError};
pub use stats::{
    DisplayNs, HISTOGRAM_HIGH_NS, HISTOGRAM_LOW_NS, HISTOGRAM_SIGFIG, LatencyHistogram,
    Percentiles, TimingStats, TimingSummary,
};
pub use ticker::{Tick, Ticker, schedule};
