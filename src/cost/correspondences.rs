//! Closest data points of the grid's vertices and their X84 outcome, refreshed once per
//! evaluation point (the min operator of eqs. (3) and (4), computed exactly: for range images
//! a pixel window around each vertex's projection, proven exact by a bound or else replaced by
//! a k-d tree query; for clouds the k-d tree). Queries run on the rayon pool from
//! [`PARALLEL_VERTICES`] vertices on.

use super::visibility::hidden_vertices;
use super::x84::x84_threshold_of;
use crate::frame::{Frame, ObservedDepth};
use crate::geometry::closest::PointIndex;
use crate::io::intrinsics::Intrinsics;
use rayon::prelude::*;
use std::sync::Arc;

/// Correspondence searches over at least this many vertices run on the rayon pool.
pub const PARALLEL_VERTICES: usize = 2048;

/// The frame's two point sets, indexed: D \ E_D for the global term, E_D for the boundary term.
#[derive(Debug)]
pub struct DataIndex {
    /// Non-boundary surface points.
    pub interior: PointIndex,
    /// Boundary points.
    pub boundary: PointIndex,
    /// For range images (and clouds with an object held in front, seen through their direction
    /// grid), the camera and every measured depth: which vertices are hidden
    /// ([`super::visibility`]).
    pub observed: Option<(Intrinsics, Arc<ObservedDepth>)>,
}

impl DataIndex {
    /// Builds both k-d trees for a frame.
    pub fn new(frame: &Frame) -> DataIndex {
        DataIndex {
            interior: PointIndex::with_camera(frame.interior.clone(), frame.camera),
            boundary: PointIndex::with_camera(frame.boundary.clone(), frame.camera),
            observed: frame
                .observed
                .clone()
                .and_then(|o| o.camera.or(frame.camera).map(|c| (c, o))),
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
    /// Per vertex, `true` when something nearer hides it ([`super::visibility`]): no data
    /// point, and not counted in [`Matches::inlier_share`].
    pub hidden: Vec<bool>,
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
            hidden: vec![false; n],
            threshold: f64::INFINITY,
        }
    }

    fn refresh(
        &mut self,
        x: &[[f64; 3]],
        points: &PointIndex,
        hidden: &[bool],
        floor: f64,
        scratch: &mut Vec<f64>,
    ) {
        for (flag, v) in self.hidden.iter_mut().zip(&self.vertices) {
            *flag = hidden.get(*v).copied().unwrap_or(false);
        }
        let query =
            |((v, hid), (target, distance)): ((&usize, &bool), (&mut [f64; 3], &mut f64))| {
                if *hid {
                    *distance = f64::INFINITY;
                    return;
                }
                match points.nearest(&x[*v]) {
                    Some((i, d2)) => {
                        *target = points.points()[i];
                        *distance = d2.sqrt();
                    }
                    None => *distance = f64::INFINITY,
                }
            };
        if self.vertices.len() < PARALLEL_VERTICES {
            self.vertices
                .iter()
                .zip(&self.hidden)
                .zip(self.target.iter_mut().zip(self.distance.iter_mut()))
                .for_each(query);
        } else {
            self.vertices
                .par_iter()
                .zip(self.hidden.par_iter())
                .zip(self.target.par_iter_mut().zip(self.distance.par_iter_mut()))
                .with_min_len(256)
                .for_each(query);
        }
        let seen = self
            .distance
            .iter()
            .zip(&self.hidden)
            .filter(|(_, &h)| !h)
            .map(|(&d, _)| d);
        self.threshold = if points.is_empty() {
            0.0
        } else {
            x84_threshold_of(seen, floor, scratch)
        };
        for (flag, &d) in self.inlier.iter_mut().zip(&self.distance) {
            *flag = d.is_finite() && d <= self.threshold;
        }
    }

    /// Share of this term's vertices with a corresponding data point, in [0, 1], among those
    /// not hidden (1 when every vertex is hidden or there is none).
    pub fn inlier_share(&self) -> f64 {
        let seen = self.hidden.iter().filter(|&&h| !h).count();
        if seen == 0 {
            return 1.0;
        }
        self.inlier.iter().filter(|&&b| b).count() as f64 / seen as f64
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
    /// The grid's `(rows, cols)`, when hidden vertices are to be found (range images).
    pub layout: Option<(usize, usize)>,
    /// Per grid vertex, `true` when hidden at the last refresh (empty without `layout` or
    /// without an observed depth image).
    pub hidden: Vec<bool>,
    scratch: Vec<f64>,
}

impl Correspondences {
    /// Empty correspondences for the given inner and border vertex lists.
    pub fn new(inner: Vec<usize>, border: Vec<usize>, floor: f64) -> Correspondences {
        Correspondences {
            global: Matches::for_vertices(inner),
            boundary: Matches::for_vertices(border),
            floor,
            layout: None,
            hidden: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// The same, finding hidden vertices of the `rows x cols` grid at each refresh when the
    /// frame is a range image ([`super::visibility`]).
    pub fn with_layout(mut self, rows: usize, cols: usize) -> Correspondences {
        self.layout = Some((rows, cols));
        self
    }

    /// Recomputes closest points and X84 outcomes at positions `x` (shape (R*C, 3)).
    pub fn refresh(&mut self, x: &[[f64; 3]], data: &DataIndex) {
        self.hidden = match (self.layout, &data.observed) {
            (Some((rows, cols)), Some((camera, observed))) => {
                hidden_vertices(x, rows, cols, camera, observed)
            }
            _ => Vec::new(),
        };
        self.global.refresh(
            x,
            &data.interior,
            &self.hidden,
            self.floor,
            &mut self.scratch,
        );
        self.boundary.refresh(
            x,
            &data.boundary,
            &self.hidden,
            self.floor,
            &mut self.scratch,
        );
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
