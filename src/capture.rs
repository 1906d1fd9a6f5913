//! A whole capture: frames streamed from a sequence folder through the tracker to output sinks
//! (OBJ meshes, the report). Reading runs one frame ahead on a second thread, so decoding and
//! boundary detection overlap the fit; each frame's fit quality, its outputs and the checkpoint
//! follow on a third one (`finisher`) while the next frame is fitted.

use crate::error::{DrapeError, Result};
use crate::fit::problem::StageTimes;
use crate::fit::{CaptureOptions, FrameResult, FrameStatus, FrameSummary, Tracker};
use crate::frame::Frame;
use crate::input::LoadedFrame;
use crate::io::sequence::{ReadOptions, Sequence};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

mod finisher;
mod identity;
pub mod output_folder;
use finisher::{Finisher, Job};
use identity::{frame_fingerprint, SequenceIdentity};

/// Receives every finished frame, in order (writers as sinks), on the capture's writing thread
/// (`finisher`), hence `Send`.
pub trait FrameSink: Send {
    /// Handles one frame's result and, when the frame could be read, its data; an error stops
    /// the capture.
    fn write_frame(&mut self, result: &FrameResult, frame: Option<&Frame>) -> Result<()>;

    /// Called once after the last frame with the complete report (for outputs that need the
    /// whole sequence, such as an animation file).
    fn finish(&mut self, _report: &CaptureReport) -> Result<()> {
        Ok(())
    }
}

/// Writes `DIR/NNNNNN.obj` for every frame with a mesh (fitted or carried).
#[derive(Debug)]
pub struct ObjWriter {
    dir: PathBuf,
    grids: crate::io::obj::GridWriter,
}

impl ObjWriter {
    /// Creates (if needed) the folder `dir`.
    pub fn new(dir: &Path) -> Result<ObjWriter> {
        std::fs::create_dir_all(dir).map_err(|e| DrapeError::io(dir, e))?;
        Ok(ObjWriter {
            dir: dir.to_path_buf(),
            grids: crate::io::obj::GridWriter::default(),
        })
    }

    /// The path of frame `index`'s mesh.
    pub fn path(dir: &Path, index: usize) -> PathBuf {
        dir.join(crate::capture::output_folder::frame_file(index, "obj"))
    }
}

impl FrameSink for ObjWriter {
    fn write_frame(&mut self, result: &FrameResult, _frame: Option<&Frame>) -> Result<()> {
        match &result.grid {
            Some(grid) => self
                .grids
                .write(&Self::path(&self.dir, result.summary.index), grid),
            None => Ok(()),
        }
    }
}

/// Totals over a capture.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    /// Frames in the sequence.
    pub frames: usize,
    /// Frames fitted.
    pub fitted: usize,
    /// Frames that carried the previous mesh.
    pub carried: usize,
    /// Frames without output.
    pub skipped: usize,
    /// Mean accepted LM steps over fitted frames.
    pub mean_iterations: f64,
    /// Mean inner-vertex inlier share over fitted frames.
    pub mean_inlier_share: f64,
    /// Mean time per frame and stage, seconds (all frames).
    pub mean_times: StageTimes,
    /// Wall-clock seconds of the whole capture.
    pub wall_seconds: f64,
}

/// `report.json`: the parameters used and every frame's summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CaptureReport {
    /// drape's version.
    pub drape_version: String,
    /// The sequence folder.
    pub sequence: PathBuf,
    /// `"range"` or `"clouds"`.
    pub layout: String,
    /// True when every frame was processed.
    pub complete: bool,
    /// The error that stopped an incomplete capture.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Fitting options.
    pub options: CaptureOptions,
    /// Reading options: depth scale (units per metre), pixel stride, mask use, jump ratio.
    pub read: ReadSettings,
    /// The sheet's developed size `[width, height]` measured on the first fitted frame (data
    /// units): the rest lengths are `width/(C-1)` along rows, `height/(R-1)` along columns.
    pub developed_size: Option<[f64; 2]>,
    /// Data points per grid vertex on the first fitted frame (see `fit::density`).
    #[serde(default)]
    pub data_density: Option<crate::fit::density::Density>,
    /// How the first fitted frame's grid was placed (see `fit::placement`).
    #[serde(default)]
    pub placement: Option<crate::fit::placement::PlacementSummary>,
    /// The factor the first fitted frame set on the bending weight (`fit::folds`; 1 when not
    /// lowered): the fit's bending weight is `options.weights.bending` times it.
    #[serde(default = "one")]
    pub bending_factor: f64,
    /// Warnings about the whole capture (a grid denser than the data, a plane placement that left
    /// the data's boundary well beyond the grid, a bending weight lowered for folds smaller than
    /// the sheet).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Totals.
    pub totals: Totals,
    /// One entry per input frame, in order.
    pub frames: Vec<FrameSummary>,
}

