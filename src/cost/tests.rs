//! Tests of the cost terms: finite-difference Jacobians and null spaces.

use super::attraction::{Attraction, AttractionTerm};
use super::bending::{Bending, CurvatureReference};
use super::inextensibility::Inextensibility;
use super::temporal::Temporal;
use super::testing::{dense, max_jacobian_error};
use super::{Correspondences, DataIndex, Term};
use crate::frame::Frame;
use crate::grid::Grid;

fn wavy_grid(rows: usize, cols: usize) -> Grid {
    let mut g = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            let (u, v) = (c as f64 * 0.1, r as f64 * 0.1);
            g.positions[r * cols + c] = [u + 0.01 * v * v, v, 1.0 + 0.05 * (3.0 * u).sin() * v];
        }
    }
    g
}

fn setup(grid: &Grid) -> (Correspondences, DataIndex) {
    // Data: a dense plane patch below the grid, boundary: points around it.
    let mut interior = Vec::new();
    for i in 0..40 {
        for j in 0..40 {
            interior.push([
                i as f64 * 0.013 - 0.05,
                j as f64 * 0.011 - 0.05,
                0.97 + 0.001 * (i * j % 7) as f64,
            ]);
        }
    }
    let boundary: Vec<[f64; 3]> = (0..60).map(|k| [k as f64 * 0.01, -0.07, 1.02]).collect();
    let data = DataIndex::new(&Frame {
        flagged_boundary: false,
        noise: None,
        interior,
        boundary,
        camera: None,
        observed: None,
    });
    let corr = Correspondences::new(grid.inner_vertices(), grid.border_vertices(), 0.0);
    (corr, data)
}

fn terms(grid: &Grid) -> Vec<Box<dyn Term>> {
    let edges = grid.edges();
    let rest = edges
        .iter()
        .map(|&(a, b)| 0.9 * crate::grid::vec3::dist(grid.positions[a], grid.positions[b]))
        .collect();
    let mut previous = grid.positions.clone();
    for p in previous.iter_mut() {
        p[2] += 0.01;
    }
    vec![
        Box::new(AttractionTerm {
            kind: Attraction::Global,
            weight: 1.0,
            vertex_weights: Vec::new(),
            target_offsets: Vec::new(),
        }),
        Box::new(AttractionTerm {
            kind: Attraction::Boundary,
            weight: 1.5,
            vertex_weights: (0..grid.len()).map(|v| 0.5 + 0.1 * v as f64).collect(),
            target_offsets: Vec::new(),
        }),
        Box::new(Bending {
            rows: grid.rows,
            cols: grid.cols,
            weight: 1.0,
            metric: [1.3, 0.7, 1.1],
            reference: None,
        }),
        Box::new(Temporal {
            previous,
            weight: 0.7,
        }),
        Box::new(Inextensibility {
            edge_weights: (0..edges.len()).map(|e| 1.0 + 0.01 * e as f64).collect(),
            edges,
            rest,
            weight: 1.3,
        }),
    ]
}

#[test]
fn every_jacobian_matches_finite_differences() {
    let grid = wavy_grid(5, 6);
    let (mut corr, data) = setup(&grid);
    for term in terms(&grid) {
        let err = max_jacobian_error(term.as_ref(), &grid.positions, &mut corr, &data, 1e-6);
        assert!(
            err < 1e-6,
            "{}: Jacobian differs from finite differences by {err}",
            term.name()
        );
    }
}

