//! One frame's least-squares problem: the cost's terms, the frame's indexed data and the
//! correspondences, with time spent per stage.

use super::term_costs::TermCosts;
use crate::cost::attraction::{Attraction, AttractionTerm};
use crate::cost::bending::Bending;
use crate::cost::inextensibility::Inextensibility;
use crate::cost::scale::Discretisation;
use crate::cost::temporal::Temporal;
use crate::cost::{Correspondences, Cost, CostSink, DataIndex, Term, Weights};
use crate::solver::lm::Problem;
use crate::solver::normal::{GradientSink, NormalEquations, NormalSink};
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
    /// Measuring the fit quality (data-to-mesh distances, `fit::quality`).
    #[serde(default)]
    pub quality: f64,
    /// Preparing the appearance term (smoothing the colour image, exposure, visibility).
    #[serde(default)]
    pub appearance: f64,
    /// Whole frame, end to end.
    pub total: f64,
}

/// The cost terms of one frame on the grid and sheet of `disc`: `previous` enables the temporal
/// term, `rest` the inextensibility term (rest length per edge of `grid.edges()`). Each term is
/// weighted as a quadrature of its continuous energy (`crate::cost::scale`), so `weights`
/// mean the same at every grid size.
pub(crate) fn build_cost(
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
            target_offsets: Vec::new(),
        }),
        Box::new(AttractionTerm {
            kind: Attraction::Boundary,
            weight: weights.boundary,
            vertex_weights: disc.border_weights(),
            target_offsets: Vec::new(),
        }),
        Box::new(bending_term(disc, weights)),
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

/// The bending term of [`build_cost`]: the plain energy, without a curvature reference.
pub(crate) fn bending_term(disc: &Discretisation, weights: &Weights) -> Bending {
    Bending {
        rows: disc.rows,
        cols: disc.cols,
        weight: weights.bending,
        metric: disc.bending_weights(),
        reference: None,
    }
}

/// A frame's problem for the LM solver.
pub(crate) struct FrameProblem<'a> {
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
    /// Second buffer of the parallel assembly (see [`assemble_in_parallel`]).
    spare: Option<NormalEquations>,
    /// Whether `spare.h` holds the parallel assembly's second term's part of `H`, constant
    /// ([`Term::constant_hessian`]) and written at the first evaluation.
    fixed_hessian: bool,
}

/// Grids with at least this many vertices assemble the normal equations on two threads.
pub(crate) const PARALLEL_ASSEMBLY_VERTICES: usize = 2048;

/// Assembles the normal equations with the bending term (the largest) on one thread and the
/// other terms on another, each into its own buffer, then sums the buffers. Fills `per_term`
/// in term order, as [`Cost::evaluate_into`] does. Bending's part of `H` is the same at every
/// evaluation ([`Term::constant_hessian`]): `spare.h` keeps the one written at the first (then
/// `fixed` is set), and later the bending thread sums only its cost and gradient, the same
/// sums as before, so the normal equations are the same bit for bit.
#[allow(clippy::too_many_arguments)]
fn assemble_in_parallel(
    cost: &Cost,
    x: &[[f64; 3]],
    correspondences: &Correspondences,
    pattern: &Pattern,
    normal: &mut NormalEquations,
    spare: &mut NormalEquations,
    fixed: &mut bool,
    per_term: &mut Vec<f64>,
) {
    use rayon::prelude::*;
    let split = cost
        .terms
        .iter()
        .position(|t| t.name() == "bending")
        .unwrap_or(0);
    // Each term's cost is summed from zero, as `Cost::evaluate_into` does; the buffers' costs
    // are set from the per-term costs at the end.
    let run = |k: usize, normal: &mut NormalEquations| {
        normal.cost = 0.0;
        cost.terms[k].evaluate(x, correspondences, &mut NormalSink { pattern, normal });
        normal.cost
    };
    let reuse = *fixed;
    *fixed = cost.terms[split].constant_hessian();
    let (others, alone) = rayon::join(
        || {
            (0..cost.terms.len())
                .filter(|&k| k != split)
                .map(|k| (k, run(k, normal)))
                .collect::<Vec<_>>()
        },
        || {
            if reuse {
                spare.g.fill(0.0);
                spare.cost = 0.0;
                let sink = &mut GradientSink {
                    pattern,
                    normal: spare,
                };
                cost.terms[split].evaluate(x, correspondences, sink);
                spare.cost
            } else {
                spare.clear();
                run(split, spare)
            }
        },
    );
    per_term.clear();
    per_term.resize(cost.terms.len(), 0.0);
    per_term[split] = alone;
    for (k, c) in others {
        per_term[k] = c;
    }
    normal
        .h
        .par_chunks_mut(1 << 16)
        .zip(spare.h.par_chunks(1 << 16))
        .for_each(|(a, b)| a.iter_mut().zip(b).for_each(|(a, b)| *a += b));
    normal.g.iter_mut().zip(&spare.g).for_each(|(a, b)| *a += b);
    normal.cost = per_term.iter().sum();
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
            spare: None,
            fixed_hessian: false,
        }
    }

    /// The cost per term at the last evaluation point.
    pub fn term_costs(&self) -> TermCosts {
        TermCosts::from_named(self.cost.names(), self.per_term.iter().copied())
            .expect("every term of the cost has a field in TermCosts (test in fit::term_costs)")
    }
}

impl Problem for FrameProblem<'_> {
    fn evaluate(&mut self, x: &[[f64; 3]], normal: Option<&mut NormalEquations>) -> f64 {
        let t = Instant::now();
        self.correspondences.refresh(x, self.data);
        self.closest_seconds += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let cost = match normal {
            Some(normal) if self.pattern.rows * self.pattern.cols >= PARALLEL_ASSEMBLY_VERTICES => {
                let pattern = self.pattern;
                let spare = self
                    .spare
                    .get_or_insert_with(|| NormalEquations::new(pattern));
                assemble_in_parallel(
                    &self.cost,
                    x,
                    &self.correspondences,
                    pattern,
                    normal,
                    spare,
                    &mut self.fixed_hessian,
                    &mut self.per_term,
                );
                normal.cost
            }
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
