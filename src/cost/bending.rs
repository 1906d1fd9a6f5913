//! Spatial smoothness (eq. 5): the bending energy of the geometry image by finite differences,
//! `sum (M_uu)^2 + 2 (M_uv)^2 + (M_vv)^2` with u along rows, v along columns. The paper writes
//! it in grid-index units (du = dv = 1); drape weights each kind of difference by `metric` so
//! that the sum is the area integral of the squared second derivatives in the sheet's rest
//! metric (see [`super::scale`]); `metric = [1, 1, 1]` is the paper's form.
//!
//! `M_uu` and `M_vv` are central second differences at the vertices where they are defined;
//! `M_uv` is the cell-centred mixed difference `m(r+1,c+1) - m(r+1,c) - m(r,c+1) + m(r,c)`. The
//! energy is `vect(M)^T K vect(M)` with K fixed and sparse (a 13-point stencil).
//!
//! **Under an occluder** (a hand or an object in front of the sheet in a range image:
//! [`Correspondences::occluded`]; also a part without data turned past 70 degrees from the
//! rays, such as a roll's ends behind its limbs, [`super::grazing`]) no data term holds the
//! sheet, and the plain energy flattens it: a corner held in a hand comes out flat while the
//! sheet is bent. With a
//! [`CurvatureReference`] (the frame's starting mesh), a second difference whose three vertices
//! include an occluded one is measured against the curvature of the visible sheet instead:
//! `|D - k n|^2`, with `n` the reference's unit normal at the difference's centre and `k` the
//! mean normal curvature `D_ref . n_ref` (on the reference) of the [`CARRIED_STENCILS`] nearest
//! differences of the same direction, along the *other* grid direction, that touch no occluded
//! vertex (a difference across columns takes the curvature of its column's visible rows, and the
//! other way round). A sheet of paper is developable: curved across its rulings and straight
//! along them, so its normal curvature in one direction is constant along a ruling, and a sheet
//! bent about an axis near a grid direction keeps its bend under the hand. When no difference
//! of the other direction is free of occluded vertices, the nearest free one along the same line
//! gives the curvature (continued); when there is none either, the plain difference is kept.
//! The targets are constant during a frame's fit (the reference is the starting mesh), so the
//! energy stays a fixed quadratic in the positions, with the plain energy's stencil.

use super::{Correspondences, ResidualSink, Term};
use crate::grid::vec3;
use std::sync::Arc;

/// A second difference under an occluder takes the mean curvature of this many visible ones
/// (module docs): one is noisy (the starting mesh follows the sensor noise), the whole line
/// mixes in parts of the sheet bent differently.
pub const CARRIED_STENCILS: usize = 3;

/// Fewest occluded vertices of one 8-connected patch for the curvature to be carried there
/// (module docs): a hand covers a corner of several vertices, a noise spike one or two.
pub const MIN_OCCLUDED_PATCH: usize = 4;

/// e_s on an R x C grid, with weight lambda_s.
#[derive(Debug, Clone)]
pub struct Bending {
    /// Grid rows R.
    pub rows: usize,
    /// Grid columns C.
    pub cols: usize,
    /// lambda_s.
    pub weight: f64,
    /// Factors of the second differences across rows (`M_uu`), across columns (`M_vv`) and of
    /// the mixed one (`M_uv`), from [`super::scale::Discretisation::bending_weights`].
    pub metric: [f64; 3],
    /// The shape whose visible curvature is carried under occluders (module docs); `None`: the
    /// plain energy everywhere.
    pub reference: Option<Arc<CurvatureReference>>,
}

/// The frame's starting mesh, for the curvature carried under occluders (module docs).
#[derive(Debug, Clone)]
pub struct CurvatureReference {
    positions: Vec<[f64; 3]>,
    /// Unit grid normal per vertex.
    normals: Vec<[f64; 3]>,
}

impl CurvatureReference {
    /// The reference of the `rows x cols` grid at `x`.
    pub fn new(x: &[[f64; 3]], rows: usize, cols: usize) -> CurvatureReference {
        CurvatureReference {
            positions: x.to_vec(),
            normals: (0..x.len())
                .map(|i| vec3::normalize(super::visibility::grid_normal(x, rows, cols, i)))
                .collect(),
        }
    }