#[test]
fn bending_is_zero_on_any_plane_and_not_on_a_curve() {
    let mut g = Grid::zeros(6, 7);
    for r in 0..6 {
        for c in 0..7 {
            // An affine (not axis-aligned) map of the grid: a plane.
            g.positions[r * 7 + c] = [
                0.3 * c as f64 + 0.1 * r as f64,
                -0.2 * c as f64 + 0.4 * r as f64,
                2.0 + 0.05 * c as f64,
            ];
        }
    }
    let (mut corr, data) = setup(&g);
    let bend = Bending {
        rows: 6,
        cols: 7,
        weight: 1.0,
        metric: [1.0, 2.0, 0.5],
        reference: None,
    };
    let r = dense(&bend, &g.positions, &mut corr, &data).residuals;
    assert!(r.iter().all(|v| v.abs() < 1e-12));
    let w = wavy_grid(6, 7);
    let r = dense(&bend, &w.positions, &mut corr, &data).residuals;
    assert!(r.iter().map(|v| v * v).sum::<f64>() > 1e-6);
}

#[test]
fn inextensibility_is_zero_under_rigid_motion() {
    let g = wavy_grid(5, 6);
    let edges = g.edges();
    let rest: Vec<f64> = edges
        .iter()
        .map(|&(a, b)| crate::grid::vec3::dist(g.positions[a], g.positions[b]))
        .collect();
    let term = Inextensibility {
        edges,
        rest,
        weight: 1.0,
        edge_weights: Vec::new(),
    };
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    let moved: Vec<[f64; 3]> = g
        .positions
        .iter()
        .map(|p| {
            [
                c * p[0] - s * p[2] + 0.5,
                p[1] - 0.2,
                s * p[0] + c * p[2] + 3.0,
            ]
        })
        .collect();
    let (mut corr, data) = setup(&g);
    let r = dense(&term, &moved, &mut corr, &data).residuals;
    assert!(
        r.iter().all(|v| v.abs() < 1e-12),
        "max {:?}",
        r.iter().cloned().fold(0.0f64, |m, v| m.max(v.abs()))
    );
    assert_eq!(
        r.len(),
        (5 - 1) * 6 + 5 * (6 - 1) + 2 * 4 * 5,
        "8-neighbourhood edges, each once"
    );
}

#[test]
fn data_terms_are_zero_on_the_data() {
    let g = wavy_grid(5, 6);
    // The data are the grid's own vertices: inner ones as surface points, border ones as boundary.
    let inner = g.inner_vertices();
    let border = g.border_vertices();
    let frame = Frame {
        flagged_boundary: false,
        noise: None,
        interior: inner.iter().map(|&v| g.positions[v]).collect(),
        boundary: border.iter().map(|&v| g.positions[v]).collect(),
        camera: None,
        observed: None,
    };
    let data = DataIndex::new(&frame);
    let mut corr = Correspondences::new(inner, border, 1e-9);
    for kind in [Attraction::Global, Attraction::Boundary] {
        let term = AttractionTerm {
            kind,
            weight: 1.0,
            vertex_weights: Vec::new(),
            target_offsets: Vec::new(),
        };
        let r = dense(&term, &g.positions, &mut corr, &data).residuals;
        assert!(!r.is_empty() && r.iter().all(|v| v.abs() < 1e-15));
    }
    assert_eq!(corr.global.inlier_share(), 1.0);
}

#[test]
fn x84_rejects_vertices_over_planted_outliers() {
    // A flat grid over flat data; three inner vertices pulled 5 cm off: they lose their match.
    let mut g = Grid::zeros(8, 9);
    let mut interior = Vec::new();
    for r in 0..8 {
        for c in 0..9 {
            g.positions[r * 9 + c] = [c as f64 * 0.01, r as f64 * 0.01, 1.0];
        }
    }
    for i in 0..90 {
        for j in 0..80 {
            interior.push([
                i as f64 * 0.001,
                j as f64 * 0.001,
                1.0 + 0.0005 * (((i * 7 + j * 3) % 5) as f64 - 2.0),
            ]);
        }
    }
    let planted = [g.index(2, 3), g.index(4, 4), g.index(5, 6)];
    for &v in &planted {
        g.positions[v][2] += 0.05;
    }
    let frame = Frame {
        flagged_boundary: false,
        noise: None,
        interior,
        boundary: vec![[0.0, 0.0, 1.0]],
        camera: None,
        observed: None,
    };
    let data = DataIndex::new(&frame);
    let mut corr = Correspondences::new(g.inner_vertices(), g.border_vertices(), 0.0);
    corr.refresh(&g.positions, &data);
    let inl = corr.vertex_inliers(g.len());
    for &v in &planted {
        assert!(!inl[v], "planted outlier vertex {v} kept");
    }
    let kept = g.inner_vertices().iter().filter(|&&v| inl[v]).count();
    assert_eq!(kept, g.inner_vertices().len() - planted.len());
}

