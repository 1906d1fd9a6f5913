//! Real captures (issue 7): the sheet and only the sheet, its own edge, hands in the way, sparse
//! clouds, and re-initialisation that keeps the shape. Short (12-frame) versions of the
//! README's 60-frame measurements, with tolerances a little looser than the README's figures.

mod common;

use common::*;
use drape::fit::{CaptureOptions, FrameStatus};
use drape::io::sequence::{Layout, ReadOptions};
use drape::synth::{self, scene::Scene, SynthKind, SynthOptions};

/// Generates `frames` frames of `kind` with `scene`, captures with `read`, returns the scores.
fn case(kind: SynthKind, frames: usize, scene: Scene, read: ReadOptions) -> (f64, f64, f64, f64) {
    let opts = SynthOptions {
        frames,
        scene,
        ..SynthOptions::default()
    };
    case_with(kind, &opts, read).0
}

/// [`case`] from any generator options; also returns the capture's report.
fn case_with(
    kind: SynthKind,
    opts: &SynthOptions,
    read: ReadOptions,
) -> ((f64, f64, f64, f64), drape::CaptureReport) {
    let dir = tempfile::tempdir().unwrap();
    let (seq, out) = (dir.path().join("seq"), dir.path().join("out"));
    // Flagged clouds are taken as the sheet's points: no region is chosen.
    let chosen = read.layout != Layout::Clouds || !opts.scene.cloud_flags();
    synth::write(&synth::generate(kind, opts).unwrap(), &seq).unwrap();
    let report = capture_into(&seq, &out, read, CaptureOptions::default());
    assert!(report.complete);
    assert!(report
        .frames
        .iter()
        .all(|f| f.status == FrameStatus::Fitted));
    assert!(report.frames.iter().all(|f| f.region.is_some() == chosen));
    let s = score(&seq, &out);
    assert_eq!(s.summary.lost_frames, 0);
    let name = format!("{kind} {:?}", opts.scene);
    (figures(&name, &s), report)
}

/// Range images read without the mask.
fn no_mask() -> ReadOptions {
    ReadOptions {
        use_mask: false,
        ..ReadOptions::default()
    }
}

/// The sequence's clouds.
fn clouds() -> ReadOptions {
    ReadOptions {
        layout: Layout::Clouds,
        ..ReadOptions::default()
    }
}

fn check(name: &str, f: (f64, f64, f64, f64), rms: f64, completeness: f64, drift: f64) {
    let (r, c, d, _) = f;
    assert!(r < rms, "{name}: RMS {r} m >= {rms}");
    assert!(
        c > completeness,
        "{name}: completeness {c} <= {completeness}"
    );
    assert!(d < drift, "{name}: drift {d} m >= {drift}");
}

#[test]
fn rough_box_mask_takes_the_sheet_not_the_wall_ring() {
    let scene = Scene {
        box_mask: Some(40),
        ..Scene::default()
    };
    let f = case(SynthKind::Bend, 12, scene, ReadOptions::default());
    check("box mask", f, 0.001, 0.995, 0.003);
}

#[test]
fn no_mask_and_a_nearer_box_takes_the_sheet() {
    let scene = Scene {
        near_box: true,
        ..Scene::default()
    };
    let f = case(SynthKind::Bend, 12, scene, no_mask());
    check("near box", f, 0.001, 0.995, 0.003);
}

#[test]
fn a_small_sheet_is_taken_not_a_nearer_box_of_its_projected_area() {
    // An A5 sheet at 1 m and the 14 cm box at 0.68 m: the box covers about twice the sheet's
    // pixels, and about its projected area (the region choice's measure), so the choice is
    // close and the region nearer the centre of the view, the sheet, is taken, with a warning.
    let opts = SynthOptions {
        frames: 8,
        sheet_width: 0.21,
        sheet_height: 0.15,
        truth_cols: 43,
        truth_rows: 31,
        scene: Scene {
            near_box: true,
            scene_clouds: true,
            ..Scene::default()
        },
        ..SynthOptions::default()
    };
    for read in [no_mask(), clouds()] {
        let (f, report) = case_with(SynthKind::Bend, &opts, read);
        check("A5 sheet and near box", f, 0.001, 0.995, 0.003);
        let close = report.frames.iter().filter(|f| {
            let region = f.region.as_ref().unwrap();
            region.runner_up.is_some_and(|r| r >= 0.7) && region.warning().is_some()
        });
        assert!(close.count() >= 6, "{:?}", read.layout);
    }
}