    /// The normal curvature of the second difference over `vs` (centre `vs[1]`).
    fn curvature(&self, vs: [usize; 3]) -> f64 {
        vec3::dot(combo(&self.positions, &vs, &SECOND), self.normals[vs[1]])
    }
}

const SECOND: [f64; 3] = [1.0, -2.0, 1.0];
const MIXED: [f64; 4] = [1.0, -1.0, -1.0, 1.0];

/// `sum_k cs[k] * x[vs[k]]`.
fn combo(x: &[[f64; 3]], vs: &[usize], cs: &[f64]) -> [f64; 3] {
    let mut r = [0.0; 3];
    for (&v, &k) in vs.iter().zip(cs) {
        for d in 0..3 {
            r[d] += k * x[v][d];
        }
    }
    r
}

impl Term for Bending {
    fn name(&self) -> &'static str {
        "bending"
    }

    /// Every residual is linear in the positions with fixed coefficients and weights; the
    /// targets under occluders only shift it (module docs).
    fn constant_hessian(&self) -> bool {
        true
    }

    fn evaluate(&self, x: &[[f64; 3]], c: &Correspondences, sink: &mut dyn ResidualSink) {
        let (rows, cols) = (self.rows, self.cols);
        let id = |r: usize, c: usize| r * cols + c;
        let occluded = match self.reference {
            Some(_) if c.occluded.len() == rows * cols && c.occluded.iter().any(|&o| o) => {
                occluded_patches(&c.occluded, rows, cols)
            }
            _ => Vec::new(),
        };
        let carried = self
            .reference
            .as_deref()
            .filter(|_| occluded.iter().any(|&o| o))
            .map(|reference| Carried {
                reference,
                occluded: &occluded,
                rows,
                cols,
            });
        let second =
            |sink: &mut dyn ResidualSink, weight: f64, vs: [usize; 3], target: Option<[f64; 3]>| {
                let mut r = combo(x, &vs, &SECOND);
                if let Some(t) = target {
                    r = vec3::sub(r, t);
                }
                sink.linear(weight, &vs, &SECOND, r);
            };
        for r in 0..rows {
            for c in 0..cols {
                if r > 0 && r + 1 < rows {
                    let vs = [id(r - 1, c), id(r, c), id(r + 1, c)];
                    let target = carried.as_ref().and_then(|k| k.across_rows(r, c));
                    second(sink, self.weight * self.metric[0], vs, target);
                }
                if c > 0 && c + 1 < cols {
                    let vs = [id(r, c - 1), id(r, c), id(r, c + 1)];
                    let target = carried.as_ref().and_then(|k| k.across_columns(r, c));
                    second(sink, self.weight * self.metric[1], vs, target);
                }
                if r + 1 < rows && c + 1 < cols {
                    let vs = [id(r + 1, c + 1), id(r + 1, c), id(r, c + 1), id(r, c)];
                    sink.linear(
                        2.0 * self.weight * self.metric[2],
                        &vs,
                        &MIXED,
                        combo(x, &vs, &MIXED),
                    );
                }
            }
        }
    }
}

/// The targets of the second differences under occluders at one evaluation (module docs).
struct Carried<'a> {
    reference: &'a CurvatureReference,
    occluded: &'a [bool],
    rows: usize,
    cols: usize,
}

