//! The fits of a frame: the first frame's placement and size-measuring fits, the full fit of
//! eq. (1) with the terms a frame needs (carried curvature, footprint boundary, boundary targets
//! moved out at turned edges, free space, appearance), and what follows from a fit: whether it
//! is lost, the last shape placed anew, the holes of a flagged cloud.

use super::{
    rms_of_inliers, Fit, Sheet, Tracker, Work, HOLE_REACH_SPACINGS, LOST_RESIDUAL_RATIO,
    MIN_BORDER_INLIER_SHARE, MIN_INNER_INLIER_SHARE, MIN_RESIDUAL_HISTORY,
};
use crate::cost::appearance::Appearance;
use crate::cost::attraction::{Attraction, AttractionTerm};
use crate::cost::bending::{Bending, CurvatureReference};
use crate::cost::correspondences::Hole;
use crate::cost::scale::Discretisation;
use crate::cost::{Correspondences, DataIndex};
use crate::fit::problem::{build_cost, FrameProblem, StageTimes};
use crate::frame::Frame;
use crate::geometry::closest::PointIndex;
use crate::grid::Grid;
use crate::io::color::ColorFrame;
use crate::solver::lm::Problem;
use std::sync::Arc;
use std::time::Instant;

/// The boundary targets' offsets at edges of the mesh `x` turned away from the sensor
/// (`crate::cost::turned_edge`), for range images only; `None` when nothing moves. Vertices
/// that `x` has hidden (`cost::visibility`), and their neighbours, keep their targets.
fn turned_edge_offsets(x: &[[f64; 3]], sheet: &Sheet, data: &DataIndex) -> Option<Vec<[f64; 3]>> {
    use crate::cost::turned_edge::{hold_hidden, target_offsets};
    use crate::cost::visibility::{sight, Sight};
    let (camera, observed) = data.observed.as_ref().filter(|_| data.is_range_image())?;
    let (rows, cols) = (sheet.disc.rows, sheet.disc.cols);
    let focal = 0.5 * (camera.fx + camera.fy);
    // Most frames have no edge turned that far: the visibility is found only when one has.
    let mut offsets = target_offsets(x, rows, cols, focal)?;
    let hidden: Vec<bool> = sight(x, rows, cols, camera, observed)
        .iter()
        .map(|&s| s != Sight::Seen)
        .collect();
    hold_hidden(&mut offsets, rows, cols, &hidden).then_some(offsets)
}

/// The free-space term of a range image's frame (`cost::free_space`) when some vertex of the
/// starting mesh `x` is grazing (turned past `cost::grazing::START_DEGREES`): none otherwise.
fn free_space(
    x: &[[f64; 3]],
    sheet: &Sheet,
    data: &DataIndex,
) -> Option<Box<dyn crate::cost::Term>> {
    use crate::cost::free_space::{FreeSpace, FreeSpaceMap, FREE_SPACE_WEIGHT};
    use crate::cost::grazing::{vertex_turned_beyond, START_DEGREES};
    let (rows, cols) = (sheet.disc.rows, sheet.disc.cols);
    let (camera, observed) = data.observed.as_ref().filter(|_| data.is_range_image())?;
    if x.len() != rows * cols
        || !(0..x.len()).any(|i| vertex_turned_beyond(x, rows, cols, i, START_DEGREES))
    {
        return None;
    }
    let map = FreeSpaceMap::new(observed)?;
    Some(Box::new(FreeSpace {
        map: Arc::new(map),
        camera: *camera,
        weight: FREE_SPACE_WEIGHT * sheet.disc.area_weight(),
        layout: (rows, cols),
    }))
}