#[test]
fn hand_at_a_corner_is_an_occlusion_not_the_edge() {
    let scene = Scene {
        hand: true,
        ..Scene::default()
    };
    let f = case(SynthKind::Bend, 12, scene.clone(), ReadOptions::default());
    // The targets (1.5 mm, 98.5 %, 3.5 mm). Measured 0.42 mm, 99.9 %, 1.51 mm here
    // (0.43 mm, 99.9 %, 1.41 mm over 60 frames); before the hidden vertices were taken out of the
    // data terms, 1.5 mm and 97 %.
    check("hand", f, 0.0015, 0.985, 0.0035);
    // The same frames read as clouds: the masked points, whose `boundary` flags follow the
    // mask's whole outline, the notch the hand cuts at the corner included; the tracked mesh
    // tells the notch's rim from the edge (fit::inner_outline). Measured 0.83 mm, 99.4 %,
    // 2.25 mm (before: 1.77 mm, 98.1 %, 2.85 mm).
    let f = case(SynthKind::Bend, 12, scene, clouds());
    check("hand, flagged clouds", f, 0.0015, 0.985, 0.0035);
}

#[test]
fn a_hand_over_a_travelling_wave_keeps_the_waves_curvature_under_it() {
    // The corner under the hand is bent by the wave: the plain bending energy flattens it, the
    // curvature carried from the visible sheet along the grid's lines keeps it
    // (cost::bending). The hand's targets; measured 0.91 mm, 99.2 %, 2.41 mm (before: 1.59 mm,
    // 98.3 %, 3.08 mm).
    let scene = Scene {
        hand: true,
        ..Scene::default()
    };
    let f = case(SynthKind::IsoWave, 12, scene, ReadOptions::default());
    check("isowave, hand", f, 0.0015, 0.985, 0.0035);
}

#[test]
fn two_hands_holding_the_top_corners() {
    // The way people hold a page: a hand at each corner of the first row. The hand's targets,
    // with the mask and without one. Measured here 0.45 / 0.43 mm, 99.9 / 100.0 %, 1.11 / 1.23 mm
    // (60 frames: 0.45 / 0.43 mm, 99.9 / 99.9 %, 1.44 / 1.45 mm).
    for (name, read) in [
        ("two hands", ReadOptions::default()),
        ("two hands, no mask", no_mask()),
    ] {
        let scene = Scene {
            hand: true,
            second_hand: true,
            ..Scene::default()
        };
        let f = case(SynthKind::Bend, 12, scene, read);
        check(name, f, 0.0015, 0.985, 0.0035);
    }
}

#[test]
fn a_hand_inside_a_rough_mask_or_without_one_is_taken_out_of_the_sheet() {
    // The fingers are 1.2-2.5 cm in front of the sheet, within the 3 % depth-jump ratio, so
    // without a mask or inside a rough one they join the sheet's component; the attached-occluder
    // rule (boundary::occluder) takes them out again. The hand targets; measured 0.43 mm,
    // 100.0 %, 2.13 mm in both cases (before the rule, with the box mask: 2.30 mm, 97.1 %, 3.91 mm:
    // the hand's outline was taken as the sheet's edge and the mesh pulled onto the fingers).
    let cases = [
        ("hand, box mask", Some(40), ReadOptions::default()),
        ("hand, no mask", None, no_mask()),
    ];
    for (name, box_mask, read) in cases {
        let scene = Scene {
            hand: true,
            box_mask,
            ..Scene::default()
        };
        let f = case(SynthKind::Bend, 12, scene, read);
        check(name, f, 0.0015, 0.985, 0.0035);
    }
    // The same hand in a whole-scene cloud without flags (boundary::cloud_occluder): measured
    // 0.45 mm, 100 %, 1.40 mm (before the rule: 1.73 mm, 97.9 %, 3.48 mm).
    let scene = Scene {
        hand: true,
        scene_clouds: true,
        ..Scene::default()
    };
    let clouds = clouds();
    let f = case(SynthKind::Bend, 12, scene, clouds);
    check("hand, whole-scene clouds", f, 0.0015, 0.985, 0.0035);
}

