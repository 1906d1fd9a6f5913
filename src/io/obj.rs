//! Wavefront OBJ for grid meshes: R*C `v` lines row-major, one `vt` per vertex, triangle faces.
//!
//! The header comment `# drape grid ROWS COLS` lets [`read_grid`] restore the grid's shape.

use crate::error::{DrapeError, Result};
use crate::grid::Grid;
use std::path::Path;

/// The OBJ text of a grid mesh.
pub fn grid_to_obj(grid: &Grid) -> String {
    let mut out = Vec::with_capacity(grid.len() * 64);
    let _ = write_obj(&mut out, grid);
    String::from_utf8(out).unwrap_or_default()
}

/// Streams the OBJ text of [`grid_to_obj`] into `w`.
pub fn write_obj(w: &mut dyn std::io::Write, grid: &Grid) -> std::io::Result<()> {
    write_vertices(w, grid)?;
    write_uvs_and_faces(w, grid.rows, grid.cols)
}

/// The header and the `v` lines: what changes from frame to frame.
fn write_vertices(w: &mut dyn std::io::Write, grid: &Grid) -> std::io::Result<()> {
    writeln!(w, "# drape grid {} {}", grid.rows, grid.cols)?;
    for p in &grid.positions {
        writeln!(w, "v {:.7} {:.7} {:.7}", p[0], p[1], p[2])?;
    }
    Ok(())
}

/// The `vt` and `f` lines of a `rows x cols` grid: the UVs and faces of `Grid::uvs` and
/// `Grid::faces`, in their order, without building them (a 128x128 grid's faces are 0.8 MB).
fn write_uvs_and_faces(
    w: &mut dyn std::io::Write,
    rows: usize,
    cols: usize,
) -> std::io::Result<()> {
    for r in 0..rows {
        for c in 0..cols {
            let u = c as f64 / (cols.max(2) - 1) as f64;
            let v = r as f64 / (rows.max(2) - 1) as f64;
            writeln!(w, "vt {u:.6} {v:.6}")?;
        }
    }
    for r in 0..rows.saturating_sub(1) {
        for c in 0..cols.saturating_sub(1) {
            let (a, b) = (r * cols + c + 1, r * cols + c + 2);
            let (d, e) = (a + cols, b + cols);
            writeln!(w, "f {a}/{a} {b}/{b} {e}/{e}")?;
            writeln!(w, "f {a}/{a} {e}/{e} {d}/{d}")?;
        }
    }
    Ok(())
}

/// Writes a grid as OBJ, atomically.
pub fn write_grid(path: &Path, grid: &Grid) -> Result<()> {
    GridWriter::default().write(path, grid)
}

/// Writes the grids of one capture as OBJ, keeping the `vt` and `f` lines of the last grid
/// shape: they are the same for every frame, and formatting them was about two thirds of a
/// frame's write time at 128x128.
#[derive(Debug, Default)]
pub struct GridWriter {
    /// The grid shape `(rows, cols)` and its `vt` and `f` lines.
    tail: Option<((usize, usize), Vec<u8>)>,
}

impl GridWriter {
    /// Writes `grid` to `path` atomically, the same bytes as [`write_obj`]; refuses a grid with
    /// non-finite coordinates.
    pub fn write(&mut self, path: &Path, grid: &Grid) -> Result<()> {
        if !grid.is_finite() {
            return Err(DrapeError::format(
                path,
                None,
                "refusing to write a mesh with non-finite coordinates",
            ));
        }
        let shape = (grid.rows, grid.cols);
        let tail = match &mut self.tail {
            Some((s, tail)) if *s == shape => tail,
            slot => {
                let mut tail = Vec::new();
                write_uvs_and_faces(&mut tail, grid.rows, grid.cols)
                    .map_err(|e| DrapeError::io(path, e))?;
                &mut slot.insert((shape, tail)).1
            }
        };
        crate::io::atomic::write_atomic_with(path, |w| {
            write_vertices(w, grid)?;
            w.write_all(tail)
        })
    }
}

