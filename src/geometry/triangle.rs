//! Closest points on triangles, and nearest-triangle queries over a triangle mesh.
//!
//! [`closest_point_on_triangle`] is Ericson's region test (Real-Time Collision Detection, 5.1.5).
//! [`TriangleMesh`] buckets the triangles in a uniform grid of cubic cells and searches shells of
//! cells outwards from the query until no closer triangle can remain: exact, and a few microseconds
//! a query on a grid mesh of a few thousand triangles.

use crate::grid::{vec3, Grid};

/// The point of triangle `abc` closest to `p`, and its barycentric coordinates `[wa, wb, wc]`
/// (non-negative, summing to 1; the point is `wa*a + wb*b + wc*c`). Any units; degenerate
/// triangles (zero area) are handled as their edges.
pub fn closest_point_on_triangle(
    p: [f64; 3],
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
) -> ([f64; 3], [f64; 3]) {
    let ab = vec3::sub(b, a);
    let ac = vec3::sub(c, a);
    let area2 = vec3::norm2(vec3::cross(ab, ac));
    if area2.is_nan() || area2 <= 1e-24 * vec3::norm2(ab) * vec3::norm2(ac) {
        return closest_on_edges(p, a, b, c);
    }
    let ap = vec3::sub(p, a);
    let d1 = vec3::dot(ab, ap);
    let d2 = vec3::dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = vec3::sub(p, b);
    let d3 = vec3::dot(ab, bp);
    let d4 = vec3::dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (vec3::add(a, vec3::scale(ab, v)), [1.0 - v, v, 0.0]);
    }
    let cp = vec3::sub(p, c);
    let d5 = vec3::dot(ab, cp);
    let d6 = vec3::dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (vec3::add(a, vec3::scale(ac, w)), [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (
            vec3::add(b, vec3::scale(vec3::sub(c, b), w)),
            [0.0, 1.0 - w, w],
        );
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    let point = vec3::add(a, vec3::add(vec3::scale(ab, v), vec3::scale(ac, w)));
    (point, [1.0 - v - w, v, w])
}

/// Closest point on segment `ab`: the point and its parameter `t` in [0, 1] (`a + t (b - a)`).
fn closest_on_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> ([f64; 3], f64) {
    let ab = vec3::sub(b, a);
    let len2 = vec3::norm2(ab);
    if len2 <= 0.0 {
        return (a, 0.0);
    }
    let t = (vec3::dot(vec3::sub(p, a), ab) / len2).clamp(0.0, 1.0);
    (vec3::add(a, vec3::scale(ab, t)), t)
}

fn closest_on_edges(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let (q1, t1) = closest_on_segment(p, a, b);
    let (q2, t2) = closest_on_segment(p, b, c);
    let (q3, t3) = closest_on_segment(p, c, a);
    let candidates = [
        (q1, [1.0 - t1, t1, 0.0]),
        (q2, [0.0, 1.0 - t2, t2]),
        (q3, [t3, 0.0, 1.0 - t3]),
    ];
    let mut best = candidates[0];
    for cand in &candidates[1..] {
        if vec3::dist(p, cand.0) < vec3::dist(p, best.0) {
            best = *cand;
        }
    }
    best
}

/// The answer to a nearest-triangle query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// Index of the closest face in the mesh's face list.
    pub face: usize,
    /// The closest point on the mesh, same units as the mesh.
    pub point: [f64; 3],
    /// Barycentric coordinates of `point` in `face` (order of the face's vertices).
    pub barycentric: [f64; 3],
    /// Distance from the query to `point`.
    pub distance: f64,
}

/// A triangle mesh with a uniform-grid index for exact nearest-triangle queries.
#[derive(Debug, Clone)]
pub struct TriangleMesh {
    /// Corner positions per face, shape (F, 3, 3).
    corners: Vec<[[f64; 3]; 3]>,
    /// Vertex indices per face, shape (F, 3).
    faces: Vec<[usize; 3]>,
    origin: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// Start of each cell's run in `cell_faces` (CSR), length cells + 1.
    cell_start: Vec<u32>,
    cell_faces: Vec<u32>,
}