/// The reading options recorded in the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReadSettings {
    /// Depth units per metre (1000 = millimetres).
    pub depth_scale: f64,
    /// Pixel stride for non-boundary points.
    pub stride: usize,
    /// Whether masks were used.
    pub use_mask: bool,
    /// Depth-continuity ratio of the segmentation.
    pub jump_ratio: f64,
    /// Farthest depth used, metres.
    pub max_depth: Option<f64>,
    /// Whether noisy depths were averaged (`ReadOptions::depth_smoothing`).
    #[serde(default = "crate::io::sequence::yes")]
    pub depth_smoothing: bool,
    /// The least averaging radius asked for (`ReadOptions::min_smoothing_radius`).
    #[serde(default)]
    pub min_smoothing_radius: usize,
    /// Nearest depth used, metres (`ReadOptions::min_depth`).
    #[serde(default)]
    pub min_depth: Option<f64>,
    /// The region of interest, `[x0, y0, x1, y1]` (`ReadOptions::roi`).
    #[serde(default)]
    pub roi: Option<[usize; 4]>,
    /// Whether colour images were read when present (`ReadOptions::use_color`; off with
    /// `--no-color` or a colour weight of 0).
    #[serde(default = "crate::io::sequence::yes")]
    pub use_color: bool,
}

impl ReadSettings {
    fn from(o: &ReadOptions) -> Self {
        ReadSettings {
            depth_scale: o.depth_scale,
            stride: o.stride,
            use_mask: o.use_mask,
            jump_ratio: o.jump_ratio,
            max_depth: o.max_depth,
            depth_smoothing: o.depth_smoothing,
            min_smoothing_radius: o.min_smoothing_radius,
            min_depth: o.min_depth,
            roi: o.roi,
            use_color: o.use_color,
        }
    }

    /// The reading options these settings record (the layout `auto`; the rest as recorded), to
    /// read the captured sequence again as the capture did.
    pub fn options(&self) -> ReadOptions {
        ReadOptions {
            layout: crate::io::sequence::Layout::Auto,
            depth_scale: self.depth_scale,
            stride: self.stride,
            use_mask: self.use_mask,
            max_depth: self.max_depth,
            min_depth: self.min_depth,
            roi: self.roi,
            jump_ratio: self.jump_ratio,
            use_color: self.use_color,
            depth_smoothing: self.depth_smoothing,
            min_smoothing_radius: self.min_smoothing_radius,
        }
    }
}

/// Runs the tracker over every frame of `seq`, pushing results to `sinks` and calling
/// `progress` after each frame. A frame that cannot be read, or has too few points, is carried
/// (the previous mesh, or skipped before the first fit) with the reason, naming the file and the
/// frame, and the capture goes on (see [`RunOptions::strict`] to stop instead).
///
/// The report is complete when `Ok`. On an error the capture stops, and [`Stopped`] holds the
/// error and the report of the frames done so far (which `drape capture` writes as the partial
/// `report.json`); `?` turns it into its [`DrapeError`].
pub fn run(
    seq: &Sequence,
    options: CaptureOptions,
    sinks: &mut [&mut dyn FrameSink],
    progress: &mut dyn FnMut(&FrameSummary),
) -> std::result::Result<CaptureReport, Stopped> {
    match Tracker::new(options) {
        Ok(tracker) => run_with(seq, tracker, sinks, progress, RunOptions::default()),
        Err(e) => Err(stop(empty_report(seq, options), e)),
    }
}