impl Tracker {
    /// First-frame placement and rest lengths (see [`crate::fit::init`] and
    /// [`crate::fit::placement`]): fits without inextensibility measure the developed size.
    /// Returns the start of the full fit.
    pub(super) fn initialise(
        &mut self,
        frame: &Frame,
        data: &DataIndex,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> std::result::Result<(Vec<[f64; 3]>, Sheet), String> {
        let (rows, cols) = (self.options.rows, self.options.cols);
        let mode = self.options.placement;
        // Fitted on the grid alone, also when dense: a coarse-to-fine start changes the
        // developed size this fit measures (and on 64x64 `bend` raised the mean drift from 0.92
        // to 1.06 mm).
        let boundary = crate::fit::extent::on_sheet(data.boundary.points(), &data.interior);
        let placed =
            crate::fit::placement::place(frame, &boundary, rows, cols, mode, |x, extent| {
                self.measuring_fit(x, extent, data, work, times)
            })?;
        self.placement_warning = placed.warning(mode);
        self.placement = Some(placed.summary(mode));
        Ok((placed.x, Sheet::new(rows, cols, placed.size)))
    }

    /// The size-measuring fit of the placement: without inextensibility, from `x`, with weights
    /// for a sheet of `extent`. Returns the fitted grid and its vertices' inlier flags.
    pub(super) fn measuring_fit(
        &mut self,
        x: &mut [[f64; 3]],
        extent: [f64; 2],
        data: &DataIndex,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> (Grid, Vec<bool>) {
        let (rows, cols) = (self.options.rows, self.options.cols);
        let disc = Discretisation::new(rows, cols, extent);
        let spacing = disc.reference;
        let cost = build_cost(&disc, &self.weights(), None, None);
        let corr = self.correspondences(spacing);
        let mut problem = FrameProblem::new(cost, data, corr, &self.pattern);
        let s = self
            .workspace
            .minimize(&mut problem, x, &self.options.lm, spacing);
        work.iterations += s.iterations;
        work.factorizations += s.factorizations;
        work.cg_iterations += s.cg_iterations;
        times.factorization += s.factorization_seconds;
        if !s.evaluated_at_result {
            problem.evaluate(x, None);
        }
        times.closest_points += problem.closest_seconds;
        times.assembly += problem.assembly_seconds;
        let inlier = problem.correspondences.vertex_inliers(rows * cols);
        let fitted = Grid {
            rows,
            cols,
            positions: x.to_vec(),
        };
        (fitted, inlier)
    }

    /// The full fit of eq. (1) from `x`, with the temporal term against `previous` if given
    /// and the appearance term when `color` is given and a reference exists.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn fit(
        &mut self,
        mut x: Vec<[f64; 3]>,
        previous: Option<&[[f64; 3]]>,
        sheet: &Sheet,
        data: &DataIndex,
        color: Option<&ColorFrame>,
        work: &mut Work,
        times: &mut StageTimes,
    ) -> Fit {
        let appearance = match (&self.reference, color) {
            (Some(r), Some(c)) => {
                let t = Instant::now();
                let term = Appearance::new(r, &x, c, &self.options.appearance);
                times.appearance += t.elapsed().as_secs_f64();
                term
            }
            _ => None,
        };
        let mut cost = build_cost(
            &sheet.disc,
            &self.weights(),
            previous,
            Some((&sheet.edges, &sheet.rest)),
        );
        // The visible sheet's curvature carried under a hand (`cost::bending`;
        // `Correspondences::occluded` says where).
        if data.is_range_image() {
            let (rows, cols) = (sheet.disc.rows, sheet.disc.cols);
            let reference = Arc::new(CurvatureReference::new(&x, rows, cols));
            if let Some(t) = cost.terms.iter_mut().find(|t| t.name() == "bending") {
                *t = Box::new(Bending {
                    reference: Some(reference),
                    ..crate::fit::problem::bending_term(&sheet.disc, &self.weights())
                });
            }
        }
        let footprint = appearance.is_some() && self.options.appearance.footprint_boundary;
        if footprint {
            let (rows, cols) = (sheet.disc.rows, sheet.disc.cols);
            let boundary = crate::cost::footprint::FootprintBoundary::new(
                &x,
                rows,
                cols,
                self.options.weights.boundary,
                sheet.disc.border_weights(),
            );
            if let Some(t) = cost.terms.iter_mut().find(|t| t.name() == "boundary") {
                *t = Box::new(boundary);
            }
        }
        // Dense grids only, from the size that is fitted coarse-to-fine (`cost::turned_edge`).
        let dense = sheet.disc.rows * sheet.disc.cols >= crate::fit::coarse::MIN_FINE_VERTICES;
        let turned = (dense && !footprint)
            .then(|| turned_edge_offsets(&x, sheet, data))
            .flatten();
        work.turned_edge_vertices = turned
            .as_ref()
            .map_or(0, |o| o.iter().filter(|d| **d != [0.0; 3]).count());
        if let Some(offsets) = turned {
            if let Some(t) = cost.terms.iter_mut().find(|t| t.name() == "boundary") {
                *t = Box::new(AttractionTerm {
                    kind: Attraction::Boundary,
                    weight: self.weights().boundary,
                    vertex_weights: sheet.disc.border_weights(),
                    target_offsets: offsets,
                });
            }
        }
        cost.terms.extend(free_space(&x, sheet, data));
        cost.terms
            .extend(appearance.map(|a| Box::new(a) as Box<dyn crate::cost::Term>));
        let corr = self.correspondences(sheet.spacing);
        let mut problem = FrameProblem::new(cost, data, corr, &self.pattern);
        // Coarse-to-fine starts from the fine normal equations at `x` (`crate::fit::coarse`).
        match self.coarse {
            Some(_) => self.workspace.evaluate(&mut problem, &x),
            None => problem.evaluate(&x, None),
        };
        let cost_before = problem.term_costs();
        let weights = self.weights();
        let s = match self.coarse.as_mut() {
            Some(coarse) => {
                let (s, w) = coarse.minimize(
                    &mut self.workspace,
                    &mut problem,
                    &mut x,
                    previous,
                    sheet.size,
                    &weights,
                    &self.options.lm,
                    self.options.x84_floor,
                    sheet.spacing,
                    data,
                    times,
                );
                work.coarse_iterations += w.iterations;
                s
            }
            None => self
                .workspace
                .minimize(&mut problem, &mut x, &self.options.lm, sheet.spacing),
        };
        if !s.evaluated_at_result {
            problem.evaluate(&x, None);
        }
        work.iterations += s.iterations;
        work.factorizations += s.factorizations;
        work.cg_iterations += s.cg_iterations;
        times.factorization += s.factorization_seconds;
        times.closest_points += problem.closest_seconds;
        times.assembly += problem.assembly_seconds;
        Fit {
            x,
            termination: s.termination,
            cost_before,
            cost_after: problem.term_costs(),
            correspondences: problem.correspondences,
        }
    }

    /// Why a tracked fit counts as lost, or `None` when it looks healthy (module docs).
    pub(super) fn lost(&self, fit: &Fit) -> Option<String> {
        let c = &fit.correspondences;
        if c.global.inlier_share() < MIN_INNER_INLIER_SHARE {
            return Some(format!(
                "{:.0}% of inner vertices matched",
                100.0 * c.global.inlier_share()
            ));
        }
        if c.boundary.inlier_share() < MIN_BORDER_INLIER_SHARE {
            return Some(format!(
                "{:.0}% of border vertices matched",
                100.0 * c.boundary.inlier_share()
            ));
        }
        if self.residuals.len() >= MIN_RESIDUAL_HISTORY {
            let mut recent: Vec<f64> = self.residuals.iter().copied().collect();
            let typical = crate::cost::x84::median_in_place(&mut recent).unwrap_or(0.0);
            let n = self.options.rows * self.options.cols;
            let rms = rms_of_inliers(&c.vertex_distances(n), &c.vertex_inliers(n));
            if typical > 0.0 && rms > LOST_RESIDUAL_RATIO * typical {
                return Some(format!(
                    "residual {rms:.3e} is {:.1} times the recent median",
                    rms / typical
                ));
            }
        }
        None
    }

    /// The last good mesh `shape` placed rigidly on the frame with a wide basin
    /// ([`crate::fit::reinit::place_shape`]): the start of a re-initialised fit.
    pub(super) fn place_last_shape(
        &self,
        frame: &Frame,
        data: &DataIndex,
        shape: &[[f64; 3]],
        sheet: &Sheet,
    ) -> Vec<[f64; 3]> {
        // The wide-basin placement caps and stops in the grid's own spacing (its cells are what
        // must land on the data), not in the reference spacing of the fit's thresholds.
        let spacing = sheet
            .disc
            .row_step
            .max(sheet.disc.col_step)
            .max(sheet.spacing);
        let mut corr = self.correspondences(spacing);
        crate::fit::reinit::place_shape(
            shape,
            frame,
            data,
            &mut corr,
            self.options.weights.boundary,
            spacing,
        )
    }

    /// For a cloud with flagged boundary points (no camera, no observed depths): the flagged
    /// points that the starting mesh `x` places inside the sheet leave `data`'s boundary points
    /// for a hole's rim ([`crate::fit::inner_outline`]).
    pub(super) fn split_holes(
        &self,
        frame: &Frame,
        x: &[[f64; 3]],
        sheet: &Sheet,
        data: &mut DataIndex,
    ) {
        if !frame.flagged_boundary || frame.camera.is_some() || frame.observed.is_some() {
            return;
        }
        // The data spacing (2000 nearest-neighbour queries) only when some point seeds a rim.
        let mut spacing = None;
        let link = || {
            spacing = data.interior.spacing();
            spacing.map(|s| HOLE_REACH_SPACINGS * s)
        };
        let (rows, cols) = (self.options.rows, self.options.cols);
        let steps = [sheet.disc.row_step, sheet.disc.col_step];
        let split = crate::fit::inner_outline::split_inner_outline(
            x,
            rows,
            cols,
            steps,
            sheet.spacing,
            link,
            frame,
        );
        let (Some(outline), Some(spacing)) = (split, spacing) else {
            return;
        };
        data.boundary = PointIndex::new(outline.edge);
        data.hole = Some(Hole {
            rim: PointIndex::new(outline.rim),
            reach: HOLE_REACH_SPACINGS * spacing,
        });
    }

    pub(super) fn correspondences(&self, spacing: f64) -> Correspondences {
        Correspondences::new(
            self.inner.clone(),
            self.border.clone(),
            self.options.x84_floor * spacing,
        )
        .with_layout(self.options.rows, self.options.cols)
    }
}
