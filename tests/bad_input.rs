//! Messy capture folders: each broken frame is recorded with a reason naming its file and the
//! run goes on; what stops a run gives a non-zero exit and a message naming the problem.

mod common;

use common::{drape, read_report, synth_cli, text};
use std::path::Path;

/// Corrupts frame 1 with `damage`, captures, and checks frame 1 is carried with a reason that
/// names the file and contains `words`, while frames 0 and 2 are fitted.
fn frame_is_carried(layout: &str, file: &str, damage: impl Fn(&Path), words: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    synth_cli(&seq, 3);
    damage(&seq.join(file));
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--layout",
        layout,
    ]);
    assert!(o.status.success(), "{file}: {}", text(&o));
    let report: serde_json::Value = read_report(&out);
    let f = &report["frames"][1];
    assert_eq!(f["status"], "carried", "{file}: {f}");
    let reason = f["reason"].as_str().unwrap();
    let stem = Path::new(file).file_name().unwrap().to_str().unwrap();
    assert!(reason.contains(stem), "{file}: {reason}");
    assert!(
        reason.to_lowercase().contains(&words.to_lowercase()),
        "{file}: '{reason}' lacks '{words}'"
    );
    assert_eq!(report["frames"][0]["status"], "fitted");
    assert_eq!(report["frames"][2]["status"], "fitted");
    assert!(!text(&o).contains("panicked"));
}

fn write_png_u8(path: &Path, w: u32, h: u32) {
    image::ImageBuffer::<image::Luma<u8>, Vec<u8>>::from_pixel(w, h, image::Luma([200]))
        .save(path)
        .unwrap();
}

#[test]
fn broken_depth_frames_are_carried_with_reasons() {
    frame_is_carried(
        "range",
        "depth/000001.png",
        |p| write_png_u8(p, 640, 480),
        "16-bit",
    );
    frame_is_carried(
        "range",
        "depth/000001.png",
        |p| {
            image::ImageBuffer::<image::Rgb<u8>, Vec<u8>>::new(640, 480)
                .save(p)
                .unwrap()
        },
        "16-bit",
    );
    frame_is_carried(
        "range",
        "depth/000001.png",
        |p| {
            let b = std::fs::read(p).unwrap();
            std::fs::write(p, &b[..b.len() / 2]).unwrap();
        },
        "000001.png",
    );
    frame_is_carried(
        "range",
        "depth/000001.png",
        |p| {
            image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(320, 240)
                .save(p)
                .unwrap()
        },
        "320",
    );
    frame_is_carried(
        "range",
        "mask/000001.png",
        |p| write_png_u8(p, 100, 100),
        "100",
    );
}

#[test]
fn broken_clouds_are_carried_with_reasons() {
    let header = |n: usize| {
        format!("ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n")
    };
    frame_is_carried(
        "clouds",
        "clouds/000001.ply",
        |p| {
            let b = std::fs::read(p).unwrap();
            std::fs::write(p, &b[..b.len() / 2]).unwrap();
        },
        "000001.ply",
    );
    frame_is_carried(
        "clouds",
        "clouds/000001.ply",
        |p| std::fs::write(p, header(3) + "0 0 1\n1 0 1\n").unwrap(),
        "000001.ply",
    );
    frame_is_carried(
        "clouds",
        "clouds/000001.ply",
        |p| std::fs::write(p, header(2) + "0 0 1\nnan 0 1\n").unwrap(),
        "1 non-finite points dropped",
    );
    frame_is_carried(
        "clouds",
        "clouds/000001.ply",
        |p| std::fs::write(p, header(2) + "0 zero 1\n1 0 1\n").unwrap(),
        "000001.ply",
    );
    frame_is_carried(
        "clouds",
        "clouds/000001.ply",
        |p| {
            std::fs::write(
                p,
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n",
            )
            .unwrap()
        },
        "000001.ply",
    );
}

#[test]
fn runs_that_cannot_go_on_fail_clearly() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    synth_cli(&seq, 3);
    // Intrinsics of another size than every depth frame: nothing can be fitted.
    let k = std::fs::read_to_string(seq.join("intrinsics.json")).unwrap();
    std::fs::write(seq.join("intrinsics.json"), k.replace("640", "800")).unwrap();
    let out = tmp.path().join("out");
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--layout",
        "range",
    ]);
    assert!(!o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("no frame"), "{}", text(&o));
    // A mask folder with a frame's mask missing.
    let seq = tmp.path().join("seq2");
    synth_cli(&seq, 3);
    std::fs::remove_file(seq.join("mask/000002.png")).unwrap();
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("000002"), "{}", text(&o));
    // A depth image missing while its mask is there: the run goes on over the depth images,
    // with a warning naming the mask that matches no frame.
    let seq = tmp.path().join("seq5");
    synth_cli(&seq, 3);
    std::fs::remove_file(seq.join("depth/000001.png")).unwrap();
    let out5 = tmp.path().join("out5");
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out5.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let warning = "holds 1 file(s) matching no depth image by stem (000001.png)";
    assert!(text(&o).contains(warning), "{}", text(&o));
    let report: serde_json::Value = read_report(&out5);
    assert_eq!(report["frames"].as_array().unwrap().len(), 2);
    assert!(
        report["warnings"].to_string().contains(warning),
        "{}",
        report["warnings"]
    );
    // An output folder that cannot be created (a file is in the way).
    let file = tmp.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let blocked = file.join("out");
    let seq = tmp.path().join("seq3");
    synth_cli(&seq, 3);
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        blocked.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("a-file"), "{}", text(&o));
    // Frame names that do not sort as plain strings: natural order is used.
    let seq = tmp.path().join("seq4");
    synth_cli(&seq, 3);
    for (from, to) in [("000000", "f2"), ("000001", "f10"), ("000002", "f9")] {
        for (dir, ext) in [("depth", "png"), ("mask", "png"), ("clouds", "ply")] {
            std::fs::rename(
                seq.join(format!("{dir}/{from}.{ext}")),
                seq.join(format!("{dir}/{to}.{ext}")),
            )
            .unwrap();
        }
    }
    let out4 = tmp.path().join("out4");
    let o = drape(&[
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out4.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = read_report(&out4);
    let names: Vec<&str> = report["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["f2", "f9", "f10"]);
}