/// A capture stopped by an error: the error, and the report of the frames done before it
/// (`complete` false, `error` set).
#[derive(Debug)]
pub struct Stopped {
    /// What stopped the capture.
    pub error: DrapeError,
    /// The partial report.
    pub report: Box<CaptureReport>,
    /// Whether the capture stopped before it changed anything in the output folder (a
    /// `--resume` refused: another sequence, other options, a damaged checkpoint): the folder's
    /// own report is then kept as it was, not replaced by this empty one.
    pub untouched: bool,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.error.fmt(f)
    }
}

impl std::error::Error for Stopped {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.error)
    }
}

impl From<Stopped> for DrapeError {
    fn from(stopped: Stopped) -> DrapeError {
        stopped.error
    }
}

/// How a capture runs beyond the fitting options.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions<'a> {
    /// Write a checkpoint after every frame (and maybe resume from it).
    pub checkpoint: Option<Checkpoint<'a>>,
    /// Stop at the first frame that cannot be read, instead of recording it as carried (or
    /// skipped) with the reason and going on.
    pub strict: bool,
}

/// Where a capture keeps its checkpoint (`DIR/progress.jsonl`: one frame summary per line;
/// `DIR/state.json`: the tracker's state after the last complete frame, in full precision),
/// and whether to resume from it.
#[derive(Debug, Clone, Copy)]
pub struct Checkpoint<'a> {
    /// The output folder.
    pub dir: &'a Path,
    /// Continue after the last complete frame recorded there.
    pub resume: bool,
}

#[derive(Serialize, Deserialize)]
struct SavedState {
    next_frame: usize,
    frames: usize,
    options: CaptureOptions,
    tracker: crate::fit::tracker::TrackerState,
    /// What the sequence was (absent in checkpoints of older drape versions, which are refused).
    #[serde(default)]
    identity: Option<SequenceIdentity>,
}

/// [`run`] with a new tracker already built by [`Tracker::new`] (its options validated, so that
/// a caller can refuse bad options before it touches an output folder; a tracker that has
/// tracked frames would carry its state into this capture) and [`RunOptions`]: with a checkpoint, one is written after every frame, and with
/// `resume`, frames already recorded in it are not fitted again: the tracker continues from its
/// saved state and the result is the same as an uninterrupted run's. Resuming needs the same
/// sequence (frame list, reading options, camera, and the same files for the frames already
/// done) and the same options, else it is an error naming what differs.
pub fn run_with(
    seq: &Sequence,
    mut tracker: Tracker,
    sinks: &mut [&mut dyn FrameSink],
    progress: &mut dyn FnMut(&FrameSummary),
    run: RunOptions<'_>,
) -> std::result::Result<CaptureReport, Stopped> {
    let start = Instant::now();
    let options = *tracker.options();
    let mut report = empty_report(seq, options);
    let first = match run.checkpoint {
        Some(c) => match open_checkpoint(c, seq, &options, &mut tracker, &mut report) {
            Ok(first) => first,
            Err(e) => {
                // Refused before anything was written (see `open_checkpoint`).
                let mut stopped = stop(report, e);
                stopped.untouched = c.resume;
                return Err(stopped);
            }
        },
        None => 0,
    };
    // Frame k's quality is measured, frame k written and checkpointed on another thread while
    // frame k + 1 is fitted (up to a size, `finisher`); its progress and report entry follow.
    tracker.defer_quality(true);
    let threaded = options.rows * options.cols <= finisher::MAX_THREADED_VERTICES;
    let frames_out = &mut report.frames;
    let outcome = std::thread::scope(|scope| -> Result<()> {
        // Two readers where the frame's second half has its own thread too (the reader is then
        // as slow as the fit on large images: 15 ms a frame at 1280x960), one on grids denser
        // than that (the fit dominates, and a frame in flight costs memory).
        let readers = if threaded { 2 } else { 1 };
        let frames = read_ahead(scope, seq, first, run.checkpoint.is_some(), readers);
        let checkpoint = run.checkpoint.map(|c| c.dir);
        let mut finisher = Finisher::start(scope, sinks, checkpoint, threaded);
        let identity = SequenceIdentity::of(seq);
        let mut record = |written: Option<finisher::Written>| -> Result<()> {
            if let Some(summary) = written.transpose()? {
                progress(&summary);
                frames_out.push(summary);
            }
            Ok(())
        };
        for (k, loaded, fingerprint) in frames {
            let name = &seq.frames[k].name;
            let (result, data) = match fit_loaded(&mut tracker, k, name, loaded, run.strict) {
                Ok(fitted) => fitted,
                Err(e) => {
                    // The frames before this one are written and reported before it stops.
                    record(finisher.flush())?;
                    return Err(e);
                }
            };
            let saved = run.checkpoint.map(|_| SavedState {
                next_frame: k + 1,
                frames: seq.len(),
                options,
                tracker: tracker.state(),
                identity: Some(identity.clone()),
            });
            let job = Job {
                result,
                data,
                fingerprint,
                saved,
                quality: tracker.quality_inputs(),
            };
            record(finisher.submit(job))?;
        }
        record(finisher.flush())
    });
    report.developed_size = tracker.developed_size();
    report.data_density = tracker.density().map(|(d, _)| d);
    report.placement = tracker.placement();
    report.warnings.extend(tracker.density_warning());
    report.warnings.extend(tracker.placement_warning());
    report.warnings.extend(tracker.folds_note());
    report.bending_factor = tracker.bending_factor();
    report.totals = totals(&report.frames, seq.len(), start.elapsed().as_secs_f64());
    match outcome.and_then(|()| finish(seq, &mut report, sinks)) {
        Ok(()) => Ok(report),
        Err(e) => Err(stop(report, e)),
    }
}

