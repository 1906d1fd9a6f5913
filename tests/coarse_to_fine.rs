//! Coarse-to-fine fitting (`drape::fit::coarse`) finds the same surface as the plain fine fit:
//! a generated `bend` sequence fitted at 64x64 both ways. On every frame each vertex of one lies
//! within a fraction of the sensor noise of the other's surface, and the two agree vertex by
//! vertex within the sensor noise plus half of it along the surface (the first frame, fitted on
//! the grid alone either way, identical): two fits of the same data slide apart along the
//! sheet by about what each drifts from the true material points (measured: 0.04-0.16 mm RMS to
//! the other's surface; 0.14-1.07 mm RMS vertex by vertex, while each fit is 0.35-1.02 mm RMS
//! from the true points on frames 2 and 3). Both are as close to the true surface, and as
//! registered.

mod common;

use common::*;
use drape::fit::coarse::CoarseToFine;
use drape::fit::quality::SurfaceDistance;
use drape::fit::CaptureOptions;
use drape::grid::vec3;
use drape::io::obj::read_grid;
use drape::io::sequence::ReadOptions;
use drape::synth::SynthKind;
use std::path::Path;

/// The sensor's depth noise at the sheet's distance (about 1 m): 1 mm standard deviation.
const SENSOR_NOISE: f64 = 0.001;

/// RMS distance allowed from one fit's vertices to the other's surface (module docs).
const SURFACE_APART: f64 = 0.5 * SENSOR_NOISE;

/// RMS distance allowed between the two fits' vertices (module docs).
const VERTICES_APART: f64 = 1.5 * SENSOR_NOISE;

/// Frames of the sequence: the first (initialisation), one without and two with prediction.
const FRAMES: usize = 4;

fn capture(seq: &Path, out: &Path, coarse_to_fine: CoarseToFine) {
    let options = CaptureOptions {
        rows: 64,
        cols: 64,
        coarse_to_fine,
        ..CaptureOptions::default()
    };
    let report = capture_into(seq, out, ReadOptions::default(), options);
    assert_eq!(report.totals.fitted, FRAMES);
    // Every solve on the 64x64 grid is a multigrid CG of at least one iteration.
    for f in &report.frames {
        assert!(f.factorizations > 0, "frame {}", f.index);
        assert!(
            f.cg_iterations >= f.factorizations,
            "frame {}: {} CG iterations in {} solves",
            f.index,
            f.cg_iterations,
            f.factorizations
        );
    }
}

#[test]
fn the_cholesky_path_counts_no_cg_iterations() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth_into(&seq, SynthKind::Bend, 2);
    let options = CaptureOptions::default();
    let report = capture_into(
        &seq,
        &dir.path().join("out"),
        ReadOptions::default(),
        options,
    );
    assert_eq!((options.rows, options.cols), (15, 20));
    for f in &report.frames {
        assert!(f.factorizations > 0, "frame {}", f.index);
        assert_eq!(f.cg_iterations, 0, "frame {}", f.index);
    }
}

#[test]
fn coarse_to_fine_agrees_with_the_fine_fit() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth_into(&seq, SynthKind::Bend, FRAMES);
    let (plain, c2f) = (dir.path().join("plain"), dir.path().join("c2f"));
    capture(&seq, &plain, CoarseToFine::Off);
    capture(&seq, &c2f, CoarseToFine::Auto);
    for k in 0..FRAMES {
        let name = format!("frames/{k:06}.obj");
        let a = read_grid(&plain.join(&name)).unwrap();
        let b = read_grid(&c2f.join(&name)).unwrap();
        let d: Vec<f64> = a
            .positions
            .iter()
            .zip(&b.positions)
            .map(|(p, q)| vec3::dist(*p, *q))
            .collect();
        let rms = (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
        let worst = d.iter().fold(0.0f64, |m, &v| m.max(v));
        let surface = SurfaceDistance::new(&a);
        let to_surface = (b
            .positions
            .iter()
            .map(|p| surface.distance(*p).powi(2))
            .sum::<f64>()
            / b.positions.len() as f64)
            .sqrt();
        eprintln!(
            "frame {k}: coarse-to-fine against the plain 64x64 fit: RMS {:.3} mm, largest {:.3} mm \
             vertex by vertex; RMS {:.3} mm to its surface",
            rms * 1e3,
            worst * 1e3,
            to_surface * 1e3
        );
        if k == 0 {
            assert_eq!(a, b, "the first frame is fitted on the grid alone");
        }
        assert!(
            to_surface < SURFACE_APART,
            "frame {k}: {to_surface} m RMS from the other's surface"
        );
        assert!(rms < VERTICES_APART, "frame {k}: {rms} m RMS apart");
        assert!(
            worst < 3.0 * SENSOR_NOISE,
            "frame {k}: up to {worst} m apart"
        );
    }
    let (rms_plain, completeness_plain, drift_plain, _) = figures("plain", &score(&seq, &plain));
    let (rms_c2f, completeness_c2f, drift_c2f, _) = figures("coarse-to-fine", &score(&seq, &c2f));
    assert!(
        rms_c2f < rms_plain + 0.1 * SENSOR_NOISE,
        "{rms_c2f} vs {rms_plain}"
    );
    assert!(completeness_c2f >= completeness_plain - 0.005);
    assert!(
        drift_c2f < drift_plain + 0.2 * SENSOR_NOISE,
        "drift {drift_c2f} vs {drift_plain}"
    );
}

/// The coarse grid's factorization is reused across LM steps (`drape::solver::reused`) but
/// never across frames: a tracker stopped after any frame and restored from its saved state
/// goes on with the uninterrupted tracker's meshes, bit for bit (32x32 with its 17x17 coarse
/// grid, whose solves reuse the factorization).
#[test]
fn a_restored_tracker_continues_with_the_same_meshes() {
    use drape::fit::problem::StageTimes;
    use drape::fit::Tracker;
    use drape::io::sequence::Sequence;
    let dir = tempfile::tempdir().unwrap();
    let seq_dir = dir.path().join("seq");
    synth_into(&seq_dir, SynthKind::Bend, 6);
    let seq = Sequence::open(&seq_dir, ReadOptions::default()).unwrap();
    let frames: Vec<_> = (0..seq.len()).map(|k| seq.load(k).unwrap()).collect();
    let options = CaptureOptions {
        rows: 32,
        cols: 32,
        ..CaptureOptions::default()
    };
    let run = |tracker: &mut Tracker, range: std::ops::Range<usize>| -> Vec<Vec<[f64; 3]>> {
        range
            .map(|k| {
                let r = tracker.track(
                    k,
                    &seq.frames[k].name,
                    &frames[k].frame,
                    StageTimes::default(),
                );
                assert!(r.summary.coarse_iterations > 0 || k == 0, "frame {k}");
                r.grid.unwrap().positions
            })
            .collect()
    };
    let all = run(&mut Tracker::new(options).unwrap(), 0..seq.len());
    for split in [2, 4] {
        let mut first = Tracker::new(options).unwrap();
        let mut resumed = run(&mut first, 0..split);
        let mut second = Tracker::new(options).unwrap();
        second.restore(&first.state()).unwrap();
        resumed.extend(run(&mut second, split..seq.len()));
        assert!(
            all == resumed,
            "restored after frame {}: other meshes",
            split - 1
        );
    }
}
