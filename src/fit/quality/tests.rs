//! The quality figures on a generated frame with known sensor noise: the fast distance query
//! against a scan of every triangle, the RMS against the noise, and coverage of a shrunk mesh.

use super::*;
use crate::fit::problem::StageTimes;
use crate::fit::{CaptureOptions, FitQuality, Tracker};
use crate::synth::{self, SynthKind, SynthOptions};

/// The first `frames` frames of the generated `flat` sequence (full resolution, default sensor
/// noise), as the cloud layout reads them, fitted by the tracker; returns the last frame's data,
/// mesh, quality, rest lengths and spacing.
fn fitted(frames: usize) -> (Frame, Grid, FitQuality, Vec<(usize, usize)>, Vec<f64>, f64) {
    let opts = SynthOptions {
        frames,
        ..SynthOptions::default()
    };
    let seq = synth::generate(SynthKind::Flat, &opts).unwrap();
    let mut tracker = Tracker::new(CaptureOptions::default()).unwrap();
    let mut last = None;
    for f in &seq.frames {
        let mut frame = Frame::default();
        for (p, &b) in f.points.iter().zip(&f.boundary) {
            if b {
                frame.boundary.push(*p);
            } else {
                frame.interior.push(*p);
            }
        }
        let r = tracker.track(f.index, "flat", &frame, StageTimes::default());
        let q = r
            .summary
            .fit_quality
            .expect("a fitted frame has fit_quality");
        last = Some((frame, r.grid.unwrap(), q));
    }
    let (frame, grid, q) = last.unwrap();
    let (edges, rest) = tracker.rest_lengths().unwrap();
    let size = tracker.developed_size().unwrap();
    let spacing = 0.5 * (size[0] / (grid.cols - 1) as f64 + size[1] / (grid.rows - 1) as f64);
    (frame, grid, q, edges.to_vec(), rest.to_vec(), spacing)
}

#[test]
fn fast_distances_match_a_scan_of_every_triangle() {
    let (frame, grid, q, edges, rest, spacing) = fitted(2);
    let points: Vec<[f64; 3]> = frame.all_points().copied().collect();
    let index = SurfaceDistance::new(&grid);
    let fast: Vec<f64> = points.iter().map(|&p| index.distance(p)).collect();
    let brute = distances_brute_force(&grid, &points);
    let differ = fast
        .iter()
        .zip(&brute)
        .filter(|(a, b)| (*a - *b).abs() > 1e-12)
        .count();
    let a = quality_from_distances(&grid, &fast, &edges, &rest, spacing);
    let b = quality_from_distances(&grid, &brute, &edges, &rest, spacing);
    let sampled = measure_sampled(&grid, &frame, &edges, &rest, spacing, usize::MAX);
    eprintln!(
        "{} points, {differ} distances differ; rms {:.6} mm fast, {:.6} mm brute force",
        points.len(),
        1e3 * a.data_to_mesh_rms,
        1e3 * b.data_to_mesh_rms
    );
    assert_eq!(a, sampled, "measure gives the same figures");
    assert!(q.data_to_mesh_rms > 0.0);
    for (x, y) in [
        (a.data_to_mesh_rms, b.data_to_mesh_rms),
        (a.data_to_mesh_p95, b.data_to_mesh_p95),
        (a.data_coverage, b.data_coverage),
    ] {
        assert!((x - y).abs() <= 0.01 * y, "fast {x} vs brute force {y}");
    }
    // The fast query never reports a distance shorter than the true one.
    assert!(fast.iter().zip(&brute).all(|(f, b)| *f >= b - 1e-12));
}

#[test]
fn data_to_mesh_rms_is_the_sensor_noise() {
    let (_, grid, q, ..) = fitted(3);
    // Depth noise 1 mm at 1 m growing with the square of the depth, then quantised to 1 mm
    // (uniform, variance 1/12 mm^2); the flat sheet faces the sensor, so a depth error is
    // nearly a distance to the surface.
    let z = grid.positions.iter().map(|p| p[2]).sum::<f64>() / grid.len() as f64;
    let sigma_depth = 1e-3 * z * z;
    let noise = (sigma_depth * sigma_depth + 1e-6 / 12.0).sqrt();
    eprintln!(
        "data_to_mesh_rms {:.3} mm, p95 {:.3} mm, coverage {:.3}, noise {:.3} mm at z {z:.3} m",
        1e3 * q.data_to_mesh_rms,
        1e3 * q.data_to_mesh_p95,
        q.data_coverage,
        1e3 * noise
    );
    assert!(
        (q.data_to_mesh_rms - noise).abs() < 0.5 * noise,
        "rms {} vs noise {noise}",
        q.data_to_mesh_rms
    );
    assert!(q.data_to_mesh_p95 > q.data_to_mesh_rms);
    assert!(q.data_coverage > 0.95, "coverage {}", q.data_coverage);
    assert!(
        q.stretch_mean_abs < 0.02 && q.stretch_max_abs < 0.1,
        "{q:?}"
    );
    assert!((q.distance - z).abs() < 0.05, "distance {}", q.distance);
}

