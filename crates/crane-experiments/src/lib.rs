//! The paper's experiments on the simulated crane, and the results page
//! (`docs/results.md`) they write:
//!
//! - [`simulate`]: one simulated move, the code path of every run here and of
//!   `cranectl sim`;
//! - [`compare`]: every control law in the paper's Experiment 1 and 2 (Sec. V) beside
//!   the paper's hardware figures, with the paper's plots (Fig. 2-10), the text and
//!   Markdown tables and the rewriting of the results page between its markers;
//! - [`sweep`]: parameter sweeps of the offline simulation (`cranectl sweep`): the runs
//!   of a grid or a seeded sample, the shards, one run, the summary, the merge;
//! - [`tune`]: the gains of a controller searched (Nelder-Mead) for the least worst
//!   settled time over a robustness set, within constraints (`cranectl tune`).
//!
//! It prints nothing: results come back as data with a text form
//! ([`std::fmt::Display`]) and a JSON one, and failures as [`ExperimentsError`].

mod compare;
mod error;
mod experiment;
mod paper;
mod plots;
mod results_page;
mod simulate;
pub mod sweep;
mod text;
pub mod tune;

pub use compare::{CompareOptions, Comparison, compare};
pub use error::ExperimentsError;
pub use experiment::ExperimentRuns;
pub use paper::Experiment;
pub use simulate::{score, simulate};
