//! End-to-end accuracy on generated sequences with exact ground truth (sensor noise 1 mm at
//! 1 m, holes, outliers, flying pixels, a noisy mask), with the tolerances stated here.

mod common;

use common::*;
use drape::fit::CaptureOptions;
use drape::io::sequence::{Layout, ReadOptions};
use drape::synth::SynthKind;

const FRAMES: usize = 15;

fn run(kind: SynthKind, read: ReadOptions, options: CaptureOptions) -> (f64, f64, f64, f64, usize) {
    let dir = tempfile::tempdir().unwrap();
    let (seq, out) = (dir.path().join("seq"), dir.path().join("out"));
    synth_into(&seq, kind, FRAMES);
    let report = capture_into(&seq, &out, read, options);
    assert!(report.complete);
    let scores = score(&seq, &out);
    let (rms, completeness, drift, drift_max) = figures(kind.name(), &scores);
    (
        rms,
        completeness,
        drift,
        drift_max,
        scores.summary.lost_frames,
    )
}

#[test]
fn isometric_bend_from_range_images() {
    let (rms, completeness, drift, drift_max, lost) = run(
        SynthKind::Bend,
        ReadOptions::default(),
        CaptureOptions::default(),
    );
    assert_eq!(lost, 0);
    assert!(
        rms < 0.001,
        "RMS distance to the true surface {rms} m >= 1 mm"
    );
    assert!(completeness > 0.97, "completeness {completeness} <= 97%");
    assert!(drift < 0.005, "mean drift {drift} m >= 5 mm");
    assert!(drift_max < 0.012, "largest drift {drift_max} m >= 12 mm");
}

#[test]
fn rigid_motion_from_range_images() {
    let (rms, completeness, drift, drift_max, lost) = run(
        SynthKind::Flat,
        ReadOptions::default(),
        CaptureOptions::default(),
    );
    assert_eq!(lost, 0);
    assert!(
        rms < 0.001,
        "RMS distance to the true surface {rms} m >= 1 mm"
    );
    assert!(completeness > 0.98, "completeness {completeness} <= 98%");
    assert!(drift < 0.005, "mean drift {drift} m >= 5 mm");
    assert!(drift_max < 0.012, "largest drift {drift_max} m >= 12 mm");
}

#[test]
fn isometric_bend_from_point_clouds() {
    let read = ReadOptions {
        layout: Layout::Clouds,
        ..ReadOptions::default()
    };
    let (rms, completeness, drift, _, lost) = run(SynthKind::Bend, read, CaptureOptions::default());
    assert_eq!(lost, 0);
    assert!(
        rms < 0.0015,
        "RMS distance to the true surface {rms} m >= 1.5 mm"
    );
    assert!(completeness > 0.95, "completeness {completeness} <= 95%");
    assert!(drift < 0.008, "mean drift {drift} m >= 8 mm");
}

#[test]
fn stretching_wave_with_a_stretchable_setting() {
    // A cloth that stretches by up to 10%: the documented setting for stretchable material is a
    // lower inextensibility weight. Tolerances are looser than for paper-like sheets: tangential
    // drift on a stretching, waving cloth is the method's weak point (see README).
    let mut options = CaptureOptions::default();
    options.weights.inextensibility = 0.3;
    let (rms, completeness, _, _, lost) = run(SynthKind::Wave, ReadOptions::default(), options);
    assert_eq!(lost, 0);
    assert!(
        rms < 0.002,
        "RMS distance to the true surface {rms} m >= 2 mm"
    );
    assert!(completeness > 0.9, "completeness {completeness} <= 90%");
}

#[test]
fn isometric_bend_from_point_clouds_without_boundary_flags() {
    // A cloud from a real sensor has no boundary flag: drape finds the outer boundary itself.
    let dir = tempfile::tempdir().unwrap();
    let (seq, out) = (dir.path().join("seq"), dir.path().join("out"));
    synth_into(&seq, SynthKind::Bend, 6);
    for k in 0..6 {
        let path = seq.join(format!("clouds/{k:06}.ply"));
        let cloud = drape::io::ply::read_cloud(&path).unwrap();
        drape::io::ply::write_cloud(&path, &cloud.points, None).unwrap();
    }
    let read = ReadOptions {
        layout: Layout::Clouds,
        ..ReadOptions::default()
    };
    let report = capture_into(&seq, &out, read, CaptureOptions::default());
    assert!(report.complete);
    let (rms, completeness, drift, _) = figures("bend, clouds without flags", &score(&seq, &out));
    assert!(
        rms < 0.0015,
        "RMS distance to the true surface {rms} m >= 1.5 mm"
    );
    assert!(completeness > 0.95, "completeness {completeness} <= 95%");
    assert!(drift < 0.008, "mean drift {drift} m >= 8 mm");
}

#[test]
fn isometric_curl_and_wave_from_range_images() {
    for kind in [SynthKind::Curl, SynthKind::IsoWave] {
        let (rms, completeness, drift, drift_max, lost) =
            run(kind, ReadOptions::default(), CaptureOptions::default());
        assert_eq!(lost, 0, "{kind}");
        assert!(rms < 0.001, "{kind}: RMS {rms} m >= 1 mm");
        assert!(
            completeness > 0.98,
            "{kind}: completeness {completeness} <= 98%"
        );
        assert!(drift < 0.004, "{kind}: mean drift {drift} m >= 4 mm");
        assert!(
            drift_max < 0.012,
            "{kind}: largest drift {drift_max} m >= 12 mm"
        );
    }
}
