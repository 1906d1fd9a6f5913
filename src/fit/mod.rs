//! Fitting the grid to frames: the per-frame problem, first-frame initialisation, and the
//! sequence tracker that carries each frame's result into the next.

#[doc(hidden)]
pub mod bench_support;
pub mod coarse;
pub mod density;
pub mod extent;
pub mod folds;
pub mod init;
pub(crate) mod inner_outline;
pub mod material;
pub mod options;
pub mod placement;
pub(crate) mod prealign;
pub(crate) mod predict;
pub mod problem;
pub mod quality;
pub(crate) mod reinit;
pub mod summary;
pub mod term_costs;
pub mod tracker;

pub use options::CaptureOptions;
pub use quality::FitQuality;
pub use summary::{FrameStatus, FrameSummary};
pub use term_costs::TermCosts;
pub use tracker::{FrameResult, Tracker};

#[cfg(test)]
pub(crate) mod tests;

#[cfg(test)]
mod parallel_tests;
