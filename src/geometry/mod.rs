//! Geometric building blocks: robust plane fit, minimum-area rectangle, closest points, triangles.

pub mod closest;
pub mod plane;
pub mod rectangle;
pub mod rigid;
pub mod triangle;
