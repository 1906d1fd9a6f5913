//! PLY point clouds: a reader for ascii and binary (little- and big-endian) files and a binary
//! little-endian writer.
//!
//! The reader takes the `vertex` element's `x`, `y`, `z` properties (float, double or any
//! integer type) and, when present, a per-vertex `boundary` property (any scalar type, non-zero =
//! boundary point of the surface). Other properties and elements (normals, colours, faces) are
//! read past and ignored. Coordinates are returned in the file's own units.

use crate::error::{DrapeError, Result};
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{PropertyAccess, PropertyAccessResult, PropertyType};
use std::path::Path;

/// A point cloud read from a PLY file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cloud {
    /// Vertex positions, shape (n, 3), in the file's units.
    pub points: Vec<[f64; 3]>,
    /// Per-vertex boundary flags, length n, when the file has a `boundary` property.
    pub boundary: Option<Vec<bool>>,
    /// Vertices dropped because a coordinate was NaN or infinite (not in `points`).
    pub non_finite: usize,
}

/// One vertex as the parser fills it; coordinates start as NaN so a missing value is caught.
struct Vertex {
    p: [f64; 3],
    boundary: bool,
}

impl Vertex {
    fn set(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        match name {
            "x" => self.p[0] = value,
            "y" => self.p[1] = value,
            "z" => self.p[2] = value,
            "boundary" => self.boundary = value != 0.0,
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex {
            p: [f64::NAN; 3],
            boundary: false,
        }
    }
    fn set_char(&mut self, name: &str, value: i8) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_uchar(&mut self, name: &str, value: u8) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_short(&mut self, name: &str, value: i16) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_ushort(&mut self, name: &str, value: u16) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_int(&mut self, name: &str, value: i32) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_uint(&mut self, name: &str, value: u32) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        self.set(name, value.into())
    }
    fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        self.set(name, value)
    }
}

/// Reads the point cloud at `path` (see the module docs for what is read).
///
/// Errors, each naming the file: not a PLY header, no `vertex` element, a missing or list-typed
/// `x`/`y`/`z`, a truncated payload, more data than the header declares, unparsable ascii.
/// Vertices with a NaN or infinite coordinate (real cameras write them for invalid pixels; in
/// ascii files as `nan`, `inf`, `-nan(ind)` and the like) are dropped and counted in
/// [`Cloud::non_finite`].
pub fn read_cloud(path: &Path) -> Result<Cloud> {
    let bytes = std::fs::read(path).map_err(|e| DrapeError::io(path, e))?;
    parse_cloud(&bytes).map_err(|m| DrapeError::format(path, None, m))
}

/// Parses a PLY file held in memory; the error is a message for the user.
pub fn parse_cloud(bytes: &[u8]) -> std::result::Result<Cloud, String> {
    let rewritten = ascii_non_finite_as_overflow(bytes);
    let bytes = rewritten.as_deref().unwrap_or(bytes);
    let parser = Parser::<Vertex>::new();
    let mut reader = Reader::new(bytes);
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| format!("not a valid PLY header: {e}"))?;
    let vertex_def = header
        .elements
        .get("vertex")
        .ok_or("the PLY file has no 'vertex' element")?;
    for axis in ["x", "y", "z"] {
        match vertex_def.properties.get(axis) {
            Some(p) if matches!(p.data_type, PropertyType::Scalar(_)) => {}
            Some(_) => {
                return Err(format!(
                    "vertex property '{axis}' is a list, expected a number"
                ))
            }
            None => return Err(format!("vertex element has no '{axis}' property")),
        }
    }
    let has_boundary = match vertex_def.properties.get("boundary") {
        Some(p) if matches!(p.data_type, PropertyType::Scalar(_)) => true,
        Some(_) => return Err("vertex property 'boundary' is a list, expected a number".into()),
        None => false,
    };

    let mut vertices = Vec::new();
    for (name, def) in &header.elements {
        let elems = parser
            .read_payload_for_element(&mut reader, def, &header)
            .map_err(|e| format!("cannot read element '{name}' ({} declared): {e}", def.count))?;
        if name == "vertex" {
            vertices = elems;
        }
    }
    let rest = reader.into_inner();
    if !rest.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(format!(
            "{} bytes follow the {} vertices the header declares (wrong vertex count?)",
            rest.len(),
            vertex_def.count
        ));
    }

    let finite = |v: &&Vertex| v.p.iter().all(|c| c.is_finite());
    let points: Vec<[f64; 3]> = vertices.iter().filter(finite).map(|v| v.p).collect();
    let boundary =
        has_boundary.then(|| vertices.iter().filter(finite).map(|v| v.boundary).collect());
    Ok(Cloud {
        non_finite: vertices.len() - points.len(),
        points,
        boundary,
    })
}