fn one() -> f64 {
    1.0
}

/// The report before the first frame: the sequence, the options, no frames.
fn empty_report(seq: &Sequence, options: CaptureOptions) -> CaptureReport {
    CaptureReport {
        drape_version: env!("CARGO_PKG_VERSION").to_string(),
        sequence: seq.root.clone(),
        layout: format!("{:?}", seq.kind).to_lowercase(),
        complete: false,
        error: None,
        options,
        read: ReadSettings::from(&seq.options),
        developed_size: None,
        data_density: None,
        placement: None,
        bending_factor: 1.0,
        warnings: seq.warnings.clone(),
        totals: Totals {
            frames: seq.len(),
            ..Default::default()
        },
        frames: Vec::with_capacity(seq.len()),
    }
}

/// A frame read ahead: its index, the frame or why it could not be read, and its input
/// fingerprint (with a checkpoint).
type Loaded = (usize, Result<LoadedFrame>, Option<String>);

/// Frames `first..` of `seq`, in order, read (and their boundaries found) ahead of the fit on
/// `readers` threads, reader `j` taking every `readers`-th frame from `first + j`; with
/// `fingerprints`, each frame's input fingerprint too. One reader keeps up to two frames
/// ready, more readers one each.
fn read_ahead<'scope>(
    scope: &'scope std::thread::Scope<'scope, '_>,
    seq: &'scope Sequence,
    first: usize,
    fingerprints: bool,
    readers: usize,
) -> impl Iterator<Item = Loaded> + 'scope {
    let readers = readers.max(1);
    let ready = if readers == 1 { 2 } else { 1 };
    let channels: Vec<std::sync::mpsc::Receiver<Loaded>> = (0..readers)
        .map(|j| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Loaded>(ready);
            scope.spawn(move || {
                for k in (first + j..seq.len()).step_by(readers) {
                    let fingerprint = if fingerprints {
                        frame_fingerprint(seq, k)
                    } else {
                        None
                    };
                    if tx.send((k, seq.load(k), fingerprint)).is_err() {
                        break;
                    }
                }
            });
            rx
        })
        .collect();
    (first..seq.len()).map_while(move |k| channels[(k - first) % readers].recv().ok())
}

/// Pushes a frame's result to every sink; returns its summary with the write time and the
/// frame's total (read, boundary and write included).
fn write_frame(
    sinks: &mut [&mut dyn FrameSink],
    result: FrameResult,
    data: Option<&Frame>,
) -> Result<FrameSummary> {
    let t = Instant::now();
    for sink in sinks.iter_mut() {
        sink.write_frame(&result, data)?;
    }
    let mut summary = result.summary;
    summary.times.write = t.elapsed().as_secs_f64();
    summary.times.total += summary.times.read + summary.times.boundary + summary.times.write;
    Ok(summary)
}

