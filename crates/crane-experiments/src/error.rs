//! Why an experiment or the rewriting of the results page failed, with the error it
//! came from.

use crate::results_page::{DOC_BEGIN, DOC_END};
use std::path::PathBuf;

/// A failure of this crate's work. [`ExperimentsError::is_input`] tells the user's input
/// (a configuration, a results page that cannot be read) from a failure of the work
/// itself. The messages name the `cranectl compare` flag a path came from, because that
/// is where the user finds it.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentsError {
    /// The configuration, or a layer laid over it (the target, an experiment's
    /// disturbance, a run's controller), does not check, or its controller cannot be
    /// designed.
    #[error(transparent)]
    Config(#[from] crane_config::ConfigError),
    /// A results page was asked for without a plot directory for its figures.
    #[error("--update-doc needs --plot: the page links to the figures")]
    PageWithoutPlots,
    /// The results page cannot be read.
    #[error("--update-doc {}: cannot read: {source}", path.display())]
    ReadPage {
        /// The page.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The results page lacks the markers of the generated section.
    #[error(
        "--update-doc {}: the markers {} and {} were not found \
         (both are needed, begin first); nothing was run or written",
        path.display(),
        DOC_BEGIN,
        DOC_END
    )]
    NoMarkers {
        /// The page.
        path: PathBuf,
    },
    /// The updated page cannot be written beside the old one.
    #[error("--update-doc {}: cannot write: {source}", path.display())]
    WritePage {
        /// The page.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The updated page, written beside the old one, cannot take its place.
    #[error("--update-doc {}: cannot replace: {source}", path.display())]
    ReplacePage {
        /// The page.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The plot directory cannot be created.
    #[error("--plot {}: cannot create: {source}", path.display())]
    CreatePlotDir {
        /// The directory.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] crane_plot::PlotError),
    /// A scenario built into this crate is not TOML (a defect of the build, not of the
    /// user's input).
    #[error("{name}: not valid TOML: {source}")]
    Scenario {
        /// How the scenario is named.
        name: &'static str,
        /// Why.
        #[source]
        source: toml::de::Error,
    },
}

impl ExperimentsError {
    /// The user's input was at fault (exit code 2), not the work.
    pub fn is_input(&self) -> bool {
        match self {
            ExperimentsError::Config(_)
            | ExperimentsError::PageWithoutPlots
            | ExperimentsError::ReadPage { .. } => true,
            ExperimentsError::NoMarkers { .. }
            | ExperimentsError::WritePage { .. }
            | ExperimentsError::ReplacePage { .. }
            | ExperimentsError::CreatePlotDir { .. }
            | ExperimentsError::Plot(_)
            | ExperimentsError::Scenario { .. } => false,
        }
    }
}
