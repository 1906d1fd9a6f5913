//! A tracker run over a sequence one frame at a time, as `drape capture` runs it, for the
//! benchmarks that time frames (`capture`, `colour`): included by `#[path]`.

use drape::fit::problem::StageTimes;
use drape::fit::{CaptureOptions, FrameSummary, Tracker};
use drape::io::sequence::Sequence;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A tracker running over one sequence, one frame per step, wrapping around at the end.
pub struct Runner<'a> {
    seq: &'a Sequence,
    tracker: Tracker,
    out: PathBuf,
    next: usize,
}

impl<'a> Runner<'a> {
    /// A runner for `seq` with `options`, writing OBJs under `out`. Frame 0 is fitted
    /// (initialisation) before this returns.
    pub fn new(seq: &'a Sequence, options: CaptureOptions, out: PathBuf) -> Runner<'a> {
        std::fs::create_dir_all(&out).expect("create the OBJ folder");
        let tracker = Tracker::new(options).expect("valid capture options");
        let mut runner = Runner {
            seq,
            tracker,
            out,
            next: 0,
        };
        runner.restart();
        runner
    }

    /// Resets the tracker and initialises it on frame 0 again; the next step fits frame 1.
    pub fn restart(&mut self) -> FrameSummary {
        self.tracker.reset();
        let first = self.process(0);
        self.next = 1;
        first
    }

    /// Processes the next frame of the cycle and returns it with its wall-clock time; the
    /// re-initialisation at the wrap-around is not part of the returned time.
    pub fn step(&mut self) -> (Duration, FrameSummary) {
        if self.next >= self.seq.len() {
            self.restart();
        }
        let t = Instant::now();
        let processed = self.process(self.next);
        let elapsed = t.elapsed();
        self.next += 1;
        (elapsed, processed)
    }

    /// Frame `k` end to end, as `drape::capture::run` does it (its colour image, when the
    /// sequence reads one, feeds the appearance term): a frame that cannot be fitted carries the
    /// previous mesh. Any other error (a file that cannot be read or written) stops
    /// the benchmark. The summary has every stage's time filled in, seconds, with `times.total`
    /// the wall-clock time of the whole frame (load, fit, write).
    fn process(&mut self, k: usize) -> FrameSummary {
        let start = Instant::now();
        let name = &self.seq.frames[k].name;
        let result = match self.seq.load(k) {
            Ok(loaded) if loaded.unusable.is_some() => {
                let reason = loaded.unusable.unwrap_or_default();
                self.tracker.carry(k, name, reason, StageTimes::default())
            }
            Ok(loaded) => {
                let times = StageTimes {
                    read: loaded.read_seconds,
                    boundary: loaded.boundary_seconds,
                    ..StageTimes::default()
                };
                self.tracker
                    .track_with_color(k, name, &loaded.frame, loaded.color.as_ref(), times)
            }
            Err(e) => panic!("frame {k} of {}: {e}", self.seq.root.display()),
        };
        let t = Instant::now();
        if let Some(grid) = &result.grid {
            let path = self.out.join(format!("{k:06}.obj"));
            drape::io::obj::write_grid(&path, grid).expect("write the OBJ");
        }
        let mut summary = result.summary;
        summary.times.write = t.elapsed().as_secs_f64();
        summary.times.total = start.elapsed().as_secs_f64();
        summary
    }
}
