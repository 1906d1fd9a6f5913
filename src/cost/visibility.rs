//! Which grid vertices the sensor cannot see, so that no data term pulls them.
//!
//! The paper's data terms attract every vertex to its closest data point. A vertex that
//! something nearer hides (a corner under a hand, the far part of a roll turned behind its front)
//! has no data of its own: its closest data point lies on what hides it or on the contour around
//! it, and pulling it there folds the hidden part onto the visible one. drape takes such a
//! vertex out of both data terms; the regularisers (bending, inextensibility, temporal) give it
//! its shape, as issue 7 asks ("behind an occlusion the mesh keeps the shape that the
//! regularisers give it").
//!
//! For range images only (a frame with [`ObservedDepth`]); clouds keep the paper's terms. A vertex
//! that projects outside the image or the region of interest (or lies behind the camera) is
//! **hidden** while most of the grid's vertices project inside it: the sheet has left the field
//! of view there (when most are outside, the mesh itself is misplaced and the data terms are
//! kept to pull it back). A vertex at depth `z` that projects into the image is **hidden** when
//! at least [`NEARER_PIXELS`] of the 3x3 pixels around its projection measured a depth nearer than `z` by more than
//! [`HIDDEN_RATIO`] of `z` (so a lone flying pixel does not count), and either
//! - that nearer measurement is not the sheet's (a hand or an object that the mask or the region
//!   choice left out), or
//! - it is the sheet's own, and the vertex's normal makes more than [`TURNED_DEGREES`] with its
//!   ray or points the other way from the sheet's majority (self-occlusion: the sheet turned away
//!   behind its own front).
//!
//! The normal condition keeps a mesh that merely lags behind the data (a fast motion towards the
//! sensor puts every vertex behind the surface) attracted as the paper's method does: its
//! normals still face the sensor.
//!
//! [`sight`] also says why a vertex is hidden ([`Sight`]): behind an object (a hand), behind the
//! sheet's own front, or out of view. Under an object, and behind the sheet's front where the
//! vertex has turned past 70 degrees ([`super::grazing`]), bending carries the visible sheet's
//! curvature ([`super::bending`]); elsewhere the plain regularisers shape the hidden part.

use super::correspondences::PARALLEL_VERTICES;
use crate::frame::ObservedDepth;
use crate::grid::vec3;
use crate::io::intrinsics::Intrinsics;
use rayon::prelude::*;

/// Something is nearer than a vertex when its depth is less by more than this share of the
/// vertex's depth (8 mm at 1 m: above the sensor noise, below a hand's distance to the sheet).
pub const HIDDEN_RATIO: f64 = 0.008;

/// A vertex behind the sheet's own front is hidden when its normal makes more than this angle
/// with its ray, degrees (the surface has turned away).
pub const TURNED_DEGREES: f64 = 75.0;

/// Whether the sensor sees a vertex, and if not, why (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sight {
    /// Seen: the data terms attract it.
    Seen,
    /// Outside the image or the region of interest, while most of the grid is inside.
    OutOfView,
    /// Behind the sheet's own front, turned away (self-occlusion).
    BehindSheet,
    /// Behind something that is not the sheet (a hand, an object).
    BehindObject,
}

/// Whether the sensor sees each vertex of the `rows x cols` grid at positions `x` (row-major),
/// seen by `camera` in `observed`, and if not, why (module docs). All [`Sight::Seen`] when the
/// image and camera disagree in size.
pub fn sight(
    x: &[[f64; 3]],
    rows: usize,
    cols: usize,
    camera: &Intrinsics,
    observed: &ObservedDepth,
) -> Vec<Sight> {
    let n = rows * cols;
    if x.len() != n
        || observed.width != camera.width
        || observed.height != camera.height
        || observed.depth.len() != observed.width * observed.height
        || observed.sheet_depth.len() != observed.depth.len()
    {
        return vec![Sight::Seen; x.len()];
    }
    let normals = per_vertex(n, |i| grid_normal(x, rows, cols, i));
    // The sheet's majority side: the sign of (normal . ray) over the vertices.
    let facing: f64 = normals
        .iter()
        .zip(x)
        .map(|(nv, p)| vec3::dot(*nv, *p).signum())
        .sum();
    let side = if facing >= 0.0 { 1.0 } else { -1.0 };
    let cos_turned = TURNED_DEGREES.to_radians().cos();
    let in_view = per_vertex(n, |i| is_in_view(&x[i], camera, observed));
    let mostly_in_view = 2 * in_view.iter().filter(|&&s| s).count() > n;
    per_vertex(n, |i| {
        let (p, nv) = (&x[i], &normals[i]);
        if !in_view[i] {
            // Out of the field of view: the sensor cannot see it, and its closest data point
            // would be the last one inside the image, which pulls the sheet's part beyond
            // the image border back into the view.
            return if mostly_in_view {
                Sight::OutOfView
            } else {
                Sight::Seen
            };
        }
        let Some(by_sheet) = nearer_than(p, camera, observed) else {
            return Sight::Seen;
        };
        if !by_sheet {
            return Sight::BehindObject;
        }
        let (ln, lp) = (vec3::norm(*nv), vec3::norm(*p));
        if ln == 0.0 || lp == 0.0 {
            return Sight::Seen;
        }
        let cos = side * vec3::dot(*nv, *p) / (ln * lp);
        if cos < cos_turned {
            Sight::BehindSheet
        } else {
            Sight::Seen
        }
    })
}