#[test]
fn a_misregistered_mask_is_moved_out_to_the_sheets_depth_edge() {
    // README, "A mask inside the sheet's depth edge". These 12 frames: completeness 98.0 ->
    // 99.997 % (`bend` shifted by (2, -2) pixels) and 98.5 -> 100 % (`curl`, (3, 0)).
    for (kind, offset) in [(SynthKind::Bend, [2, -2]), (SynthKind::Curl, [3, 0])] {
        let opts = SynthOptions {
            frames: 12,
            scene: Scene {
                mask_offset: Some(offset),
                ..Scene::default()
            },
            ..SynthOptions::default()
        };
        let (f, report) = case_with(kind, &opts, ReadOptions::default());
        check("misregistered mask", f, 0.001, 0.995, 0.003);
        let moved = |f: &drape::fit::FrameSummary| f.region.as_ref().unwrap().to_depth_edge;
        assert!(report.frames.iter().all(|f| moved(f) > 50));
    }
    // The sensor's own mask, jittered about the depth edge, keeps its boundary points, and so
    // do a mask eroded all round and a true mask inside a depth edge that the sensor widened
    // (the two look the same), which are reported.
    let eroded = Scene {
        mask_inset: Some(2),
        ..Scene::default()
    };
    for (scene, widening, all_round) in [
        (Scene::default(), 0, false),
        (eroded, 0, true),
        (Scene::default(), 2, true),
    ] {
        let opts = SynthOptions {
            frames: 4,
            scene,
            edge_widening_px: widening,
            ..SynthOptions::default()
        };
        let (_, report) = case_with(SynthKind::Bend, &opts, ReadOptions::default());
        for f in &report.frames {
            let region = f.region.as_ref().unwrap();
            assert_eq!(region.to_depth_edge, 0);
            assert_eq!(region.inset_all_round.is_some_and(|m| m >= 0.75), all_round);
        }
    }
}

#[test]
fn whole_scene_and_sparse_clouds_without_flags() {
    let clouds = clouds();
    let scene = Scene {
        scene_clouds: true,
        ..Scene::default()
    };
    let f = case(SynthKind::Bend, 10, scene, clouds);
    check("whole-scene clouds", f, 0.001, 0.995, 0.003);
    let sparse = Scene {
        sparse_cloud: Some(1500),
        ..Scene::default()
    };
    let f = case(SynthKind::Bend, 12, sparse, clouds);
    check("sparse clouds", f, 0.0015, 0.99, 0.005);
}

#[test]
fn a_sheet_cut_by_or_leaving_the_view_keeps_its_size_and_material_points() {
    // A region of interest that cuts the bent sheet's right third off from frame 0 on: the
    // region's edge is not the sheet's edge (as the image's own border is not). Measured 0.79
    // mm RMS, 70.8 % completeness (the third outside is never seen), 3.1 mm drift; with the
    // region's edge taken as the sheet's, 1.48 mm, 69.6 %, 29.8 mm.
    let cut = ReadOptions {
        roi: Some([0, 0, 380, 480]),
        ..ReadOptions::default()
    };
    let f = case(SynthKind::Bend, 30, Scene::default(), cut);
    check("cut by the view", f, 0.0012, 0.65, 0.006);
    // The sheet starts 3 px from the region's left and top edges and moves out of it (up to a
    // third of it outside): the vertices outside the view are out of the data terms. Measured
    // 3.5 mm RMS (the part outside keeps the shape the regularisers give it), 92.7 %, 4.7 mm
    // drift; when they were pulled onto the data inside the view, 6.7 mm, 77.4 %, 22.2 mm.
    let leaving = ReadOptions {
        roi: Some([259, 197, 639, 480]),
        ..ReadOptions::default()
    };
    let f = case(SynthKind::Bend, 30, Scene::default(), leaving);
    check("leaving the view", f, 0.005, 0.88, 0.008);
}

