//! Tests of the appearance term ([`super::appearance`]).

use super::appearance::*;
use crate::cost::testing::DenseSink;
use crate::cost::{Correspondences, DataIndex, ResidualSink, Term};
use crate::io::color::ColorFrame;
use crate::io::color::ColorImage;
use crate::io::intrinsics::Intrinsics;
use crate::solver::normal::{NormalEquations, NormalSink};
use crate::solver::pattern::Pattern;

/// A textured plane at depth 1 m seen by a 160x120 camera: luminance a smooth pattern of
/// pixel coordinates, depth 1 m everywhere.
fn frame() -> ColorFrame {
    let (w, h) = (160, 120);
    let mut rgb = Vec::with_capacity(3 * w * h);
    for v in 0..h {
        for u in 0..w {
            let l = 128.0 + 60.0 * (u as f64 * 0.31).sin() * (v as f64 * 0.23).cos();
            rgb.extend_from_slice(&[l as u8; 3]);
        }
    }
    ColorFrame {
        image: ColorImage {
            width: w,
            height: h,
            rgb,
        },
        depth: vec![1.0; w * h],
        intrinsics: Intrinsics {
            width: w,
            height: h,
            fx: 131.25,
            fy: 131.25,
            cx: 79.5,
            cy: 59.5,
        },
    }
}

fn plane(rows: usize, cols: usize, shift: [f64; 2]) -> Vec<[f64; 3]> {
    let mut x = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            x.push([
                -0.2 + 0.4 * c as f64 / (cols - 1) as f64 + shift[0],
                -0.15 + 0.3 * r as f64 / (rows - 1) as f64 + shift[1],
                1.0,
            ]);
        }
    }
    x
}

fn options() -> AppearanceOptions {
    AppearanceOptions {
        weight: 1.0,
        sample_spacing: 2.0,
        ..AppearanceOptions::default()
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let f = frame();
    let x0 = plane(5, 6, [0.0, 0.0]);
    let reference = AppearanceReference::new(&x0, 5, 6, &f, &options()).unwrap();
    assert!(reference.samples.len() > 200, "{}", reference.samples.len());
    // Away from the reference, with a little bend so that z varies.
    let mut x = plane(5, 6, [0.004, -0.003]);
    for (i, p) in x.iter_mut().enumerate() {
        p[2] += 0.01 * ((i * 7) % 5) as f64;
    }
    let term = Appearance::new(&reference, &x, &f, &options()).unwrap();
    let data = DataIndex::new(&crate::Frame {
        flagged_boundary: false,
        noise: None,
        interior: vec![[0.0, 0.0, 1.0]; 4],
        boundary: vec![[0.0, 0.0, 1.0]; 4],
        camera: None,
        observed: None,
    });
    let mut corr = Correspondences::new(vec![], vec![], 0.0);
    // Finite differences cross pixel boundaries of the bilinear interpolant, where its
    // gradient jumps; a small step makes that rare, and the tolerance allows it.
    let h = 1e-7;
    let base = crate::cost::testing::dense(&term, &x, &mut corr, &data);
    let (mut worst, mut largest) = (0.0f64, 0.0f64);
    let mut wrong = 0;
    for v in 0..x.len() {
        for d in 0..3 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[v][d] += h;
            xm[v][d] -= h;
            let rp = crate::cost::testing::dense(&term, &xp, &mut corr, &data).residuals;
            let rm = crate::cost::testing::dense(&term, &xm, &mut corr, &data).residuals;
            for i in 0..rp.len() {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let e = (fd - base.jacobian[i][3 * v + d]).abs();
                largest = largest.max(base.jacobian[i][3 * v + d].abs());
                if e > 1e-6 {
                    wrong += 1;
                }
                worst = worst.max(e);
            }
        }
    }
    assert!(largest > 1e-3, "the term has a gradient: {largest}");
    let total = base.residuals.len() * 3 * x.len();
    assert!(
        wrong * 1000 < total,
        "{wrong} of {total} entries off; worst {worst}"
    );
}