/// `f` of each vertex `0..n`, on the rayon pool from [`PARALLEL_VERTICES`] vertices on (each
/// vertex's value its own, so the same list either way).
fn per_vertex<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    if n >= PARALLEL_VERTICES {
        (0..n).into_par_iter().with_min_len(256).map(f).collect()
    } else {
        (0..n).map(f).collect()
    }
}

/// Whether `p` projects into the pixels the frame was read from ([`ObservedDepth::view`]).
fn is_in_view(p: &[f64; 3], camera: &Intrinsics, observed: &ObservedDepth) -> bool {
    let [x0, y0, x1, y1] = observed.view;
    camera
        .pixel(*p)
        .is_some_and(|(u, v)| u >= x0 && u < x1 && v >= y0 && v < y1)
}

/// Pixels of the 3x3 around a vertex's projection that must be nearer for something to hide it
/// (a lone flying pixel or sensor spike does not).
pub const NEARER_PIXELS: usize = 3;

/// Whether something measured hides `p` (module docs): `None` when nothing nearer covers
/// [`NEARER_PIXELS`] of the 3x3 pixels around its projection (or it projects outside the image),
/// else `Some(by_sheet)`: whether the nearer measurement is the sheet's own (a sheet point within
/// `observed.reach` pixels at the nearer pixels' median depth, within [`HIDDEN_RATIO`]).
fn nearer_than(p: &[f64; 3], camera: &Intrinsics, observed: &ObservedDepth) -> Option<bool> {
    let (u, v) = camera.pixel(*p)?;
    let limit = (p[2] * (1.0 - HIDDEN_RATIO)) as f32;
    let mut near = [0f32; 9];
    let mut n = 0;
    for y in v.saturating_sub(1)..=(v + 1).min(observed.height - 1) {
        for x in u.saturating_sub(1)..=(u + 1).min(observed.width - 1) {
            let z = observed.depth[y * observed.width + x];
            if z > 0.0 && z < limit {
                near[n] = z;
                n += 1;
            }
        }
    }
    if n < NEARER_PIXELS {
        return None;
    }
    near[..n].sort_unstable_by(f32::total_cmp);
    let d = near[n / 2] as f64;
    let r = observed.reach;
    for y in v.saturating_sub(r)..=(v + r).min(observed.height - 1) {
        let line = &observed.sheet_depth[y * observed.width..(y + 1) * observed.width];
        for &s in &line[u.saturating_sub(r)..=(u + r).min(observed.width - 1)] {
            if s > 0.0 && (s as f64 - d).abs() <= HIDDEN_RATIO * d {
                return Some(true);
            }
        }
    }
    Some(false)
}

