//! Which region of a frame is the sheet: the scoring shared by range images and clouds, and the
//! description of the region taken that goes into the frame's summary.
//!
//! A frame is split into depth-continuous components (pixels, `crate::boundary::range`) or 3D
//! clusters (points, `boundary::cluster`). Along the contour between two components, one
//! of them is nearer to the sensor. A component is **foreground** when, along its contour, it is
//! more often the nearer side than the farther one (the sheet in front of the wall, a box in
//! front of the wall) and it does not run along more than [`BORDER_SHARE`] of the image's
//! border; otherwise it is **background** (the wall, the ring of wall inside a rough mask, which
//! is behind the sheet all along its inner contour). The sheet is the largest foreground
//! component; when there is none, the largest component. Components smaller than
//! [`MIN_SHARE`] of the candidates are not considered (speckle, outliers).
//!
//! *Largest* is by projected area, the solid angle a component covers times its depth squared
//! (range images: the sum over its pixels of `z^2`; clouds: the same over the cells of the grid
//! of directions where it is the nearest point), not by its pixels or points: an object at
//! two thirds of the sheet's distance covers over twice the pixels of a sheet of its size
//! (measured: a 14 cm box at 0.68 m, 15,500 pixels, against an A5 sheet at 1 m, 7,900).
//! When other foreground components come within [`CLOSE_RATIO`] of the largest area (that box
//! and that sheet: 93 %), the choice between them is by area alone a coin toss from frame to
//! frame; of those, the one whose centre lies nearest the centre of the view is taken (a
//! camera is pointed at what it captures), and the summary warns that the choice was close.

use serde::{Deserialize, Serialize};

/// Share of the image border a foreground component may run along.
pub const BORDER_SHARE: f64 = 0.25;
/// Smallest component considered, as a share of the candidate pixels or points.
pub const MIN_SHARE: f64 = 0.002;
/// A runner-up candidate at least this large relative to the region taken is reported as close.
pub const CLOSE_RATIO: f64 = 0.7;

/// What is known of one component for the choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Pixels or points.
    pub size: usize,
    /// Projected area (module docs), in any unit common to the frame's candidates.
    pub area: f64,
    /// Contour steps where this component is the nearer side of a depth jump.
    pub front: usize,
    /// Contour steps where this component is the farther side of a depth jump.
    pub back: usize,
    /// Share of the image border (or, for clouds, of the field of view's rim) it runs along.
    pub border: f64,
    /// How far its centre lies from the centre of the view (range images: pixels over the
    /// image's width; clouds: the direction `(x/z, y/z)` from the optical axis).
    pub offset: f64,
}

impl Candidate {
    /// True for a foreground component (module docs).
    pub fn is_foreground(&self) -> bool {
        self.front > self.back && self.border <= BORDER_SHARE
    }
}

/// The index of the component taken (module docs), and of the runner-up foreground component.
/// `None` when `candidates` is empty.
pub fn choose(candidates: &[Candidate]) -> Option<(usize, Option<usize>)> {
    let total: usize = candidates.iter().map(|c| c.size).sum();
    let min_size = ((MIN_SHARE * total as f64).ceil() as usize).max(1);
    let mut foreground: Vec<usize> = (0..candidates.len())
        .filter(|&i| candidates[i].size >= min_size && candidates[i].is_foreground())
        .collect();
    let larger = |&i: &usize, &j: &usize| {
        candidates[j]
            .area
            .total_cmp(&candidates[i].area)
            .then(i.cmp(&j))
    };
    foreground.sort_by(larger);
    if let Some(&first) = foreground.first() {
        let close = CLOSE_RATIO * candidates[first].area;
        let centred = |&i: &usize, &j: &usize| {
            candidates[i]
                .offset
                .total_cmp(&candidates[j].offset)
                .then(larger(&i, &j))
        };
        let chosen = foreground
            .iter()
            .copied()
            .take_while(|&i| candidates[i].area >= close)
            .min_by(centred)
            .unwrap_or(first);
        let runner = foreground.iter().copied().find(|&i| i != chosen);
        return Some((chosen, runner));
    }
    let largest = (0..candidates.len()).min_by(larger)?;
    Some((largest, None))
}

/// The region taken as the sheet in one frame, for the frame's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// Pixels (range images) or points (clouds) of the region.
    pub size: usize,
    /// Median depth (range images: metres; clouds: the z coordinate, in the file's units).
    pub distance: f64,
    /// Share of the frame: of the image's pixels, or of the cloud's points.
    pub share: f64,
    /// Components large enough to be considered.
    pub candidates: usize,
    /// Whether the region is foreground (false: no foreground component, the largest was taken).
    pub foreground: bool,
    /// Projected area of the runner-up foreground component relative to this one's
    /// ([`Candidate::area`]), if there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runner_up: Option<f64>,
    /// Contour points: physical edge (boundary points E_D), occlusion, grazing or self-occlusion.
    #[serde(default)]
    pub contour: [usize; 3],
    /// Contour pixels dropped as mixed (flying) pixels between the sheet and the background.
    #[serde(default)]
    pub mixed: usize,
    /// Range images: boundary points moved out of the mask to the sheet's depth edge, on sides
    /// where the mask lies inside it (`boundary::mask_edge`).
    #[serde(default)]
    pub to_depth_edge: usize,
    /// Range images: when the mask lies inside the sheet's depth edge on opposite sides (an
    /// eroded mask, or a sensor that widens depth edges), the smaller of the two sides' mean
    /// insets, pixels; those boundary points are left where the mask puts them
    /// (`boundary::mask_edge`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inset_all_round: Option<f64>,
    /// Range images: pixels of objects held against the sheet (a hand) taken out of the region
    /// (`boundary::occluder`).
    #[serde(default)]
    pub occluder: usize,
    /// Range images: the sensor's depth noise measured on the region, metres
    /// (`boundary::depth_noise`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_noise: Option<f64>,
    /// Range images whose depths come on levels wider than their units (a structured-light
    /// sensor's disparity quantisation): the levels' spacing at the region's median depth,
    /// metres (`boundary::depth_levels`); absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_levels: Option<f64>,
    /// Range images: the radius, pixels, of the window the interior points' depths were averaged
    /// over (0: the raw depths).
    #[serde(default)]
    pub smoothing_radius: usize,
    /// Share of the image's border (clouds: of the field of view's rim) the region runs along:
    /// above 0, the sheet may continue beyond the view.
    #[serde(default)]
    pub border: f64,
}

