//! Closest data points of the grid's vertices and their X84 outcome, refreshed once per
//! evaluation point (the min operator of eqs. (3) and (4), computed exactly: for range images
//! a pixel window around each vertex's projection, proven exact by a bound or else replaced by
//! a k-d tree query; for clouds the k-d tree). Queries run on the rayon pool from
//! [`PARALLEL_VERTICES`] vertices on.

use super::visibility::{sight, Sight};
use super::x84::x84_threshold_of;
use crate::frame::{Frame, ObservedDepth};
use crate::geometry::closest::PointIndex;
use crate::grid::vec3;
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
    /// For a cloud whose outline includes a hole's rim (`fit::inner_outline`): the rim's
    /// points, data points of the global term besides `interior`, and which vertices are over
    /// the hole ([`Hole`]).
    pub hole: Option<Hole>,
}

/// A hole in a cloud and the rule that hides the vertices over it. A vertex whose closest data
/// point lies more than `reach` away along the mesh's tangent plane has no data under it; when a
/// point of the hole's rim is about as near (within `reach` more), it is over the hole (what was
/// in front of the sheet there was cut out of the cloud), and pulling it to the data folds the
/// mesh into the hole. It is hidden, as range images hide what a hand covers
/// ([`super::visibility`]). A border vertex is over it also when no edge point is under it.
#[derive(Debug)]
pub struct Hole {
    /// The rim's points: outline points taken as data points, not as the sheet's edge.
    pub rim: PointIndex,
    /// Tangential distance to the nearest data point beyond which a vertex has no data under
    /// it, data units.
    pub reach: f64,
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
            hole: None,
        }
    }

    /// Whether the observed depths are a range image's (not a cloud's direction grid, which is
    /// not a sensor's image of the sheet): where bending carries the visible sheet's curvature
    /// under a hand ([`super::bending`]).
    pub fn is_range_image(&self) -> bool {
        self.observed
            .as_ref()
            .is_some_and(|(_, o)| o.camera.is_none())
    }

    /// The closest point to `q` of the global term's data (the interior points and a hole's
    /// rim): `(point, squared distance)`.
    fn nearest_data(&self, q: &[f64; 3]) -> Option<([f64; 3], f64)> {
        nearest_of(&self.interior, self.hole.as_ref().map(|h| &h.rim), q)
    }
}

/// The closest point to `q` in `points` and, when given, `rim`: `(point, squared distance)`.
fn nearest_of(
    points: &PointIndex,
    rim: Option<&PointIndex>,
    q: &[f64; 3],
) -> Option<([f64; 3], f64)> {
    let at = |p: &PointIndex| p.nearest(q).map(|(i, d2)| (p.points()[i], d2));
    match (at(points), rim.and_then(at)) {
        (Some(a), Some(b)) => Some(if b.1 < a.1 { b } else { a }),
        (a, b) => a.or(b),
    }
}