/// The grid's normal at vertex `i`: cross product of its row and column directions (central
/// differences inside, one-sided on the border), `(c+1 - c) x (r+1 - r)` as the grid's own normal.
pub(crate) fn grid_normal(x: &[[f64; 3]], rows: usize, cols: usize, i: usize) -> [f64; 3] {
    let (r, c) = (i / cols, i % cols);
    let at = |r: usize, c: usize| x[r * cols + c];
    let (c0, c1) = (c.saturating_sub(1), (c + 1).min(cols - 1));
    let (r0, r1) = (r.saturating_sub(1), (r + 1).min(rows - 1));
    let du = vec3::sub(at(r, c1), at(r, c0));
    let dv = vec3::sub(at(r1, c), at(r0, c));
    vec3::cross(du, dv)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hidden flag of every vertex (anything but [`Sight::Seen`]).
    fn hidden_vertices(
        x: &[[f64; 3]],
        rows: usize,
        cols: usize,
        camera: &Intrinsics,
        observed: &ObservedDepth,
    ) -> Vec<bool> {
        sight(x, rows, cols, camera, observed)
            .into_iter()
            .map(|s| s != Sight::Seen)
            .collect()
    }

    fn camera() -> Intrinsics {
        crate::cost::testing::camera_64x48()
    }

    /// A flat 5x5 grid at depth `z`, 0.2 m wide, facing the camera.
    fn flat_grid(z: f64) -> Vec<[f64; 3]> {
        (0..25)
            .map(|i| {
                let (r, c) = ((i / 5) as f64, (i % 5) as f64);
                [(c - 2.0) * 0.05, (r - 2.0) * 0.05, z]
            })
            .collect()
    }

    /// Observed depth `z` everywhere; the sheet's (at depth `z`) where `sheet(u, v)`.
    fn observed(z: f32, sheet: impl Fn(usize, usize) -> bool) -> ObservedDepth {
        let k = camera();
        ObservedDepth {
            width: k.width,
            height: k.height,
            depth: vec![z; k.width * k.height],
            sheet_depth: (0..k.width * k.height)
                .map(|i| {
                    if sheet(i % k.width, i / k.width) {
                        z
                    } else {
                        0.0
                    }
                })
                .collect(),
            reach: 1,
            camera: None,
            view: [0, 0, k.width, k.height],
        }
    }

    #[test]
    fn an_occluder_that_is_not_the_sheet_hides_the_vertices_behind_it() {
        let x = flat_grid(1.0);
        // A "hand" 3 cm nearer over the image's columns 0-30 (the grid's left two columns
        // project to columns 26 and 29, its middle one to 32); the sheet elsewhere, at 1 m.
        let mut obs = observed(1.0, |u, _| u >= 31);
        for v in 0..obs.height {
            for u in 0..31 {
                obs.depth[v * obs.width + u] = 0.97;
            }
        }
        let seen = sight(&x, 5, 5, &camera(), &obs);
        for (i, &s) in seen.iter().enumerate() {
            let left = x[i][0] < -0.01;
            let expected = if left {
                Sight::BehindObject
            } else {
                Sight::Seen
            };
            assert_eq!(s, expected, "vertex {i} at x = {}", x[i][0]);
        }
    }

    #[test]
    fn a_mesh_lagging_behind_the_sheet_stays_attracted() {
        // The sheet is observed 5 cm nearer than the mesh, facing the sensor: motion, not
        // occlusion.
        let x = flat_grid(1.05);
        let obs = observed(1.0, |_, _| true);
        assert!(hidden_vertices(&x, 5, 5, &camera(), &obs)
            .iter()
            .all(|&h| !h));
    }

    #[test]
    fn a_part_turned_away_behind_the_sheet_is_hidden() {
        // The grid's right column folds back (away from the sensor) behind a nearer sheet.
        let mut x = flat_grid(1.0);
        for r in 0..5 {
            let p = x[r * 5 + 3];
            x[r * 5 + 4] = [p[0] + 0.001, p[1], p[2] + 0.05];
        }
        let obs = observed(0.98, |_, _| true);
        let seen = sight(&x, 5, 5, &camera(), &obs);
        for r in 0..5 {
            assert_eq!(
                seen[r * 5 + 4],
                Sight::BehindSheet,
                "row {r}: the turned column"
            );
            assert_eq!(seen[r * 5 + 1], Sight::Seen, "row {r}: a facing vertex");
        }
    }

    #[test]
    fn a_part_beyond_the_image_border_is_hidden() {
        // The grid's right column projects past the image's right border (column 64 and on),
        // the rest inside: the sheet left the view there.
        let mut x = flat_grid(1.0);
        for r in 0..5 {
            x[r * 5 + 4][0] = 0.6;
        }
        let obs = observed(1.0, |_, _| true);
        let seen = sight(&x, 5, 5, &camera(), &obs);
        for (i, &s) in seen.iter().enumerate() {
            let expected = if i % 5 == 4 {
                Sight::OutOfView
            } else {
                Sight::Seen
            };
            assert_eq!(s, expected, "vertex {i}");
        }
        // A region of interest over columns 0-32 (the grid's columns project to 26, 28-29, 32,
        // 34-35): column 3 is out of view too.
        let roi = ObservedDepth {
            view: [0, 0, 33, 48],
            ..obs
        };
        let hidden = hidden_vertices(&x, 5, 5, &camera(), &roi);
        for (i, &h) in hidden.iter().enumerate() {
            assert_eq!(h, i % 5 >= 3, "vertex {i} with the region of interest");
        }
    }

    #[test]
    fn nothing_measured_or_outside_the_image_is_not_hidden() {
        let x = flat_grid(1.0);
        let obs = observed(0.0, |_, _| false);
        assert!(hidden_vertices(&x, 5, 5, &camera(), &obs)
            .iter()
            .all(|&h| !h));
        let far: Vec<[f64; 3]> = x.iter().map(|p| [p[0] + 10.0, p[1], p[2]]).collect();
        let obs = observed(0.5, |_, _| false);
        assert!(hidden_vertices(&far, 5, 5, &camera(), &obs)
            .iter()
            .all(|&h| !h));
    }
}
