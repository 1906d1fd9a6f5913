//! Clouds: outline points that the tracked mesh places inside the sheet are a hole's rim, not
//! the sheet's edge.
//!
//! A cloud's `boundary` flags, as a tool writes them from a mask, mark where the data end: at
//! the sheet's edge, but also around a hole, where a hand or a tool held in front was cut out of
//! the cloud (a mask that leaves it out) or the sensor measured nothing.
//! Pulled onto a hole's rim, the grid's border folds into the hole. Range images tell the two
//! apart by what the depth image holds beyond the contour (`boundary::contour`); a masked cloud
//! holds no point of what was in front. The tracked mesh does: the sheet's edge is where the
//! developed rectangle ends. An outline point whose closest point on the frame's starting mesh
//! (the last fits predicted and moved rigidly onto the data) lies at least
//! [`SEED_REFERENCE_SPACINGS`] reference spacings inside the rectangle's border seeds a rim,
//! and the rim grows along the outline (points within the link distance) through points at
//! least [`GROW_REFERENCE_SPACINGS`] inside (hysteresis: a notch cut at the edge runs out to
//! the edge, where the mesh's border is a few millimetres off the data). The rim's points
//! become data points (as occlusion contours of range images do), and vertices over the hole
//! get no data term ([`crate::cost::correspondences::Hole`]).
//!
//! Only after the first frame (there is no mesh before it), only for clouds with flags (range
//! images keep their contour classes and hidden vertices; drape's own outline of an unflagged
//! cloud has no hole rims of this kind), and not when the starting mesh would take most of the
//! outline for rims (it is then off the data, and the edge must pull it back).

use crate::frame::Frame;
use crate::geometry::cells::{Cells, NEIGHBOURS};
use crate::geometry::closest::PointIndex;
use crate::geometry::triangle::closest_point_on_triangle;
use crate::grid::vec3;

/// A frame's outline points split by [`split_inner_outline`].
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    /// The sheet's edge: the boundary points E_D.
    pub edge: Vec<[f64; 3]>,
    /// The rims of holes: data points.
    pub rim: Vec<[f64; 3]>,
}

/// An outline point is a hole's seed when the starting mesh's closest point to it lies at
/// least this many reference spacings (`cost::scale`, the spacing of a 15x20 grid on the sheet)
/// inside the developed rectangle's border.
pub const SEED_REFERENCE_SPACINGS: f64 = 0.5;

/// From the seeds, the hole takes in the outline points linked to it (within the link distance)
/// that lie at least this many reference spacings inside the border: the outline of a hole cut
/// at the sheet's edge runs out to the edge, where the mesh's border can be a few millimetres
/// off the data.
pub const GROW_REFERENCE_SPACINGS: f64 = 0.2;

