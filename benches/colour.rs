//! Colour's cost per frame at 15x20: the same generated `bend` with registered colour images
//! (640x480, [`FRAMES`] frames), captured with the appearance term and without it (the colour
//! images not read, as `--no-color`).
//!
//! Run with `cargo bench --bench colour`. One criterion group, `colour_15x20`, with the
//! benchmarks `with_colour` and `without_colour`; an iteration processes one frame as `drape
//! capture` does (`Sequence::load` with stride 2, colour image included, `Tracker::track_with_color`,
//! `io::obj::write_grid`), one after the other on one thread (the CLI reads the next frame on a
//! second thread meanwhile, so its wall time per frame is lower; this is the sum of the stages,
//! the report's per-frame `total`). Frame 0 (the initialisation, and the reference appearance)
//! is fitted outside the measurement; at the wrap-around the tracker starts again on frame 0,
//! also outside it.
//!
//! Afterwards [`PASSES`] alternating passes over frames 1..N-1 per mode print a table of the
//! time per stage: each frame's fastest time over the passes (the same work each time, so the
//! fastest is the least slowed by other work on the machine), averaged over the frames, with the
//! ratio with / without and the machine's load average; and the same for the fitting thread's
//! part of a frame (the total without reading and the boundary, which the CLI's reader thread
//! does meanwhile), the time per frame of `drape capture` while its reader keeps up.

#[path = "support/runner.rs"]
mod runner;

use criterion::{Criterion, SamplingMode, Throughput};
use drape::fit::problem::StageTimes;
use drape::fit::{CaptureOptions, FrameStatus, FrameSummary};
use drape::io::sequence::{ReadOptions, Sequence};
use drape::synth::color::ColorOptions;
use drape::synth::{generate, write, SynthKind, SynthOptions};
use runner::Runner;
use std::path::PathBuf;
use std::time::Duration;

/// Frames of the generated sequence.
const FRAMES: usize = 20;

/// One sequence, opened twice: reading its colour images and ignoring them.
struct Fixture {
    dir: tempfile::TempDir,
    with: Sequence,
    without: Sequence,
}

impl Fixture {
    fn new() -> Fixture {
        let dir = tempfile::tempdir().expect("create a temporary folder");
        let options = SynthOptions {
            frames: FRAMES,
            color: Some(ColorOptions::default()),
            ..SynthOptions::default()
        };
        let root = dir.path().join("bend");
        let seq = generate(SynthKind::Bend, &options).expect("generate the sequence");
        write(&seq, &root).expect("write the sequence");
        let open = |use_color| {
            let read = ReadOptions {
                stride: 2,
                use_color,
                ..ReadOptions::default()
            };
            Sequence::open(&root, read).expect("open the sequence")
        };
        Fixture {
            with: open(true),
            without: open(false),
            dir,
        }
    }
}

/// The next frame of `runner`'s cycle, which must be fitted (the generated sequence has no
/// unusable frame), with its wall-clock time.
fn fitted_step(runner: &mut Runner<'_>) -> (Duration, FrameSummary) {
    let (elapsed, summary) = runner.step();
    assert_eq!(
        summary.status,
        FrameStatus::Fitted,
        "frame {}",
        summary.index
    );
    (elapsed, summary)
}

fn bench(c: &mut Criterion, fixture: &Fixture) {
    let mut group = c.benchmark_group("colour_15x20");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4))
        .sampling_mode(SamplingMode::Flat)
        .throughput(Throughput::Elements(1));
    for (name, seq) in [
        ("with_colour", &fixture.with),
        ("without_colour", &fixture.without),
    ] {
        let mut runner = Runner::new(
            seq,
            CaptureOptions::default(),
            fixture.dir.path().join("out").join(name),
        );
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                (0..iters)
                    .map(|_| {
                        let (elapsed, summary) = fitted_step(&mut runner);
                        std::hint::black_box(&summary);
                        elapsed
                    })
                    .sum()
            })
        });
    }
    group.finish();
}

/// Passes over the sequence per mode for the stage table.
const PASSES: usize = 15;

