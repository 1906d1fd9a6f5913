//! The second half of each frame's work, on a thread of its own while the next frame is
//! fitted: the fit quality (`fit::quality`) of a fitted frame, then the sinks' writes (the OBJ
//! mesh and the other outputs), then the checkpoint. None of them reads anything the fit
//! changes, and the fit thread is the capture's slowest stage (at 15x20 these were about 30 %
//! of its time). The progress callback and the report stay with the caller, after the frame is
//! written.

use super::SavedState;
use crate::error::{DrapeError, Result};
use crate::fit::tracker::QualityInputs;
use crate::fit::{FrameResult, FrameStatus, FrameSummary};
use crate::frame::Frame;
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::Instant;

/// A fitted (or carried) frame on its way to the sinks.
pub(super) struct Job {
    /// The tracker's result; a fitted frame's summary gets its `fit_quality` here.
    pub(super) result: FrameResult,
    /// The frame's data, when it was read.
    pub(super) data: Option<Frame>,
    /// The frame's input fingerprint (with a checkpoint).
    pub(super) fingerprint: Option<String>,
    /// The checkpoint to write once the frame is written (with a checkpoint).
    pub(super) saved: Option<SavedState>,
    /// What a fitted frame's quality is measured against.
    pub(super) quality: Option<QualityInputs>,
}

/// A frame written to every sink and checkpointed: its summary (with the quality and the write
/// time).
pub(super) type Written = Result<FrameSummary>;

/// Starts the finisher in `scope`, writing to `sinks` and, with `checkpoint`, the checkpoint in
/// that folder: jobs sent to the first channel come back written, in order, on the second.
/// After an error it sends that error and stops.
pub(super) fn spawn<'scope>(
    scope: &'scope std::thread::Scope<'scope, '_>,
    sinks: &'scope mut [&mut dyn super::FrameSink],
    checkpoint: Option<&'scope std::path::Path>,
) -> (SyncSender<Job>, Receiver<Written>) {
    let (to_finisher, jobs) = std::sync::mpsc::sync_channel::<Job>(2);
    let (to_fit, done) = std::sync::mpsc::sync_channel::<Written>(2);
    scope.spawn(move || {
        for mut job in jobs {
            measure(&mut job);
            let written =
                super::write_frame(sinks, job.result, job.data.as_ref()).and_then(|mut s| {
                    s.input_fingerprint = job.fingerprint;
                    if let (Some(dir), Some(saved)) = (checkpoint, &job.saved) {
                        super::save_checkpoint(dir, saved, &s)?;
                    }
                    Ok(s)
                });
            let failed = written.is_err();
            if to_fit.send(written).is_err() || failed {
                break;
            }
        }
    });
    (to_finisher, done)
}

/// Fills in a fitted frame's quality and its time (`times.quality`, also added to
/// `times.total`); nothing for a carried or skipped frame.
fn measure(job: &mut Job) {
    let summary = &mut job.result.summary;
    if summary.status != FrameStatus::Fitted {
        return;
    }
    if let (Some(grid), Some(frame), Some(inputs)) = (&job.result.grid, &job.data, &job.quality) {
        let t = Instant::now();
        summary.fit_quality = Some(inputs.measure(grid, frame));
        let seconds = t.elapsed().as_secs_f64();
        summary.times.quality += seconds;
        summary.times.total += seconds;
    }
}

/// The error when the finisher has gone without an error of its own.
pub(super) fn gone() -> DrapeError {
    DrapeError::Solver("the thread writing the frames stopped".into())
}

/// Receives the next written frame.
pub(super) fn next(done: &Receiver<Written>) -> Written {
    done.recv().map_err(|_| gone())?
}
