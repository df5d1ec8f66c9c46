//! What is known about a move and its record, for the operator's tools (`cranectl`):
//!
//! - scoring the moves of a run: [`summary`] (each move's metrics beside the
//!   time-optimal reference of [`optimal`], and the run's totals, as a table or JSON),
//!   [`score`] (a run split into moves and scored from its samples as they come, live
//!   or from a file), [`trajectory`] (the per-tick CSV of `sim` and `run`);
//! - reading a run file back ([`load()`]) and what a control engineer does with it:
//!   [`report`], [`export`] as CSV (its codes named by [`codes`], its columns those of
//!   [`columns`], shared with the trajectory), [`replay`] through a controller or
//!   another (a what-if);
//! - [`words`]: the supervisor's reason codes in an operator's words and units.
//!
//! Results come back as data with a text form ([`std::fmt::Display`] or a function
//! returning `String`) and failures as [`RunsError`]. The one thing it writes itself is
//! a warning on stderr when a move's time-optimal reference cannot be computed
//! ([`optimal::score`]): the move is still scored, without that figure.

pub mod cell;
pub mod codes;
pub mod columns;
mod error;
pub mod export;
pub mod load;
pub mod optimal;
pub mod replay;
pub mod report;
pub mod score;
pub mod simulate;
pub mod stages;
pub mod summary;
pub mod trajectory;
pub mod words;

pub use error::RunsError;
pub use load::{Lifetime, Run, lifetimes, load};
pub use score::{MonitorCounts, Score, ScoredMove};
pub use summary::{MoveSummary, RunSummary, Scored, Scoring, Totals};
pub use trajectory::Trajectory;
pub use words::reason_text;
