//! Registered point clouds: every data point of a frame with its (u, v) on the sheet, so that
//! points of different frames can be put in correspondence (the paper's "registration obtained
//! by composing the deformation fields").
//!
//! A point's (u, v) is that of its closest point on the fitted mesh: the triangle it falls on,
//! and the barycentric blend of that triangle's grid UVs (`u = c/(C-1)`, `v = r/(R-1)`), so it is
//! always in [0, 1]. Its distance to that closest point tells how far off the sheet it lies
//! (outliers, the background and flying pixels are far).
//!
//! File (binary little endian PLY): `float x, y, z` (data units), `float u, v`,
//! `float distance`, `uchar boundary` (1 = a boundary point E_D). Interior points come first.

use super::ply_mesh::{header, parse_elements, scalar};
use crate::error::{DrapeError, Result};
use crate::frame::Frame;
use crate::geometry::triangle::TriangleMesh;
use crate::grid::Grid;
use rayon::prelude::*;
use std::path::Path;

/// A frame's data points registered to the sheet; every array has one entry per point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RegisteredCloud {
    /// The data points, shape (n, 3), interior first then boundary.
    pub points: Vec<[f64; 3]>,
    /// Per point: a boundary point (E_D).
    pub boundary: Vec<bool>,
    /// Per point: (u, v) of its closest point on the mesh, in [0, 1].
    pub uv: Vec<[f64; 2]>,
    /// Per point: distance to the mesh, data units.
    pub distance: Vec<f64>,
}

/// Registers every point of `frame` to `grid` (exact closest points on the triangles).
pub fn register(grid: &Grid, frame: &Frame) -> RegisteredCloud {
    let mesh = TriangleMesh::from_grid(grid);
    let uvs = grid.uvs();
    let points: Vec<[f64; 3]> = frame.all_points().copied().collect();
    let located: Vec<([f64; 2], f64)> = points
        .par_iter()
        .with_min_len(1024)
        .map(|p| match mesh.nearest(*p) {
            Some(n) => {
                let f = mesh.face(n.face);
                let w = n.barycentric;
                let uv = [0, 1].map(|k| {
                    let x = w[0] * uvs[f[0]][k] + w[1] * uvs[f[1]][k] + w[2] * uvs[f[2]][k];
                    x.clamp(0.0, 1.0)
                });
                (uv, n.distance)
            }
            None => ([f64::NAN; 2], f64::NAN),
        })
        .collect();
    let mut boundary = vec![false; frame.interior.len()];
    boundary.resize(points.len(), true);
    let (uv, distance) = located.into_iter().unzip();
    RegisteredCloud {
        points,
        boundary,
        uv,
        distance,
    }
}

/// Writes a registered cloud, atomically (format in the module docs).
pub fn write_registered(path: &Path, cloud: &RegisteredCloud) -> Result<()> {
    let n = cloud.points.len();
    if cloud.boundary.len() != n || cloud.uv.len() != n || cloud.distance.len() != n {
        let m = format!("{n} points with unequal property arrays");
        return Err(DrapeError::format(path, None, m));
    }
    let props = [
        ("float", "x"),
        ("float", "y"),
        ("float", "z"),
        ("float", "u"),
        ("float", "v"),
        ("float", "distance"),
        ("uchar", "boundary"),
    ];
    let mut bytes = header(&[], n, &props, None).into_bytes();
    bytes.reserve(n * 25);
    for i in 0..n {
        let p = cloud.points[i];
        let values = [
            p[0],
            p[1],
            p[2],
            cloud.uv[i][0],
            cloud.uv[i][1],
            cloud.distance[i],
        ];
        for x in values {
            bytes.extend_from_slice(&(x as f32).to_le_bytes());
        }
        bytes.push(cloud.boundary[i] as u8);
    }
    crate::io::atomic::write_atomic(path, &bytes)
}

/// Reads a file written by [`write_registered`] (values rounded to f32); errors name the file.
pub fn read_registered(path: &Path) -> Result<RegisteredCloud> {
    let (_, ply) = parse_elements(path)?;
    let mut cloud = RegisteredCloud::default();
    let empty = Vec::new();
    for (i, e) in ply
        .payload
        .get("vertex")
        .unwrap_or(&empty)
        .iter()
        .enumerate()
    {
        let get = |name: &str| {
            scalar(e, name).ok_or_else(|| {
                DrapeError::format(path, None, format!("vertex {i} has no '{name}'"))
            })
        };
        cloud.points.push([get("x")?, get("y")?, get("z")?]);
        cloud.uv.push([get("u")?, get("v")?]);
        cloud.distance.push(get("distance")?);
        cloud.boundary.push(get("boundary")? != 0.0);
    }
    Ok(cloud)
}
