//! Objects held against the sheet in a cloud without boundary flags (a hand in a whole-scene
//! cloud): the range-image rule of [`super::occluder`] on the sheet cluster's
//! [`DirectionGrid`], the cloud seen from the origin as a range image.
//!
//! 1. The sheet cluster's points fall into the direction grid (cells of
//!    [`super::cluster::DIRECTION_CELLS`] median angular spacings); each cell's depth is its
//!    nearest point's, in units of 1/10,000 of the cluster's median depth.
//! 2. The noise is measured on the grid as [`super::depth_noise`] measures it on pixels (each
//!    cell against the mean of its eight neighbours, where all are filled and within the
//!    depth-jump ratio), and [`super::occluder::attached_occluders`] flags the occluder cells.
//! 3. The points of an occluder cell at its depth (within [`super::occluder::Step::at`]) leave
//!    the sheet; outline points within [`OCCLUSION_CELLS`] cells of an occluder cell are
//!    occlusion contour, not the sheet's edge.
//! 4. The grid's depths become the image of a virtual pinhole camera at the origin
//!    ([`DirectionGrid::camera`]), so that the vertices behind the occluder are hidden from the
//!    data terms as on range images ([`crate::cost::visibility`]). Only frames with an occluder
//!    get one: without it, a cloud keeps the paper's data terms.

use super::cluster::DIRECTION_CELLS;
use super::depth_levels::DepthLevels;
use super::direction_grid::DirectionGrid;
use super::occluder::{attached_occluders, window_min, Step, STEP_RATIO};
use crate::frame::ObservedDepth;

/// Outline points within this many cells (Chebyshev) of an occluder are occlusion contour (the
/// reach of the range images' occlusion test, [`super::contour::OCCLUSION_REACH`]).
pub const OCCLUSION_CELLS: usize = super::contour::OCCLUSION_REACH;

/// An occluder holds at least this many cells per cell of its silhouette against the background
/// (range images: [`super::occluder::MIN_THICKNESS`], 3 pixels). A cell spans 1.5 of the cloud's
/// angular spacings and the cut keeps the plain [`STEP_RATIO`] over [`super::occluder::STEP_REACH`]
/// cells, so on the grid a smooth surface is cut from a slope of 54 degrees instead of the range
/// images' 64: the band where an edge curls towards the sensor is cut wider, and its rim came out
/// 3.2-3.4 cells thick (measured: a sheet's curled edge taken for a held object, and 1,535 of
/// its points taken out, in a frame of `bend --scene-clouds --turn 45`, 1.20 mm RMS and 10 mm
/// drift there). The parts that the hands of `bend --hand --scene-clouds` (seeds 1-3) leave in
/// front are 4.25 cells thick or more, but one of 3.3, now left on the sheet.
pub const MIN_THICKNESS: usize = 4;

/// Depth units per median depth of the grid's image.
const UNITS: f64 = 10_000.0;

/// What the rule found in a cloud's sheet cluster.
#[derive(Debug, Clone)]
pub struct CloudOccluders {
    /// Per point of the cluster: false for the occluders' points.
    pub keep: Vec<bool>,
    /// Per point of the cluster: within [`OCCLUSION_CELLS`] cells of an occluder.
    pub near_occluder: Vec<bool>,
    /// Points taken out.
    pub removed: usize,
    /// The cluster's depths as the image of a virtual camera (its direction grid with a margin
    /// of [`MARGIN_SHARE`]), and where the kept points are: so that the fit can tell which
    /// vertices the occluder hides ([`crate::cost::visibility`]), as on range images.
    pub observed: ObservedDepth,
}

/// Margin of the virtual image around the direction grid, as a share of its larger side: the
/// grid spans only the cluster, and vertices beyond its rim are not out of the sensor's view.
pub const MARGIN_SHARE: f64 = 0.5;

/// The occluders of the sheet cluster `points` (module docs), or `None` when there is none.
/// `jump_ratio` is the depth-jump ratio of the read options, `levels` the depth levels of the
/// points' `z` ([`super::depth_levels::measure_cloud`]).
pub fn cloud_occluders(
    points: &[[f64; 3]],
    jump_ratio: f64,
    levels: DepthLevels,
) -> Option<CloudOccluders> {
    let grid = DirectionGrid::new(points, DIRECTION_CELLS)?;
    let (nx, ny) = (grid.nx, grid.ny);
    let mut depths: Vec<f64> = grid
        .nearest
        .iter()
        .filter(|&&i| i != usize::MAX)
        .map(|&i| points[i][2])
        .collect();
    let reference = crate::stats::median_in_place(&mut depths).filter(|&m| m > 0.0)?;
    let units = |z: f64| (z / reference * UNITS).round().clamp(1.0, u16::MAX as f64);
    let image: Vec<u16> = grid
        .nearest
        .iter()
        .map(|&i| {
            if i == usize::MAX {
                0
            } else {
                units(points[i][2]) as u16
            }
        })
        .collect();
    let noise = grid_noise(&image, nx, ny, jump_ratio);
    // The cells are not a camera's pixels: the plain ratio.
    let step = Step {
        ratio: STEP_RATIO,
        noise,
        min_thickness: MIN_THICKNESS,
        levels: levels.scaled(UNITS / reference),
    };
    let flags = attached_occluders(&image, nx, ny, step)?;
    let near = dilate(&flags, nx, ny, OCCLUSION_CELLS);
    let mut out = CloudOccluders {
        keep: vec![true; points.len()],
        near_occluder: vec![false; points.len()],
        removed: 0,
        observed: ObservedDepth::default(),
    };
    for (i, p) in points.iter().enumerate() {
        let Some(c) = grid.cell(p) else { continue };
        out.near_occluder[i] = near[c] != 0;
        let cell_depth = image[c] as f64;
        if flags[c] != 0 && units(p[2]) <= cell_depth + step.at(cell_depth) {
            out.keep[i] = false;
            out.removed += 1;
        }
    }
    let margin = (MARGIN_SHARE * nx.max(ny) as f64).ceil() as usize;
    let camera = grid.camera(margin);
    let mut raw = vec![0u16; camera.width * camera.height];
    for (y, row) in image.chunks_exact(nx).enumerate() {
        let start = (y + margin) * camera.width + margin;
        raw[start..start + nx].copy_from_slice(row);
    }
    let kept = points.iter().zip(&out.keep).filter(|(_, &k)| k);
    out.observed = ObservedDepth::new(
        &raw,
        camera.width,
        camera.height,
        UNITS / reference,
        &camera,
        1,
        [0, 0, camera.width, camera.height],
        kept.map(|(p, _)| *p),
    );
    out.observed.camera = Some(camera);
    Some(out)
}

