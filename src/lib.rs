//! drape: capture the time-varying 3D shape of a deforming sheet from range images or point clouds.
//!
//! The method is Castellani, Gay-Bellile and Bartoli, "Robust deformation capture from temporal
//! range data for surface rendering" (2008): an R x C grid mesh placed on the first frame by a
//! robust plane fit, then deformed to fit every frame by Levenberg-Marquardt on
//! `e = e_g + lb*e_b + ls*e_s + lt*e_t + lx*e_x`.
#![deny(missing_docs)]

pub mod boundary;
pub mod capture;
pub mod cost;
pub mod error;
pub mod eval;
pub mod export;
pub mod fit;
pub mod frame;
pub mod geometry;
pub mod grid;
pub mod interpolate;
pub mod io;
pub mod output_folder;
pub mod render;
pub mod solver;
pub mod synth;

pub use error::{DrapeError, Result};
pub use frame::Frame;
pub use grid::Grid;
