//! Boundary points E_D: the outer contour of the surface, from masks, depth discontinuities or clouds.

pub mod cloud;
pub(crate) mod cluster;
pub mod contour;
pub(crate) mod range;
pub mod region;
pub mod surface_edge;
