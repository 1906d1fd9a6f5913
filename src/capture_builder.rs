//! [`Capture`]: a whole capture of a sequence folder in one call, as `drape capture` runs it.

use crate::capture::output_folder::{OutputFolder, Reuse};
use crate::capture::{self, CaptureReport, Checkpoint, FrameSink, ObjWriter, RunOptions};
use crate::cost::Weights;
use crate::error::{DrapeError, Result};
use crate::fit::{self, FrameResult, FrameStatus, FrameSummary};
use crate::frame::Frame;
use crate::grid::Grid;
use crate::io::sequence::Sequence;
use crate::settings::Settings;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A capture of a sequence folder, configured by a builder and run by [`Capture::run`] (into an
/// output folder, as `drape capture SEQ -o OUT` writes it) or [`Capture::run_in_memory`].
///
/// Options set by name ([`Capture::option`]) are checked when the capture runs, so a chain of
/// calls needs a single `?`.
pub struct Capture {
    sequence: PathBuf,
    settings: Settings,
    strict: bool,
    resume: bool,
    force: bool,
    /// The first option that could not be set: its name and the problem.
    error: Option<(String, String)>,
    progress: Option<Progress>,
}

type Progress = Box<dyn FnMut(&FrameSummary) + Send>;

impl std::fmt::Debug for Capture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Capture")
            .field("sequence", &self.sequence)
            .field("settings", &self.settings)
            .field("strict", &self.strict)
            .field("resume", &self.resume)
            .field("force", &self.force)
            .field("error", &self.error)
            .finish_non_exhaustive()
    }
}

/// The outcome of a capture: the report (as `report.json`) and every frame's mesh.
#[derive(Debug, Clone)]
pub struct Captured {
    /// The report: options, totals and one summary per frame.
    pub report: CaptureReport,
    /// One entry per frame: the fitted or carried mesh, `None` for a skipped frame.
    pub meshes: Vec<Option<Grid>>,
}

impl Captured {
    /// Each frame's status, in order.
    pub fn statuses(&self) -> Vec<FrameStatus> {
        self.report.frames.iter().map(|f| f.status).collect()
    }
}

impl Capture {
    /// A capture of the sequence folder `sequence` with the default settings.
    pub fn new(sequence: impl AsRef<Path>) -> Capture {
        Capture {
            sequence: sequence.as_ref().to_path_buf(),
            settings: Settings::default(),
            strict: false,
            resume: false,
            force: false,
            error: None,
            progress: None,
        }
    }

    /// Grid size: `rows` along the sheet's short side, `cols` along the long side.
    pub fn grid(mut self, rows: usize, cols: usize) -> Capture {
        self.settings.fit.rows = rows;
        self.settings.fit.cols = cols;
        self
    }

    /// The weights of eq. (1).
    pub fn weights(mut self, weights: Weights) -> Capture {
        self.settings.fit.weights = weights;
        self
    }

    /// Replaces all reading and fitting settings.
    pub fn settings(mut self, settings: Settings) -> Capture {
        self.settings = settings;
        self
    }

    /// Sets an option by its `drape capture` long name (`"temporal-weight"`, `"stride"`, ...;
    /// see [`Settings::set`]), or the run options `"strict"`, `"resume"` and `"force"`
    /// (booleans). An
    /// error is kept and returned by `run`. Options apply in call order: set `material` (a
    /// weight preset) before the weights it should not override.
    pub fn option(mut self, name: &str, value: impl Into<Value>) -> Capture {
        if self.error.is_some() {
            return self;
        }
        let value = value.into();
        let result = match name {
            "strict" | "resume" | "force" => match value.as_bool() {
                Some(b) if name == "strict" => Ok(self.strict = b),
                Some(b) if name == "resume" => Ok(self.resume = b),
                Some(b) => Ok(self.force = b),
                None => Err(DrapeError::OptionValue {
                    name: name.to_string(),
                    message: format!("expected true or false, got {value}"),
                }),
            },
            _ => self.settings.set(name, value),
        };
        self.error = result.err().map(|e| match e {
            DrapeError::OptionValue { name, message } => (name, message),
            other => (name.to_string(), other.to_string()),
        });
        self
    }

    /// Stop at the first frame that cannot be read, instead of carrying it (`--strict`).
    pub fn strict(mut self, strict: bool) -> Capture {
        self.strict = strict;
        self
    }

    /// Continue an interrupted capture in the output folder (`--resume`).
    pub fn resume(mut self, resume: bool) -> Capture {
        self.resume = resume;
        self
    }

    /// Replace a capture already in the output folder (`--force`; without it, and without
    /// `resume`, [`Capture::run`] refuses a folder holding a capture).
    pub fn force(mut self, force: bool) -> Capture {
        self.force = force;
        self
    }