/// For an ascii PLY whose payload holds non-finite tokens (`nan`, `-nan`, `inf`, `infinity`,
/// `nan(ind)`, any case and sign), which the ascii grammar refuses, a copy with each replaced by
/// `1e999` (with its sign), which parses as an infinite float or double; `None` when nothing
/// needs replacing.
fn ascii_non_finite_as_overflow(bytes: &[u8]) -> Option<Vec<u8>> {
    let end = bytes.windows(10).position(|w| w == b"end_header")? + 10;
    let header = &bytes[..end];
    if !header.windows(12).any(|w| w == b"format ascii") {
        return None;
    }
    let payload = &bytes[end..];
    let non_finite = |token: &[u8]| {
        let t = token
            .strip_prefix(b"-")
            .or(token.strip_prefix(b"+"))
            .unwrap_or(token);
        let t = t.to_ascii_lowercase();
        t.starts_with(b"nan") || t == b"inf" || t == b"infinity"
    };
    let mut tokens = payload
        .split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty());
    if !tokens.any(non_finite) {
        return None;
    }
    let mut out = Vec::with_capacity(bytes.len() + 64);
    out.extend_from_slice(header);
    let mut start = 0;
    for i in 0..=payload.len() {
        if i == payload.len() || payload[i].is_ascii_whitespace() {
            let token = &payload[start..i];
            if !token.is_empty() && non_finite(token) {
                if token[0] == b'-' {
                    out.push(b'-');
                }
                out.extend_from_slice(b"1e999");
            } else {
                out.extend_from_slice(token);
            }
            if i < payload.len() {
                out.push(payload[i]);
            }
            start = i + 1;
        }
    }
    Some(out)
}

