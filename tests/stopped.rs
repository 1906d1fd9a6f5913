//! `capture::run` stopped by an error: the error comes back with the partial report, and `?`
//! turns it into the library's `DrapeError`.

use drape::capture::{self, FrameSink, Stopped};
use drape::fit::{CaptureOptions, FrameResult, FrameStatus};
use drape::io::sequence::{ReadOptions, Sequence};
use drape::synth::{self, SynthKind, SynthOptions};
use drape::{DrapeError, Frame};

/// A sink whose disk fills up on frame `fail_at`.
struct FailingSink {
    fail_at: usize,
}

impl FrameSink for FailingSink {
    fn write_frame(&mut self, result: &FrameResult, _: Option<&Frame>) -> drape::Result<()> {
        if result.summary.index == self.fail_at {
            return Err(DrapeError::Solver("disk full (test sink)".into()));
        }
        Ok(())
    }
}

fn small_sequence(dir: &std::path::Path) -> Sequence {
    let opts = SynthOptions::quarter_resolution(4);
    synth::write(&synth::generate(SynthKind::Flat, &opts).unwrap(), dir).unwrap();
    Sequence::open(dir, ReadOptions::default()).unwrap()
}

fn options() -> CaptureOptions {
    CaptureOptions {
        rows: 5,
        cols: 7,
        ..CaptureOptions::default()
    }
}

/// What a caller writes: `?` on the capture's result.
fn fitted_frames(seq: &Sequence, sink: &mut FailingSink) -> drape::Result<usize> {
    let report = capture::run(
        seq,
        options(),
        &mut [sink as &mut dyn FrameSink],
        &mut |_| {},
    )?;
    Ok(report.totals.fitted)
}

#[test]
fn a_stopped_capture_keeps_the_partial_report_and_converts_with_question_mark() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = small_sequence(tmp.path());

    let mut sink = FailingSink { fail_at: 2 };
    let Stopped { error, report, .. } =
        capture::run(&seq, options(), &mut [&mut sink], &mut |_| {}).unwrap_err();
    assert!(error.to_string().contains("disk full"), "{error}");
    assert!(!report.complete);
    assert_eq!(report.error.as_deref(), Some(error.to_string().as_str()));
    // Frames 0 and 1 were done before the sink failed on frame 2.
    assert_eq!(report.frames.len(), 2);
    assert!(report
        .frames
        .iter()
        .all(|f| f.status == FrameStatus::Fitted));

    let e = fitted_frames(&seq, &mut FailingSink { fail_at: 1 }).unwrap_err();
    assert!(
        matches!(e, DrapeError::Solver(ref m) if m.contains("disk full")),
        "{e}"
    );
    let fitted = fitted_frames(&seq, &mut FailingSink { fail_at: 99 }).unwrap();
    assert_eq!(fitted, 4);
}