impl TriangleMesh {
    /// Indexes the triangles `faces` (vertex index triples into `vertices`, shape (F, 3)).
    ///
    /// # Panics
    /// When a face refers to a vertex index out of range.
    pub fn new(vertices: &[[f64; 3]], faces: Vec<[usize; 3]>) -> TriangleMesh {
        let corners: Vec<[[f64; 3]; 3]> = faces
            .iter()
            .map(|f| [vertices[f[0]], vertices[f[1]], vertices[f[2]]])
            .collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let mut side_sum = 0.0;
        for tri in &corners {
            let (tlo, thi) = bounds(tri);
            for k in 0..3 {
                lo[k] = lo[k].min(tlo[k]);
                hi[k] = hi[k].max(thi[k]);
            }
            side_sum += (0..3).map(|k| thi[k] - tlo[k]).fold(0.0, f64::max);
        }
        if corners.is_empty() {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        // Cells about twice a triangle's size, at most 128 along the longest side.
        let mean_side = side_sum / corners.len().max(1) as f64;
        let mut cell = (2.0 * mean_side).max(extent / 128.0);
        if !(cell > 0.0 && cell.is_finite()) {
            cell = 1.0;
        }
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / cell).floor() as usize + 1).min(129));
        let mut mesh = TriangleMesh {
            corners,
            faces,
            origin: lo,
            cell,
            dims,
            cell_start: Vec::new(),
            cell_faces: Vec::new(),
        };
        mesh.bucket();
        mesh
    }

    /// The mesh of a grid's vertices and its two triangles per cell ([`Grid::faces`]).
    pub fn from_grid(grid: &Grid) -> TriangleMesh {
        TriangleMesh::new(&grid.positions, grid.faces())
    }

    /// The vertex indices of face `f`.
    pub fn face(&self, f: usize) -> [usize; 3] {
        self.faces[f]
    }

    fn cell_of(&self, p: [f64; 3]) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            let x = ((p[k] - self.origin[k]) / self.cell).floor();
            if x.is_nan() || x < 0.0 {
                0
            } else {
                (x as usize).min(self.dims[k] - 1)
            }
        })
    }

    fn cell_index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Fills the CSR lists: each face goes into every cell its bounding box overlaps.
    fn bucket(&mut self) {
        let ncells = self.dims.iter().product::<usize>();
        let ranges: Vec<([usize; 3], [usize; 3])> = self
            .corners
            .iter()
            .map(|t| {
                let (lo, hi) = bounds(t);
                (self.cell_of(lo), self.cell_of(hi))
            })
            .collect();
        let mut counts = vec![0u32; ncells + 1];
        for_each_cell(&ranges, |_, c| counts[self.cell_index(c) + 1] += 1);
        for i in 0..ncells {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut cell_faces = vec![0u32; counts[ncells] as usize];
        for_each_cell(&ranges, |f, c| {
            let slot = &mut fill[self.cell_index(c)];
            cell_faces[*slot as usize] = f as u32;
            *slot += 1;
        });
        self.cell_start = counts;
        self.cell_faces = cell_faces;
    }

    /// The closest point of the mesh to `p`; `None` for a mesh without faces or a non-finite `p`.
    pub fn nearest(&self, p: [f64; 3]) -> Option<Nearest> {
        if self.faces.is_empty() || !p.iter().all(|x| x.is_finite()) {
            return None;
        }
        let mut best: Option<Nearest> = None;
        let visit = |f: usize, best: &mut Option<Nearest>| {
            let [a, b, c] = self.corners[f];
            let (q, w) = closest_point_on_triangle(p, a, b, c);
            let d = vec3::dist(p, q);
            if best.is_none_or(|n| d < n.distance) {
                *best = Some(Nearest {
                    face: f,
                    point: q,
                    barycentric: w,
                    distance: d,
                });
            }
        };
        // Far outside the index every cell is about equally far: scan the faces directly.
        let outside = (0..3)
            .map(|k| {
                let hi = self.origin[k] + self.dims[k] as f64 * self.cell;
                (self.origin[k] - p[k]).max(p[k] - hi).max(0.0)
            })
            .fold(0.0, f64::max);
        if outside >= 4.0 * self.cell {
            for f in 0..self.faces.len() {
                visit(f, &mut best);
            }
            return best;
        }
        let centre = self.cell_of(p);
        let max_ring = *self.dims.iter().max().unwrap_or(&1);
        for ring in 0..=max_ring {
            self.shell(centre, ring, |cell| {
                let (s, e) = (
                    self.cell_start[cell] as usize,
                    self.cell_start[cell + 1] as usize,
                );
                for &f in &self.cell_faces[s..e] {
                    visit(f as usize, &mut best);
                }
            });
            // Every cell of a later shell is at least `ring * cell` away from `p`.
            if best.is_some_and(|n| n.distance <= ring as f64 * self.cell) {
                break;
            }
        }
        best
    }

    /// Calls `f` for every in-range cell at Chebyshev distance exactly `ring` from `centre`.
    fn shell(&self, centre: [usize; 3], ring: usize, mut f: impl FnMut(usize)) {
        let r = ring as isize;
        let c = centre.map(|x| x as isize);
        let inside = |k: usize, x: isize| x >= 0 && x < self.dims[k] as isize;
        for dz in -r..=r {
            if !inside(2, c[2] + dz) {
                continue;
            }
            for dy in -r..=r {
                if !inside(1, c[1] + dy) {
                    continue;
                }
                let on_face = dz.abs() == r || dy.abs() == r;
                let step = if on_face || r == 0 { 1 } else { 2 * r as usize };
                for dx in (-r..=r).step_by(step) {
                    if inside(0, c[0] + dx) {
                        let cell = [
                            (c[0] + dx) as usize,
                            (c[1] + dy) as usize,
                            (c[2] + dz) as usize,
                        ];
                        f(self.cell_index(cell));
                    }
                }
            }
        }
    }

    /// The point with barycentric coordinates `w` in face `face` of this mesh.
    #[cfg(test)]
    pub fn point_at(&self, face: usize, w: [f64; 3]) -> [f64; 3] {
        let [a, b, c] = self.corners[face];
        barycentric_point([a, b, c], w)
    }
}