    /// Called with every frame's summary as soon as it is done.
    pub fn on_frame(mut self, progress: impl FnMut(&FrameSummary) + Send + 'static) -> Capture {
        self.progress = Some(Box::new(progress));
        self
    }

    /// The settings the capture will use.
    pub fn current_settings(&self) -> &Settings {
        &self.settings
    }

    /// Runs the capture and writes `out` as `drape capture` does: `out/frames/NNNNNN.obj`,
    /// `out/report.json` (also, partial, when the capture stops on an error) and the
    /// checkpoint (`progress.jsonl`, `state.json`). A folder that already holds a capture is
    /// refused ([`DrapeError::FolderInUse`]) unless `force` (replace it) or `resume` is set, as
    /// on the command line.
    pub fn run(mut self, out: impl AsRef<Path>) -> Result<Captured> {
        let out = out.as_ref();
        let (seq, tracker, mut sinks) = self.open()?;
        if self.force && self.resume {
            return Err(DrapeError::OptionValue {
                name: "force".into(),
                message: "cannot be used with resume".into(),
            });
        }
        OutputFolder::new(out).prepare(match (self.force, self.resume) {
            (true, _) => Reuse::Replace,
            (_, true) => Reuse::Resume,
            _ => Reuse::Refuse,
        })?;
        let mut objs = ObjWriter::new(&out.join("frames"))?;
        let checkpoint = Checkpoint {
            dir: out,
            resume: self.resume,
        };
        let outcome = self.run_with(&seq, tracker, &mut objs, &mut sinks, Some(checkpoint));
        let report_path = out.join("report.json");
        match outcome {
            Ok(report) => {
                capture::write_report(&report_path, &report)?;
                // Frames done before a resume are read back from their OBJ files.
                let done = report.frames.len() - sinks.meshes.len();
                let mut meshes = Vec::with_capacity(report.frames.len());
                for f in &report.frames[..done] {
                    meshes.push(match f.status {
                        FrameStatus::Skipped => None,
                        _ => Some(crate::io::obj::read_grid(&ObjWriter::path(
                            &out.join("frames"),
                            f.index,
                        ))?),
                    });
                }
                meshes.append(&mut sinks.meshes);
                Ok(Captured { report, meshes })
            }
            Err(stopped) => {
                if !stopped.untouched {
                    capture::write_report(&report_path, &stopped.report)?;
                }
                Err(stopped.error)
            }
        }
    }

    /// Runs the capture without writing anything.
    pub fn run_in_memory(mut self) -> Result<Captured> {
        let (seq, tracker, mut sinks) = self.open()?;
        if let Some(name) = [(self.force, "force"), (self.resume, "resume")]
            .into_iter()
            .find_map(|(on, name)| on.then_some(name))
        {
            return Err(DrapeError::OptionValue {
                name: name.into(),
                message: "needs an output folder (Capture::run)".into(),
            });
        }
        let mut none = NoSink;
        let report = self.run_with(&seq, tracker, &mut none, &mut sinks, None)?;
        Ok(Captured {
            report,
            meshes: sinks.meshes,
        })
    }

    /// The sequence and the tracker, each validating its own options (before anything is
    /// written).
    fn open(&self) -> Result<(Sequence, fit::Tracker, Meshes)> {
        if let Some((name, message)) = &self.error {
            return Err(DrapeError::OptionValue {
                name: name.clone(),
                message: message.clone(),
            });
        }
        let tracker = fit::Tracker::new(self.settings.fit)?;
        let seq = Sequence::open(&self.sequence, self.settings.read_options())?;
        Ok((seq, tracker, Meshes::default()))
    }

    fn run_with(
        &mut self,
        seq: &Sequence,
        tracker: fit::Tracker,
        writer: &mut dyn FrameSink,
        meshes: &mut Meshes,
        checkpoint: Option<Checkpoint<'_>>,
    ) -> std::result::Result<CaptureReport, capture::Stopped> {
        let mut sinks: Vec<&mut dyn FrameSink> = vec![writer, meshes];
        let run = RunOptions {
            checkpoint,
            strict: self.strict,
        };
        let callback = &mut self.progress;
        let mut progress = |s: &FrameSummary| {
            if let Some(p) = callback.as_mut() {
                p(s)
            }
        };
        capture::run_with(seq, tracker, &mut sinks, &mut progress, run)
    }
}

/// Keeps every frame's mesh.
#[derive(Default)]
struct Meshes {
    meshes: Vec<Option<Grid>>,
}

impl FrameSink for Meshes {
    fn write_frame(&mut self, result: &FrameResult, _: Option<&Frame>) -> Result<()> {
        self.meshes.push(result.grid.clone());
        Ok(())
    }
}

struct NoSink;

impl FrameSink for NoSink {
    fn write_frame(&mut self, _: &FrameResult, _: Option<&Frame>) -> Result<()> {
        Ok(())
    }
}
