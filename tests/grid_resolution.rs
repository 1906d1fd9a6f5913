//! The same surface at any grid size: one generated frame fitted at 15x20 and at 64x64 with the
//! default options, the fine grid sampled bilinearly (in grid coordinates) at the coarse grid's
//! vertices, and the two agree within the sensor noise.

mod common;

use common::*;
use drape::fit::CaptureOptions;
use drape::grid::{vec3, Grid};
use drape::io::obj::read_grid;
use drape::io::sequence::ReadOptions;
use drape::synth::SynthKind;
use std::path::Path;

/// The sensor's depth noise at the sheet's distance (about 1 m): 1 mm standard deviation.
const SENSOR_NOISE: f64 = 0.001;

/// `g` at grid coordinates `(u, v)` in [0, 1]^2 (`u` along the columns, `v` along the rows),
/// bilinear in the cell that holds it.
fn sample(g: &Grid, u: f64, v: f64) -> [f64; 3] {
    let (x, y) = (u * (g.cols - 1) as f64, v * (g.rows - 1) as f64);
    let (c, r) = (
        (x.floor() as usize).min(g.cols - 2),
        (y.floor() as usize).min(g.rows - 2),
    );
    let (fx, fy) = (x - c as f64, y - r as f64);
    let lerp =
        |a: [f64; 3], b: [f64; 3], t: f64| vec3::add(vec3::scale(a, 1.0 - t), vec3::scale(b, t));
    lerp(
        lerp(g.at(r, c), g.at(r, c + 1), fx),
        lerp(g.at(r + 1, c), g.at(r + 1, c + 1), fx),
        fy,
    )
}

fn fit(seq: &Path, out: &Path, rows: usize, cols: usize) -> Grid {
    let options = CaptureOptions {
        rows,
        cols,
        ..CaptureOptions::default()
    };
    let report = capture_into(seq, out, ReadOptions::default(), options);
    assert_eq!(report.totals.fitted, 1);
    read_grid(&out.join("frames/000000.obj")).unwrap()
}

#[test]
fn coarse_and_fine_grids_fit_the_same_surface() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth_into(&seq, SynthKind::Bend, 1);
    let coarse = fit(&seq, &dir.path().join("coarse"), 15, 20);
    let fine = fit(&seq, &dir.path().join("fine"), 64, 64);
    let mut sum = 0.0;
    let mut worst = 0.0f64;
    for r in 0..coarse.rows {
        for c in 0..coarse.cols {
            let (u, v) = (
                c as f64 / (coarse.cols - 1) as f64,
                r as f64 / (coarse.rows - 1) as f64,
            );
            let d = vec3::dist(coarse.at(r, c), sample(&fine, u, v));
            sum += d * d;
            worst = worst.max(d);
        }
    }
    let rms = (sum / coarse.len() as f64).sqrt();
    eprintln!(
        "15x20 against 64x64 at the same grid coordinates: RMS {:.3} mm, largest {:.3} mm",
        rms * 1e3,
        worst * 1e3
    );
    assert!(
        rms < SENSOR_NOISE,
        "the two grids differ by {rms} m RMS (sensor noise {SENSOR_NOISE} m)"
    );
    assert!(
        worst < 3.0 * SENSOR_NOISE,
        "the two grids differ by up to {worst} m (3 x sensor noise {SENSOR_NOISE} m)"
    );
}

/// A dense grid reaches a curled edge: on a generated page curl, whose curled edge turns up to
/// 70 degrees from the sensor at frames 20-29, the 64x64 mesh's boundary targets move out by the
/// footprint's growth there (`cost::turned_edge`). Measured: frames 20-29 at 99.94 % mean
/// completeness and 99.47 % at the worst (99.22 and 98.46 % with the plain boundary term), RMS
/// 0.19 mm (0.19 before).
#[test]
fn a_dense_grid_reaches_a_curled_edge() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth_into(&seq, SynthKind::Curl, 30);
    let options = CaptureOptions {
        rows: 64,
        cols: 64,
        ..CaptureOptions::default()
    };
    let out = dir.path().join("out");
    let report = capture_into(&seq, &out, ReadOptions::default(), options);
    assert_eq!(report.totals.fitted, 30);
    // The rule acts where the edge has turned, and only there (the report says where).
    let moved: Vec<usize> = report
        .frames
        .iter()
        .map(|f| f.turned_edge_vertices)
        .collect();
    assert!(moved[..15].iter().all(|&n| n == 0), "{moved:?}");
    assert!(moved[20..30].iter().all(|&n| n > 0), "{moved:?}");
    let scores = score(&seq, &out);
    let tight = &scores.frames[20..30];
    let completeness: Vec<f64> = tight.iter().map(|f| f.completeness.unwrap()).collect();
    let mean = completeness.iter().sum::<f64>() / completeness.len() as f64;
    let worst = completeness.iter().copied().fold(1.0, f64::min);
    let rms = tight.iter().map(|f| f.rms.unwrap()).sum::<f64>() / tight.len() as f64;
    eprintln!(
        "frames 20-29: completeness {:.2} % mean, {:.2} % worst; RMS {:.3} mm",
        100.0 * mean,
        100.0 * worst,
        rms * 1e3
    );
    assert!(mean >= 0.997, "mean completeness {mean} (at least 99.7 %)");
    assert!(
        worst >= 0.992,
        "worst completeness {worst} (at least 99.2 %)"
    );
    assert!(rms < 0.3e-3, "RMS {rms} m (under 0.3 mm)");
}
