//! The fit quality of each fitted frame (`fit::quality`), measured on a thread of its own while
//! the next frame is fitted: it reads nothing the fit changes, and the fit thread is the
//! capture's slowest stage (a sixth of its time at 15x20 was this measure).

use super::SavedState;
use crate::error::{DrapeError, Result};
use crate::fit::tracker::QualityInputs;
use crate::fit::{FrameResult, FrameStatus};
use crate::frame::Frame;
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::Instant;

/// A fitted (or carried) frame on its way to the sinks.
pub(super) struct Finished {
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

/// Starts the worker in `scope`: frames sent to the first channel come back, in order, on the
/// second, fitted ones with their `fit_quality` and its time (`times.quality`, also added to
/// `times.total`).
pub(super) fn spawn<'scope>(
    scope: &'scope std::thread::Scope<'scope, '_>,
) -> (SyncSender<Finished>, Receiver<Finished>) {
    let (to_worker, jobs) = std::sync::mpsc::sync_channel::<Finished>(2);
    let (to_fit, done) = std::sync::mpsc::sync_channel::<Finished>(2);
    scope.spawn(move || {
        for mut job in jobs {
            measure(&mut job);
            if to_fit.send(job).is_err() {
                break;
            }
        }
    });
    (to_worker, done)
}

/// Fills in a fitted frame's quality (nothing for a carried or skipped frame).
fn measure(job: &mut Finished) {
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

/// The error when the worker has gone (it only stops when its channel closes).
pub(super) fn gone() -> DrapeError {
    DrapeError::Solver("the fit-quality thread stopped".into())
}

/// Receives the next finished frame.
pub(super) fn next(done: &Receiver<Finished>) -> Result<Finished> {
    done.recv().map_err(|_| gone())
}
