//! Geometric building blocks: robust plane fit, minimum-area rectangle, closest points, triangles.

pub mod cells;
pub mod closest;
pub mod plane;
pub mod projective;
pub mod rectangle;
pub mod rigid;
pub mod triangle;
