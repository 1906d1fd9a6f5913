//! Coarse-to-fine fitting (`drape::fit::coarse`) finds the same surface as the plain fine fit:
//! a generated `bend` sequence fitted at 64x64 both ways, vertex by vertex on every frame,
//! within the sensor noise (the first frame, fitted on the grid alone either way, identical);
//! and both are as close to the true surface.

mod common;

use common::*;
use drape::fit::coarse::CoarseToFine;
use drape::fit::CaptureOptions;
use drape::grid::vec3;
use drape::io::obj::read_grid;
use drape::io::sequence::ReadOptions;
use drape::synth::SynthKind;
use std::path::Path;

/// The sensor's depth noise at the sheet's distance (about 1 m): 1 mm standard deviation.
const SENSOR_NOISE: f64 = 0.001;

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
        eprintln!(
            "frame {k}: coarse-to-fine against the plain 64x64 fit: RMS {:.3} mm, largest {:.3} mm",
            rms * 1e3,
            worst * 1e3
        );
        if k == 0 {
            assert_eq!(a, b, "the first frame is fitted on the grid alone");
        }
        assert!(rms < SENSOR_NOISE, "frame {k}: {rms} m RMS apart");
        assert!(
            worst < 3.0 * SENSOR_NOISE,
            "frame {k}: up to {worst} m apart"
        );
    }
    let (rms_plain, completeness_plain, ..) = figures("plain", &score(&seq, &plain));
    let (rms_c2f, completeness_c2f, ..) = figures("coarse-to-fine", &score(&seq, &c2f));
    assert!(
        rms_c2f < rms_plain + 0.1 * SENSOR_NOISE,
        "{rms_c2f} vs {rms_plain}"
    );
    assert!(completeness_c2f >= completeness_plain - 0.005);
}
