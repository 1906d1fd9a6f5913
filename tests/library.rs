//! The crate-root API: a folder capture through `drape::Capture` equals the live `drape::Tracker`
//! fed the same frames from memory, for range images and for clouds (meshes, iterations and fit
//! quality).

use drape::synth::{self, SynthKind, SynthOptions};
use drape::{Capture, DrapeError, FrameStatus, Grid, Settings, Tracker};

fn max_gap(a: &Grid, b: &Grid) -> f64 {
    a.positions
        .iter()
        .zip(&b.positions)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

/// A generated sequence of `kind` written to `DIR/seq` in a new temporary folder: the folder,
/// the sequence's path and what was generated.
fn written(
    kind: SynthKind,
    opts: &SynthOptions,
) -> (tempfile::TempDir, std::path::PathBuf, synth::SynthSequence) {
    let dir = tempfile::tempdir().unwrap();
    let seq_dir = dir.path().join("seq");
    let generated = synth::generate(kind, opts).unwrap();
    synth::write(&generated, &seq_dir).unwrap();
    (dir, seq_dir, generated)
}

#[test]
fn tracker_from_memory_equals_folder_capture() {
    let (dir, seq_dir, generated) = written(SynthKind::Wave, &SynthOptions::quarter_resolution(8));

    let out = dir.path().join("out");
    let captured = Capture::new(&seq_dir)
        .grid(9, 12)
        .option("temporal_weight", 0.02)
        .run(&out)
        .unwrap();
    assert!(out.join("report.json").is_file() && out.join("frames/000007.obj").is_file());
    assert_eq!(captured.statuses(), vec![FrameStatus::Fitted; 8]);
    // Runs never mix: the folder now holds a capture, refused unless replaced or resumed.
    let again = || {
        Capture::new(&seq_dir)
            .grid(9, 12)
            .option("temporal_weight", 0.02)
    };
    let e = again().run(&out).unwrap_err();
    assert!(matches!(e, DrapeError::FolderInUse { .. }), "{e}");
    assert!(e.to_string().contains("--force"), "{e}");
    let replaced = again().force(true).run(&out).unwrap();
    assert_eq!(replaced.statuses(), captured.statuses());
    let e = again().force(true).resume(true).run(&out).unwrap_err();
    assert!(
        matches!(e, DrapeError::OptionValue { ref name, .. } if name == "force"),
        "{e}"
    );
    let e = again().force(true).run_in_memory().unwrap_err();
    assert!(e.to_string().contains("output folder"), "{e}");
    let in_memory = Capture::new(&seq_dir)
        .grid(9, 12)
        .option("temporal_weight", 0.02)
        .run_in_memory()
        .unwrap();

    let settings =
        Settings::from_pairs([("grid", "9x12".into()), ("temporal-weight", 0.02.into())]).unwrap();
    let mut live = Tracker::new(Some(generated.intrinsics), settings).unwrap();
    let mut clouds = Tracker::new(None, settings).unwrap();
    let mut with_nan = Tracker::new(None, settings).unwrap();
    let cloud_capture = Capture::new(&seq_dir)
        .settings(settings)
        .option("layout", "clouds")
        .run_in_memory()
        .unwrap();
    for (k, f) in generated.frames.iter().enumerate() {
        let r = live.track_depth(&f.depth, Some(&f.mask)).unwrap();
        let mesh = r.grid.unwrap();
        let folder = captured.meshes[k].as_ref().unwrap();
        assert_eq!(max_gap(&mesh, folder), 0.0, "frame {k}");
        assert_eq!(in_memory.meshes[k].as_ref(), Some(folder));
        assert_eq!(r.summary.iterations, captured.report.frames[k].iterations);
        // The folder capture measures the fit quality on its own thread, the tracker inline.
        let quality = captured.report.frames[k].fit_quality;
        assert!(quality.is_some(), "frame {k}");
        assert_eq!(r.summary.fit_quality, quality, "frame {k}");

        let c = clouds.track_points(&f.points, Some(&f.boundary)).unwrap();
        let cloud_mesh = c.grid.unwrap();
        let cloud_folder = cloud_capture.meshes[k].as_ref().unwrap();
        // The PLY file stores coordinates as written by the generator (f64 or f32).
        assert!(max_gap(&cloud_mesh, cloud_folder) < 1e-6, "cloud frame {k}");
        // The same cloud with invalid points, as a camera writes them: dropped and counted.
        let mut points = f.points.clone();
        let mut flags = f.boundary.clone();
        for p in [
            [f64::NAN; 3],
            [0.0, f64::INFINITY, 1.0],
            [f64::NAN, 0.0, 1.0],
        ] {
            points.insert(k % points.len(), p);
            flags.insert(k % flags.len(), false);
        }
        let n = with_nan.track_points(&points, Some(&flags)).unwrap();
        assert_eq!(n.summary.non_finite_points, 3);
        assert_eq!(
            max_gap(n.grid.as_ref().unwrap(), &cloud_mesh),
            0.0,
            "frame {k}"
        );
    }
    assert_eq!(live.frames(), 8);
    assert_eq!(live.summary().unwrap().index, 7);
}

#[test]
fn tracker_carries_unusable_frames_and_rejects_bad_input() {
    let generated = synth::generate(SynthKind::Flat, &SynthOptions::quarter_resolution(2)).unwrap();
    let k = generated.intrinsics;
    let mut t = Tracker::new(Some(k), Settings::default()).unwrap();
    let empty = vec![0u16; k.width * k.height];
    let r = t.track_depth(&empty, None).unwrap();
    assert_eq!(r.summary.status, FrameStatus::Skipped);
    assert!(r.summary.reason.unwrap().contains("surface points"));
    let f = &generated.frames[0];
    let r = t.track_depth(&f.depth, Some(&f.mask)).unwrap();
    assert_eq!(r.summary.status, FrameStatus::Fitted);
    let r = t.track_depth(&empty, None).unwrap();
    assert_eq!(r.summary.status, FrameStatus::Carried);
    // Depths in metres give the same surface within the quantisation (0.05 mm at 3 m).
    let metres: Vec<f32> = f.depth.iter().map(|&d| d as f32 / 1000.0).collect();
    let r = t.track_depth_metres(&metres, Some(&f.mask)).unwrap();
    assert_eq!(r.summary.status, FrameStatus::Fitted);
    match t.track_depth(&empty[1..], None) {
        Err(e @ DrapeError::Input { frame: 4, .. }) => {
            assert!(e.to_string().contains("pixels"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let mut no_camera = Tracker::new(None, Settings::default()).unwrap();
    assert!(no_camera.track_depth(&empty, None).is_err());
    // Non-finite points are dropped (a frame of only such points has nothing left to fit).
    let r = no_camera
        .track_points(&[[0.0, 0.0, f64::NAN]], None)
        .unwrap();
    assert_eq!(r.summary.status, FrameStatus::Skipped);
    let bad = Settings::from_pairs([("bending-weight", (-1.0).into())]).unwrap();
    let e = Tracker::new(Some(k), bad).unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid option bending-weight: must be a finite number >= 0, got -1"
    );
    let e = Capture::new("/nonexistent/seq")
        .option("stride", "two")
        .run_in_memory()
        .unwrap_err();
    assert!(e.to_string().starts_with("invalid option stride:"), "{e}");
}

/// The live tracker fed depth, mask and the registered colour image of each frame gives the
/// folder capture's meshes with `SEQ/color/`; without the colour it gives other meshes (the
/// appearance term was used); a colour image of the wrong size is an error naming the frame.
#[test]
fn tracker_with_colour_equals_folder_capture_with_color() {
    let opts = SynthOptions {
        color: Some(drape::synth::color::ColorOptions::default()),
        ..SynthOptions::quarter_resolution(6)
    };
    let (_dir, seq_dir, generated) = written(SynthKind::Blanket, &opts);
    assert!(seq_dir.join("color").is_dir());
    let captured = Capture::new(&seq_dir)
        .grid(9, 12)
        .option("inextensibility_weight", 0.3)
        .run_in_memory()
        .unwrap();
    let settings = Settings::from_pairs([
        ("grid", "9x12".into()),
        ("inextensibility-weight", 0.3.into()),
    ])
    .unwrap();
    let mut live = Tracker::new(Some(generated.intrinsics), settings).unwrap();
    let mut blind = Tracker::new(Some(generated.intrinsics), settings).unwrap();
    let mut differs = false;
    for (k, f) in generated.frames.iter().enumerate() {
        let color = f.color.as_deref();
        let r = live
            .track_depth_with_color(&f.depth, Some(&f.mask), color)
            .unwrap();
        let mesh = r.grid.unwrap();
        assert_eq!(
            max_gap(&mesh, captured.meshes[k].as_ref().unwrap()),
            0.0,
            "frame {k}"
        );
        let b = blind.track_depth(&f.depth, Some(&f.mask)).unwrap();
        differs |= max_gap(&mesh, b.grid.as_ref().unwrap()) > 1e-6;
    }
    assert!(differs, "the colour images changed no mesh");
    let f = &generated.frames[0];
    let short = &f.color.as_ref().unwrap()[1..];
    match live.track_depth_with_color(&f.depth, Some(&f.mask), Some(short)) {
        Err(DrapeError::Input { frame, message }) => {
            assert_eq!(frame, generated.frames.len());
            assert!(message.contains("colour image"), "{message}");
        }
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn a_grid_past_the_threaded_finisher_finishes_its_frames_inline() {
    // 129x129 = 16641 vertices, past `MAX_THREADED_VERTICES` (16384): each frame's quality,
    // mesh and checkpoint come from the fit thread, with the same figures as the live tracker's.
    let (dir, seq_dir, generated) = written(SynthKind::Bend, &SynthOptions::quarter_resolution(2));
    let out = dir.path().join("out");
    let captured = Capture::new(&seq_dir).grid(129, 129).run(&out).unwrap();
    assert_eq!(captured.statuses(), vec![FrameStatus::Fitted; 2]);
    let settings = Settings::from_pairs([("grid", "129x129".into())]).unwrap();
    let mut live = Tracker::new(Some(generated.intrinsics), settings).unwrap();
    for (k, f) in generated.frames.iter().enumerate() {
        let r = live.track_depth(&f.depth, Some(&f.mask)).unwrap();
        assert_eq!(r.grid.as_ref(), captured.meshes[k].as_ref(), "frame {k}");
        let quality = captured.report.frames[k].fit_quality;
        assert!(quality.is_some(), "frame {k}");
        assert_eq!(r.summary.fit_quality, quality, "frame {k}");
        assert!(out.join(format!("frames/{k:06}.obj")).is_file());
    }
    assert!(out.join("state.json").is_file());
}