/// A sink that hands every residual of a batch to [`NormalSink::scalar_at_point`] one by
/// one (the trait's default), to compare with the normal sink's own batched sum.
struct OneByOne<'a>(NormalSink<'a>);

impl ResidualSink for OneByOne<'_> {
    fn linear(&mut self, w: f64, v: &[usize], c: &[f64], r: [f64; 3]) {
        self.0.linear(w, v, c, r)
    }
    fn scalar(&mut self, w: f64, v: [usize; 2], g: [[f64; 3]; 2], r: f64) {
        self.0.scalar(w, v, g, r)
    }
    fn scalar_at_point(&mut self, w: f64, v: &[usize], c: &[f64], g: [f64; 3], r: f64) {
        self.0.scalar_at_point(w, v, c, g, r)
    }
}

#[test]
fn batched_normal_equations_match_one_residual_at_a_time() {
    let f = frame();
    let x0 = plane(5, 6, [0.0, 0.0]);
    let reference = AppearanceReference::new(&x0, 5, 6, &f, &options()).unwrap();
    let x = plane(5, 6, [0.003, 0.002]);
    let term = Appearance::new(&reference, &x, &f, &options()).unwrap();
    let pattern = Pattern::new(5, 6);
    let corr = Correspondences::new(vec![], vec![], 0.0);
    let mut batched = NormalEquations::new(&pattern);
    term.evaluate(
        &x,
        &corr,
        &mut NormalSink {
            pattern: &pattern,
            normal: &mut batched,
        },
    );
    let mut single = NormalEquations::new(&pattern);
    term.evaluate(
        &x,
        &corr,
        &mut OneByOne(NormalSink {
            pattern: &pattern,
            normal: &mut single,
        }),
    );
    let largest = single.h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(largest > 0.0);
    for (a, b) in batched.h.iter().zip(&single.h) {
        assert!((a - b).abs() <= 1e-12 * largest, "{a} against {b}");
    }
    for (a, b) in batched.g.iter().zip(&single.g) {
        assert!(
            (a - b).abs() <= 1e-12 * largest.sqrt().max(1.0),
            "{a} against {b}"
        );
    }
    assert!((batched.cost - single.cost).abs() <= 1e-12 * single.cost);
}

#[test]
fn zero_at_the_reference_and_robust_to_gain_and_offset() {
    let f = frame();
    let x = plane(5, 6, [0.0, 0.0]);
    let reference = AppearanceReference::new(&x, 5, 6, &f, &options()).unwrap();
    let mut brighter = f.clone();
    for b in brighter.image.rgb.iter_mut() {
        *b = (0.8 * *b as f64 + 30.0).round() as u8;
    }
    let term = Appearance::new(&reference, &x, &brighter, &options()).unwrap();
    let (g, o) = term.exposure();
    assert!(
        (g - 1.25).abs() < 0.02 && (o + 37.5).abs() < 2.0,
        "gain {g} offset {o}"
    );
    let mut sink = DenseSink {
        n: x.len(),
        ..Default::default()
    };
    let corr = Correspondences::new(vec![], vec![], 0.0);
    term.evaluate(&x, &corr, &mut sink);
    let rms =
        (sink.residuals.iter().map(|r| r * r).sum::<f64>() / sink.residuals.len() as f64).sqrt();
    // Rounding to 8 bits after the exposure change: well under a pixel (1 px = 7.6 mm).
    assert!(rms < 0.2e-3, "rms residual {rms}");
}

