//! The appearance (colour) term on generated sequences with registered colour images: drift with
//! colour against drift without, on short versions (12 frames, 640x480, 15x20 grid) of the
//! README's Colour table, with the tolerances stated here. Also the colour input's errors and the
//! material presets on the command line.

mod common;

use common::*;
use std::path::Path;

const FRAMES: &str = "12";

fn synth(kind: &str, dir: &Path, extra: &[&str]) {
    let mut args = vec![
        "synth",
        kind,
        dir.to_str().unwrap(),
        "--frames",
        FRAMES,
        "--color",
    ];
    args.extend_from_slice(extra);
    let o = drape(&args);
    assert!(o.status.success(), "{}", text(&o));
}

/// With and without colour on one sequence, cloth preset.
fn with_and_without(
    kind: &str,
    synth_flags: &[&str],
    material: &str,
) -> ((f64, f64, f64, f64), (f64, f64, f64, f64)) {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth(kind, &seq, synth_flags);
    let on = capture_cli(&seq, &dir.path().join("on"), &["--material", material]);
    let off = capture_cli(
        &seq,
        &dir.path().join("off"),
        &["--material", material, "--no-color"],
    );
    (on, off)
}

#[test]
fn stretching_blanket_light_sensor() {
    let (on, off) = with_and_without("blanket", &["--sensor", "light"], "cloth");
    // Measured (12 frames): with colour drift 0.5 mm, without 1.7 mm.
    assert!(on.2 < 0.002, "drift with colour {} m >= 2 mm", on.2);
    assert!(
        on.2 < 0.6 * off.2,
        "drift {} m not well below {} m without colour",
        on.2,
        off.2
    );
    assert!(on.0 < 0.001, "RMS {} m >= 1 mm", on.0);
    assert!(on.1 >= 0.995, "completeness {} < 99.5%", on.1);
}

#[test]
fn stretching_blanket_stereo_like_noise() {
    let (on, off) = with_and_without("blanket", &["--sensor", "stereo"], "cloth");
    assert!(on.2 < 0.003, "drift with colour {} m >= 3 mm", on.2);
    assert!(
        on.2 < 0.8 * off.2,
        "drift {} m not below {} m without colour",
        on.2,
        off.2
    );
    assert!(on.0 < 0.003, "RMS {} m >= 3 mm", on.0);
    assert!(on.1 >= 0.95, "completeness {} < 95%", on.1);
}

#[test]
fn stretching_wave_with_colour() {
    let (on, off) = with_and_without("wave", &[], "cloth");
    assert!(on.2 < 0.003, "drift with colour {} m >= 3 mm", on.2);
    assert!(
        on.2 < 0.5 * off.2,
        "drift {} m not well below {} m without colour",
        on.2,
        off.2
    );
}

#[test]
fn isometric_paper_is_not_worse_with_colour() {
    let (on, off) = with_and_without("bend", &[], "paper");
    assert!(
        on.2 <= off.2,
        "drift with colour {} m > {} m without",
        on.2,
        off.2
    );
    assert!(
        on.0 <= off.0 + 0.00005,
        "RMS with colour {} m > {} m without",
        on.0,
        off.0
    );
    assert!(
        on.1 >= off.1 - 0.002,
        "completeness {} < {} without",
        on.1,
        off.1
    );
}