/// An 8 x 10 grid on a cylinder of radius 0.3 whose axis runs along the grid's columns (bent
/// across columns, straight across rows), 0.05 between vertices.
fn cylinder_grid() -> Grid {
    let (rows, cols, h, radius) = (8, 10, 0.05, 0.3);
    let mut g = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            let t = (c as f64 - 4.5) * h / radius;
            g.positions[r * cols + c] = [
                radius * t.sin(),
                r as f64 * h,
                1.0 + radius * (1.0 - t.cos()),
            ];
        }
    }
    g
}

/// Bending's residuals at `x` with `occluded` flags (no data term involved).
fn bending_residuals(term: &Bending, x: &[[f64; 3]], occluded: Vec<bool>) -> Vec<f64> {
    let mut corr = Correspondences::new(Vec::new(), Vec::new(), 0.0);
    corr.occluded = occluded;
    let mut sink = super::testing::DenseSink {
        n: x.len(),
        ..Default::default()
    };
    term.evaluate(x, &corr, &mut sink);
    sink.residuals
}

#[test]
fn bending_carries_the_visible_curvature_under_an_occluder() {
    let g = cylinder_grid();
    let plain = Bending {
        rows: g.rows,
        cols: g.cols,
        weight: 1.0,
        metric: [1.0, 1.0, 1.0],
        reference: None,
    };
    let carried = Bending {
        reference: Some(std::sync::Arc::new(CurvatureReference::new(
            &g.positions,
            g.rows,
            g.cols,
        ))),
        ..plain.clone()
    };
    // A hand over the first three rows and columns.
    let corner: Vec<bool> = (0..g.len())
        .map(|i| i / g.cols < 3 && i % g.cols < 3)
        .collect();
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    // On the cylinder itself, the differences that touch the corner vanish once carried; the
    // plain ones do not (the rest are the same residuals, in the same order).
    let plain_at = bending_residuals(&plain, &g.positions, corner.clone());
    let carried_at = bending_residuals(&carried, &g.positions, corner.clone());
    assert_eq!(plain_at.len(), carried_at.len());
    let changed: Vec<usize> = (0..plain_at.len())
        .filter(|&i| plain_at[i] != carried_at[i])
        .collect();
    assert!(changed.iter().all(|&i| carried_at[i].abs() < 1e-12));
    let bent: f64 = changed.iter().map(|&i| plain_at[i] * plain_at[i]).sum();
    assert!(bent > 1e-5, "plain bending of the corner: {bent}");
    // The corner flattened onto its tangent plane at column 3 costs more than the bent one.
    let mut flat = g.positions.clone();
    for r in 0..3 {
        for c in 0..3 {
            let (p, q) = (g.positions[r * g.cols + 3], g.positions[r * g.cols + 4]);
            let d = (3 - c) as f64;
            flat[r * g.cols + c] = [0, 1, 2].map(|k| p[k] + d * (p[k] - q[k]));
        }
    }
    let carried_flat = bending_residuals(&carried, &flat, corner.clone());
    assert!(cost(&carried_flat) > cost(&carried_at) + 1e-5);
    // Without occluded vertices the reference changes nothing.
    let none = vec![false; g.len()];
    assert_eq!(
        bending_residuals(&carried, &flat, none.clone()),
        bending_residuals(&plain, &flat, none)
    );
}
