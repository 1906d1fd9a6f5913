//! drape: capture the time-varying 3D shape of a deforming sheet from range images or point clouds.
//!
//! A capture of a sequence folder (`intrinsics.json` + `depth/*.png`, or `clouds/*.ply`), as
//! `drape capture SEQ -o OUT` runs it:
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let dir = tempfile::tempdir()?;
//! # let seq = dir.path().join("seq");
//! # let out = dir.path().join("out");
//! # let opts = drape::synth::SynthOptions::quarter_resolution(3);
//! # drape::synth::write(&drape::synth::generate(drape::synth::SynthKind::Bend, &opts)?, &seq)?;
//! let captured = drape::Capture::new(&seq)
//!     .grid(15, 20)
//!     .option("temporal-weight", 0.01) // any `drape capture` long option, by name
//!     .run(&out)?; // writes out/frames/NNNNNN.obj and out/report.json
//! assert_eq!(captured.meshes.len(), 3);
//! let mesh = captured.meshes[2].as_ref().expect("fitted");
//! assert_eq!((mesh.rows, mesh.cols, mesh.positions.len()), (15, 20, 300));
//! println!("{} of 3 frames fitted", captured.report.totals.fitted);
//! # Ok(())
//! # }
//! ```
//!
//! Frames from memory, one at a time (a camera SDK's depth images), go through a [`Tracker`],
//! which uses the folder reader's conversion and fitting step, so both give the same meshes.
//!
//! **Supported API.** The items re-exported here ([`Capture`], [`Captured`], [`Tracker`],
//! [`Settings`], [`Intrinsics`], [`Grid`], [`Frame`], [`FrameResult`], [`FrameSummary`],
//! [`FrameStatus`], [`CaptureReport`], [`Weights`], [`DrapeError`], [`Result`]) and the modules
//! [`synth`], [`eval`], [`export`], [`render`], [`interpolate`] and [`io`] that the command line
//! is built on. The other public modules are internals kept public for the command line's tests
//! and benchmarks; they may change.
//!
//! The method is Castellani, Gay-Bellile and Bartoli, "Robust deformation capture from temporal
//! range data for surface rendering" (2008): an R x C grid mesh placed on the first frame by a
//! robust plane fit, then deformed to fit every frame by Levenberg-Marquardt on
//! `e = e_g + lb*e_b + ls*e_s + lt*e_t + lx*e_x`.
#![deny(missing_docs)]

pub mod boundary;
pub mod capture;
mod capture_builder;
pub mod cost;
pub mod error;
pub mod eval;
pub mod export;
pub mod fit;
pub mod frame;
pub(crate) mod geometry;
pub mod grid;
pub(crate) mod input;
pub mod interpolate;
pub mod io;
pub use capture::output_folder;
mod live;
pub mod render;
pub mod settings;
pub mod solver;
pub(crate) mod stats;
pub mod synth;

pub use capture::CaptureReport;
pub use capture_builder::{Capture, Captured};
pub use cost::Weights;
pub use error::{DrapeError, Result};
pub use fit::{FrameResult, FrameStatus, FrameSummary};
pub use frame::Frame;
pub use grid::Grid;
pub use io::intrinsics::Intrinsics;
pub use live::Tracker;
pub use settings::Settings;
