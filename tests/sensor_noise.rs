//! Noisier sensors than the generated default (1 mm): the depth noise is measured on every range
//! image (and cloud) and, above 1.5 mm, the interior points' depths are averaged and the
//! boundary points' taken from local planes (`boundary::depth_noise`, `boundary::cloud_noise`),
//! which keeps the closest-point data term from leaving the mesh anywhere inside the noise band.
//! Tolerances are stated per assertion; the figures measured are in the README (Accuracy, Sensor
//! noise).

mod common;

use common::*;
use std::path::Path;

/// Captures `seq` into `out` with `extra` flags ([`capture_cli`]); returns the report and (rms,
/// completeness, drift mean, drift max).
fn capture(seq: &Path, out: &Path, extra: &[&str]) -> (serde_json::Value, (f64, f64, f64, f64)) {
    let figures = capture_cli(seq, out, extra);
    (read_report(out), figures)
}

fn synth(seq: &Path, frames: &str, extra: &[&str]) {
    let mut args = vec!["synth", "bend", seq.to_str().unwrap(), "--frames", frames];
    args.extend_from_slice(extra);
    let o = drape(&args);
    assert!(o.status.success(), "{}", text(&o));
}

/// Every fitted frame's region's measured noise and averaging radius.
fn noise_per_frame(report: &serde_json::Value) -> Vec<(f64, u64)> {
    report["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let r = &f["region"];
            (
                r["depth_noise"].as_f64().unwrap(),
                r["smoothing_radius"].as_u64().unwrap(),
            )
        })
        .collect()
}

/// Every frame's measured noise is within `tolerance` (relative) of `sigma` and its averaging
/// radius is `radius`.
fn assert_noise(report: &serde_json::Value, sigma: f64, tolerance: f64, radius: u64) {
    for (measured, r) in noise_per_frame(report) {
        assert!(
            (measured / sigma - 1.0).abs() < tolerance,
            "noise {measured} against {sigma}"
        );
        assert_eq!(r, radius);
    }
}

#[test]
fn five_millimetre_noise_is_measured_and_averaged_away() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth(&seq, "12", &["--noise-mm", "5"]);
    let (report, (rms, completeness, drift, _)) = capture(&seq, &dir.path().join("on"), &[]);
    let (raw_report, (raw_rms, raw_completeness, raw_drift, _)) =
        capture(&seq, &dir.path().join("off"), &["--no-depth-smoothing"]);
    // The noise is measured within 15 % of the generator's 5 mm, with or without averaging; the
    // 5x5 window is used only when averaging is on.
    assert_noise(&report, 5e-3, 0.15, 2);
    assert_noise(&raw_report, 5e-3, 0.15, 0);
    assert_eq!(raw_report["read"]["depth_smoothing"], false);
    // Measured: 0.57 against 2.04 mm RMS, 99.9 against 98.2 % completeness, 1.47 against
    // 2.70 mm mean drift.
    assert!(rms < 0.5 * raw_rms, "RMS {rms} against {raw_rms}");
    assert!(rms < 0.8e-3, "RMS {rms}");
    assert!(
        completeness >= raw_completeness,
        "{completeness} against {raw_completeness}"
    );
    assert!(completeness >= 0.995, "completeness {completeness}");
    assert!(drift < raw_drift, "drift {drift} against {raw_drift}");
}

#[test]
fn the_default_one_millimetre_noise_keeps_the_raw_depths() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth(&seq, "4", &[]);
    let (report, _) = capture(&seq, &dir.path().join("on"), &[]);
    // 1 mm of noise and 1 mm depth units: within 20 %.
    assert_noise(&report, 1e-3, 0.2, 0);
    // Millimetre depths are no disparity levels (`boundary::depth_levels`).
    for f in report["frames"].as_array().unwrap() {
        assert!(f["region"]["depth_levels"].is_null(), "{}", f["region"]);
    }
    capture(&seq, &dir.path().join("off"), &["--no-depth-smoothing"]);
    for k in 0..4 {
        let name = format!("frames/{k:06}.obj");
        let on = std::fs::read(dir.path().join("on").join(&name)).unwrap();
        let off = std::fs::read(dir.path().join("off").join(&name)).unwrap();
        assert!(on == off, "{name} differs");
    }
}

