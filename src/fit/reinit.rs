//! Re-initialisation that keeps the sheet's shape: the last good mesh is placed on the new
//! frame rigidly, with a wide basin, before the non-rigid fit starts from it.
//!
//! Candidates: the mesh where it was; when its ICP (below) still crawls after its iterations
//! ([`CRAWL_STEP`]: a sheet that moved far between two frames, which point-to-point ICP takes
//! out a little at a time), the mesh moved unturned onto the data's centroid; and the mesh's
//! centroid moved onto the data's centroid and its principal axes turned onto the data's (the
//! two in-plane axes matched largest to largest, with the four sign choices that keep a
//! rotation). Each candidate is refined by the robust
//! rigid ICP of [`super::prealign`], then scored both ways: the mean distance (capped at
//! [`SCORE_CAP_SPACINGS`] grid spacings) from the mesh vertices to the data and from a sample of
//! the data to the mesh vertices. The best-scoring candidate is kept, where the moved one must
//! score below [`SHIFT_ADVANTAGE`] and a turned one below [`TURN_ADVANTAGE`] times the mesh
//! refined where it was. A bent sheet is therefore
//! placed bent, never as a flat rectangle.

use super::prealign::prealign;
use crate::cost::{Correspondences, DataIndex};
use crate::frame::Frame;
use crate::geometry::closest::PointIndex;
use crate::geometry::plane::principal_axes;
use crate::grid::vec3;

/// Distances in the score are capped at this many grid spacings.
pub const SCORE_CAP_SPACINGS: f64 = 10.0;
/// A candidate turned onto the data's axes is taken only when its score is below this share of
/// the score of the mesh refined where it was.
pub const TURN_ADVANTAGE: f64 = 0.5;
/// When the ICP from where the mesh was still moves a vertex farther than this many grid
/// spacings in its last iteration, the mesh moved onto the data's centroid is a candidate too
/// (module docs).
pub const CRAWL_STEP: f64 = 0.03;
/// ... and is taken only when its score is below this share of the score of the mesh refined
/// where it was. The score's distances from the data to the nearest vertex keep about half the
/// grid's spacing however well a mesh is placed (8.4 mm at 15x20 on a mesh placed on the
/// sheet, against 14.0 mm on one 66 mm off after its ICP; 18.2 against 18.2 mm after the
/// 10 empty frames of `tests/real_inputs.rs`, where both fit the sheet).
pub const SHIFT_ADVANTAGE: f64 = 0.8;
/// Data points sampled for the score and the principal axes.
const SAMPLE: usize = 4000;

/// Centroid and principal axes (ascending variance: the first is the normal) of `points`.
fn frame_of(points: &[[f64; 3]]) -> Option<([f64; 3], [[f64; 3]; 3])> {
    principal_axes(points).map(|(c, _, axes)| (c, axes))
}

/// Places `shape` (the last good mesh, shape (R*C, 3)) on `frame`'s data (module docs).
/// Returns the placed positions.
pub fn place_shape(
    shape: &[[f64; 3]],
    frame: &Frame,
    data: &DataIndex,
    corr: &mut Correspondences,
    boundary_weight: f64,
    spacing: f64,
) -> Vec<[f64; 3]> {
    let all: Vec<[f64; 3]> = frame.all_points().copied().collect();
    let step = all.len().div_ceil(SAMPLE).max(1);
    let sample: Vec<[f64; 3]> = all.iter().step_by(step).copied().collect();
    let frames = frame_of(shape).zip(frame_of(&sample));
    let mut turned = Vec::new();
    if let Some(((cm, am), (cd, ad))) = frames {
        for (s1, s2) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let b2 = vec3::scale(ad[2], s2);
            let b1 = vec3::scale(ad[1], s1);
            let b0 = vec3::cross(b2, b1);
            let a0 = vec3::cross(am[2], am[1]);
            // Rotation taking (a2, a1, a0) to (b2, b1, b0): R = B A^T.
            let (a, b) = ([am[2], am[1], a0], [b2, b1, b0]);
            let rotate = |d: [f64; 3]| {
                let coords = [vec3::dot(a[0], d), vec3::dot(a[1], d), vec3::dot(a[2], d)];
                vec3::add(
                    vec3::add(vec3::scale(b[0], coords[0]), vec3::scale(b[1], coords[1])),
                    vec3::scale(b[2], coords[2]),
                )
            };
            turned.push(
                shape
                    .iter()
                    .map(|p| vec3::add(cd, rotate(vec3::sub(*p, cm))))
                    .collect(),
            );
        }
    }
    let cap = SCORE_CAP_SPACINGS * spacing;
    let mut best: Option<(f64, Vec<[f64; 3]>)> = None;
    // Refines candidate `x` and keeps it when its score over `advantage` is the best so far.
    let mut consider = |mut x: Vec<[f64; 3]>, advantage: f64| {
        let alignment = prealign(&mut x, data, corr, boundary_weight, None, spacing);
        let score = two_way_score(&x, &sample, data, cap) / advantage;
        if best.as_ref().is_none_or(|(s, _)| score < *s) {
            best = Some((score, x));
        }
        alignment
    };
    let here = consider(shape.to_vec(), 1.0);
    if let Some(((cm, _), (cd, _))) = frames.filter(|_| here.last_step > CRAWL_STEP * spacing) {
        // The ICP from where the mesh was still crawls: the sheet moved far. The mesh moved
        // onto the data's centroid must be clearly better: moving it without need would slide
        // its material points.
        let shift = vec3::sub(cd, cm);
        consider(
            shape.iter().map(|p| vec3::add(*p, shift)).collect(),
            SHIFT_ADVANTAGE,
        );
    }
    for x in turned {
        // A turned candidate must be clearly better than the mesh where it was: a sheet is
        // nearly symmetric, and turning it without need would swap its material points.
        consider(x, TURN_ADVANTAGE);
    }
    best.map(|(_, x)| x).unwrap_or_else(|| shape.to_vec())
}

/// Mean capped distance from the vertices to the data plus from the data sample to the vertices.
fn two_way_score(x: &[[f64; 3]], sample: &[[f64; 3]], data: &DataIndex, cap: f64) -> f64 {
    let to_data: f64 = x
        .iter()
        .map(|p| {
            let d = [&data.interior, &data.boundary]
                .iter()
                .filter_map(|idx| idx.nearest(p).map(|(_, d2)| d2.sqrt()))
                .fold(f64::INFINITY, f64::min);
            d.min(cap)
        })
        .sum::<f64>()
        / x.len().max(1) as f64;
    let mesh = PointIndex::new(x.to_vec());
    let to_mesh: f64 = sample
        .iter()
        .map(|q| mesh.nearest(q).map_or(cap, |(_, d2)| d2.sqrt().min(cap)))
        .sum::<f64>()
        / sample.len().max(1) as f64;
    to_data + to_mesh
}
