//! Runs never mix in one folder, every failure reaches the log, real-camera input (NaN points, a
//! row-major matrix) is handled, and every fitted frame reports its fit quality.

mod common;

use common::{drape, read_report as report, synth_cli, text};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

fn capture(seq: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["capture", s(seq), "-o", s(out), "--grid", "9x12"];
    args.extend_from_slice(extra);
    drape(&args)
}

#[test]
fn a_used_folder_is_refused_and_left_untouched() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 3);
    let o = capture(&seq, &out, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let before = snapshot(&out);
    let o = capture(&seq, &out, &[]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(t.contains("--force") && t.contains("--resume"), "{t}");
    assert!(
        before == snapshot(&out),
        "the refused run changed the folder"
    );
    // `drape synth` into a used sequence folder: refused, untouched.
    let seq_before = snapshot(&seq);
    let o = drape(&["synth", "bend", s(&seq), "--frames", "2"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--force"), "{}", text(&o));
    assert!(seq_before == snapshot(&seq));
}

#[test]
fn force_leaves_exactly_the_new_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 6);
    let o = capture(&seq, &out, &["-q", "--ply", "--registered", "--glb"]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = drape(&["synth", "flat", s(&seq), "--frames", "3", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        names(&seq.join("depth")).len(),
        3,
        "stale frames in the sequence"
    );
    assert_eq!(names(&seq.join("truth")).len(), 3);
    let o = capture(&seq, &out, &["-q", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        names(&out.join("frames")),
        ["000000.obj", "000001.obj", "000002.obj"]
    );
    assert_eq!(
        names(&out),
        [
            "frames",
            "notes.txt",
            "progress.jsonl",
            "report.json",
            "state.json"
        ]
    );
    assert_eq!(report(&out)["frames"].as_array().unwrap().len(), 3);
    let o = drape(&["eval", s(&seq), s(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    // --force and --resume together make no sense.
    let o = capture(&seq, &out, &["--force", "--resume"]);
    assert!(!o.status.success());
}

#[test]
fn a_resume_on_other_data_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, out) = (tmp.path().join("a"), tmp.path().join("out"));
    synth_cli(&a, 4);
    let o = capture(&a, &out, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
    let resume = |seq: &Path| {
        let o = capture(seq, &out, &["-q", "--resume"]);
        assert!(!o.status.success(), "{}", text(&o));
        let t = text(&o);
        assert!(t.contains("cannot resume"), "{t}");
        t
    };
    // Another sequence of the same length, frame names and options.
    let b = tmp.path().join("b");
    let o = drape(&["synth", "flat", s(&b), "--frames", "4", "--seed", "9"]);
    assert!(o.status.success());
    let t = resume(&b);
    assert!(t.contains("frame 0") && t.contains("000000.png"), "{t}");
    // The same frames with another camera.
    let c = tmp.path().join("c");
    synth_cli(&c, 4);
    let k = std::fs::read_to_string(c.join("intrinsics.json")).unwrap();
    std::fs::write(c.join("intrinsics.json"), k.replacen("525.0", "520.0", 1)).unwrap();
    assert!(resume(&c).contains("intrinsics.json"));
    // One frame re-exported.
    let d = tmp.path().join("d");
    synth_cli(&d, 4);
    let other = tmp.path().join("other");
    drape(&["synth", "flat", s(&other), "--frames", "4", "--seed", "5"]);
    std::fs::copy(other.join("depth/000002.png"), d.join("depth/000002.png")).unwrap();
    let t = resume(&d);
    assert!(t.contains("frame 2") && t.contains("000002.png"), "{t}");
    // Another frame list: frame 3 renamed.
    let e = tmp.path().join("e");
    synth_cli(&e, 4);
    for sub in ["depth", "mask"] {
        std::fs::rename(
            e.join(sub).join("000003.png"),
            e.join(sub).join("000009.png"),
        )
        .unwrap();
    }
    let t = resume(&e);
    assert!(t.contains("frame 3") && t.contains("frame list"), "{t}");
    // Other reading options.
    assert!(capture(&a, &out, &["-q", "--resume", "--stride", "3"])
        .status
        .code()
        .is_some_and(|c| c != 0));
    // The same sequence resumes.
    let o = capture(&a, &out, &["-q", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_broken_frame_is_named_in_a_log_file() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 3);
    std::fs::write(seq.join("depth/000001.png"), b"not a png").unwrap();
    let log = tmp.path().join("log.txt");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["capture", s(&seq), "-o", s(&out), "--grid", "9x12"])
        .stderr(std::fs::File::create(&log).unwrap())
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let logged = std::fs::read_to_string(&log).unwrap();
    assert!(
        logged.contains("frame 1") && logged.contains("000001.png") && logged.contains("Carried"),
        "log: {logged}"
    );
    assert!(
        !logged.contains("capture ["),
        "a progress bar in a log file: {logged}"
    );
    // Every frame broken: the first reasons are printed with the error.
    let bad = tmp.path().join("bad");
    synth_cli(&bad, 3);
    for k in 0..3 {
        std::fs::write(bad.join(format!("depth/{k:06}.png")), b"junk").unwrap();
    }
    let o = capture(&bad, &tmp.path().join("bad-out"), &["-q"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let last = err.split("error:").last().unwrap();
    assert!(
        last.contains("no frame") && (0..3).all(|k| last.contains(&format!("{k:06}.png"))),
        "{err}"
    );
}

#[test]
fn an_os_error_is_printed_once() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    synth_cli(&seq, 2);
    let file = tmp.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let o = capture(&seq, &file.join("out"), &["-q"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

#[test]
fn nan_points_are_dropped_and_the_frame_is_fitted() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 3);
    // Frame 1: a binary PLY with 40 NaN points among the others.
    let p1 = seq.join("clouds/000001.ply");
    let cloud = drape::io::ply::read_cloud(&p1).unwrap();
    let (mut pts, mut flags) = (cloud.points.clone(), cloud.boundary.clone().unwrap());
    for i in 0..40 {
        let at = i * pts.len() / 40;
        pts.insert(at, [f64::NAN, 0.0, f64::NAN]);
        flags.insert(at, i % 2 == 0);
    }
    drape::io::ply::write_cloud(&p1, &pts, Some(&flags)).unwrap();
    // Frame 2: an ascii PLY with `nan` tokens, as Open3D writes invalid points.
    let p2 = seq.join("clouds/000002.ply");
    let cloud = drape::io::ply::read_cloud(&p2).unwrap();
    let flags = cloud.boundary.unwrap();
    let mut ascii = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar boundary\nend_header\n",
        cloud.points.len() + 25
    );
    for (i, (p, b)) in cloud.points.iter().zip(&flags).enumerate() {
        if i % 100 == 0 && i / 100 < 25 {
            ascii += "nan nan nan 0\n";
        }
        ascii += &format!("{} {} {} {}\n", p[0], p[1], p[2], *b as u8);
    }
    std::fs::write(&p2, ascii).unwrap();
    let o = capture(&seq, &out, &["-q", "--layout", "clouds"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = report(&out);
    for (k, dropped) in [(0, 0), (1, 40), (2, 25)] {
        let f = &r["frames"][k];
        assert_eq!(f["status"], "fitted", "frame {k}: {f}");
        assert_eq!(f["non_finite_points"], dropped, "frame {k}");
        assert!(f["fit_quality"]["data_coverage"].as_f64().unwrap() > 0.9);
    }
}

#[test]
fn a_row_major_intrinsics_matrix_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 2);
    std::fs::write(
        seq.join("intrinsics.json"),
        r#"{"width":640,"height":480,"intrinsic_matrix":[525,0,319.5,0,525,239.5,0,0,1]}"#,
    )
    .unwrap();
    let o = capture(&seq, &out, &["-q"]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(
        t.contains("intrinsic_matrix") && t.contains("row-major") && t.contains("column-major"),
        "{t}"
    );
    assert!(!out.exists(), "a refused run created its output folder");
}

#[test]
fn a_skewed_intrinsics_matrix_is_refused_and_a_float_size_read() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 2);
    let write = |k: &str| std::fs::write(seq.join("intrinsics.json"), k).unwrap();
    write(r#"{"width":640,"height":480,"intrinsic_matrix":[525,0,0,6,525,0,319.5,239.5,1]}"#);
    let o = capture(&seq, &out, &["-q"]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(t.contains("intrinsics.json") && t.contains("skew"), "{t}");
    assert!(!out.exists(), "a refused run created its output folder");
    // The synthesised camera with its size written as floats: the same capture.
    write(r#"{"width":640.0,"height":480.0,"intrinsic_matrix":[525,0,0,0,525,0,319.5,239.5,1]}"#);
    let o = capture(&seq, &out, &["-q"]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn fit_quality_is_in_every_fitted_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 4);
    let blank = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(640, 480);
    blank.save(seq.join("depth/000002.png")).unwrap();
    let o = capture(&seq, &out, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("developed") && t.contains("from the sensor"),
        "{t}"
    );
    assert!(t.contains("fit quality") && t.contains("coverage"), "{t}");
    let r = report(&out);
    let frames = r["frames"].as_array().unwrap();
    for f in frames {
        let q = &f["fit_quality"];
        if f["status"] == "fitted" {
            for key in [
                "data_to_mesh_rms",
                "data_to_mesh_p95",
                "data_coverage",
                "stretch_mean_abs",
                "stretch_max_abs",
            ] {
                let v = q[key].as_f64().unwrap_or_else(|| panic!("{key} in {f}"));
                assert!(v.is_finite() && v >= 0.0, "{key} = {v}");
            }
            // Generated sensor noise: about 1.1 mm at 1.06 m.
            let rms = q["data_to_mesh_rms"].as_f64().unwrap();
            assert!(rms > 0.5e-3 && rms < 2e-3, "rms {rms}");
            assert!(q["data_coverage"].as_f64().unwrap() > 0.9);
            assert!(rms < f["rms_residual"].as_f64().unwrap());
        } else {
            assert!(q.is_null(), "a carried frame has no fit quality: {f}");
        }
    }
    assert_eq!(frames[2]["status"], "carried");
}

#[test]
fn eval_needs_ground_truth_and_the_whole_sequence() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 3);
    assert!(capture(&seq, &out, &["-q"]).status.success());
    let plain = tmp.path().join("plain");
    std::fs::create_dir_all(plain.join("depth")).unwrap();
    std::fs::copy(seq.join("intrinsics.json"), plain.join("intrinsics.json")).unwrap();
    let o = drape(&["eval", s(&plain), s(&out)]);
    assert!(!o.status.success());
    assert!(text(&o).contains("drape synth"), "{}", text(&o));
    let longer = tmp.path().join("longer");
    synth_cli(&longer, 5);
    let o = drape(&["eval", s(&longer), s(&out)]);
    assert!(!o.status.success());
    assert!(text(&o).contains("subset"), "{}", text(&o));
}
