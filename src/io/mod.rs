//! Reading sequences and writing results: depth PNGs, masks, PLY clouds, OBJ meshes, atomic writes.

pub mod atomic;
pub mod color;
pub mod depth;
pub(crate) mod fingerprint;
pub mod intrinsics;
pub mod mask;
pub(crate) mod natural_sort;
pub mod obj;
pub mod ply;
pub mod sequence;
