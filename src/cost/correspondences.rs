//! Closest data points of the grid's vertices and their X84 outcome, refreshed once per
//! evaluation point (the min operator of eqs. (3) and (4), computed exactly: for range images
//! a pixel window around each vertex's projection, proven exact by a bound or else replaced by
//! a k-d tree query; for clouds the k-d tree). Queries run on the rayon pool from
//! [`PARALLEL_VERTICES`] vertices on.

use super::x84::x84_threshold;
use crate::frame::Frame;
use crate::geometry::closest::PointIndex;
use rayon::prelude::*;

/// Correspondence searches over at least this many vertices run on the rayon pool.
pub const PARALLEL_VERTICES: usize = 2048;

/// The frame's two point sets, indexed: D \ E_D for the global term, E_D for the boundary term.
#[derive(Debug)]
pub struct DataIndex {
    /// Non-boundary surface points.
    pub interior: PointIndex,
    /// Boundary points.
    pub boundary: PointIndex,
}

impl DataIndex {
    /// Builds both k-d trees for a frame.
    pub fn new(frame: &Frame) -> DataIndex {
        DataIndex {
            interior: PointIndex::with_camera(frame.interior.clone(), frame.camera),
            boundary: PointIndex::with_camera(frame.boundary.clone(), frame.camera),
        }
    }
}

/// Correspondences of one data term: for each of its vertices, the closest data point, the
/// distance to it, and whether X84 keeps it.
#[derive(Debug, Clone, Default)]
pub struct Matches {
    /// Grid vertices of this term (inner vertices for the global term, border for the boundary).
    pub vertices: Vec<usize>,
    /// Closest data point per vertex, shape (n, 3).
    pub target: Vec<[f64; 3]>,
    /// Distance to it per vertex, in data units.
    pub distance: Vec<f64>,
    /// X84 outcome per vertex: `true` when the vertex has a corresponding data point.
    pub inlier: Vec<bool>,
    /// The X84 acceptance threshold on distances used for `inlier`.
    pub threshold: f64,
}

impl Matches {
    fn for_vertices(vertices: Vec<usize>) -> Matches {
        let n = vertices.len();
        Matches {
            vertices,
            target: vec![[0.0; 3]; n],
            distance: vec![f64::INFINITY; n],
            inlier: vec![false; n],
            threshold: f64::INFINITY,
        }
    }

    fn refresh(&mut self, x: &[[f64; 3]], points: &PointIndex, floor: f64, scratch: &mut Vec<f64>) {
        let query = |(v, (target, distance)): (&usize, (&mut [f64; 3], &mut f64))| match points
            .nearest(&x[*v])
        {
            Some((i, d2)) => {
                *target = points.points()[i];
                *distance = d2.sqrt();
            }
            None => *distance = f64::INFINITY,
        };
        if self.vertices.len() < PARALLEL_VERTICES {
            self.vertices
                .iter()
                .zip(self.target.iter_mut().zip(self.distance.iter_mut()))
                .for_each(query);
        } else {
            self.vertices
                .par_iter()
                .zip(self.target.par_iter_mut().zip(self.distance.par_iter_mut()))
                .with_min_len(256)
                .for_each(query);
        }
        self.threshold = if points.is_empty() {
            0.0
        } else {
            x84_threshold(&self.distance, floor, scratch)
        };
        for (flag, &d) in self.inlier.iter_mut().zip(&self.distance) {
            *flag = d.is_finite() && d <= self.threshold;
        }
    }

    /// Share of this term's vertices with a corresponding data point, in [0, 1].
    pub fn inlier_share(&self) -> f64 {
        if self.vertices.is_empty() {
            return 1.0;
        }
        self.inlier.iter().filter(|&&b| b).count() as f64 / self.vertices.len() as f64
    }
}

/// Correspondences of both data terms at one evaluation point.
#[derive(Debug, Clone, Default)]
pub struct Correspondences {
    /// Global attraction: inner vertices to D \ E_D.
    pub global: Matches,
    /// Boundary attraction: border vertices to E_D.
    pub boundary: Matches,
    /// Floor of the X84 threshold, in data units (see [`super::x84`]).
    pub floor: f64,
    scratch: Vec<f64>,
}

impl Correspondences {
    /// Empty correspondences for the given inner and border vertex lists.
    pub fn new(inner: Vec<usize>, border: Vec<usize>, floor: f64) -> Correspondences {
        Correspondences {
            global: Matches::for_vertices(inner),
            boundary: Matches::for_vertices(border),
            floor,
            scratch: Vec::new(),
        }
    }

    /// Recomputes closest points and X84 outcomes at positions `x` (shape (R*C, 3)).
    pub fn refresh(&mut self, x: &[[f64; 3]], data: &DataIndex) {
        self.global
            .refresh(x, &data.interior, self.floor, &mut self.scratch);
        self.boundary
            .refresh(x, &data.boundary, self.floor, &mut self.scratch);
    }

    /// Per-vertex outcome over the whole grid: `true` when the vertex (inner or border) has a
    /// corresponding data point. Length R*C.
    pub fn vertex_inliers(&self, n_vertices: usize) -> Vec<bool> {
        let mut out = vec![false; n_vertices];
        for m in [&self.global, &self.boundary] {
            for (&v, &k) in m.vertices.iter().zip(&m.inlier) {
                out[v] = k;
            }
        }
        out
    }

    /// Distance of each vertex to its closest data point (inner: D \ E_D, border: E_D). Length R*C.
    pub fn vertex_distances(&self, n_vertices: usize) -> Vec<f64> {
        let mut out = vec![f64::INFINITY; n_vertices];
        for m in [&self.global, &self.boundary] {
            for (&v, &d) in m.vertices.iter().zip(&m.distance) {
                out[v] = d;
            }
        }
        out
    }
}