/// After the last frame: marks the report complete and lets every sink finish, or says why
/// the capture stopped early.
fn finish(
    seq: &Sequence,
    report: &mut CaptureReport,
    sinks: &mut [&mut dyn FrameSink],
) -> Result<()> {
    if report.frames.len() != seq.len() {
        return Err(DrapeError::Sequence {
            path: seq.root.clone(),
            message: "the reader stopped early".into(),
        });
    }
    report.complete = true;
    for sink in sinks.iter_mut() {
        if let Err(e) = sink.finish(report) {
            report.complete = false;
            return Err(e);
        }
    }
    Ok(())
}

/// The step from one read frame to its result, shared by folder captures and
/// [`crate::Tracker`]: a frame that cannot be fitted (unusable, or the solver gave up) is carried
/// with the reason, and so is one that could not be read unless `strict`. Returns the result and,
/// when the frame was read, its data.
pub(crate) fn fit_loaded(
    tracker: &mut Tracker,
    k: usize,
    name: &str,
    loaded: Result<LoadedFrame>,
    strict: bool,
) -> Result<(FrameResult, Option<Frame>)> {
    Ok(match loaded {
        Ok(l) if l.unusable.is_some() => {
            let times = StageTimes {
                read: l.read_seconds,
                boundary: l.boundary_seconds,
                ..Default::default()
            };
            let reason = l.unusable.clone().unwrap_or_default();
            let mut r = tracker.carry(k, name, reason, times);
            r.summary.points = [l.frame.interior.len(), l.frame.boundary.len()];
            r.summary.region = l.region.clone();
            r.summary.non_finite_points = l.non_finite_points;
            (r, None)
        }
        Ok(l) => {
            let times = StageTimes {
                read: l.read_seconds,
                boundary: l.boundary_seconds,
                ..Default::default()
            };
            let mut r = tracker.track_with_color(k, name, &l.frame, l.color.as_ref(), times);
            r.summary.region = l.region.clone();
            r.summary.non_finite_points = l.non_finite_points;
            (r, Some(l.frame))
        }
        Err(e) if strict => return Err(e),
        Err(e) => (
            tracker.carry(k, name, format!("unreadable: {e}"), StageTimes::default()),
            None,
        ),
    })
}

fn open_checkpoint(
    c: Checkpoint<'_>,
    seq: &Sequence,
    options: &CaptureOptions,
    tracker: &mut Tracker,
    report: &mut CaptureReport,
) -> Result<usize> {
    let folder = crate::capture::output_folder::OutputFolder::new(c.dir);
    let (journal, state_path) = (folder.progress(), folder.state());
    std::fs::create_dir_all(c.dir).map_err(|e| DrapeError::io(c.dir, e))?;
    if !c.resume || !state_path.exists() {
        // A fresh start: no state of an earlier run may be resumed with this run's journal.
        if state_path.exists() {
            std::fs::remove_file(&state_path).map_err(|e| DrapeError::io(&state_path, e))?;
        }
        std::fs::write(&journal, b"").map_err(|e| DrapeError::io(&journal, e))?;
        return Ok(0);
    }
    let text = std::fs::read_to_string(&state_path).map_err(|e| DrapeError::io(&state_path, e))?;
    let saved: SavedState = serde_json::from_str(&text).map_err(|e| {
        DrapeError::format(&state_path, None, format!("not a drape checkpoint: {e}"))
    })?;
    let refuse = |m: String| DrapeError::format(&state_path, None, format!("cannot resume: {m}"));
    if saved.frames != seq.len() {
        return Err(refuse(format!(
            "the checkpoint has {} frames, the sequence {}",
            saved.frames,
            seq.len()
        )));
    }
    if saved.options != *options {
        return Err(refuse(
            "the fitting options differ from the interrupted run's".into(),
        ));
    }
    identity::check_sequence(saved.identity.as_ref(), seq).map_err(refuse)?;
    let lines = std::fs::read_to_string(&journal).map_err(|e| DrapeError::io(&journal, e))?;
    for (n, line) in lines.lines().take(saved.next_frame).enumerate() {
        let summary: FrameSummary = serde_json::from_str(line)
            .map_err(|e| DrapeError::format(&journal, Some(n), format!("unreadable entry: {e}")))?;
        report.frames.push(summary);
    }
    if report.frames.len() != saved.next_frame {
        return Err(refuse(format!(
            "{} holds {} of {} frames",
            journal.display(),
            report.frames.len(),
            saved.next_frame
        )));
    }
    if let Some(saved) = &saved.identity {
        identity::check_done(saved, &report.frames, seq).map_err(refuse)?;
    }
    // Drop any partial line after the last complete frame.
    let mut kept = String::new();
    for line in lines.lines().take(saved.next_frame) {
        kept.push_str(line);
        kept.push('\n');
    }
    crate::io::atomic::write_atomic(&journal, kept.as_bytes())?;
    tracker.restore(&saved.tracker)?;
    if let Some(k) = tracker.appearance_frame() {
        let loaded = seq.load(k)?;
        tracker.restore_appearance(loaded.color.as_ref());
    }
    Ok(saved.next_frame)
}

