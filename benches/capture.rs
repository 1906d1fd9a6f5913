//! Time per frame of a capture, end to end: reading the 16-bit depth PNG (and its mask),
//! segmentation and boundary points, the fit, and writing the frame's OBJ.
//!
//! Run with `cargo bench --bench capture`. Setup generates a `flat` (rigid motion) and a `bend`
//! sequence of [`FRAMES`] frames at 640x480 into a temporary folder. For each grid size there is
//! one criterion group (`frame_15x20`, `frame_32x32`) with one benchmark per sequence; an
//! iteration processes one frame exactly as `drape capture` does (`Sequence::load` with stride 2,
//! `Tracker::track`, `io::obj::write_grid`). Throughput is one element per iteration, so
//! criterion's `thrpt` line is frames per second.
//!
//! Tracking state: the tracker is started on frame 0 before anything is measured, and each
//! iteration fits the next frame from the previous frame's result. When the cycle wraps around,
//! the tracker is reset and frame 0 re-initialised outside the measurement (frame 19 is far from
//! frame 0, so tracking across the wrap would not be a realistic frame). The measured frames are
//! therefore the tracking frames 1..N-1; the initialisation frame, a one-off per sequence with a
//! two-stage fit, is reported on its own row of the per-stage table.
//!
//! Threads: the fit path is sequential (faer with `Par::Seq`), and the global rayon pool is set
//! to one thread so nothing reachable from the measurement can fan out. The CLI additionally
//! reads the next frame on a second thread while fitting the current one; this benchmark does
//! not overlap them, so its time per frame is the sum of the stages, an upper bound on the CLI's.
//!
//! After criterion's runs, one extra pass over every frame of every sequence prints a table of
//! mean milliseconds per stage and mean LM iterations, labelled with the machine.

#[path = "support/runner.rs"]
mod runner;

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput};
use drape::fit::problem::StageTimes;
use drape::fit::{CaptureOptions, FrameStatus, FrameSummary};
use drape::io::sequence::{ReadOptions, Sequence};
use drape::synth::{generate, write, SynthKind, SynthOptions};
use runner::Runner;
use std::time::Duration;

/// Frames per generated sequence.
const FRAMES: usize = 20;

/// Grid sizes benchmarked, (rows, cols).
const GRIDS: [(usize, usize); 2] = [(15, 20), (32, 32)];

/// Sequences benchmarked.
const KINDS: [SynthKind; 2] = [SynthKind::Flat, SynthKind::Bend];

/// Pixel stride of interior points, as the CLI's default `--stride 2`.
const STRIDE: usize = 2;

/// The generated sequences and the folder holding them (removed on drop).
struct Fixture {
    dir: tempfile::TempDir,
    sequences: Vec<(SynthKind, Sequence)>,
}

impl Fixture {
    fn new() -> Fixture {
        let dir = tempfile::tempdir().expect("create a temporary folder");
        let options = SynthOptions {
            frames: FRAMES,
            ..SynthOptions::default()
        };
        let sequences = KINDS
            .iter()
            .map(|&kind| {
                let root = dir.path().join(kind.name());
                let seq = generate(kind, &options).expect("generate the sequence");
                write(&seq, &root).expect("write the sequence");
                let read = ReadOptions {
                    stride: STRIDE,
                    ..ReadOptions::default()
                };
                (
                    kind,
                    Sequence::open(&root, read).expect("open the sequence"),
                )
            })
            .collect();
        Fixture { dir, sequences }
    }
}

fn options(rows: usize, cols: usize) -> CaptureOptions {
    CaptureOptions {
        rows,
        cols,
        ..CaptureOptions::default()
    }
}

fn grid_label(rows: usize, cols: usize) -> String {
    format!("{rows}x{cols}")
}

/// The criterion groups: one per grid size, one benchmark per sequence.
fn bench_frames(c: &mut Criterion, fixture: &Fixture) {
    for &(rows, cols) in &GRIDS {
        let label = grid_label(rows, cols);
        let mut group = c.benchmark_group(format!("frame_{label}"));
        group
            .sample_size(20)
            .warm_up_time(Duration::from_secs(2))
            .measurement_time(Duration::from_secs(5))
            .sampling_mode(SamplingMode::Flat)
            .throughput(Throughput::Elements(1));
        for (kind, seq) in &fixture.sequences {
            let out = fixture
                .dir
                .path()
                .join("out")
                .join(format!("{label}_{kind}"));
            let mut runner = Runner::new(seq, options(rows, cols), out);
            group.bench_function(BenchmarkId::from_parameter(kind), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let (elapsed, summary) = runner.step();
                        std::hint::black_box(&summary);
                        total += elapsed;
                    }
                    total
                })
            });
        }
        group.finish();
    }
}