/// Reads a grid written by [`write_grid`] (needs the `# drape grid R C` header).
pub fn read_grid(path: &Path) -> Result<Grid> {
    let text = std::fs::read_to_string(path).map_err(|e| DrapeError::io(path, e))?;
    parse_grid(&text).map_err(|m| DrapeError::format(path, None, m))
}

fn parse_grid(text: &str) -> std::result::Result<Grid, String> {
    let mut shape = None;
    let mut positions = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("#") => {
                let w: Vec<&str> = it.collect();
                if w.len() == 4 && w[0] == "drape" && w[1] == "grid" {
                    let r = w[2]
                        .parse::<usize>()
                        .map_err(|_| format!("line {}: bad row count", n + 1))?;
                    let c = w[3]
                        .parse::<usize>()
                        .map_err(|_| format!("line {}: bad column count", n + 1))?;
                    shape = Some((r, c));
                }
            }
            Some("v") => {
                let mut p = [0.0; 3];
                for x in p.iter_mut() {
                    *x = it
                        .next()
                        .and_then(|t| t.parse::<f64>().ok())
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| format!("line {}: bad vertex", n + 1))?;
                }
                positions.push(p);
            }
            _ => {}
        }
    }
    let (rows, cols) = shape.ok_or("no '# drape grid R C' header: not a drape grid mesh")?;
    if rows * cols != positions.len() {
        return Err(format!(
            "header says {rows}x{cols} but the file has {} vertices",
            positions.len()
        ));
    }
    Ok(Grid {
        rows,
        cols,
        positions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_streamed_uvs_and_faces_are_the_grids_own() {
        let g = Grid::zeros(3, 5);
        let text = grid_to_obj(&g);
        let vt: Vec<&str> = text.lines().filter(|l| l.starts_with("vt ")).collect();
        let want: Vec<String> = g
            .uvs()
            .iter()
            .map(|t| format!("vt {:.6} {:.6}", t[0], t[1]))
            .collect();
        assert_eq!(vt, want);
        let f: Vec<&str> = text.lines().filter(|l| l.starts_with("f ")).collect();
        let want: Vec<String> = g
            .faces()
            .iter()
            .map(|f| {
                let (a, b, c) = (f[0] + 1, f[1] + 1, f[2] + 1);
                format!("f {a}/{a} {b}/{b} {c}/{c}")
            })
            .collect();
        assert_eq!(f, want);
    }

    #[test]
    fn the_writer_of_a_capture_writes_every_frame_as_grid_to_obj_does() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer = GridWriter::default();
        // Two frames of one shape (the kept lines reused), then another shape (made anew).
        for (k, (rows, cols)) in [(3, 4), (3, 4), (4, 3)].into_iter().enumerate() {
            let mut g = Grid::zeros(rows, cols);
            for (i, p) in g.positions.iter_mut().enumerate() {
                *p = [i as f64 * 0.1 + k as f64, 0.5, 1.0];
            }
            let path = dir.path().join(format!("{k}.obj"));
            writer.write(&path, &g).unwrap();
            assert_eq!(std::fs::read_to_string(&path).unwrap(), grid_to_obj(&g));
        }
        let mut bad = Grid::zeros(2, 2);
        bad.positions[1][0] = f64::NAN;
        let err = writer.write(&dir.path().join("bad.obj"), &bad).unwrap_err();
        assert!(err.to_string().contains("non-finite"), "{err}");
    }

    #[test]
    fn obj_round_trip() {
        let mut g = Grid::zeros(3, 4);
        for (i, p) in g.positions.iter_mut().enumerate() {
            *p = [i as f64 * 0.25, -(i as f64), 1.0 + i as f64 * 1e-3];
        }
        let text = grid_to_obj(&g);
        assert_eq!(
            text.lines().filter(|l| l.starts_with("f ")).count(),
            2 * 2 * 3
        );
        let back = parse_grid(&text).unwrap();
        assert_eq!(back.rows, 3);
        for (a, b) in g.positions.iter().zip(&back.positions) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-6);
            }
        }
    }
}
