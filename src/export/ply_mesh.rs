//! Per-frame PLY meshes with per-vertex properties (binary little endian).
//!
//! ```text
//! comment drape grid R C
//! element vertex R*C          (row-major, as the OBJ)
//! property float x, y, z      (data units)
//! property float u, v         (u = c/(C-1), v = r/(R-1))
//! property uchar inlier       (1 = the vertex had a corresponding data point: the X84 outcome)
//! property float distance     (to its closest data point; NaN when the frame was not fitted)
//! property float stretch      (see [`crate::export::vertex_stretch`])
//! element face 2(R-1)(C-1)
//! property list uchar int vertex_indices
//! ```
//!
//! [`crate::io::ply::read_cloud`] reads the vertices' x, y, z back; [`read_mesh`] reads all of it.

use crate::error::{DrapeError, Result};
use crate::grid::Grid;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};
use std::path::Path;

/// A mesh file read back.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshFile {
    /// The grid (positions rounded to f32).
    pub grid: Grid,
    /// Per vertex, the X84 outcome.
    pub inlier: Vec<bool>,
    /// Per vertex, distance to the data (NaN when not measured).
    pub distance: Vec<f64>,
    /// Per vertex, local stretch.
    pub stretch: Vec<f64>,
    /// Triangles, shape (F, 3).
    pub faces: Vec<[usize; 3]>,
}

/// A binary little-endian PLY header: comments, `vertices` records of the scalar `properties`
/// (`(type, name)`), and when given a `face` element of that many triangles.
pub(crate) fn header(
    comments: &[String],
    vertices: usize,
    properties: &[(&str, &str)],
    faces: Option<usize>,
) -> String {
    let mut h = String::from("ply\nformat binary_little_endian 1.0\ncomment written by drape\n");
    for c in comments {
        h += &format!("comment {c}\n");
    }
    h += &format!("element vertex {vertices}\n");
    for (ty, name) in properties {
        h += &format!("property {ty} {name}\n");
    }
    if let Some(f) = faces {
        h += &format!("element face {f}\nproperty list uchar int vertex_indices\n");
    }
    h + "end_header\n"
}

/// Writes `grid` with its per-vertex `inlier` flags and `distance` (each either empty, for a
/// frame that was not fitted, or one per vertex) and `stretch` (one per vertex), atomically.
pub fn write_mesh(
    path: &Path,
    grid: &Grid,
    inlier: &[bool],
    distance: &[f64],
    stretch: &[f64],
) -> Result<()> {
    let n = grid.len();
    for (name, len, optional) in [
        ("inlier flags", inlier.len(), true),
        ("distances", distance.len(), true),
        ("stretch values", stretch.len(), false),
    ] {
        if len != n && !(optional && len == 0) {
            let m = format!("{len} {name} for {n} vertices");
            return Err(DrapeError::format(path, None, m));
        }
    }
    if !grid.is_finite() {
        let m = "refusing to write a mesh with non-finite coordinates";
        return Err(DrapeError::format(path, None, m));
    }
    let faces = grid.faces();
    let props = [
        ("float", "x"),
        ("float", "y"),
        ("float", "z"),
        ("float", "u"),
        ("float", "v"),
        ("uchar", "inlier"),
        ("float", "distance"),
        ("float", "stretch"),
    ];
    let comment = [format!("drape grid {} {}", grid.rows, grid.cols)];
    let mut bytes = header(&comment, n, &props, Some(faces.len())).into_bytes();
    bytes.reserve(n * 29 + faces.len() * 13);
    let f32s = |bytes: &mut Vec<u8>, xs: &[f64]| {
        for x in xs {
            bytes.extend_from_slice(&(*x as f32).to_le_bytes());
        }
    };
    for (v, (p, uv)) in grid.positions.iter().zip(grid.uvs()).enumerate() {
        f32s(&mut bytes, p);
        f32s(&mut bytes, &uv);
        bytes.push(inlier.get(v).copied().unwrap_or(false) as u8);
        f32s(
            &mut bytes,
            &[distance.get(v).copied().unwrap_or(f64::NAN), stretch[v]],
        );
    }
    for f in &faces {
        bytes.push(3);
        for &v in f {
            bytes.extend_from_slice(&(v as i32).to_le_bytes());
        }
    }
    crate::io::atomic::write_atomic(path, &bytes)
}

/// A scalar property of a parsed element as f64.
pub(crate) fn scalar(e: &DefaultElement, name: &str) -> Option<f64> {
    Some(match e.get(name)? {
        Property::Char(x) => *x as f64,
        Property::UChar(x) => *x as f64,
        Property::Short(x) => *x as f64,
        Property::UShort(x) => *x as f64,
        Property::Int(x) => *x as f64,
        Property::UInt(x) => *x as f64,
        Property::Float(x) => *x as f64,
        Property::Double(x) => *x,
        _ => return None,
    })
}

/// Parses any PLY file into its comments and elements (for files drape wrote; small).
pub(crate) fn parse_elements(
    path: &Path,
) -> Result<(Vec<String>, ply_rs_bw::ply::Ply<DefaultElement>)> {
    let bytes = std::fs::read(path).map_err(|e| DrapeError::io(path, e))?;
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut bytes.as_slice())
        .map_err(|e| DrapeError::format(path, None, format!("not a readable PLY file: {e}")))?;
    Ok((ply.header.comments.clone(), ply))
}

/// Reads a mesh written by [`write_mesh`]; errors name the file.
pub fn read_mesh(path: &Path) -> Result<MeshFile> {
    let (comments, ply) = parse_elements(path)?;
    let bad = |m: String| DrapeError::format(path, None, m);
    let shape = comments.iter().find_map(|c| {
        let w: Vec<&str> = c.split_whitespace().collect();
        match w[..] {
            ["drape", "grid", r, c] => Some((r.parse::<usize>().ok()?, c.parse::<usize>().ok()?)),
            _ => None,
        }
    });
    let (rows, cols) = shape.ok_or_else(|| bad("no 'drape grid R C' comment".into()))?;
    let empty = Vec::new();
    let vertices = ply.payload.get("vertex").unwrap_or(&empty);
    if vertices.len() != rows * cols {
        return Err(bad(format!(
            "{} vertices in a {rows}x{cols} grid",
            vertices.len()
        )));
    }
    let mut mesh = MeshFile {
        grid: Grid::zeros(rows, cols),
        inlier: Vec::with_capacity(vertices.len()),
        distance: Vec::with_capacity(vertices.len()),
        stretch: Vec::with_capacity(vertices.len()),
        faces: Vec::new(),
    };
    for (i, e) in vertices.iter().enumerate() {
        let get = |name: &str| scalar(e, name).ok_or_else(|| bad(format!("vertex {i}: no {name}")));
        mesh.grid.positions[i] = [get("x")?, get("y")?, get("z")?];
        mesh.inlier.push(get("inlier")? != 0.0);
        mesh.distance.push(get("distance")?);
        mesh.stretch.push(get("stretch")?);
    }
    for (i, e) in ply.payload.get("face").unwrap_or(&empty).iter().enumerate() {
        match e.get("vertex_indices") {
            Some(Property::ListInt(v)) if v.len() == 3 && v.iter().all(|&k| k >= 0) => mesh
                .faces
                .push([v[0] as usize, v[1] as usize, v[2] as usize]),
            _ => return Err(bad(format!("face {i} is not a triangle"))),
        }
    }
    Ok(mesh)
}