/// Mean stage times (seconds), mean LM iterations and the fitted count over `frames`.
fn means(frames: &[FrameSummary]) -> (StageTimes, f64, usize) {
    let n = frames.len().max(1) as f64;
    let mut t = StageTimes::default();
    let mut iterations = 0usize;
    for s in frames {
        t.read += s.times.read / n;
        t.boundary += s.times.boundary / n;
        t.closest_points += s.times.closest_points / n;
        t.assembly += s.times.assembly / n;
        t.factorization += s.times.factorization / n;
        t.write += s.times.write / n;
        t.total += s.times.total / n;
        iterations += s.iterations;
    }
    let fitted = frames
        .iter()
        .filter(|s| s.status == FrameStatus::Fitted)
        .count();
    (t, iterations as f64 / n, fitted)
}

/// `nproc`, the CPU model and the load average, for the table's heading.
fn machine() -> String {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get().to_string())
        .unwrap_or_else(|_| "?".into());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown (no /proc/cpuinfo)".into());
    format!(
        "nproc {threads}, CPU {model}, load average {}",
        load_average()
    )
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| {
            let f: Vec<&str> = s.split_whitespace().take(3).collect();
            format!("{} (1, 5, 15 min)", f.join(" "))
        })
        .unwrap_or_else(|| "unknown".into())
}

/// One extra pass over every frame of every sequence with a fresh tracker per grid size and
/// sequence; prints mean milliseconds per stage.
fn stage_table(fixture: &Fixture) {
    println!();
    println!("drape capture: mean time per frame by stage, milliseconds");
    println!("machine: {}", machine());
    println!(
        "input: {FRAMES}-frame generated sequences, 640x480 16-bit depth PNG + mask, stride {STRIDE}; \
         fit single-threaded; reading not overlapped with fitting (the CLI overlaps them)"
    );
    println!(
        "{:<6} {:<5} {:<10} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7} {:>8} {:>7}",
        "grid",
        "seq",
        "frames",
        "fitted",
        "read",
        "boundary",
        "closest",
        "assembly",
        "factor",
        "write",
        "other",
        "total",
        "LM it."
    );
    for &(rows, cols) in &GRIDS {
        let label = grid_label(rows, cols);
        for (kind, seq) in &fixture.sequences {
            let out = fixture
                .dir
                .path()
                .join("out")
                .join(format!("table_{label}_{kind}"));
            let mut runner = Runner::new(seq, options(rows, cols), out);
            // Frame 0 again, measured this time, then frames 1..N-1 in order.
            let first = runner.restart();
            let tracked: Vec<FrameSummary> = (1..seq.len()).map(|_| runner.step().1).collect();
            let rows_out = [
                (format!("1-{} track", seq.len() - 1), tracked),
                ("0 init".to_string(), vec![first]),
            ];
            for (frames, set) in rows_out {
                let (t, iterations, fitted) = means(&set);
                let ms = |s: f64| s * 1e3;
                let other = t.total
                    - (t.read
                        + t.boundary
                        + t.closest_points
                        + t.assembly
                        + t.factorization
                        + t.write);
                println!(
                    "{:<6} {:<5} {:<10} {:>6} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>7.2} {:>7.2} {:>8.2} {:>7.1}",
                    label,
                    kind.name(),
                    frames,
                    format!("{fitted}/{}", set.len()),
                    ms(t.read),
                    ms(t.boundary),
                    ms(t.closest_points),
                    ms(t.assembly),
                    ms(t.factorization),
                    ms(t.write),
                    ms(other),
                    ms(t.total),
                    iterations
                );
            }
        }
    }
    println!(
        "read: PNG decode (depth + mask); boundary: segmentation and boundary points; closest: k-d \
         tree builds, pre-alignment and closest-point queries; assembly: residuals and normal \
         equations; factor: numeric Cholesky and solves; write: OBJ; other: the rest of the \
         frame (LM bookkeeping, cost set-up); total: wall clock of the frame, as criterion times it"
    );
    println!("load average after the pass: {}", load_average());
}

/// True when criterion measures (`cargo bench`), false under `cargo test --benches` (one run of
/// each benchmark as a test) or `--list`.
fn measuring() -> bool {
    let args: Vec<String> = std::env::args().collect();
    args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test" || a == "--list")
}

fn main() {
    // The global rayon pool gets one thread before anything touches it, so nothing measured can
    // fan out; generating the sequences (setup, not measured) uses a pool of its own.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .expect("a one-thread global rayon pool");
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let fixture = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool for the setup")
        .install(Fixture::new);
    let mut criterion = Criterion::default().configure_from_args();
    bench_frames(&mut criterion, &fixture);
    criterion.final_summary();
    if measuring() {
        stage_table(&fixture);
    }
}