impl Region {
    /// The depth noise of the points as delivered to the fit: the measured noise divided by the
    /// side of the window the depths were averaged over (`2 r + 1`); `None` when not measured.
    pub fn delivered_noise(&self) -> Option<f64> {
        let sigma = self.depth_noise.filter(|&s| s > 0.0)?;
        Some(sigma / (2 * self.smoothing_radius + 1) as f64)
    }

    /// The description of candidate `chosen` of `cands` (`runner` its runner-up, as [`choose`]
    /// returns them), at median depth `distance`, in a frame of `frame` pixels or points of
    /// which `total` are candidates. The contour, occluder and noise figures start at zero.
    pub fn of_choice(
        cands: &[Candidate],
        (chosen, runner): (usize, Option<usize>),
        distance: f64,
        frame: usize,
        total: usize,
    ) -> Region {
        let size = cands[chosen].size;
        let min_size = ((MIN_SHARE * total as f64).ceil() as usize).max(1);
        Region {
            size,
            distance,
            share: size as f64 / frame as f64,
            candidates: cands.iter().filter(|c| c.size >= min_size).count(),
            foreground: cands[chosen].is_foreground(),
            runner_up: runner.map(|j| cands[j].area / cands[chosen].area),
            contour: [0; 3],
            mixed: 0,
            to_depth_edge: 0,
            inset_all_round: None,
            occluder: 0,
            depth_noise: None,
            depth_levels: None,
            smoothing_radius: 0,
            border: cands[chosen].border,
        }
    }

    /// A warning when the choice was close (a runner-up of at least [`CLOSE_RATIO`] of the size)
    /// or when no foreground component was found.
    pub fn warning(&self) -> Option<String> {
        if !self.foreground {
            return Some("no region in front of its surroundings; the largest was taken".into());
        }
        match self.runner_up {
            Some(r) if r > 1.0 => Some(format!(
                "another region is {:.0}% as large as the one taken, which is nearer the centre \
                 of the view",
                100.0 * r
            )),
            Some(r) if r >= CLOSE_RATIO => Some(format!(
                "another region is {:.0}% as large as the one taken",
                100.0 * r
            )),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(size: usize, front: usize, back: usize, border: f64) -> Candidate {
        Candidate {
            size,
            area: size as f64,
            front,
            back,
            border,
            offset: 0.0,
        }
    }

    #[test]
    fn background_is_not_chosen() {
        // A wall (large, behind everything, along the border), the sheet, a smaller box.
        let cands = [
            c(250_000, 10, 900, 1.0),
            c(20_000, 600, 5, 0.0),
            c(15_000, 500, 0, 0.0),
        ];
        assert_eq!(choose(&cands), Some((1, Some(2))));
        // A ring of wall inside a rough mask: behind the sheet along its inner contour.
        let ring = [c(30_000, 3, 600, 0.0), c(21_000, 600, 2, 0.0)];
        assert_eq!(choose(&ring), Some((1, None)));
        // Nothing in front: the largest.
        assert_eq!(
            choose(&[c(10, 0, 0, 0.0), c(20, 0, 0, 0.0)]),
            Some((1, None))
        );
        assert_eq!(choose(&[]), None);
        let r = Region {
            size: 100,
            distance: 1.0,
            share: 0.1,
            candidates: 2,
            foreground: true,
            runner_up: Some(0.9),
            contour: [1, 2, 3],
            mixed: 0,
            to_depth_edge: 0,
            inset_all_round: None,
            occluder: 0,
            depth_noise: None,
            depth_levels: None,
            smoothing_radius: 0,
            border: 0.0,
        };
        assert!(r.warning().unwrap().contains("90%"));
    }

    #[test]
    fn of_regions_close_in_area_the_most_central_is_taken() {
        let at = |area: f64, offset: f64| Candidate {
            area,
            offset,
            ..c(1000, 500, 0, 0.0)
        };
        // A sheet in the middle of the view and a box near its side of 93 % of its area, either
        // way round.
        assert_eq!(choose(&[at(0.93, 0.35), at(1.0, 0.02)]), Some((1, Some(0))));
        assert_eq!(choose(&[at(1.0, 0.35), at(0.93, 0.02)]), Some((1, Some(0))));
        // Not within the close ratio: the larger, wherever it is.
        assert_eq!(choose(&[at(0.6, 0.0), at(1.0, 0.4)]), Some((1, Some(0))));
        // The taken region smaller than the runner-up: the warning says why.
        let cands = [at(1.0, 0.35), at(0.93, 0.02)];
        let r = Region::of_choice(&cands, (1, Some(0)), 1.0, 10_000, 2000);
        let w = r.warning().unwrap();
        assert!(w.contains("108%") && w.contains("centre"), "{w}");
    }
}