impl Carried<'_> {
    /// The difference across rows at `(r, c)`: its vertices.
    fn rows_at(&self, r: usize, c: usize) -> [usize; 3] {
        [
            (r - 1) * self.cols + c,
            r * self.cols + c,
            (r + 1) * self.cols + c,
        ]
    }

    /// The difference across columns at `(r, c)`: its vertices.
    fn columns_at(&self, r: usize, c: usize) -> [usize; 3] {
        let i = r * self.cols + c;
        [i - 1, i, i + 1]
    }

    fn free(&self, vs: [usize; 3]) -> bool {
        vs.iter().all(|&v| !self.occluded[v])
    }

    /// The target of the difference across rows at `(r, c)`, if it touches an occluded vertex:
    /// the curvature of the differences across rows of row `r` (other columns), else of column
    /// `c` (module docs).
    fn across_rows(&self, r: usize, c: usize) -> Option<[f64; 3]> {
        self.target(self.rows_at(r, c), || {
            self.mean_curvature(c, self.cols, |j| self.rows_at(r, j))
                .or_else(|| self.continued(r, self.rows - 2, |j| self.rows_at(j, c)))
        })
    }

    /// The same for the difference across columns at `(r, c)`: from those of column `c` (other
    /// rows), else of row `r`.
    fn across_columns(&self, r: usize, c: usize) -> Option<[f64; 3]> {
        self.target(self.columns_at(r, c), || {
            self.mean_curvature(r, self.rows, |j| self.columns_at(j, c))
                .or_else(|| self.continued(c, self.cols - 2, |j| self.columns_at(r, j)))
        })
    }

    /// The target `k n` of the difference over `vs` when it touches an occluded vertex: `n` the
    /// reference normal at its centre, `k` from `curvature` (none when that finds none).
    fn target(&self, vs: [usize; 3], curvature: impl FnOnce() -> Option<f64>) -> Option<[f64; 3]> {
        if self.free(vs) {
            return None;
        }
        Some(vec3::scale(self.reference.normals[vs[1]], curvature()?))
    }

    /// The mean reference curvature of the [`CARRIED_STENCILS`] free differences `along(j)`,
    /// `j` in `0..n`, nearest to `i` (the lower of two as near first).
    fn mean_curvature(
        &self,
        i: usize,
        n: usize,
        along: impl Fn(usize) -> [usize; 3],
    ) -> Option<f64> {
        let (mut sum, mut count) = (0.0, 0usize);
        for j in outward(i, 0, n - 1)
            .filter(|&j| self.free(along(j)))
            .take(CARRIED_STENCILS)
        {
            sum += self.reference.curvature(along(j));
            count += 1;
        }
        (count > 0).then(|| sum / count as f64)
    }

    /// The reference curvature of the free difference `line(j)`, `j` in `1..=last`, nearest to
    /// `at` (`line(at)` is the difference itself, not free): the curvature continued along the
    /// difference's own line.
    fn continued(&self, at: usize, last: usize, line: impl Fn(usize) -> [usize; 3]) -> Option<f64> {
        outward(at, 1, last)
            .find(|&j| self.free(line(j)))
            .map(|j| self.reference.curvature(line(j)))
    }
}

/// The occluded vertices of `occluded` (a `rows x cols` grid) that lie in an 8-connected patch
/// of at least [`MIN_OCCLUDED_PATCH`] of them: a lone vertex behind a noise spike nearer than
/// the sheet keeps the plain energy.
fn occluded_patches(occluded: &[bool], rows: usize, cols: usize) -> Vec<bool> {
    let mut kept = vec![false; occluded.len()];
    let mut seen = vec![false; occluded.len()];
    for start in 0..occluded.len() {
        if !occluded[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        let mut patch = vec![start];
        let mut next = 0;
        while next < patch.len() {
            let v = patch[next];
            next += 1;
            let (r, c) = ((v / cols) as isize, (v % cols) as isize);
            for (dr, dc) in [
                (-1, -1),
                (-1, 0),
                (-1, 1),
                (0, -1),
                (0, 1),
                (1, -1),
                (1, 0),
                (1, 1),
            ] {
                let (y, x) = (r + dr, c + dc);
                if y < 0 || x < 0 || y >= rows as isize || x >= cols as isize {
                    continue;
                }
                let w = y as usize * cols + x as usize;
                if occluded[w] && !seen[w] {
                    seen[w] = true;
                    patch.push(w);
                }
            }
        }
        if patch.len() >= MIN_OCCLUDED_PATCH {
            for v in patch {
                kept[v] = true;
            }
        }
    }
    kept
}

/// The positions of `first..=last` by their distance from `i`, the lower one of two as near
/// first: `i`, `i - 1`, `i + 1`, `i - 2`, ...
fn outward(i: usize, first: usize, last: usize) -> impl Iterator<Item = usize> {
    (0..=i.abs_diff(first).max(i.abs_diff(last))).flat_map(move |d| {
        let below = i.checked_sub(d);
        let above = (d > 0).then_some(i + d);
        [below, above]
            .into_iter()
            .flatten()
            .filter(move |&j| j >= first && j <= last)
    })
}
