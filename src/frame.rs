//! One frame of data as the fitter sees it: surface points split into boundary (E_D) and the rest.

use crate::io::intrinsics::Intrinsics;
use std::sync::Arc;

/// The data of one frame, in the input's units (metres for range images).
///
/// `interior` is D \ E_D and `boundary` is E_D of the paper, both as (n, 3) arrays of points.
#[derive(Debug, Clone, Default)]
pub struct Frame {
    /// Surface points that are not boundary points, shape (n, 3).
    pub interior: Vec<[f64; 3]>,
    /// Boundary points of the surface's outer contour, shape (m, 3).
    pub boundary: Vec<[f64; 3]>,
    /// For a range image, the camera every point was back-projected with (pixel windows then
    /// answer closest-point queries, see `geometry::projective`); `None` for point clouds.
    pub camera: Option<Intrinsics>,
    /// For a range image, every valid depth of the image (the sheet, hands, other objects),
    /// so that the fit can tell which vertices something nearer hides
    /// (see `cost::visibility`); `None` for point clouds.
    pub observed: Option<Arc<ObservedDepth>>,
    /// True when `boundary` holds the points a cloud's `boundary` property flagged rather than
    /// an outline drape found: such flags follow every outline of the data, the rims of holes
    /// included, which the tracked mesh tells from the sheet's edge (`fit::inner_outline`).
    pub flagged_boundary: bool,
    /// The depth noise of the points as delivered (the sensor's measured noise, divided by the
    /// side of the window its depths were averaged over), data units; `None` when not measured
    /// (clouds with `boundary` flags). The first frame's fit compares it with the data's distance
    /// from the mesh (`fit::folds`).
    pub noise: Option<f64>,
}

/// A range image's depths in metres, mask not applied, and where the sheet's points are.
#[derive(Debug, Clone, Default)]
pub struct ObservedDepth {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Depth per pixel, metres, row-major; 0 where the sensor measured nothing.
    pub depth: Vec<f32>,
    /// Per pixel, the depth of the sheet point (interior or boundary) taken there, metres; 0
    /// where there is none.
    pub sheet_depth: Vec<f32>,
    /// Half-width in pixels of the window in which a pixel looks for the sheet's points (the
    /// interior is kept every few pixels; the contour's band may hold pixels that are neither).
    pub reach: usize,
    /// The pixels the frame's points were taken from, `[x0, y0, x1, y1]` (`x0 <= u < x1`,
    /// `y0 <= v < y1`): the region of interest, or the whole image. What projects outside is
    /// out of view.
    pub view: [usize; 4],
    /// For a cloud, the camera these depths are an image of (its direction grid seen from the
    /// origin, `boundary::direction_grid`); `None` for a range image, whose camera is the
    /// frame's.
    pub camera: Option<Intrinsics>,
}

impl ObservedDepth {
    /// The observed depths of `raw` (`scale` raw units per metre) and the depths of `points`
    /// (back-projected with `camera`) at their pixels; `view` as [`ObservedDepth::view`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        raw: &[u16],
        width: usize,
        height: usize,
        scale: f64,
        camera: &Intrinsics,
        reach: usize,
        view: [usize; 4],
        points: impl Iterator<Item = [f64; 3]>,
    ) -> ObservedDepth {
        let inv = (1.0 / scale) as f32;
        let depth = raw.iter().map(|&d| d as f32 * inv).collect();
        let mut sheet_depth = vec![0f32; width * height];
        for p in points {
            if let Some((u, v)) = camera.pixel(p).filter(|&(u, v)| u < width && v < height) {
                sheet_depth[v * width + u] = p[2] as f32;
            }
        }
        ObservedDepth {
            width,
            height,
            depth,
            sheet_depth,
            reach,
            view,
            camera: None,
        }
    }
}

impl Frame {
    /// Number of points, boundary included.
    pub fn len(&self) -> usize {
        self.interior.len() + self.boundary.len()
    }

    /// True when the frame holds no point at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// All points, interior first then boundary.
    pub fn all_points(&self) -> impl Iterator<Item = &[f64; 3]> {
        self.interior.iter().chain(self.boundary.iter())
    }

    /// Multiplies every coordinate by `s` (used to change units).
    pub fn scaled(&self, s: f64) -> Frame {
        let f = |p: &[f64; 3]| [p[0] * s, p[1] * s, p[2] * s];
        Frame {
            interior: self.interior.iter().map(f).collect(),
            boundary: self.boundary.iter().map(f).collect(),
            camera: self.camera,
            flagged_boundary: self.flagged_boundary,
            noise: self.noise.map(|n| n * s),
            observed: self.observed.as_ref().map(|o| {
                Arc::new(ObservedDepth {
                    width: o.width,
                    height: o.height,
                    depth: o.depth.iter().map(|&d| d * s as f32).collect(),
                    sheet_depth: o.sheet_depth.iter().map(|&d| d * s as f32).collect(),
                    reach: o.reach,
                    view: o.view,
                    camera: o.camera,
                })
            }),
        }
    }
}
