//! One frame's least-squares problem: the cost's terms, the frame's indexed data and the
//! correspondences, with time spent per stage.

use crate::cost::attraction::{Attraction, AttractionTerm};
use crate::cost::bending::Bending;
use crate::cost::inextensibility::Inextensibility;
use crate::cost::scale::Discretisation;
use crate::cost::temporal::Temporal;
use crate::cost::{Correspondences, Cost, CostSink, DataIndex, Term, Weights};
use crate::solver::lm::Problem;
use crate::solver::normal::{NormalEquations, NormalSink};
use crate::solver::pattern::Pattern;
use std::time::Instant;

/// Seconds spent per stage while fitting one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    /// Reading and decoding the frame's files.
    pub read: f64,
    /// Segmenting the surface and finding its boundary points.
    pub boundary: f64,
    /// Building k-d trees and querying closest points.
    pub closest_points: f64,
    /// Evaluating residuals and assembling the normal equations.
    pub assembly: f64,
    /// Numeric Cholesky factorization and solves.
    pub factorization: f64,
    /// Writing outputs.
    pub write: f64,
    /// Whole frame, end to end.
    pub total: f64,
}

/// The cost terms of one frame on the grid and sheet of `disc`: `previous` enables the temporal
/// term, `rest` the inextensibility term (rest length per edge of `grid.edges()`). Each term is
/// weighted as a quadrature of its continuous energy ([`crate::cost::scale`]), so `weights`
/// mean the same at every grid size.
pub fn build_cost(
    disc: &Discretisation,
    weights: &Weights,
    previous: Option<&[[f64; 3]]>,
    edges_and_rest: Option<(&[(usize, usize)], &[f64])>,
) -> Cost {
    let area = disc.area_weight();
    let mut terms: Vec<Box<dyn Term>> = vec![
        Box::new(AttractionTerm {
            kind: Attraction::Global,
            weight: area,
            vertex_weights: Vec::new(),
        }),
        Box::new(AttractionTerm {
            kind: Attraction::Boundary,
            weight: weights.boundary,
            vertex_weights: disc.border_weights(),
        }),
        Box::new(Bending {
            rows: disc.rows,
            cols: disc.cols,
            weight: weights.bending,
            metric: disc.bending_weights(),
        }),
    ];
    if let Some(prev) = previous {
        terms.push(Box::new(Temporal {
            previous: prev.to_vec(),
            weight: weights.temporal * area,
        }));
    }
    if let Some((edges, rest)) = edges_and_rest {
        terms.push(Box::new(Inextensibility {
            edges: edges.to_vec(),
            rest: rest.to_vec(),
            weight: weights.inextensibility,
            edge_weights: disc.edge_weights(edges, rest),
        }));
    }
    Cost { terms }
}

/// A frame's problem for the LM solver.
pub struct FrameProblem<'a> {
    /// The weighted terms.
    pub cost: Cost,
    /// The frame's data.
    pub data: &'a DataIndex,
    /// Correspondences at the last evaluation point.
    pub correspondences: Correspondences,
    /// The pattern the normal equations follow.
    pub pattern: &'a Pattern,
    /// Per-term costs at the last evaluation point, in `cost.terms` order.
    pub per_term: Vec<f64>,
    /// Time in closest points so far.
    pub closest_seconds: f64,
    /// Time in assembly so far.
    pub assembly_seconds: f64,
}

impl<'a> FrameProblem<'a> {
    /// A problem over `data` with correspondences for the given vertex lists.
    pub fn new(
        cost: Cost,
        data: &'a DataIndex,
        correspondences: Correspondences,
        pattern: &'a Pattern,
    ) -> Self {
        FrameProblem {
            cost,
            data,
            correspondences,
            pattern,
            per_term: Vec::new(),
            closest_seconds: 0.0,
            assembly_seconds: 0.0,
        }
    }

    /// Named per-term costs at the last evaluation point.
    pub fn named_costs(&self) -> Vec<(String, f64)> {
        self.cost
            .names()
            .into_iter()
            .map(String::from)
            .zip(self.per_term.iter().copied())
            .collect()
    }
}

impl Problem for FrameProblem<'_> {
    fn evaluate(&mut self, x: &[[f64; 3]], normal: Option<&mut NormalEquations>) -> f64 {
        let t = Instant::now();
        self.correspondences.refresh(x, self.data);
        self.closest_seconds += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let cost = match normal {
            Some(normal) => {
                let mut sink = NormalSink {
                    pattern: self.pattern,
                    normal,
                };
                self.cost
                    .evaluate_into(x, &self.correspondences, &mut sink, &mut self.per_term);
                sink.normal.cost
            }
            None => {
                let mut sink = CostSink::default();
                self.cost
                    .evaluate_into(x, &self.correspondences, &mut sink, &mut self.per_term);
                sink.cost
            }
        };
        self.assembly_seconds += t.elapsed().as_secs_f64();
        cost
    }
}
