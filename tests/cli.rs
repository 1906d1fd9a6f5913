//! The `drape` command line on tiny sequences in temporary folders: the happy path, and bad
//! input that must give a clear error and a non-zero exit, never a panic.

mod common;

use common::{drape, read_report, synth_cli, text};

#[test]
fn synth_capture_eval() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 3);
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--grid",
        "9x12",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("3 fitted, 0 carried, 0 skipped of 3"),
        "{}",
        text(&o)
    );
    for k in 0..3 {
        let obj = std::fs::read_to_string(out.join(format!("frames/{k:06}.obj"))).unwrap();
        assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 9 * 12);
        assert_eq!(obj.lines().filter(|l| l.starts_with("vt ")).count(), 9 * 12);
        assert_eq!(
            obj.lines().filter(|l| l.starts_with("f ")).count(),
            2 * 8 * 11
        );
    }
    let report: serde_json::Value = read_report(&out);
    assert_eq!(report["complete"], true);
    assert_eq!(report["frames"].as_array().unwrap().len(), 3);
    assert_eq!(report["options"]["rows"], 9);
    assert_eq!(report["frames"][1]["status"], "fitted");
    assert!(
        report["frames"][1]["cost_after"].as_array().unwrap().len() == 5,
        "five terms after the first frame"
    );
    let o = drape(&["eval", seq.to_str().unwrap(), out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("rms error (mm)"));
}

#[test]
fn an_empty_depth_frame_is_carried_and_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 3);
    let blank = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(640, 480);
    blank.save(seq.join("depth/000001.png")).unwrap();
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = read_report(&out);
    assert_eq!(report["frames"][1]["status"], "carried");
    assert!(report["frames"][1]["reason"].as_str().unwrap().len() > 5);
    assert!(out.join("frames/000001.obj").exists());
    assert_eq!(report["frames"][2]["status"], "fitted");
}

#[test]
fn bad_input_gives_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let out_s = out.to_str().unwrap();
    // A folder that does not exist.
    let missing = tmp.path().join("nope");
    let o = drape(&["capture", missing.to_str().unwrap(), "-o", out_s]);
    assert!(!o.status.success());
    assert!(text(&o).contains("nope"), "{}", text(&o));
    // An empty folder.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = drape(&["capture", empty.to_str().unwrap(), "-o", out_s]);
    assert!(!o.status.success());
    assert!(text(&o).contains("empty"), "{}", text(&o));
    // Malformed intrinsics.
    let seq = tmp.path().join("seq");
    synth_cli(&seq, 2);
    std::fs::write(seq.join("intrinsics.json"), "{\"width\": 640}").unwrap();
    let o = drape(&["capture", seq.to_str().unwrap(), "-o", out_s]);
    assert!(!o.status.success());
    assert!(text(&o).contains("intrinsics.json"), "{}", text(&o));
    // A depth frame that is not a PNG: recorded as carried with a reason naming the file, the
    // run goes on; with --strict it stops with an error naming the file.
    let seq = tmp.path().join("seq2");
    synth_cli(&seq, 3);
    std::fs::write(seq.join("depth/000001.png"), b"not a png at all").unwrap();
    let o = drape(&["capture", seq.to_str().unwrap(), "-o", out_s]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = read_report(&out);
    assert_eq!(report["frames"][1]["status"], "carried");
    assert!(report["frames"][1]["reason"]
        .as_str()
        .unwrap()
        .contains("000001.png"));
    assert_eq!(report["frames"][2]["status"], "fitted");
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out_s,
        "--strict",
        "--force",
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("000001.png"), "{}", text(&o));
    assert!(!text(&o).contains("panicked"), "{}", text(&o));
    // The frame before the stop is written and in the partial report, its quality measured.
    let report: serde_json::Value = read_report(&out);
    assert_eq!(report["complete"], false);
    assert_eq!(report["frames"].as_array().map(|f| f.len()), Some(1));
    assert_eq!(report["frames"][0]["status"], "fitted");
    assert!(report["frames"][0]["fit_quality"].is_object());
    assert!(out.join("frames/000000.obj").is_file());
    // A bad option.
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out_s,
        "--grid",
        "2x20",
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("grid"), "{}", text(&o));
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out_s,
        "--temporal-weight=-1",
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("temporal-weight"), "{}", text(&o));
}

#[test]
fn synth_sets_the_camera_and_the_sheet() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("small");
    let path = seq.to_str().unwrap();
    let o = drape(&[
        "synth", "bend", path, "--frames", "2", "--camera", "320x240",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let k: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(seq.join("intrinsics.json")).unwrap())
            .unwrap();
    assert_eq!(
        (k["width"].as_u64(), k["height"].as_u64()),
        (Some(320), Some(240))
    );
    // The focal length and principal point scale with the image: the same field of view.
    let m: Vec<f64> = serde_json::from_value(k["intrinsic_matrix"].clone()).unwrap();
    assert_eq!((m[0], m[4], m[6], m[7]), (262.5, 262.5, 159.5, 119.5));
    let depth = image::open(seq.join("depth/000000.png")).unwrap();
    assert_eq!((depth.width(), depth.height()), (320, 240));
    // A card on a wider lens; its truth grid keeps the 5 mm spacing.
    let o = drape(&[
        "synth",
        "bend",
        path,
        "--frames",
        "2",
        "--sheet",
        "0.16x0.12",
        "--focal",
        "400",
        "--force",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(seq.join("truth.json")).unwrap()).unwrap();
    assert_eq!(truth["sheet_width"], 0.16);
    assert_eq!(
        (truth["truth_cols"].as_u64(), truth["truth_rows"].as_u64()),
        (Some(33), Some(25))
    );
    let k: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(seq.join("intrinsics.json")).unwrap())
            .unwrap();
    assert_eq!(k["width"], 640);
    assert_eq!(k["intrinsic_matrix"][0], 400.0);
    // Bad values: a clear error and a non-zero exit.
    for (flag, value, message) in [
        ("--camera", "320", "is not WIDTHxHEIGHT"),
        ("--sheet", "2x1", "sheet-width: 2 m is not in (0, 1] m"),
        ("--focal=-5", "", "focal length -5 must be positive"),
    ] {
        let mut args = vec!["synth", "bend", path, "--force", flag];
        if !value.is_empty() {
            args.push(value);
        }
        let o = drape(&args);
        assert!(!o.status.success(), "{flag} {value}");
        assert!(text(&o).contains(message), "{flag} {value}: {}", text(&o));
    }
}