impl Hole {
    /// Whether vertex `i` of the `rows x cols` grid at `x` is over the hole ([`Hole`]), given
    /// its closest data point `data` and, for a border vertex, its closest edge point `edge`
    /// (squared distances).
    fn covers(
        &self,
        x: &[[f64; 3]],
        rows: usize,
        cols: usize,
        i: usize,
        data: Option<([f64; 3], f64)>,
        edge: Option<([f64; 3], f64)>,
    ) -> bool {
        // The distance to `near` when it lies beyond the reach along the tangent plane.
        let n = vec3::normalize(super::visibility::grid_normal(x, rows, cols, i));
        let beyond = |near: Option<([f64; 3], f64)>| -> Option<f64> {
            let (p, d2) = near?;
            let along = vec3::dot(vec3::sub(p, x[i]), n);
            (d2 - along * along > self.reach * self.reach).then(|| d2.sqrt())
        };
        let Some(gap) = beyond(data).or_else(|| beyond(edge)) else {
            return false;
        };
        let reach = gap + self.reach;
        self.rim
            .nearest(&x[i])
            .is_some_and(|(_, h2)| h2 <= reach * reach)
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

    /// Closest points of the vertices not `hidden` (per grid vertex; empty: none), in
    /// `points` and, when given, the hole's rim.
    fn query(
        &mut self,
        x: &[[f64; 3]],
        points: &PointIndex,
        rim: Option<&PointIndex>,
        hidden: &[bool],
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
                match nearest_of(points, rim, &x[*v]) {
                    Some((p, d2)) => {
                        *target = p;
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
    }

    /// Takes vertex `k` of this term out (hidden after its query).
    fn hide(&mut self, k: usize) {
        self.hidden[k] = true;
        self.distance[k] = f64::INFINITY;
    }

    /// The X84 outcome of the vertices queried (`empty`: no data point at all).
    fn classify(&mut self, empty: bool, floor: f64, scratch: &mut Vec<f64>) {
        let seen = self
            .distance
            .iter()
            .zip(&self.hidden)
            .filter(|(_, &h)| !h)
            .map(|(&d, _)| d);
        self.threshold = if empty {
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
    /// Per grid vertex, `true` when a range image shows something that is not the sheet in
    /// front of it ([`Sight::BehindObject`]), or when the vertex has no data and has turned away
    /// past [`super::grazing::START_DEGREES`] (behind the sheet's front, or an X84 outlier);
    /// empty without `layout` or without an observed depth image: bending carries the visible
    /// sheet's curvature there ([`super::bending`]).
    pub occluded: Vec<bool>,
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
            occluded: Vec::new(),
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
        let seen = match (self.layout, &data.observed) {
            (Some((rows, cols)), Some((camera, observed))) => {
                sight(x, rows, cols, camera, observed)
            }
            _ => Vec::new(),
        };
        self.hidden = seen.iter().map(|&s| s != Sight::Seen).collect();
        let range = data.is_range_image();
        self.occluded = seen
            .iter()
            .map(|&s| range && s == Sight::BehindObject)
            .collect();
        let rim = data.hole.as_ref().map(|h| &h.rim);
        self.global.query(x, &data.interior, rim, &self.hidden);
        self.boundary.query(x, &data.boundary, None, &self.hidden);
        if let (Some(hole), Some((rows, cols))) = (&data.hole, self.layout) {
            self.hide_over_hole(x, rows, cols, data, hole);
        }
        let no_data = data.interior.is_empty() && rim.is_none_or(|r| r.is_empty());
        self.global.classify(no_data, self.floor, &mut self.scratch);
        self.boundary
            .classify(data.boundary.is_empty(), self.floor, &mut self.scratch);
        if let (true, Some((rows, cols))) = (range && self.occluded.len() == x.len(), self.layout) {
            self.occlude_grazing(x, rows, cols, &seen);
        }
    }

    /// Marks as occluded (bending carries the visible curvature there) the vertices without data
    /// that have turned away: behind the sheet's own front or X84 outliers of either term, with
    /// a normal past [`super::grazing::START_DEGREES`] from the ray (a roll's ends past its
    /// limbs, where the sensor drops the pixels turned more than about 78 degrees).
    fn occlude_grazing(&mut self, x: &[[f64; 3]], rows: usize, cols: usize, seen: &[Sight]) {
        let grazing = |v: usize| {
            super::grazing::vertex_turned_beyond(x, rows, cols, v, super::grazing::START_DEGREES)
        };
        for (v, s) in seen.iter().enumerate() {
            if *s == Sight::BehindSheet && grazing(v) {
                self.occluded[v] = true;
            }
        }
        for m in [&self.global, &self.boundary] {
            for (&v, &inlier) in m.vertices.iter().zip(&m.inlier) {
                if !inlier && grazing(v) {
                    self.occluded[v] = true;
                }
            }
        }
    }

    /// Hides the vertices over `hole` ([`Hole`]), from the closest points just found.
    fn hide_over_hole(
        &mut self,
        x: &[[f64; 3]],
        rows: usize,
        cols: usize,
        data: &DataIndex,
        hole: &Hole,
    ) {
        if self.hidden.len() != x.len() {
            self.hidden = vec![false; x.len()];
        }
        let found = |m: &Matches, k: usize| {
            m.distance[k]
                .is_finite()
                .then(|| (m.target[k], m.distance[k] * m.distance[k]))
        };
        let inner: Vec<usize> = (0..self.global.vertices.len())
            .filter(|&k| {
                !self.global.hidden[k]
                    && hole.covers(
                        x,
                        rows,
                        cols,
                        self.global.vertices[k],
                        found(&self.global, k),
                        None,
                    )
            })
            .collect();
        let border: Vec<usize> = (0..self.boundary.vertices.len())
            .filter(|&k| {
                let v = self.boundary.vertices[k];
                !self.boundary.hidden[k]
                    && hole.covers(
                        x,
                        rows,
                        cols,
                        v,
                        data.nearest_data(&x[v]),
                        found(&self.boundary, k),
                    )
            })
            .collect();
        for k in inner {
            self.hidden[self.global.vertices[k]] = true;
            self.global.hide(k);
        }
        for k in border {
            self.hidden[self.boundary.vertices[k]] = true;
            self.boundary.hide(k);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A 5x5 grid at about 1 m whose first three columns lie on a flat sheet of data facing the
    /// camera and whose last two turn away from it by `degrees` (or, with `degrees` 0, stand 5
    /// cm in front of the sheet, facing it): those have no data near them.
    fn case(degrees: f64) -> (Vec<[f64; 3]>, DataIndex) {
        let camera = crate::cost::testing::camera_64x48();
        let h = 0.04;
        let t = degrees.to_radians();
        let mut x = Vec::new();
        for r in 0..5 {
            for c in 0..5 {
                let y = (r as f64 - 2.0) * h;
                let p = if c <= 2 {
                    [(c as f64 - 2.0) * h, y, 1.0]
                } else if degrees > 0.0 {
                    let k = (c - 2) as f64 * h;
                    [k * t.cos(), y, 1.0 + k * t.sin()]
                } else {
                    [(c as f64 - 2.0) * h, y, 0.95]
                };
                x.push(p);
            }
        }
        let mut interior = Vec::new();
        for i in 0..41 {
            for j in 0..41 {
                let (u, v) = (-0.08 + 0.002 * i as f64, -0.08 + 0.004 * j as f64);
                interior.push([u, v, 1.0]);
            }
        }
        let boundary = (0..41)
            .map(|j| [-0.08, -0.08 + 0.004 * j as f64, 1.0])
            .collect();
        let observed = ObservedDepth {
            width: 64,
            height: 48,
            depth: vec![1.0; 64 * 48],
            sheet_depth: vec![1.0; 64 * 48],
            reach: 1,
            view: [0, 0, 64, 48],
            camera: None,
        };
        let frame = Frame {
            flagged_boundary: false,
            noise: None,
            interior,
            boundary,
            camera: Some(camera),
            observed: Some(Arc::new(observed)),
        };
        (x, DataIndex::new(&frame))
    }

    fn occluded(degrees: f64) -> Vec<bool> {
        let (x, data) = case(degrees);
        let inner: Vec<usize> = (0..25)
            .filter(|v| ![0, 4].contains(&(v / 5)) && ![0, 4].contains(&(v % 5)))
            .collect();
        let border: Vec<usize> = (0..25).filter(|v| !inner.contains(v)).collect();
        let mut c = Correspondences::new(inner, border, 0.001).with_layout(5, 5);
        c.refresh(&x, &data);
        assert!(data.is_range_image());
        c.occluded
    }

    #[test]
    fn vertices_without_data_are_occluded_only_when_turned_away() {
        // Turned 85 degrees: the last column (and the turned part of the next) has no data and
        // carries the visible curvature; the flat part does not.
        let o = occluded(85.0);
        assert!((0..5).all(|r| o[r * 5 + 4]), "{o:?}");
        assert!(
            (0..5).all(|r| !o[r * 5] && !o[r * 5 + 1] && !o[r * 5 + 2]),
            "{o:?}"
        );
        // Lifted off the data but facing the camera: X84 outliers, not occluded.
        let o = occluded(0.0);
        assert!(o.iter().all(|&b| !b), "{o:?}");
    }
}
