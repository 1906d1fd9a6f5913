//! The geometry image: an R x C grid of vertices in row-major order, its faces, UVs and neighbourhoods.
//!
//! Vertex `(r, c)` has index `r * cols + c`. Row 0 is the first row of the OBJ output. The R rows
//! are counted along the sheet's short side and the C columns along its long side (each row of C
//! vertices runs along the long side), as placed by [`crate::fit::init::place_grid`]; the
//! default 15x20 grid has `rows <= cols`.

/// A deformed grid mesh: `rows * cols` vertices, row-major, in the data's units.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Number of rows R (vertices along the short side).
    pub rows: usize,
    /// Number of columns C (vertices along the long side).
    pub cols: usize,
    /// Vertex positions, shape (R*C, 3), row-major.
    pub positions: Vec<[f64; 3]>,
}

/// The eight neighbour offsets `(dr, dc)` of the inextensibility term, each undirected edge once.
pub const EDGE_OFFSETS: [(isize, isize); 4] = [(0, 1), (1, 0), (1, 1), (1, -1)];

impl Grid {
    /// A grid of the given size with every vertex at the origin.
    pub fn zeros(rows: usize, cols: usize) -> Grid {
        Grid {
            rows,
            cols,
            positions: vec![[0.0; 3]; rows * cols],
        }
    }

    /// Number of vertices R*C.
    pub fn len(&self) -> usize {
        self.rows * self.cols
    }

    /// True when the grid has no vertex.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of vertex `(r, c)`.
    #[inline]
    pub fn index(&self, r: usize, c: usize) -> usize {
        r * self.cols + c
    }

    /// Vertex `(r, c)`.
    #[inline]
    pub fn at(&self, r: usize, c: usize) -> [f64; 3] {
        self.positions[self.index(r, c)]
    }

    /// True for the vertices of the grid's border (E_M of the paper).
    pub fn is_border(&self, r: usize, c: usize) -> bool {
        r == 0 || c == 0 || r + 1 == self.rows || c + 1 == self.cols
    }

    /// Indices of the border vertices E_M, in row-major order.
    pub fn border_vertices(&self) -> Vec<usize> {
        self.vertices_where(|g, r, c| g.is_border(r, c))
    }

    /// Indices of the inner vertices M \ E_M, in row-major order.
    pub fn inner_vertices(&self) -> Vec<usize> {
        self.vertices_where(|g, r, c| !g.is_border(r, c))
    }

    fn vertices_where(&self, keep: impl Fn(&Grid, usize, usize) -> bool) -> Vec<usize> {
        let mut out = Vec::new();
        for r in 0..self.rows {
            for c in 0..self.cols {
                if keep(self, r, c) {
                    out.push(self.index(r, c));
                }
            }
        }
        out
    }

    /// Undirected 8-neighbour edges `(a, b)` with `a < b`: horizontal, vertical and both diagonals.
    pub fn edges(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for r in 0..self.rows {
            for c in 0..self.cols {
                for (dr, dc) in EDGE_OFFSETS {
                    let (r2, c2) = (r as isize + dr, c as isize + dc);
                    if r2 < 0 || c2 < 0 || r2 >= self.rows as isize || c2 >= self.cols as isize {
                        continue;
                    }
                    let a = self.index(r, c);
                    let b = self.index(r2 as usize, c2 as usize);
                    out.push((a.min(b), a.max(b)));
                }
            }
        }
        out
    }

    /// Triangles as vertex index triples, two per grid cell, counter-clockwise in (c, r) order.
    pub fn faces(&self) -> Vec<[usize; 3]> {
        let mut out =
            Vec::with_capacity(2 * (self.rows.saturating_sub(1)) * (self.cols.saturating_sub(1)));
        for r in 0..self.rows.saturating_sub(1) {
            for c in 0..self.cols.saturating_sub(1) {
                let a = self.index(r, c);
                let b = self.index(r, c + 1);
                let d = self.index(r + 1, c);
                let e = self.index(r + 1, c + 1);
                out.push([a, b, e]);
                out.push([a, e, d]);
            }
        }
        out
    }

    /// Texture coordinates per vertex: `u = c / (C-1)`, `v = r / (R-1)`, both in [0, 1].
    pub fn uvs(&self) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(self.len());
        for r in 0..self.rows {
            for c in 0..self.cols {
                out.push([
                    c as f64 / (self.cols.max(2) - 1) as f64,
                    r as f64 / (self.rows.max(2) - 1) as f64,
                ]);
            }
        }
        out
    }

    /// True when every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.positions
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite()))
    }
}

/// Small vector helpers used across the crate.
pub mod vec3 {
    /// a - b
    #[inline]
    pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    /// a + b
    #[inline]
    pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    /// s * a
    #[inline]
    pub fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
        [a[0] * s, a[1] * s, a[2] * s]
    }
    /// a . b
    #[inline]
    pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    /// a x b
    #[inline]
    pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    /// |a|^2
    #[inline]
    pub fn norm2(a: [f64; 3]) -> f64 {
        dot(a, a)
    }
    /// |a|
    #[inline]
    pub fn norm(a: [f64; 3]) -> f64 {
        dot(a, a).sqrt()
    }
    /// a / |a| (a itself when |a| is zero)
    #[inline]
    pub fn normalize(a: [f64; 3]) -> [f64; 3] {
        let n = norm(a);
        if n > 0.0 {
            scale(a, 1.0 / n)
        } else {
            a
        }
    }
    /// |a - b|
    #[inline]
    pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        norm(sub(a, b))
    }
}
