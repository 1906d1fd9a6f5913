//! Shared helpers of the integration tests: generated sequences in temporary folders, captures.

#![allow(dead_code)]

use drape::capture::{self, CaptureReport, ObjWriter};
use drape::eval::{self, EvalOptions, EvalReport};
use drape::fit::CaptureOptions;
use drape::io::sequence::{ReadOptions, Sequence};
use drape::synth::{self, SynthKind, SynthOptions, SynthSequence};
use std::path::Path;

/// Writes a generated sequence of `frames` frames into `dir`.
pub fn synth_into(dir: &Path, kind: SynthKind, frames: usize) {
    let opts = SynthOptions {
        frames,
        ..SynthOptions::default()
    };
    let seq = synth::generate(kind, &opts).expect("generate");
    synth::write(&seq, dir).expect("write");
}

/// Writes to `dir` the generated frames `picked` of `kind` (with `opts`, whose frame count is
/// set to theirs), renumbered from 0.
pub fn write_picked_frames(
    kind: SynthKind,
    opts: SynthOptions,
    picked: &[usize],
    dir: &Path,
) -> SynthSequence {
    let opts = SynthOptions {
        frames: picked.len(),
        ..opts
    };
    let frames = picked
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let mut f = synth::generate_frame(kind, &opts, i).expect("generate");
            f.index = k;
            f
        })
        .collect();
    let seq = SynthSequence {
        kind,
        options: opts.clone(),
        intrinsics: opts.camera,
        frames,
    };
    synth::write(&seq, dir).expect("write");
    seq
}

/// Captures `seq_dir` into `out_dir` with the given options; returns the report.
pub fn capture_into(
    seq_dir: &Path,
    out_dir: &Path,
    read: ReadOptions,
    options: CaptureOptions,
) -> CaptureReport {
    let seq = Sequence::open(seq_dir, read).expect("open sequence");
    let mut objs = ObjWriter::new(&out_dir.join("frames")).expect("frames folder");
    let report = capture::run(&seq, options, &mut [&mut objs], &mut |_| {}).expect("capture");
    capture::write_report(&out_dir.join("report.json"), &report).expect("report");
    report
}

/// Scores a capture.
pub fn score(seq_dir: &Path, out_dir: &Path) -> EvalReport {
    eval::evaluate(seq_dir, out_dir, &EvalOptions::default()).expect("evaluate")
}

/// Prints the summary (visible with --nocapture) and returns (rms mean, completeness mean,
/// drift mean, drift max) in metres / share.
pub fn figures(name: &str, r: &EvalReport) -> (f64, f64, f64, f64) {
    let s = &r.summary;
    eprintln!("{name}: {}", r.summary_text());
    (
        s.rms_mean.unwrap(),
        s.completeness_mean.unwrap(),
        s.drift_mean.unwrap(),
        s.drift_max.unwrap(),
    )
}

/// Runs `drape capture SEQ -o OUT -q` with `extra` flags, checks it succeeded and scores it;
/// returns [`figures`].
pub fn capture_cli(seq: &Path, out: &Path, extra: &[&str]) -> (f64, f64, f64, f64) {
    let mut args = vec![
        "capture",
        seq.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.push("-q");
    args.extend_from_slice(extra);
    let o = drape(&args);
    assert!(o.status.success(), "{}", text(&o));
    let name = format!("{} {}", seq.display(), extra.join(" "));
    figures(&name, &score(seq, out))
}

/// Runs the `drape` binary with `args`.
pub fn drape(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(args)
        .output()
        .expect("run drape")
}

/// Everything a run printed, stdout then stderr.
pub fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `drape synth flat DIR --frames N`, asserting success.
pub fn synth_cli(dir: &Path, frames: usize) {
    let o = drape(&[
        "synth",
        "flat",
        dir.to_str().unwrap(),
        "--frames",
        &frames.to_string(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

/// Writes to `dir` a 30-frame sequence cut from `full` (at least 45 frames): frames 0-9 as
/// generated, 10-19 empty (no depth at all), 20-24 as generated, then a jump: 25-29 are
/// generated frames 40-44.
pub fn gap_and_jump(full: SynthSequence, dir: &Path) {
    let source: Vec<usize> = (0..25).chain(40..45).collect();
    let mut frames = Vec::new();
    for (k, &s) in source.iter().enumerate() {
        let mut f = full.frames[s].clone();
        f.index = k;
        if (10..20).contains(&k) {
            f.depth.iter_mut().for_each(|d| *d = 0);
            f.points.clear();
            f.boundary.clear();
        }
        frames.push(f);
    }
    let opts = SynthOptions {
        frames: 30,
        ..full.options.clone()
    };
    let seq = SynthSequence {
        frames,
        options: opts,
        ..full
    };
    synth::write(&seq, dir).unwrap();
}

/// The `report.json` of capture folder `out`, parsed.
pub fn read_report(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}