#[test]
fn coverage_drops_when_the_mesh_is_shrunk() {
    let (frame, mut grid, q, edges, rest, spacing) = fitted(2);
    let n = grid.len() as f64;
    let centroid = grid
        .positions
        .iter()
        .fold([0.0; 3], |a, p| vec3::add(a, vec3::scale(*p, 1.0 / n)));
    for p in grid.positions.iter_mut() {
        *p = vec3::add(centroid, vec3::scale(vec3::sub(*p, centroid), 0.9));
    }
    let shrunk = measure(&grid, &frame, &edges, &rest, spacing);
    eprintln!(
        "coverage {:.3} fitted, {:.3} shrunk by 10%; stretch {:.3}",
        q.data_coverage, shrunk.data_coverage, shrunk.stretch_mean_abs
    );
    assert!(q.data_coverage > 0.9, "fitted coverage {}", q.data_coverage);
    assert!(
        shrunk.data_coverage < 0.9,
        "shrunk {}",
        shrunk.data_coverage
    );
    assert!((shrunk.stretch_mean_abs - 0.1).abs() < 0.02);
    assert!((shrunk.mesh_size[0] - 0.9 * q.mesh_size[0]).abs() < 1e-3);
}

#[test]
fn figures_on_exact_data() {
    // A flat 5x6 grid of unit cells, data on the surface and one point 1 unit above a cell.
    let mut grid = Grid::zeros(5, 6);
    for r in 0..5 {
        for c in 0..6 {
            grid.positions[r * 6 + c] = [c as f64, r as f64, 0.0];
        }
    }
    let mut frame = Frame::default();
    for i in 0..40 {
        frame.interior.push([
            0.5 + (i % 8) as f64 * 0.6,
            0.5 + (i / 8) as f64 * 0.7,
            1e-4 * (i % 3) as f64,
        ]);
    }
    frame.boundary.push([2.5, 2.5, 1.0]);
    let edges = grid.edges();
    let rest = crate::fit::init::regular_rest_lengths(&grid, [5.0, 4.0]);
    let q = measure(&grid, &frame, &edges, &rest, 1.0);
    assert_eq!(
        q.inlier_points, 40,
        "the point off the sheet is not an inlier"
    );
    let expected = ((0..40)
        .map(|i| (1e-4 * (i % 3) as f64).powi(2))
        .sum::<f64>()
        / 40.0)
        .sqrt();
    assert!((q.data_to_mesh_rms - expected).abs() < 1e-12);
    assert!((q.data_to_mesh_p95 - 2e-4).abs() < 1e-12);
    assert!((q.data_coverage - 40.0 / 41.0).abs() < 1e-12);
    assert!(q.stretch_mean_abs < 1e-12 && q.stretch_max_abs < 1e-12);
    assert_eq!(q.mesh_size, [5.0, 4.0]);
}

#[test]
fn a_sample_of_the_points_gives_the_figures_of_all() {
    let (frame, grid, q, edges, rest, spacing) = fitted(2);
    assert!(
        frame.len() > 4 * QUALITY_MAX_POINTS,
        "{} points",
        frame.len()
    );
    let all = measure_sampled(&grid, &frame, &edges, &rest, spacing, usize::MAX);
    eprintln!(
        "{} points: rms {:.4} mm all, {:.4} mm sampled; coverage {:.4} / {:.4}",
        frame.len(),
        1e3 * all.data_to_mesh_rms,
        1e3 * q.data_to_mesh_rms,
        all.data_coverage,
        q.data_coverage
    );
    assert!((q.data_to_mesh_rms - all.data_to_mesh_rms).abs() < 0.03 * all.data_to_mesh_rms);
    assert!((q.data_to_mesh_p95 - all.data_to_mesh_p95).abs() < 0.05 * all.data_to_mesh_p95);
    assert!((q.data_coverage - all.data_coverage).abs() < 0.01);
}

/// A `rows x cols` grid rolled along its columns round a cylinder of radius `radius` through
/// `arc` degrees, its middle facing the sensor 1 m away (axis along y), then turned by `tilt`
/// degrees about that axis.
fn rolled(rows: usize, cols: usize, radius: f64, arc: f64, tilt: f64) -> Grid {
    let mut positions = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            let a = (arc * (c as f64 / (cols - 1) as f64 - 0.5) + tilt).to_radians();
            let y = 0.2 * (r as f64 / (rows - 1) as f64 - 0.5);
            positions.push([radius * a.sin(), y, 1.0 - radius * a.cos()]);
        }
    }
    Grid {
        rows,
        cols,
        positions,
    }
}

#[test]
fn ends_turned_away_only_when_both_ends_are_seen_edge_on() {
    // A roll of 200 degrees: both ends 100 degrees round from the sensor.
    assert!(ends_turned_away(&rolled(15, 20, 0.09, 200.0, 0.0)));
    // Turned by 8 degrees about its axis, the ends at 92 and 108 degrees; by 35, one end
    // comes round to 65 degrees and the sheet's place is seen there.
    assert!(ends_turned_away(&rolled(15, 20, 0.09, 200.0, 8.0)));
    assert!(!ends_turned_away(&rolled(15, 20, 0.09, 200.0, 35.0)));
    // 120 degrees (the generated roll's first frame): ends at 60 degrees.
    assert!(!ends_turned_away(&rolled(15, 20, 0.15, 120.0, 0.0)));
    // Flat; a single row has no normal across it.
    assert!(!ends_turned_away(&rolled(15, 20, 1e3, 0.02, 0.0)));
    let mut one = rolled(2, 20, 0.09, 200.0, 0.0);
    one.rows = 1;
    one.positions.truncate(20);
    assert!(!ends_turned_away(&one));
    // Rolled along its rows instead (the grid transposed): the end rows.
    let g = rolled(20, 15, 0.09, 200.0, 0.0);
    let t = Grid {
        rows: 15,
        cols: 20,
        positions: (0..15 * 20)
            .map(|i| g.positions[(i % 20) * 15 + i / 20])
            .collect(),
    };
    assert!(ends_turned_away(&t));
}