fn save_checkpoint(dir: &Path, state: &SavedState, summary: &FrameSummary) -> Result<()> {
    use std::io::Write;
    let folder = crate::capture::output_folder::OutputFolder::new(dir);
    let journal = folder.progress();
    let line = serde_json::to_string(summary)
        .map_err(|e| DrapeError::format(&journal, None, e.to_string()))?;
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(&journal)
        .map_err(|e| DrapeError::io(&journal, e))?;
    writeln!(f, "{line}").map_err(|e| DrapeError::io(&journal, e))?;
    let path = folder.state();
    crate::io::atomic::write_atomic_with(&path, |w| {
        serde_json::to_writer(w, state).map_err(std::io::Error::other)
    })
}

/// The capture stopped by `error`, with the report so far.
fn stop(mut report: CaptureReport, error: DrapeError) -> Stopped {
    report.error = Some(error.to_string());
    Stopped {
        error,
        report: Box::new(report),
        untouched: false,
    }
}

fn totals(frames: &[FrameSummary], n: usize, wall: f64) -> Totals {
    let fitted: Vec<&FrameSummary> = frames
        .iter()
        .filter(|f| f.status == FrameStatus::Fitted)
        .collect();
    let mean = |f: &dyn Fn(&FrameSummary) -> f64, set: &[&FrameSummary]| {
        if set.is_empty() {
            0.0
        } else {
            set.iter().map(|s| f(s)).sum::<f64>() / set.len() as f64
        }
    };
    let all: Vec<&FrameSummary> = frames.iter().collect();
    let mean_times = StageTimes {
        read: mean(&|s| s.times.read, &all),
        boundary: mean(&|s| s.times.boundary, &all),
        closest_points: mean(&|s| s.times.closest_points, &all),
        assembly: mean(&|s| s.times.assembly, &all),
        factorization: mean(&|s| s.times.factorization, &all),
        write: mean(&|s| s.times.write, &all),
        quality: mean(&|s| s.times.quality, &all),
        appearance: mean(&|s| s.times.appearance, &all),
        total: mean(&|s| s.times.total, &all),
    };
    Totals {
        frames: n,
        fitted: fitted.len(),
        carried: frames
            .iter()
            .filter(|f| f.status == FrameStatus::Carried)
            .count(),
        skipped: frames
            .iter()
            .filter(|f| f.status == FrameStatus::Skipped)
            .count(),
        mean_iterations: mean(&|s| s.iterations as f64, &fitted),
        mean_inlier_share: mean(&|s| s.inlier_share, &fitted),
        mean_times,
        wall_seconds: wall,
    }
}

/// Writes `report` as pretty JSON to `path`, atomically.
pub fn write_report(path: &Path, report: &CaptureReport) -> Result<()> {
    let text = serde_json::to_string_pretty(report)
        .map_err(|e| DrapeError::format(path, None, e.to_string()))?;
    crate::io::atomic::write_atomic(path, text.as_bytes())
}