#[test]
fn a_least_averaging_radius_averages_the_default_noise_too() {
    // `--min-smoothing-radius 1`: 3x3 averaging at 1 mm of noise, which is read raw by default.
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth(&seq, "8", &[]);
    let (_, (raw_rms, raw_completeness, _, _)) = capture(&seq, &dir.path().join("raw"), &[]);
    let (report, (rms, completeness, drift, _)) = capture(
        &seq,
        &dir.path().join("on"),
        &["--min-smoothing-radius", "1"],
    );
    assert_noise(&report, 1e-3, 0.2, 1);
    assert_eq!(report["read"]["min_smoothing_radius"], 1);
    // Measured: 0.233 against 0.350 mm mean RMS, 100.0 against 99.99 % completeness, 1.01
    // against 1.09 mm mean drift.
    assert!(rms < 0.8 * raw_rms, "RMS {rms} against {raw_rms}");
    assert!(
        completeness >= raw_completeness - 1e-3,
        "{completeness} against {raw_completeness}"
    );
    assert!(drift < 1.5e-3, "drift {drift}");
    // It averages depths: refused together with the raw depths, and beyond a 5x5 window.
    for bad in [
        &["--min-smoothing-radius", "1", "--no-depth-smoothing"][..],
        &["--min-smoothing-radius", "3"][..],
    ] {
        let out = dir.path().join("bad");
        let mut args = vec![
            "capture",
            seq.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(bad);
        let o = drape(&args);
        assert!(!o.status.success(), "{bad:?} accepted");
        assert!(text(&o).contains("min-smoothing-radius"), "{}", text(&o));
        assert!(!out.join("frames").exists(), "{bad:?} wrote frames");
    }
}

#[test]
fn three_millimetre_noise_on_whole_scene_clouds_is_measured_and_averaged_away() {
    // Clouds without the boundary property: the sheet's cluster, its outline on the surface,
    // then the noise along the rays (`boundary::cloud_noise`).
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth(&seq, "10", &["--noise-mm", "3", "--scene-clouds"]);
    let clouds = ["--layout", "clouds"];
    let (report, (rms, completeness, drift, _)) = capture(&seq, &dir.path().join("on"), &clouds);
    let (raw_report, (raw_rms, raw_completeness, raw_drift, _)) = capture(
        &seq,
        &dir.path().join("off"),
        &["--layout", "clouds", "--no-depth-smoothing"],
    );
    // Within 15 % of the generator's 3 mm either way; the 9-point window only when averaging.
    assert_noise(&report, 3e-3, 0.15, 1);
    assert_noise(&raw_report, 3e-3, 0.15, 0);
    // Measured: 0.64 against 1.68 mm RMS, 99.9 against 99.7 % completeness, 1.96 against
    // 2.88 mm mean drift.
    assert!(rms < 0.5 * raw_rms, "RMS {rms} against {raw_rms}");
    assert!(rms < 0.8e-3, "RMS {rms}");
    assert!(
        completeness >= raw_completeness,
        "{completeness} against {raw_completeness}"
    );
    assert!(drift < raw_drift, "drift {drift} against {raw_drift}");
}

/// Frames `frames` of a generated `kind` (with `opts`) on a Kinect v1's disparity levels, 2.9 mm
/// apart at 1 m (`drape synth --depth-step-mm`), renumbered from 0, as a sequence in `seq`.
fn on_disparity_levels(
    kind: drape::synth::SynthKind,
    opts: drape::synth::SynthOptions,
    frames: std::ops::Range<usize>,
    seq: &Path,
) {
    let opts = drape::synth::SynthOptions {
        depth_step_mm: 2.9,
        ..opts
    };
    write_picked_frames(kind, opts, &frames.collect::<Vec<_>>(), seq);
}

/// Every frame of `report` has the levels' spacing within 10 % of 2.9 mm at 1 m (growing with
/// the square of the region's median depth), averaging radius `radius` and no occluder.
fn assert_levels(report: &serde_json::Value, radius: u64) {
    for f in report["frames"].as_array().unwrap() {
        let g = &f["region"];
        let z = g["distance"].as_f64().unwrap();
        let levels = g["depth_levels"].as_f64().unwrap();
        let expected = 2.9e-3 * z * z;
        assert!((levels / expected - 1.0).abs() < 0.1, "{levels} m at {z} m");
        assert_eq!(g["smoothing_radius"].as_u64().unwrap(), radius);
        // A steep flank seen in terraces is no object held in front.
        assert_eq!(g["occluder"].as_u64().unwrap(), 0, "{g}");
    }
}

#[test]
fn a_structured_light_sensors_depth_levels_are_measured_and_averaged() {
    use drape::synth::{SynthKind, SynthOptions};
    // Frames 18-27 of a generated `curl`: its edge curled steeply towards the sensor.
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    on_disparity_levels(SynthKind::Curl, SynthOptions::default(), 18..28, &seq);
    let (report, (rms, completeness, drift, _)) = capture(&seq, &dir.path().join("on"), &[]);
    let (raw_report, (raw_rms, _, raw_drift, _)) =
        capture(&seq, &dir.path().join("off"), &["--no-depth-smoothing"]);
    // A 3x3 window: the levels' spacing, 2.9 mm, is above the 1.5 mm target. Before the levels
    // were measured, "occluders" of 84 and 607 pixels on frames 20 and 26.
    assert_levels(&report, 1);
    assert_levels(&raw_report, 0);
    // Measured: 0.28 against 0.42 mm RMS, 1.02 against 1.36 mm mean drift; completeness 98.6 %
    // against 99.1 % (the averaged border stops 0.2 mm further inside on this sheet, which
    // starts curled).
    assert!(rms < 0.8 * raw_rms, "RMS {rms} against {raw_rms}");
    assert!(rms < 0.4e-3, "RMS {rms}");
    assert!(completeness >= 0.98, "completeness {completeness}");
    assert!(drift < raw_drift, "drift {drift} against {raw_drift}");
    assert!(drift < 2e-3, "drift {drift}");
}

#[test]
fn whole_scene_clouds_on_disparity_levels() {
    use drape::synth::{scene::Scene, SynthKind, SynthOptions};
    // Frames 24-27 of a generated `bend` as whole-scene clouds without boundary flags; the
    // levels are measured on the sheet cluster's z, read as metres.
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let scene = Scene {
        scene_clouds: true,
        ..Scene::default()
    };
    let opts = SynthOptions {
        scene,
        ..SynthOptions::default()
    };
    on_disparity_levels(SynthKind::Bend, opts, 24..28, &seq);
    let clouds = ["--layout", "clouds"];
    let (report, (rms, completeness, drift, _)) = capture(&seq, &dir.path().join("on"), &clouds);
    // The 9-point window; before the levels were measured, a 1,363-point "occluder" on frame
    // 26 (1.43 mm RMS there).
    assert_levels(&report, 1);
    // Measured: 0.37 mm RMS, 100.0 % completeness, 0.85 mm mean drift.
    assert!(rms < 0.5e-3, "RMS {rms}");
    assert!(completeness >= 0.995, "completeness {completeness}");
    assert!(drift < 2.5e-3, "drift {drift}");
}