#[test]
fn depth_range_and_roi_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth_into(&seq, SynthKind::Flat, 1);
    let s = seq.to_str().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    for (flag, value) in [
        ("--roi", "10,10,5,20"),
        ("--roi", "0,0,700,100"),
        ("--roi", "1,2,3"),
        ("--min-depth", "-1"),
    ] {
        let arg = format!("{flag}={value}");
        let r = drape(&["capture", s, "-o", o, "-q", &arg]);
        assert!(!r.status.success(), "{flag} {value} accepted");
        assert!(
            text(&r).contains(flag.trim_start_matches('-')),
            "{}",
            text(&r)
        );
    }
    // A depth window that holds only the wall: no sheet in range, every frame unusable.
    let r = drape(&["capture", s, "-o", o, "-q", "--min-depth", "1.7"]);
    assert!(!r.status.success());
    // An ROI around the sheet works.
    let r = drape(&[
        "capture",
        s,
        "-o",
        o,
        "-q",
        "--force",
        "--roi",
        "100,60,540,420",
    ]);
    assert!(r.status.success(), "{}", text(&r));
}

#[test]
fn reinitialisation_on_a_bent_sheet_keeps_the_shape() {
    let opts = SynthOptions {
        frames: 45,
        ..SynthOptions::default()
    };
    let full = synth::generate(SynthKind::Bend, &opts).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (seq, out) = (dir.path().join("seq"), dir.path().join("out"));
    gap_and_jump(full, &seq);
    let report = capture_into(
        &seq,
        &out,
        ReadOptions::default(),
        CaptureOptions::default(),
    );
    assert!(report.frames[20].reinitialised.is_some());
    let s = score(&seq, &out);
    for f in &s.frames {
        eprintln!("frame {}: {:?} {:?}", f.index, f.rms, f.completeness);
    }
    for f in &s.frames {
        if f.index >= 21 {
            let (rms, c) = (f.rms.unwrap(), f.completeness.unwrap());
            assert!(rms <= 0.0015, "frame {}: RMS {rms} m", f.index);
            // The 99 % from the second frame after the gap (measured: 99.5 % or more).
            assert!(c >= 0.99, "frame {}: completeness {c}", f.index);
        }
    }
}

/// Frames `from..from + frames` of a generated `curl`, renumbered from 0, as a sequence in `dir`:
/// a sheet that is already curled on its first frame.
fn curled_from(from: usize, frames: usize, dir: &std::path::Path) {
    let picked: Vec<usize> = (from..from + frames).collect();
    write_picked_frames(SynthKind::Curl, SynthOptions::default(), &picked, dir);
}

#[test]
fn a_first_frame_curled_on_one_side_is_placed_at_its_full_size_when_grown() {
    use drape::fit::placement::Placement;
    // From frame 15 (one half curled up by about 40 degrees) and from frame 25 (the curl at its
    // tightest, 60 degrees: the plane's rectangle then has its sides the wrong way round).
    for from in [15, 25] {
        let dir = tempfile::tempdir().unwrap();
        let seq = dir.path().join("seq");
        curled_from(from, 6, &seq);
        let run = |placement: Placement| {
            let out = dir.path().join(format!("{placement:?}"));
            let options = CaptureOptions {
                placement,
                ..CaptureOptions::default()
            };
            let report = capture_into(&seq, &out, ReadOptions::default(), options);
            let name = format!("curl from {from}, {placement:?}");
            (report, figures(&name, &score(&seq, &out)))
        };
        let (plane, (_, plane_completeness, _, _)) = run(Placement::Plane);
        let (grown, f) = run(Placement::Grown);
        let [w, h] = grown.developed_size.unwrap();
        // The sheet is 0.32 x 0.24 m; the plane's placement measured 0.24 x 0.24 and 0.24 x 0.22.
        assert!(w > 0.305 && w < 0.325, "from {from}: grown width {w} m");
        assert!(h > 0.23 && h < 0.245, "from {from}: grown height {h} m");
        // Measured (6 frames): 98.7 / 98.4 % (plane 78.0 / 70.8 %), 0.37 / 0.32 mm RMS.
        check(&format!("curl from {from}, grown"), f, 0.0005, 0.98, 0.004);
        assert!(
            plane_completeness < 0.9,
            "from {from}: plane {plane_completeness}"
        );
        // The report says how the grid was placed: one fit on the plane; on the curl at its
        // tightest the grown grid is turned, its sides the other way round from the plane's.
        let (p, g) = (plane.placement.unwrap(), grown.placement.unwrap());
        assert_eq!((p.mode, p.fits, p.turned), (Placement::Plane, 1, false));
        assert_eq!(g.mode, Placement::Grown);
        assert!(g.fits > 1, "from {from}: {g:?}");
        assert_eq!(g.turned, from == 25, "from {from}: {g:?}");
        assert!(
            g.gaps.iter().flatten().all(|gap| gap.abs() < 0.005),
            "from {from}: the grown grid reaches the boundary: {g:?}"
        );
        assert!(grown
            .warnings
            .iter()
            .all(|w| !w.contains("--placement grown")));
        assert!(
            plane
                .warnings
                .iter()
                .any(|w| w.contains("--placement grown")),
            "from {from}: the plane placement's short size is warned about: {:?}",
            plane.warnings
        );
    }
}