/// Writes points as a binary little-endian PLY with float x, y, z and, when given, a uchar
/// `boundary` property (1 = boundary point). Written atomically.
/// `boundary`, when given, must hold one flag per point.
pub fn write_cloud(path: &Path, points: &[[f64; 3]], boundary: Option<&[bool]>) -> Result<()> {
    if let Some(b) = boundary {
        if b.len() != points.len() {
            return Err(DrapeError::format(
                path,
                None,
                format!("{} boundary flags for {} points", b.len(), points.len()),
            ));
        }
    }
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
            bytes.push(b.get(i).copied().unwrap_or(false) as u8);
        }
    }
    crate::io::atomic::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    const PTS: [[f64; 3]; 3] = [
        [0.5, -1.25, 2.0],
        [1e-3, 3.0, -0.75],
        [10.0, 0.0, 1.0 / 3.0],
    ];

    /// A PLY file with `kind` ("float" or "double") coordinates, in `format`, with an extra
    /// `nx` property between the coordinates and an optional `boundary` of type `btype`.
    fn ply(format: &str, kind: &str, btype: Option<&str>, count: usize) -> Vec<u8> {
        let mut h = format!("ply\nformat {format} 1.0\ncomment test\nelement vertex {count}\n");
        h += &format!(
            "property {kind} x\nproperty {kind} y\nproperty float nx\nproperty {kind} z\n"
        );
        if let Some(t) = btype {
            h += &format!("property {t} boundary\n");
        }
        h += "end_header\n";
        let mut out = h.into_bytes();
        for (i, p) in PTS.iter().enumerate() {
            let b = (i % 2 == 0) as u8;
            let vals = [p[0], p[1], 7.0, p[2]];
            if format == "ascii" {
                let mut line: Vec<String> = vals.iter().map(|v| format!("{v:e}")).collect();
                if btype.is_some() {
                    line.push(b.to_string());
                }
                out.extend_from_slice((line.join(" ") + "\n").as_bytes());
                continue;
            }
            let le = format == "binary_little_endian";
            for (j, v) in vals.iter().enumerate() {
                if kind == "double" && j != 2 {
                    out.extend(if le { v.to_le_bytes() } else { v.to_be_bytes() });
                } else {
                    let f = *v as f32;
                    out.extend(if le { f.to_le_bytes() } else { f.to_be_bytes() });
                }
            }
            match btype {
                Some("uchar") => out.push(b),
                Some("int") => out.extend(if le {
                    (b as i32).to_le_bytes()
                } else {
                    (b as i32).to_be_bytes()
                }),
                _ => {}
            }
        }
        out
    }

    #[test]
    fn reads_all_variants() {
        for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
            for kind in ["float", "double"] {
                for btype in [None, Some("uchar"), Some("int")] {
                    let c = parse_cloud(&ply(format, kind, btype, 3)).unwrap();
                    assert_eq!(c.points.len(), 3, "{format} {kind}");
                    for (p, q) in c.points.iter().zip(PTS.iter()) {
                        for k in 0..3 {
                            let tol = if kind == "double" { 1e-12 } else { 1e-6 };
                            assert!(
                                (p[k] - q[k]).abs() <= tol * q[k].abs().max(1.0),
                                "{format} {kind}"
                            );
                        }
                    }
                    match btype {
                        None => assert!(c.boundary.is_none()),
                        Some(_) => assert_eq!(c.boundary, Some(vec![true, false, true])),
                    }
                }
            }
        }
    }

    #[test]
    fn double_keeps_full_precision() {
        let c = parse_cloud(&ply("binary_little_endian", "double", None, 3)).unwrap();
        assert_eq!(c.points[2][2], 1.0 / 3.0);
        assert_eq!(c.points[1][0], 1e-3);
    }

    #[test]
    fn write_then_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.ply");
        write_cloud(&path, &PTS, Some(&[false, true, false])).unwrap();
        let c = read_cloud(&path).unwrap();
        assert_eq!(c.boundary, Some(vec![false, true, false]));
        assert!((c.points[0][1] + 1.25).abs() < 1e-7);
        write_cloud(&path, &PTS, None).unwrap();
        assert!(read_cloud(&path).unwrap().boundary.is_none());
        assert!(write_cloud(&path, &PTS, Some(&[true])).is_err());
    }

    /// A header for `n` vertices with the given property lines.
    fn head(format: &str, n: usize, props: &[&str]) -> Vec<u8> {
        let props: String = props.iter().map(|p| format!("property {p}\n")).collect();
        format!("ply\nformat {format} 1.0\nelement vertex {n}\n{props}end_header\n").into_bytes()
    }

    #[test]
    fn bad_files_are_errors() {
        let mut missing_z = head("ascii", 1, &["float x", "float y"]);
        missing_z.extend(b"1 2\n");
        assert!(parse_cloud(&missing_z).unwrap_err().contains("'z'"));
        let mut list_x = head("ascii", 1, &["list uchar float x", "float y", "float z"]);
        list_x.extend(b"1 1 2 3\n");
        assert!(parse_cloud(&list_x).unwrap_err().contains("list"));
        let no_vertex =
            b"ply\nformat ascii 1.0\nelement point 1\nproperty float x\nend_header\n1\n";
        assert!(parse_cloud(no_vertex).unwrap_err().contains("vertex"));
        let xyz = ["float x", "float y", "float z"];
        // Non-finite vertices are dropped and counted, in ascii and binary files.
        let mut ascii_nan = head("ascii", 5, &xyz);
        ascii_nan.extend(b"1 2 3\n1 nan 3\n-inf 0 0\n4 5 -NaN(ind)\n7 8 9\n");
        let c = parse_cloud(&ascii_nan).unwrap();
        assert_eq!(
            (c.points, c.non_finite),
            (vec![[1.0, 2.0, 3.0], [7.0, 8.0, 9.0]], 3)
        );
        let mut nan = head(
            "binary_little_endian",
            2,
            &["float x", "float y", "double z"],
        );
        for (x, y) in [(1.0f32, 2.0f32), (1.0, f32::NAN)] {
            nan.extend(x.to_le_bytes().into_iter().chain(y.to_le_bytes()));
            nan.extend(3.0f64.to_le_bytes());
        }
        let c = parse_cloud(&nan).unwrap();
        assert_eq!((c.points, c.non_finite), (vec![[1.0, 2.0, 3.0]], 1));
        let mut inf = head(
            "binary_big_endian",
            1,
            &["double x", "double y", "double z"],
        );
        for v in [1.0f64, f64::INFINITY, 3.0] {
            inf.extend(v.to_be_bytes());
        }
        let c = parse_cloud(&inf).unwrap();
        assert!(c.points.is_empty() && c.non_finite == 1);
        let mut garbage = head("ascii", 1, &xyz);
        garbage.extend(b"1 two 3\n");
        assert!(parse_cloud(&garbage).is_err());
        assert!(parse_cloud(b"not a ply file").is_err());
        assert!(parse_cloud(b"").is_err());
        for format in ["ascii", "binary_little_endian"] {
            let full = ply(format, "double", Some("uchar"), 3);
            // Ascii: cut inside the header, drop the last line, drop the last token.
            let cuts = if format == "ascii" {
                let last_line = full[..full.len() - 1]
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .unwrap()
                    + 1;
                vec![10, last_line, full.len() - 3]
            } else {
                vec![10, full.len() - 30, full.len() - 1]
            };
            for cut in cuts {
                assert!(parse_cloud(&full[..cut]).is_err(), "{format} cut {cut}");
            }
            assert!(
                parse_cloud(&ply(format, "double", Some("uchar"), 4)).is_err(),
                "{format} too few"
            );
            let err = parse_cloud(&ply(format, "double", Some("uchar"), 2)).unwrap_err();
            assert!(
                err.contains("wrong vertex count"),
                "{format} too many: {err}"
            );
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.ply");
        std::fs::write(&path, &garbage).unwrap();
        let err = read_cloud(&path).unwrap_err();
        assert!(matches!(err, DrapeError::Format { .. }) && err.to_string().contains("bad.ply"));
    }
}