/// The boundary points of `frame` split into the sheet's edge and the rims of holes (module
/// docs), by the mesh `x` (a `rows x cols` grid, row-major, whose rest spacings are `steps =
/// [row_step, col_step]`, `reference` the reference spacing); `None` when no point is a rim's.
/// Outline points within the distance `link` gives of each other belong to one outline; it is
/// asked for only when some point is deep enough to seed a rim (`None`: no split).
pub fn split_inner_outline(
    x: &[[f64; 3]],
    rows: usize,
    cols: usize,
    steps: [f64; 2],
    reference: f64,
    link: impl FnOnce() -> Option<f64>,
    frame: &Frame,
) -> Option<Outline> {
    if rows < 2 || cols < 2 || x.len() != rows * cols {
        return None;
    }
    let vertices = PointIndex::new(x.to_vec());
    let at = |r: usize, c: usize| x[r * cols + c];
    // The material point closest to `p` on the triangles of the cells around its nearest vertex
    // (the closest point of the mesh for points near it), as its distance inside the border.
    let inset = |p: [f64; 3]| -> f64 {
        let Some((v, _)) = vertices.nearest(&p) else {
            return 0.0;
        };
        let (r, c) = (v / cols, v % cols);
        let mut best = (f64::INFINITY, [0.0, 0.0]);
        for r0 in r.saturating_sub(1)..r.min(rows - 2) + 1 {
            for c0 in c.saturating_sub(1)..c.min(cols - 2) + 1 {
                // The cell's two triangles, as in `Grid::faces`: corners as (row, column).
                for tri in [[(0, 0), (0, 1), (1, 1)], [(0, 0), (1, 1), (1, 0)]] {
                    let rc = tri.map(|(dr, dc)| [(r0 + dr) as f64, (c0 + dc) as f64]);
                    let corner = tri.map(|(dr, dc)| at(r0 + dr, c0 + dc));
                    let (q, w) = closest_point_on_triangle(p, corner[0], corner[1], corner[2]);
                    let d = vec3::dist(p, q);
                    if d < best.0 {
                        let m = |e: usize| w[0] * rc[0][e] + w[1] * rc[1][e] + w[2] * rc[2][e];
                        best = (d, [m(0), m(1)]);
                    }
                }
            }
        }
        let [r, c] = best.1;
        let (last_r, last_c) = ((rows - 1) as f64, (cols - 1) as f64);
        (r.min(last_r - r) * steps[0]).min(c.min(last_c - c) * steps[1])
    };
    let depth: Vec<f64> = frame.boundary.iter().map(|&p| inset(p)).collect();
    let (seed, grow) = (
        SEED_REFERENCE_SPACINGS * reference,
        GROW_REFERENCE_SPACINGS * reference,
    );
    if !depth.iter().any(|&d| d > seed) {
        return None;
    }
    let link = link()?;
    // Each rim: a seed and the outline points linked to it through points deep enough.
    let cells = Cells::new(&frame.boundary, link);
    let mut inside = vec![false; depth.len()];
    let mut visited = vec![false; depth.len()];
    let mut queue = Vec::new();
    for start in 0..depth.len() {
        if visited[start] || depth[start] <= seed {
            continue;
        }
        visited[start] = true;
        inside[start] = true;
        let mut rim = vec![start];
        queue.push(start);
        while let Some(i) = queue.pop() {
            let p = frame.boundary[i];
            let k = cells.key(&p);
            for d in NEIGHBOURS {
                for &j in cells.points_in(&[k[0] + d[0], k[1] + d[1], k[2] + d[2]]) {
                    if !visited[j] && depth[j] > grow && vec3::dist(p, frame.boundary[j]) <= link {
                        visited[j] = true;
                        inside[j] = true;
                        rim.push(j);
                        queue.push(j);
                    }
                }
            }
        }
    }
    // A mesh that places most of the outline inside itself is off the data (or the sheet
    // mostly hidden): it cannot tell rims from the edge, and the edge must keep pulling it.
    let rims = inside.iter().filter(|&&b| b).count();
    if rims == 0 || 2 * rims > inside.len() {
        return None;
    }
    let (mut edge, mut rim) = (Vec::new(), Vec::new());
    for (&p, &i) in frame.boundary.iter().zip(&inside) {
        if i {
            rim.push(p);
        } else {
            edge.push(p);
        }
    }
    Some(Outline { edge, rim })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::correspondences::Hole;
    use crate::cost::{Correspondences, DataIndex};
    use crate::geometry::closest::PointIndex;
    use crate::grid::Grid;

    const SIZE: [f64; 2] = [0.32, 0.24];
    const SPACING: f64 = 0.003;
    /// Centre of the round hole in the middle and its radius.
    const HOLE: ([f64; 2], f64) = ([0.16, 0.12], 0.03);
    /// Radius of the notch cut at corner (0, 0).
    const NOTCH: f64 = 0.05;

    /// A flat 15x20 grid over the sheet at 1 m.
    fn mesh() -> Grid {
        let (rows, cols) = (15, 20);
        let positions = (0..rows * cols)
            .map(|i| {
                let (r, c) = ((i / cols) as f64, (i % cols) as f64);
                [c * SIZE[0] / 19.0, r * SIZE[1] / 14.0, 1.0]
            })
            .collect();
        Grid {
            rows,
            cols,
            positions,
        }
    }

    fn in_notch(p: [f64; 2]) -> bool {
        p[0].hypot(p[1]) < NOTCH
    }

    fn in_hole(p: [f64; 2]) -> bool {
        (p[0] - HOLE.0[0]).hypot(p[1] - HOLE.0[1]) < HOLE.1
    }

    /// The sheet sampled every 3 mm without the notch and the hole; the outline is the
    /// rectangle's perimeter outside the notch, the notch's arc and the hole's rim.
    fn frame() -> Frame {
        let (nx, ny) = (
            (SIZE[0] / SPACING).round() as usize,
            (SIZE[1] / SPACING).round() as usize,
        );
        let mut interior = Vec::new();
        let mut boundary = Vec::new();
        for j in 0..=ny {
            for i in 0..=nx {
                let p = [i as f64 * SPACING, j as f64 * SPACING];
                if in_notch(p) || in_hole(p) {
                    continue;
                }
                let edge = i == 0 || j == 0 || i == nx || j == ny;
                let rim = [-1.0, 1.0].iter().any(|&d| {
                    in_notch([p[0] + d * SPACING, p[1]])
                        || in_notch([p[0], p[1] + d * SPACING])
                        || in_hole([p[0] + d * SPACING, p[1]])
                        || in_hole([p[0], p[1] + d * SPACING])
                });
                let q = [p[0], p[1], 1.0];
                if edge || rim {
                    boundary.push(q);
                } else {
                    interior.push(q);
                }
            }
        }
        Frame {
            interior,
            boundary,
            ..Frame::default()
        }
    }

    fn reference() -> f64 {
        (SIZE[0] * SIZE[1] / (14.0 * 19.0)).sqrt()
    }

    /// The outline of `f` split by `mesh`, rims linked within 2 samples.
    fn split_by(mesh: &Grid, f: &Frame) -> Option<Outline> {
        let steps = [SIZE[1] / 14.0, SIZE[0] / 19.0];
        let link = || Some(2.0 * SPACING);
        split_inner_outline(
            &mesh.positions,
            mesh.rows,
            mesh.cols,
            steps,
            reference(),
            link,
            f,
        )
    }

    #[test]
    fn the_rims_of_a_notch_and_a_hole_leave_the_edge() {
        let f = frame();
        let split = split_by(&mesh(), &f).unwrap();
        assert_eq!(split.edge.len() + split.rim.len(), f.boundary.len());
        let inset = |p: &[f64; 3]| p[0].min(SIZE[0] - p[0]).min(p[1]).min(SIZE[1] - p[1]);
        // Every rim point more than the growth depth inside the border left the edge, notch and
        // hole alike; the perimeter stayed.
        let grow = GROW_REFERENCE_SPACINGS * reference();
        for p in &split.rim {
            assert!(inset(p) > grow - 1e-9, "{p:?} left the edge");
        }
        let rim = |p: &[f64; 3]| inset(p) > 1e-9;
        let kept_rim: Vec<_> = split.edge.iter().filter(|p| rim(p)).collect();
        assert!(
            kept_rim.iter().all(|p| inset(p) <= grow + 1e-9),
            "{kept_rim:?}"
        );
        let moved = split.rim.len();
        let rims = f.boundary.iter().filter(|p| rim(p)).count();
        assert!(
            moved + kept_rim.len() == rims && moved > rims * 9 / 10,
            "{moved} of {rims}"
        );
        // Without a rim nothing moves.
        let plain = Frame {
            boundary: f.boundary.iter().copied().filter(|p| !rim(p)).collect(),
            ..f.clone()
        };
        assert!(split_by(&mesh(), &plain).is_none());
        // A mesh 30 % too large places the whole outline inside itself: it is not trusted, and
        // the outline stays the edge.
        let mut off = mesh();
        for p in &mut off.positions {
            *p = [1.3 * p[0] - 0.048, 1.3 * p[1] - 0.036, p[2]];
        }
        assert!(split_by(&off, &f).is_none());
    }

    #[test]
    fn vertices_over_a_hole_have_no_data_term() {
        let f = frame();
        let split = split_by(&mesh(), &f).unwrap();
        let g = mesh();
        let reach = 2.0 * SPACING;
        let mut data = DataIndex::new(&f);
        data.boundary = PointIndex::new(split.edge.clone());
        data.hole = Some(Hole {
            rim: PointIndex::new(split.rim.clone()),
            reach,
        });
        let mut corr = Correspondences::new(g.inner_vertices(), g.border_vertices(), 0.02)
            .with_layout(g.rows, g.cols);
        corr.refresh(&g.positions, &data);
        for (i, p) in g.positions.iter().enumerate() {
            let q = [p[0], p[1]];
            // Beyond the reach inside the hole or the notch, a vertex is hidden; on the data
            // (or within the reach of its end) it is not.
            let inside = (in_hole(q)
                && (q[0] - HOLE.0[0]).hypot(q[1] - HOLE.0[1]) < HOLE.1 - reach - SPACING)
                || (in_notch(q) && q[0].hypot(q[1]) < NOTCH - reach - SPACING);
            let outside = !in_hole(q) && !in_notch(q);
            if inside {
                assert!(
                    corr.hidden[i],
                    "vertex {i} at {q:?} over the hole is not hidden"
                );
            }
            if outside {
                assert!(!corr.hidden[i], "vertex {i} at {q:?} on the data is hidden");
            }
        }
        assert!(corr.hidden.iter().filter(|&&h| h).count() >= 8);
        // Without the hole rule nothing is hidden (clouds keep the paper's terms).
        let plain = DataIndex::new(&f);
        corr.refresh(&g.positions, &plain);
        assert!(corr.hidden.is_empty());
    }
}
