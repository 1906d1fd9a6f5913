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
