//! The second half of each frame's work, on a thread of its own while the next frame is
//! fitted (grids up to [`MAX_THREADED_VERTICES`]): the fit quality (`fit::quality`) of a fitted
//! frame, then the sinks' writes (the OBJ mesh and the other outputs), then the checkpoint. None
//! of them reads anything the fit changes, and the fit thread is the capture's slowest stage (at
//! 15x20 these were about 30 % of its time). The progress callback and the report stay with the
//! caller, after the frame is written.

use super::SavedState;
use crate::error::{DrapeError, Result};
use crate::fit::tracker::QualityInputs;
use crate::fit::{FrameResult, FrameStatus, FrameSummary};
use crate::frame::Frame;
use std::path::Path;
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

/// Grids of more vertices finish each frame on the fit thread, before the next (and have one
/// reader, `crate::capture`). Session 14 measured at 128x128 that a frame in the finisher's
/// hands (its data and its quality's index, and the thread's own heap) raised a 60-frame
/// capture's peak memory from 190.7 to 201.2 MB, past the 200 MB target, and kept 128x128 on
/// the fit thread; with the solver's memory cut since (no copy of H per solve, the Galerkin
/// lists' weights by index) 128x128 is threaded too: peak 163.8 -> 182-184 MB, wall clock of
/// the 60-frame `bend` 24.8 -> 24.0 s (medians of 6 alternating pairs on a slow machine,
/// faster in 4 of them).
pub const MAX_THREADED_VERTICES: usize = 16384;

/// Where frames are finished: on a thread of their own, one frame behind the fit, or inline.
pub(super) enum Finisher<'scope, 'sink> {
    /// The finishing thread's channels, and whether a frame is in its hands.
    Thread {
        jobs: Option<SyncSender<Job>>,
        done: Receiver<Written>,
        pending: bool,
    },
    /// On the caller's thread.
    Inline {
        sinks: &'scope mut [&'sink mut dyn super::FrameSink],
        checkpoint: Option<&'scope Path>,
    },
}

impl<'scope, 'sink> Finisher<'scope, 'sink> {
    /// Starts finishing frames into `sinks` and, with `checkpoint`, the checkpoint in that
    /// folder: on a thread in `scope` when `threaded`, else inline.
    pub(super) fn start(
        scope: &'scope std::thread::Scope<'scope, '_>,
        sinks: &'scope mut [&'sink mut dyn super::FrameSink],
        checkpoint: Option<&'scope Path>,
        threaded: bool,
    ) -> Finisher<'scope, 'sink> {
        if !threaded {
            return Finisher::Inline { sinks, checkpoint };
        }
        // The caller sends frame k after receiving frame k - 1: one job at a time.
        let (to_finisher, jobs) = std::sync::mpsc::sync_channel::<Job>(1);
        let (to_fit, done) = std::sync::mpsc::sync_channel::<Written>(1);
        scope.spawn(move || {
            for job in jobs {
                let written = finish(job, sinks, checkpoint);
                let failed = written.is_err();
                // After an error the thread stops; the caller receives the error before it
                // would send another frame.
                if to_fit.send(written).is_err() || failed {
                    break;
                }
            }
        });
        Finisher::Thread {
            jobs: Some(to_finisher),
            done,
            pending: false,
        }
    }

    /// Hands over a frame. Returns the frame finished now: inline, this one; on the thread,
    /// the one before it (finished while this one was fitted), if any.
    pub(super) fn submit(&mut self, job: Job) -> Option<Written> {
        match self {
            Finisher::Inline { sinks, checkpoint } => Some(finish(job, sinks, *checkpoint)),
            Finisher::Thread {
                jobs,
                done,
                pending,
            } => {
                let previous = std::mem::replace(pending, false).then(|| next(done));
                if let Some(Err(e)) = previous {
                    return Some(Err(e));
                }
                let sent = jobs.as_ref().is_some_and(|j| j.send(job).is_ok());
                if !sent {
                    return Some(Err(gone()));
                }
                *pending = true;
                previous
            }
        }
    }

    /// The frame still in the finishing thread's hands, finished (none inline); no frame may
    /// be submitted after it.
    pub(super) fn flush(&mut self) -> Option<Written> {
        match self {
            Finisher::Inline { .. } => None,
            Finisher::Thread {
                jobs,
                done,
                pending,
            } => {
                *jobs = None;
                std::mem::replace(pending, false).then(|| next(done))
            }
        }
    }
}

/// A frame's quality, outputs and checkpoint, in that order.
fn finish(
    mut job: Job,
    sinks: &mut [&mut dyn super::FrameSink],
    checkpoint: Option<&Path>,
) -> Written {
    measure(&mut job);
    let mut s = super::write_frame(sinks, job.result, job.data.as_ref())?;
    s.input_fingerprint = job.fingerprint;
    if let (Some(dir), Some(saved)) = (checkpoint, &job.saved) {
        super::save_checkpoint(dir, saved, &s)?;
    }
    Ok(s)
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

/// The error when the finishing thread has gone without an error of its own.
fn gone() -> DrapeError {
    DrapeError::Solver("the thread writing the frames stopped".into())
}

/// Receives the next finished frame.
fn next(done: &Receiver<Written>) -> Written {
    done.recv().map_err(|_| gone())?
}
