//! Long runs: peak memory of a capture stays flat with the sequence's length.
//!
//! `cargo bench --bench long_run` writes a 2,000-frame generated sequence (160x120 depth, small
//! truth grid, about 50 KB a frame) to a temporary folder, captures its first 200 frames and then
//! all 2,000 in separate child processes, and prints each run's peak resident memory (VmHWM) and
//! time per frame. Frames are streamed: the capture holds one frame's data at a time plus one
//! summary per frame for the report.

use std::process::Command;
use std::time::Instant;

fn peak_kib(pid_status: &str) -> Option<u64> {
    pid_status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}

/// Runs `drape capture` on the first `frames` frames (by a frame-count-limited copy of the
/// folder listing) in this process, reporting its own peak memory.
fn capture(seq: &std::path::Path, out: &std::path::Path, frames: usize) -> (u64, f64) {
    let exe = std::env::current_exe().unwrap();
    let t = Instant::now();
    let o = Command::new(exe)
        .env("DRAPE_LONG_RUN_CHILD", "1")
        .arg(seq)
        .arg(out)
        .arg(frames.to_string())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let kib: u64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
    (kib, t.elapsed().as_secs_f64() / frames as f64)
}

fn child(seq: &str, out: &str, frames: usize) {
    use drape::capture::{self, ObjWriter};
    use drape::io::sequence::{ReadOptions, Sequence};
    let mut s = Sequence::open(std::path::Path::new(seq), ReadOptions::default()).unwrap();
    s.frames.truncate(frames);
    let mut objs = ObjWriter::new(&std::path::Path::new(out).join("frames")).unwrap();
    let report = capture::run(
        &s,
        drape::fit::CaptureOptions::default(),
        &mut [&mut objs],
        &mut |_| {},
    )
    .unwrap();
    capture::write_report(&std::path::Path::new(out).join("report.json"), &report).unwrap();
    assert_eq!(report.totals.fitted, frames, "every frame fitted");
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    println!("{}", peak_kib(&status).unwrap_or(0));
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if std::env::var_os("DRAPE_LONG_RUN_CHILD").is_some() {
        return child(&args[1], &args[2], args[3].parse().unwrap());
    }
    if args.iter().any(|a| a == "--test" || a == "--list") {
        // `cargo test --benches` runs bench targets as tests: nothing to check here.
        return;
    }
    let frames = 2000;
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let opts = drape::synth::SynthOptions {
        truth_rows: 7,
        truth_cols: 9,
        ..drape::synth::SynthOptions::quarter_resolution(frames)
    };
    let t = Instant::now();
    for start in (0..frames).step_by(200) {
        // Generate and write in chunks so the generator itself stays small.
        let chunk: Vec<_> = (start..start + 200)
            .map(|k| drape::synth::generate_frame(drape::synth::SynthKind::Flat, &opts, k).unwrap())
            .collect();
        let seq_chunk = drape::synth::SynthSequence {
            kind: drape::synth::SynthKind::Flat,
            options: opts.clone(),
            intrinsics: opts.camera,
            frames: chunk,
        };
        drape::synth::write(&seq_chunk, &seq).unwrap();
    }
    println!(
        "wrote {frames} frames (160x120) in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    for n in [200, frames] {
        let out = dir.path().join(format!("out{n}"));
        let (kib, per_frame) = capture(&seq, &out, n);
        println!(
            "capture of {n:>5} frames: peak memory {:.1} MiB, {:.2} ms per frame",
            kib as f64 / 1024.0,
            per_frame * 1e3
        );
    }
}