/// The noise of the grid's depths (module docs, step 2), in its units; 0 when no cell has a
/// full neighbourhood.
fn grid_noise(image: &[u16], nx: usize, ny: usize, jump_ratio: f64) -> f64 {
    let mut differences = Vec::new();
    for y in 1..ny.saturating_sub(1) {
        for x in 1..nx.saturating_sub(1) {
            let centre = image[y * nx + x] as f64;
            let mut sum = 0.0;
            let full = (y - 1..=y + 1).all(|b| {
                (x - 1..=x + 1).all(|a| {
                    let d = image[b * nx + a] as f64;
                    sum += d;
                    d > 0.0 && (d - centre).abs() <= jump_ratio * d.min(centre)
                })
            });
            if full && centre > 0.0 {
                differences.push((centre - (sum - centre) / 8.0).abs());
            }
        }
    }
    super::depth_noise::noise_of_differences(&mut differences)
}

/// `flags` (`ny` x `nx`) grown by `r` cells (Chebyshev): a window minimum of their complement.
fn dilate(flags: &[u8], nx: usize, ny: usize, r: usize) -> Vec<u8> {
    let free: Vec<u16> = flags.iter().map(|&f| (f == 0) as u16).collect();
    window_min(&free, nx, ny, r)
        .iter()
        .map(|&m| (m == 0) as u8)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hand_in_front_of_the_sheet_leaves_it_and_its_outline_is_occlusion() {
        // A sheet at 1 m, 2 mm apart, and a finger 2 cm in front across its corner, off the
        // sheet's edge on one side (as a hand holds it).
        let mut pts = Vec::new();
        for i in 0..100 {
            for j in 0..80 {
                let (x, y) = (-0.1 + i as f64 * 0.002, -0.08 + j as f64 * 0.002);
                pts.push([x, y, 1.0]);
            }
        }
        let sheet = pts.len();
        for i in 0..40 {
            for j in 0..8 {
                let (x, y) = (-0.13 + i as f64 * 0.002, -0.05 + j as f64 * 0.002);
                pts.push([x * 0.98, y * 0.98, 0.98]);
            }
        }
        let found =
            cloud_occluders(&pts, 0.03, DepthLevels::default()).expect("the finger is found");
        assert_eq!(found.removed, 40 * 8);
        assert!(found.keep[..sheet].iter().all(|&k| k));
        assert!(found.keep[sheet..].iter().all(|&k| !k));
        // The sheet's points next to the finger are near it; its far corner is not.
        assert!(found.near_occluder[15 * 80 + 23]);
        assert!(!found.near_occluder[99 * 80 + 79]);
        // The sheet alone: nothing.
        assert!(cloud_occluders(&pts[..sheet], 0.03, DepthLevels::default()).is_none());
    }

    /// The whole-scene cloud's sheet cluster in frame `index` of a generated `bend` (seed 7).
    fn bend_cluster(index: usize, turn: f64, hand: bool) -> Vec<[f64; 3]> {
        use crate::synth::{generate_frame, scene::Scene, SynthKind, SynthOptions};
        let opts = SynthOptions {
            seed: 7,
            turn,
            scene: Scene {
                scene_clouds: true,
                hand,
                ..Scene::default()
            },
            ..SynthOptions::default()
        };
        let f = generate_frame(SynthKind::Bend, &opts, index).unwrap();
        let (keep, _) = super::super::cluster::sheet_cluster(&f.points, 0.03).unwrap();
        let cluster = f.points.iter().zip(&keep).filter(|(_, &k)| k);
        cluster.map(|(p, _)| *p).collect()
    }

    #[test]
    fn a_curled_edge_seen_at_a_slant_stays_the_sheets_and_a_hand_does_not() {
        // Frame 27 of `bend --scene-clouds --turn 45 --seed 7`: with the range images' 3 cells,
        // a strip of 1,535 points along the edge that curls towards the sensor was taken out.
        assert!(
            cloud_occluders(&bend_cluster(27, 45.0, false), 0.03, DepthLevels::default()).is_none()
        );
        // The same frame with a hand at the corner, unturned: the hand is still found.
        let found = cloud_occluders(&bend_cluster(27, 0.0, true), 0.03, DepthLevels::default())
            .expect("the hand");
        assert!(found.removed > 500, "{} points taken out", found.removed);
    }
}