#[test]
fn page_curl_is_not_worse_with_colour_on_its_tightest_frames() {
    // 30 frames: the curl is tightest (60 degrees) at frames 24-28, where the curled edge is
    // seen at 65-70 degrees. Measured: with colour 0.35 / 0.44 mm RMS (mean / worst frame),
    // without 0.37 / 0.47 mm; before the boundary's footprint weighting, 0.38 / 0.60 mm.
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let o = drape(&[
        "synth",
        "curl",
        seq.to_str().unwrap(),
        "--frames",
        "30",
        "--color",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let mut worst = Vec::new();
    for (name, extra) in [("on", None), ("off", Some("--no-color"))] {
        let out = dir.path().join(name);
        let mut args = vec![
            "capture",
            seq.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend(["-q"].into_iter().chain(extra));
        let o = drape(&args);
        assert!(o.status.success(), "{}", text(&o));
        let r = score(&seq, &out);
        let f = figures(name, &r);
        worst.push((f, r.summary.rms_max.unwrap()));
    }
    let ((on, on_worst), (off, off_worst)) = (worst[0], worst[1]);
    assert!(
        on_worst <= off_worst,
        "worst frame's RMS with colour {on_worst} m > {off_worst} m without"
    );
    assert!(
        on.0 <= off.0,
        "RMS with colour {} m > {} m without",
        on.0,
        off.0
    );
    assert!(
        on.2 < 0.5 * off.2,
        "drift {} m not well below {} m",
        on.2,
        off.2
    );
}

#[test]
fn blurred_colour_with_gain_changes_still_pins_the_cloth() {
    let (on, off) = with_and_without(
        "blanket",
        &["--sensor", "light", "--color-blur", "1.5"],
        "cloth",
    );
    assert!(
        on.2 < 0.7 * off.2,
        "drift {} m not below {} m without colour",
        on.2,
        off.2
    );
}

#[test]
fn colour_of_the_wrong_size_is_a_carried_frame_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let o = drape(&[
        "synth",
        "flat",
        seq.to_str().unwrap(),
        "--frames",
        "4",
        "--color",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let bad = seq.join("color").join("000002.png");
    image::RgbImage::new(20, 10).save(&bad).unwrap();
    let out = dir.path().join("out");
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = read_report(&out);
    let f = &report["frames"][2];
    assert_eq!(f["status"], "carried");
    let reason = f["reason"].as_str().unwrap();
    assert!(
        reason.contains("000002.png") && reason.contains("20x10") && reason.contains("640x480"),
        "{reason}"
    );
    assert_eq!(report["frames"][3]["status"], "fitted");
    // A missing colour image stops the run at the start, naming it.
    std::fs::remove_file(seq.join("color").join("000001.png")).unwrap();
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(t.contains("000001.png") && t.contains("--no-color"), "{t}");
    // --no-color ignores the folder.
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--no-color",
        "--force",
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn material_presets_and_explicit_weights_in_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let o = drape(&[
        "synth",
        "flat",
        seq.to_str().unwrap(),
        "--frames",
        "2",
        "--color",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let options = |extra: &[&str]| -> serde_json::Value {
        let out = dir.path().join("out");
        let mut args = vec![
            "capture",
            seq.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--force",
            "-q",
        ];
        args.extend_from_slice(extra);
        let o = drape(&args);
        assert!(o.status.success(), "{}", text(&o));
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        r["options"].clone()
    };
    let paper = options(&[]);
    assert_eq!(paper["weights"]["inextensibility"], 10.0);
    assert_eq!(paper["appearance"]["weight"], 1000.0);
    let cloth = options(&["--material", "cloth"]);
    assert_eq!(cloth["weights"]["inextensibility"], 0.3);
    let both = options(&[
        "--material",
        "cloth",
        "--inextensibility-weight",
        "2",
        "--color-weight",
        "50",
    ]);
    assert_eq!(both["weights"]["inextensibility"], 2.0);
    assert_eq!(both["appearance"]["weight"], 50.0);
    // The summary's per-frame stage times list the colour term's set-up when it ran.
    let summary = |extra: &[&str]| -> String {
        let out = dir.path().join("summary");
        let mut args = vec![
            "capture",
            seq.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        args.push("--force");
        args.extend_from_slice(extra);
        let o = drape(&args);
        assert!(o.status.success(), "{}", text(&o));
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        let line = stdout.lines().find(|l| l.contains("ms per frame"));
        line.unwrap_or_else(|| panic!("no stage times in {stdout}"))
            .to_string()
    };
    assert!(summary(&[]).contains("+ appearance "));
    assert!(!summary(&["--no-color"]).contains("appearance"));
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        dir.path().join("x").to_str().unwrap(),
        "--color-weight=-1",
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("color-weight"), "{}", text(&o));
}

#[test]
fn texture_from_color_unwraps_the_printed_pattern() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let o = drape(&[
        "synth",
        "bend",
        seq.to_str().unwrap(),
        "--frames",
        "3",
        "--color",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("out");
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let render = dir.path().join("render");
    let o = drape(&[
        "render",
        out.to_str().unwrap(),
        "--texture-from-color",
        "--atlas-width",
        "256",
        "--supersample",
        "1",
        "-o",
        render.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(render.join("000002.png").is_file());
    // The atlas is the sheet's print, seen through frame 0's exposure: compare with the pattern
    // at each texel's material point, under the grid's unknown flip of u and v.
    let atlas = image::open(render.join("atlas.png")).unwrap().to_rgb8();
    let (w, h) = (atlas.width() as f64, atlas.height() as f64);
    let (gain, offset) = drape::synth::color::ColorOptions::default().exposure(0);
    let opts = drape::synth::SynthOptions::default();
    let mut best = f64::INFINITY;
    for (fu, fv) in [(false, false), (true, false), (false, true), (true, true)] {
        let mut diff = 0.0;
        let mut n = 0.0;
        for ty in (0..atlas.height()).step_by(3) {
            for tx in (0..atlas.width()).step_by(3) {
                let mut u = (tx as f64 + 0.5) / w;
                let mut v = (ty as f64 + 0.5) / h;
                if fu {
                    u = 1.0 - u;
                }
                if fv {
                    v = 1.0 - v;
                }
                let p = drape::synth::color::pattern(u * opts.sheet_width, v * opts.sheet_height);
                let a = atlas.get_pixel(tx, ty);
                for d in 0..3 {
                    diff += (a[d] as f64 - (gain * p[d] + offset).clamp(0.0, 255.0)).abs();
                    n += 1.0;
                }
            }
        }
        best = best.min(diff / n);
    }
    // Measured: 13 levels (the mesh's border stops short of the sheet's edge, the
    // pattern's sharp print edges are resampled twice).
    eprintln!("atlas: mean difference to the print {best:.1} levels");
    assert!(best < 20.0, "mean difference to the print {best} levels");
    // The glTF export embeds it.
    let o = drape(&[
        "export",
        out.to_str().unwrap(),
        "--texture-from-color",
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let glb = std::fs::read(out.join("sequence.glb")).unwrap();
    assert!(glb.windows(9).any(|w| w == b"image/png"));
    assert!(out.join("atlas.png").is_file());
    // Without colour images it is an error naming the folder.
    std::fs::remove_dir_all(seq.join("color")).unwrap();
    let o = drape(&["export", out.to_str().unwrap(), "--texture-from-color"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("color"), "{}", text(&o));
}

#[test]
fn killed_then_resumed_with_colour_equals_uninterrupted() {
    let lines = |p: &Path| {
        std::fs::read_to_string(p)
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let frames = 40;
    let o = drape(&[
        "synth",
        "flat",
        seq.to_str().unwrap(),
        "--frames",
        "40",
        "--color",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        a.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
        .args([
            "capture",
            seq.to_str().unwrap(),
            "-o",
            b.to_str().unwrap(),
            "-q",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let journal = b.join("progress.jsonl");
    let t = std::time::Instant::now();
    while lines(&journal) < 5 && t.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done = lines(&journal);
    assert!(
        done >= 5 && done < frames,
        "not interrupted part-way ({done} frames done)"
    );
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        b.to_str().unwrap(),
        "-q",
        "--resume",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for k in 0..frames {
        let name = format!("frames/{k:06}.obj");
        let x = std::fs::read(a.join(&name)).unwrap();
        let y = std::fs::read(b.join(&name)).unwrap();
        assert!(
            x == y,
            "{name} differs between the uninterrupted and the resumed run"
        );
    }
}

/// Keyframes (`--color-keyframes`) change the reference during the run; a tracker restored from
/// the state saved after a keyframe that sampled cells anew continues exactly as the
/// uninterrupted one (the refreshed reference is part of the saved state).
#[test]
fn keyframe_refresh_is_saved_and_resumed_exactly() {
    use drape::fit::problem::StageTimes;
    use drape::fit::tracker::TrackerState;
    use drape::fit::{CaptureOptions, Tracker};
    use drape::io::sequence::{ReadOptions, Sequence};
    let dir = tempfile::tempdir().unwrap();
    let seq_dir = dir.path().join("seq");
    synth("blanket", &seq_dir, &["--sensor", "light"]);
    let seq = Sequence::open(&seq_dir, ReadOptions::default()).unwrap();
    let mut options = CaptureOptions::default();
    options.appearance.keyframe_interval = 2;
    let frames: Vec<_> = (0..seq.len()).map(|k| seq.load(k).unwrap()).collect();
    let run = |tracker: &mut Tracker, range: std::ops::Range<usize>| -> Vec<Vec<[f64; 3]>> {
        range
            .map(|k| {
                let l = &frames[k];
                let r = tracker.track_with_color(
                    k,
                    &seq.frames[k].name,
                    &l.frame,
                    l.color.as_ref(),
                    StageTimes::default(),
                );
                r.grid.unwrap().positions
            })
            .collect()
    };
    let mut whole = Tracker::new(options).unwrap();
    let all = run(&mut whole, 0..seq.len());
    let split = 7;
    let mut first = Tracker::new(options).unwrap();
    let mut resumed = run(&mut first, 0..split);
    let saved: TrackerState = first.state();
    assert!(
        saved.appearance_reference.is_some(),
        "no keyframe sampled cells anew in the first {split} frames"
    );
    assert_eq!(
        saved.appearance_reference.as_ref(),
        first.appearance_reference()
    );
    // The checkpoint's JSON holds the same samples (values to JSON's float precision).
    let read: TrackerState = serde_json::from_str(&serde_json::to_string(&saved).unwrap()).unwrap();
    let (a, b) = (
        saved.appearance_reference.as_ref().unwrap(),
        read.appearance_reference.as_ref().unwrap(),
    );
    assert_eq!(a.samples.len(), b.samples.len());
    for (p, q) in a.samples.iter().zip(&b.samples) {
        assert_eq!(p.vertices, q.vertices);
        assert!((p.value - q.value).abs() <= 1e-12 * p.value.abs().max(1.0));
    }
    let mut second = Tracker::new(options).unwrap();
    second.restore(&saved).unwrap();
    assert_eq!(
        second.appearance_frame(),
        None,
        "the saved reference is used as is"
    );
    resumed.extend(run(&mut second, split..seq.len()));
    assert_eq!(all, resumed);
    // Keyframes off: the reference is the first frame's, taken again from its image on resume.
    let mut off = Tracker::new(CaptureOptions::default()).unwrap();
    run(&mut off, 0..split);
    assert!(off.state().appearance_reference.is_none());
}