/// The roll's first 30 frames (with colour images when `color` is given), written into a new
/// temporary folder: the folder and the sequence's path in it.
fn roll_30(
    color: Option<drape::synth::color::ColorOptions>,
) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let opts = SynthOptions {
        frames: 30,
        color,
        ..SynthOptions::default()
    };
    synth::write(&synth::generate(SynthKind::Roll, &opts).unwrap(), &seq).unwrap();
    (dir, seq)
}

#[test]
fn a_roll_past_half_a_turn_keeps_its_size_and_hides_its_ends() {
    // Frames 0-29 of the roll: 120 degrees of arc up to 200 at frame 20 (its ends behind the
    // roll) and back to 150. Measured (default options): 0.93 mm RMS, 95.5 % completeness, 6.6
    // mm drift; before the grown placement became the default and grazing parts were handled
    // (`cost::grazing`): 1.04 mm, 82.8 %, 13.8 mm.
    let (dir, seq) = roll_30(None);
    let out = dir.path().join("out");
    let report = capture_into(
        &seq,
        &out,
        ReadOptions::default(),
        CaptureOptions::default(),
    );
    let s = score(&seq, &out);
    assert_eq!(s.summary.lost_frames, 0);
    check("roll", figures("roll", &s), 0.0012, 0.93, 0.009);
    let [w, _] = report.developed_size.unwrap();
    assert!(w > 0.30, "developed width {w} m of 0.32");
    // The free-space term is set up where the roll turns its ends away, not on a frame whose
    // mesh faces the sensor everywhere (the first, its ends at 60 degrees).
    assert!(report
        .frames
        .iter()
        .any(|f| f.cost_after.free_space.is_some()));
    assert!(report.frames[0].cost_after.free_space.is_none());
    // Where both ends are turned away the report says so (frames 11-29 of these 30), and not
    // on the first frame, whose ends face the sensor at 60 degrees.
    let turned = |f: &drape::fit::FrameSummary| f.fit_quality.is_some_and(|q| q.ends_turned_away);
    assert!(report.frames.iter().filter(|f| turned(f)).count() >= 10);
    assert!(!turned(&report.frames[0]));
}

#[test]
fn a_roll_with_colour_keeps_its_place_round_the_axis() {
    // The same 30 frames with colour images (the depth images are the same bytes). Depth alone
    // leaves the roll's turn about its own axis free once the ends are hidden, and the mesh
    // slides round it (README, "The roll's slide is the mesh's own"); the appearance term holds
    // it. Measured: drift 6.58 mm without colour, 2.02 mm with it (RMS 0.93 and 1.09 mm,
    // completeness 95.5 and 95.8 %).
    let (dir, seq) = roll_30(Some(drape::synth::color::ColorOptions::default()));
    let out = dir.path().join("out");
    assert!(seq.join("color").is_dir());
    capture_into(
        &seq,
        &out,
        ReadOptions::default(),
        CaptureOptions::default(),
    );
    let with = score(&seq, &out);
    assert_eq!(with.summary.lost_frames, 0);
    check(
        "roll with colour",
        figures("roll", &with),
        0.0012,
        0.95,
        0.0025,
    );
    let depth_only = dir.path().join("depth-only");
    capture_into(
        &seq,
        &depth_only,
        ReadOptions {
            use_color: false,
            ..ReadOptions::default()
        },
        CaptureOptions::default(),
    );
    let (_, _, without, _) = figures("roll", &score(&seq, &depth_only));
    let (_, _, drift, _) = figures("roll", &with);
    assert!(
        drift < 0.5 * without,
        "drift {drift} m with colour, {without} without"
    );
}
