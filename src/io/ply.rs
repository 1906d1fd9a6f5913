//! PLY point clouds: binary little-endian writer (reader below).

use crate::error::Result;
use std::path::Path;

/// Writes points as a binary little-endian PLY with float x, y, z and, when given, a uchar
/// `boundary` property (1 = boundary point). Written atomically.
pub fn write_cloud(path: &Path, points: &[[f64; 3]], boundary: Option<&[bool]>) -> Result<()> {
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by drape\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        points.len()
    );
    if boundary.is_some() {
        header.push_str("property uchar boundary\n");
    }
    header.push_str("end_header\n");
    let mut bytes = header.into_bytes();
    bytes.reserve(points.len() * 13);
    for (i, p) in points.iter().enumerate() {
        for x in p {
            bytes.extend_from_slice(&(*x as f32).to_le_bytes());
        }
        if let Some(b) = boundary {
            bytes.push(b[i] as u8);
        }
    }
    crate::io::atomic::write_atomic(path, &bytes)
}