#[test]
fn keyframes_sample_anew_only_the_cells_the_reference_no_longer_explains() {
    let f = frame();
    let x = plane(5, 6, [0.0, 0.0]);
    let opts = options();
    let mut reference = AppearanceReference::new(&x, 5, 6, &f, &opts).unwrap();
    let before = reference.clone();
    // Nothing changed: every cell is still explained, nothing is sampled anew.
    assert_eq!(reference.refresh(&x, 5, 6, &f, &opts), 0);
    assert_eq!(reference, before);
    // A hand over the sheet's left column of cells (pixels u < 64): hidden, so stale, but
    // the frame gives no sample there either (the hand is not sampled): nothing changes.
    let mut hand = f.clone();
    for v in 0..hand.image.height {
        for u in 0..64 {
            hand.depth[v * hand.image.width + u] = 0.5;
        }
    }
    assert_eq!(reference.refresh(&x, 5, 6, &hand, &opts), 0);
    assert_eq!(reference, before);
    // The print changed over the same column (a stain), under a new exposure: those cells
    // are sampled anew, brought to the reference's exposure; the others keep their samples.
    let mut stained = f.clone();
    for v in 0..stained.image.height {
        for u in 0..stained.image.width {
            let p = 3 * (v * stained.image.width + u);
            let l = if u < 64 {
                128.0 + 60.0 * (u as f64 * 0.53).cos() * (v as f64 * 0.41).sin()
            } else {
                stained.image.rgb[p] as f64
            };
            let l = (0.9 * l + 10.0).round() as u8;
            stained.image.rgb[p..p + 3].copy_from_slice(&[l; 3]);
        }
    }
    let outliers = Appearance::new(&reference, &x, &stained, &opts).unwrap();
    let cells = reference.refresh(&x, 5, 6, &stained, &opts);
    assert!(cells > 0, "no cell sampled anew");
    let left = |s: &Sample| s.vertices[0] % 6 == 0;
    let kept: Vec<&Sample> = before.samples.iter().filter(|s| !left(s)).collect();
    let now: Vec<&Sample> = reference.samples.iter().filter(|s| !left(s)).collect();
    assert_eq!(kept, now, "cells away from the stain keep their samples");
    assert_ne!(
        before
            .samples
            .iter()
            .filter(|s| left(s))
            .collect::<Vec<_>>(),
        reference
            .samples
            .iter()
            .filter(|s| left(s))
            .collect::<Vec<_>>()
    );
    // The refreshed reference explains the stained frame: more samples are active and the
    // residuals are back at the rounding level.
    let term = Appearance::new(&reference, &x, &stained, &opts).unwrap();
    assert!(term.active_samples() > outliers.active_samples());
    let mut sink = DenseSink {
        n: x.len(),
        ..Default::default()
    };
    term.evaluate(&x, &Correspondences::new(vec![], vec![], 0.0), &mut sink);
    let rms =
        (sink.residuals.iter().map(|r| r * r).sum::<f64>() / sink.residuals.len() as f64).sqrt();
    assert!(rms < 0.3e-3, "rms residual {rms}");
}

#[test]
fn no_sample_without_texture_and_occluders_are_dropped() {
    let mut f = frame();
    let x = plane(5, 6, [0.0, 0.0]);
    let flat = ColorFrame {
        image: ColorImage {
            rgb: vec![100; f.image.rgb.len()],
            ..f.image.clone()
        },
        ..f.clone()
    };
    assert!(AppearanceReference::new(&x, 5, 6, &flat, &options()).is_none());
    let reference = AppearanceReference::new(&x, 5, 6, &f, &options()).unwrap();
    let all = Appearance::new(&reference, &x, &f, &options()).unwrap();
    // A hand in front of the left half: 0.5 m from the camera.
    for v in 0..f.image.height {
        for u in 0..80 {
            f.depth[v * f.image.width + u] = 0.5;
        }
    }
    let hidden = Appearance::new(&reference, &x, &f, &options()).unwrap();
    let share = hidden.active_samples() as f64 / all.active_samples() as f64;
    assert!((0.4..0.6).contains(&share), "{share} of the samples kept");
}