/// `w[0]*t[0] + w[1]*t[1] + w[2]*t[2]`.
pub fn barycentric_point(t: [[f64; 3]; 3], w: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|k| w[0] * t[0][k] + w[1] * t[1][k] + w[2] * t[2][k])
}

fn bounds(t: &[[f64; 3]; 3]) -> ([f64; 3], [f64; 3]) {
    let lo = [0, 1, 2].map(|k| t[0][k].min(t[1][k]).min(t[2][k]));
    let hi = [0, 1, 2].map(|k| t[0][k].max(t[1][k]).max(t[2][k]));
    (lo, hi)
}

fn for_each_cell(ranges: &[([usize; 3], [usize; 3])], mut f: impl FnMut(usize, [usize; 3])) {
    for (face, (lo, hi)) in ranges.iter().enumerate() {
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    f(face, [x, y, z]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator for the tests (splitmix64).
    fn random(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    fn point(state: &mut u64) -> [f64; 3] {
        [random(state), random(state), random(state)]
    }

    #[test]
    fn closest_point_matches_brute_force_sampling() {
        let mut s = 42;
        for _ in 0..300 {
            let (a, b, c) = (point(&mut s), point(&mut s), point(&mut s));
            let p = vec3::scale(point(&mut s), 2.0);
            let (q, w) = closest_point_on_triangle(p, a, b, c);
            assert!(w.iter().all(|&x| x >= -1e-12) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(vec3::dist(q, barycentric_point([a, b, c], w)) < 1e-12);
            let n = 300;
            let mut sampled = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    let x = barycentric_point([a, b, c], [1.0 - u - v, u, v]);
                    sampled = sampled.min(vec3::dist(p, x));
                }
            }
            let d = vec3::dist(p, q);
            let longest = vec3::dist(a, b).max(vec3::dist(b, c)).max(vec3::dist(c, a));
            assert!(
                d <= sampled + 1e-12,
                "closest {d} worse than a sample {sampled}"
            );
            assert!(
                sampled - d <= 2.0 * longest / n as f64,
                "closest {d} vs sampled {sampled}"
            );
        }
    }

    #[test]
    fn degenerate_triangles() {
        let p = [0.3, 1.0, 0.0];
        let (q, w) = closest_point_on_triangle(p, [0.0; 3], [1.0, 0.0, 0.0], [0.5, 0.0, 0.0]);
        assert!(vec3::dist(q, [0.3, 0.0, 0.0]) < 1e-12 && w.iter().all(|x| x.is_finite()));
        let (q, _) = closest_point_on_triangle(p, [1.0; 3], [1.0; 3], [1.0; 3]);
        assert_eq!(q, [1.0; 3]);
    }

    #[test]
    fn mesh_nearest_matches_brute_force() {
        let mut g = Grid::zeros(20, 30);
        for r in 0..20 {
            for c in 0..30 {
                let (x, y) = (c as f64 * 0.01, r as f64 * 0.01);
                g.positions[r * 30 + c] = [x, y, 0.05 * (x * 20.0).sin() + 0.03 * (y * 15.0).cos()];
            }
        }
        let mesh = TriangleMesh::from_grid(&g);
        let faces = g.faces();
        let mut s = 7;
        for i in 0..500 {
            // Queries near the surface, and a few far away.
            let scale = if i % 50 == 0 { 3.0 } else { 0.2 };
            let p = vec3::add([0.15, 0.1, 0.0], vec3::scale(point(&mut s), scale));
            let n = mesh.nearest(p).unwrap();
            let brute = faces
                .iter()
                .map(|f| {
                    let (q, _) = closest_point_on_triangle(
                        p,
                        g.positions[f[0]],
                        g.positions[f[1]],
                        g.positions[f[2]],
                    );
                    vec3::dist(p, q)
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                (n.distance - brute).abs() < 1e-12,
                "query {i}: {} vs {brute}",
                n.distance
            );
            assert!(vec3::dist(mesh.point_at(n.face, n.barycentric), n.point) < 1e-12);
        }
        assert!(TriangleMesh::new(&[], Vec::new())
            .nearest([0.0; 3])
            .is_none());
    }
}
