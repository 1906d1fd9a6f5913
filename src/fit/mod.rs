//! Fitting the grid to frames: the per-frame problem, first-frame initialisation, and the
//! sequence tracker that carries each frame's result into the next.

pub mod init;
pub mod options;
pub mod prealign;
pub mod problem;
pub mod reinit;
pub mod summary;
pub mod tracker;

pub use options::CaptureOptions;
pub use summary::{FrameStatus, FrameSummary};
pub use tracker::{FrameResult, Tracker};

#[cfg(test)]
mod tests;
