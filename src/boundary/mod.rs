//! Boundary points E_D: the outer contour of the surface, from masks, depth discontinuities or clouds.

pub mod cloud_noise;
pub(crate) mod cloud_occluder;
pub(crate) mod cluster;
mod components;
pub mod contour;
pub mod depth_levels;
pub mod depth_noise;
pub(crate) mod direction_grid;
pub mod mask_edge;
pub mod occluder;
pub mod range;
#[cfg(test)]
mod range_tests;
pub mod region;
pub(crate) mod runs;
pub(crate) mod spacing;
pub mod surface_edge;
