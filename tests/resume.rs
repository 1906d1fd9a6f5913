//! `drape capture --resume` after the run was killed gives the same meshes as an uninterrupted
//! run, and nothing half-written is left under a final name.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn drape() -> Command {
    Command::new(env!("CARGO_BIN_EXE_drape"))
}

fn lines(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

/// `drape synth KIND SEQ --frames N EXTRA...`, which must succeed.
fn synth(kind: &str, seq: &Path, frames: usize, extra: &[&str]) {
    assert!(drape()
        .args(["synth", kind])
        .arg(seq)
        .args(["--frames", &frames.to_string()])
        .args(extra)
        .status()
        .unwrap()
        .success());
}

/// `drape capture SEQ -o OUT -q EXTRA...`.
fn capture(seq: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    drape()
        .arg("capture")
        .arg(seq)
        .arg("-o")
        .arg(out)
        .arg("-q")
        .args(extra)
        .output()
        .unwrap()
}

/// Starts `drape capture SEQ -o OUT -q EXTRA...` and kills it once its journal holds 5 frames;
/// returns the frames done (checked to be at least 5 and fewer than `frames`).
fn capture_killed_part_way(seq: &Path, out: &Path, extra: &[&str], frames: usize) -> usize {
    let mut child = drape()
        .arg("capture")
        .arg(seq)
        .arg("-o")
        .arg(out)
        .arg("-q")
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let journal = out.join("progress.jsonl");
    let t = Instant::now();
    while lines(&journal) < 5 && t.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done = lines(&journal);
    assert!(
        done >= 5 && done < frames,
        "the run was not interrupted part-way ({done} frames done)"
    );
    done
}

#[test]
fn killed_then_resumed_equals_uninterrupted() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let frames = 60;
    synth("flat", &seq, frames, &[]);
    assert!(capture(&seq, &a, &[]).status.success());

    // Start a second run and kill it part-way.
    capture_killed_part_way(&seq, &b, &[], frames);
    assert!(
        !b.join("report.json").exists(),
        "a killed run left a report that looks complete"
    );
    for entry in std::fs::read_dir(b.join("frames")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(
            !name.ends_with(".obj") || !name.starts_with('.'),
            "temporary file {name} left"
        );
    }

    let out = capture(&seq, &b, &["--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["complete"], true);
    assert_eq!(report["frames"].as_array().unwrap().len(), frames);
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

#[test]
fn resume_with_other_options_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    let out = tmp.path().join("out");
    synth("flat", &seq, 3, &[]);
    assert!(capture(&seq, &out, &[]).status.success());
    // The finished capture's report and journal, which a refused resume must leave as they
    // are (before session 27 it replaced the report by an empty partial one).
    let report = std::fs::read(out.join("report.json")).unwrap();
    let journal = std::fs::read(out.join("progress.jsonl")).unwrap();
    for other in [
        &["--grid", "9x12"][..],
        &["--roi", "0,0,400,480"][..],
        &["--min-depth", "0.2"][..],
    ] {
        let o = capture(&seq, &out, &[&["--resume"][..], other].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{other:?}");
        assert!(err.contains("cannot resume"), "{other:?}: {err}");
        assert!(err.contains("left as it was"), "{other:?}: {err}");
        assert!(
            std::fs::read(out.join("report.json")).unwrap() == report,
            "{other:?}"
        );
        assert!(
            std::fs::read(out.join("progress.jsonl")).unwrap() == journal,
            "{other:?}"
        );
    }
}

#[test]
fn resume_checks_the_colour_images_too() {
    // Colour is read: turning it off, or a colour image of a frame already done that changed,
    // refuses the resume (before session 27 both went on, the first fitting the rest of the
    // frames without colour).
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    let out = tmp.path().join("out");
    synth("bend", &seq, 3, &["--color"]);
    let capture = |extra: &[&str]| capture(&seq, &out, extra);
    assert!(capture(&[]).status.success());
    assert!(capture(&["--resume"]).status.success());
    let o = capture(&["--resume", "--no-color"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("reading options differ"), "{err}");
    let colour = seq.join("color/000001.png");
    let mut image = image::open(&colour).unwrap().to_rgb8();
    image.get_pixel_mut(0, 0).0[0] ^= 0xff;
    image.save(&colour).unwrap();
    let o = capture(&["--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("cannot resume"), "{err}");
    assert!(err.contains("000001"), "{err}");
}

#[test]
fn resume_writes_the_same_per_frame_outputs_or_is_refused() {
    // meshes/ (--ply) and registered/ (--registered) hold one file per frame: a resume that
    // drops a flag would leave the folder with the frames before the interruption only, one
    // that adds it the frames after (before session 27 both went on, exit 0). A finished
    // capture writes no frame on resume, so a flag may be dropped there.
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    let out = tmp.path().join("out");
    let frames = 60;
    synth("flat", &seq, frames, &[]);
    let capture = |extra: &[&str]| capture(&seq, &out, extra);
    let done = capture_killed_part_way(&seq, &out, &["--ply"], frames);
    let journal = out.join("progress.jsonl");
    for (extra, needle) in [
        (&["--resume"][..], "resume with --ply too"),
        (
            &["--resume", "--ply", "--registered"][..],
            "resume without --registered",
        ),
    ] {
        let o = capture(extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?}");
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
    assert!(!out.join("registered").exists());
    assert_eq!(lines(&journal), done);
    assert!(capture(&["--resume", "--ply"]).status.success());
    assert_eq!(
        std::fs::read_dir(out.join("meshes")).unwrap().count(),
        frames
    );
    // Finished: resuming without --ply writes nothing, and is allowed.
    assert!(capture(&["--resume"]).status.success());
}