/// A stage's name and its time (seconds) in a frame's summary.
type Stage = (&'static str, fn(&StageTimes) -> f64);

/// The stages of the table.
const STAGES: [Stage; 9] = [
    ("read", |t| t.read),
    ("boundary", |t| t.boundary),
    ("appearance", |t| t.appearance),
    ("closest points", |t| t.closest_points),
    ("assembly", |t| t.assembly),
    ("factorization", |t| t.factorization),
    ("quality", |t| t.quality),
    ("write", |t| t.write),
    ("total", |t| t.total),
];

/// One pass over frames 1..N-1: their summaries.
fn pass(seq: &Sequence, out: PathBuf) -> Vec<FrameSummary> {
    let mut runner = Runner::new(seq, CaptureOptions::default(), out);
    (1..seq.len()).map(|_| fitted_step(&mut runner).1).collect()
}

/// Per stage, the mean over frames of each frame's smallest time over the passes
/// (milliseconds): the work of a frame is the same in every pass, so the smallest time is the
/// one least slowed by other work on the machine.
fn stage_minima(passes: &[Vec<FrameSummary>]) -> Vec<f64> {
    STAGES.iter().map(|(_, f)| minimum(passes, *f)).collect()
}

/// The mean over frames of each frame's smallest `f` over the passes (milliseconds).
fn minimum(passes: &[Vec<FrameSummary>], f: fn(&StageTimes) -> f64) -> f64 {
    let frames = passes[0].len();
    (0..frames)
        .map(|k| {
            passes
                .iter()
                .map(|p| 1e3 * f(&p[k].times))
                .fold(f64::INFINITY, f64::min)
        })
        .sum::<f64>()
        / frames as f64
}

/// What the capture's fitting thread does per frame (everything but reading and the boundary,
/// which `drape capture` does on its reader thread meanwhile): its time per frame when the
/// reader keeps up.
fn fit_thread(t: &StageTimes) -> f64 {
    t.total - t.read - t.boundary
}

fn main() {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .expect("a one-thread rayon pool");
    let fixture = Fixture::new();
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c, &fixture);
    c.final_summary();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let out = fixture.dir.path().join("table");
    let (mut with, mut without) = (Vec::new(), Vec::new());
    for p in 0..PASSES {
        with.push(pass(&fixture.with, out.join(format!("with{p}"))));
        without.push(pass(&fixture.without, out.join(format!("without{p}"))));
    }
    let steps = |passes: &[Vec<FrameSummary>]| {
        let f = &passes[0];
        f.iter().map(|s| s.iterations).sum::<usize>() as f64 / f.len() as f64
    };
    println!(
        "\nms per frame, bend {FRAMES} frames (1..{}), 15x20, each frame's fastest of {PASSES} \
         alternating passes, mean over frames; load average {}",
        FRAMES - 1,
        load.trim()
    );
    println!("| stage | with colour | without | ratio |\n|---|---|---|---|");
    for ((name, _), (a, b)) in STAGES
        .iter()
        .zip(stage_minima(&with).into_iter().zip(stage_minima(&without)))
    {
        let ratio = if b >= 0.01 {
            format!("{:.2}", a / b)
        } else {
            "-".into()
        };
        println!("| {name} | {a:.2} | {b:.2} | {ratio} |");
    }
    let (a, b) = (stage_minima(&with), stage_minima(&without));
    let staged = |t: &[f64]| t[..STAGES.len() - 1].iter().sum::<f64>();
    println!(
        "| sum of the stages above total | {:.2} | {:.2} | {:.2} |",
        staged(&a),
        staged(&b),
        staged(&a) / staged(&b)
    );
    let (a, b) = (minimum(&with, fit_thread), minimum(&without, fit_thread));
    println!(
        "| fit thread (total - read - boundary) | {a:.2} | {b:.2} | {:.2} |",
        a / b
    );
    println!(
        "| LM steps | {:.2} | {:.2} | |",
        steps(&with),
        steps(&without)
    );
}
