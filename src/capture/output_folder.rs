//! The layout of a capture's output folder `OUT`, owned in one place: the paths of every file
//! drape writes there, the six-digit frame naming, the guard that keeps two runs from mixing in
//! one folder, and the readers of `OUT/report.json`.
//!
//! ```text
//! OUT/frames/NNNNNN.obj       mesh of every frame that has one (fitted or carried)
//! OUT/meshes/NNNNNN.ply       with --ply: meshes with per-vertex properties
//! OUT/registered/NNNNNN.ply   with --registered: each fitted frame's points with their (u, v)
//! OUT/report.json             the report, written when the capture ends
//! OUT/progress.jsonl          the checkpoint's journal: one frame summary per line
//! OUT/state.json              the checkpoint's tracker state and sequence fingerprint
//! OUT/sequence.glb            with --glb (or `drape export`): the animated glTF binary
//! ```
//!
//! `NNNNNN` is the frame's index in the sequence, zero-padded to six digits.

use crate::capture::CaptureReport;
use crate::capture::ReadSettings;
use crate::error::{DrapeError, Result};
use crate::fit::FrameStatus;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// File name of frame `index` with extension `ext`: `000012.obj` for 12 and `"obj"`.
pub fn frame_file(index: usize, ext: &str) -> String {
    format!("{index:06}.{ext}")
}

/// What a new run may do with a folder that already holds a capture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reuse {
    /// Refuse a folder that holds a capture (the default).
    Refuse,
    /// Delete the earlier capture's files first (`--force`).
    Replace,
    /// Continue the capture whose checkpoint is there (`--resume`); the capture checks that the
    /// checkpoint is of the same sequence.
    Resume,
}

/// A capture's output folder (see the module docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputFolder {
    root: PathBuf,
}

/// The names directly under `OUT` that belong to a capture.
const ENTRIES: [&str; 7] = [
    "frames",
    "meshes",
    "registered",
    "report.json",
    "progress.jsonl",
    "state.json",
    "sequence.glb",
];

impl OutputFolder {
    /// The folder `root` (nothing is read or created).
    pub fn new(root: impl Into<PathBuf>) -> OutputFolder {
        OutputFolder { root: root.into() }
    }

    /// The folder itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `OUT/frames`.
    pub fn frames_dir(&self) -> PathBuf {
        self.root.join("frames")
    }

    /// `OUT/frames/NNNNNN.obj`.
    pub fn frame_mesh(&self, index: usize) -> PathBuf {
        self.frames_dir().join(frame_file(index, "obj"))
    }

    /// `OUT/meshes`.
    pub fn meshes_dir(&self) -> PathBuf {
        self.root.join("meshes")
    }

    /// `OUT/registered`.
    pub fn registered_dir(&self) -> PathBuf {
        self.root.join("registered")
    }

    /// `OUT/report.json`.
    pub fn report(&self) -> PathBuf {
        self.root.join("report.json")
    }

    /// `OUT/progress.jsonl`.
    pub fn progress(&self) -> PathBuf {
        self.root.join("progress.jsonl")
    }

    /// `OUT/state.json`.
    pub fn state(&self) -> PathBuf {
        self.root.join("state.json")
    }

    /// `OUT/sequence.glb`.
    pub fn glb(&self) -> PathBuf {
        self.root.join("sequence.glb")
    }

    /// The capture's files and folders that exist in `OUT` (empty for a new or unrelated folder).
    pub fn existing_entries(&self) -> Vec<PathBuf> {
        ENTRIES
            .iter()
            .map(|e| self.root.join(e))
            .filter(|p| p.symlink_metadata().is_ok())
            .collect()
    }

    /// True when `OUT` holds any file or folder of a capture.
    pub fn holds_capture(&self) -> bool {
        !self.existing_entries().is_empty()
    }

    /// Makes `OUT` ready for a new run: refuses a folder holding a capture (naming `--force`
    /// and `--resume`) without touching it, deletes the earlier capture's files with
    /// [`Reuse::Replace`] (other files in `OUT` are left alone), and with [`Reuse::Resume`]
    /// refuses a capture that has no checkpoint to resume. Creates `OUT` when missing.
    pub fn prepare(&self, reuse: Reuse) -> Result<()> {
        let found = self.existing_entries();
        let names = || {
            found
                .iter()
                .filter_map(|p| p.file_name())
                .map(|n| n.to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join(", ")
        };
        match reuse {
            Reuse::Refuse if !found.is_empty() => {
                return Err(DrapeError::FolderInUse {
                    path: self.root.clone(),
                    message: format!(
                        "already holds a capture ({}); use --force to replace it, or --resume \
                         to continue an interrupted capture of the same sequence",
                        names()
                    ),
                })
            }
            Reuse::Resume if !found.is_empty() && !self.state().is_file() => {
                return Err(DrapeError::FolderInUse {
                    path: self.root.clone(),
                    message: format!(
                        "holds a capture ({}) without a checkpoint (state.json) to resume; use \
                         --force to replace it",
                        names()
                    ),
                })
            }
            Reuse::Replace => {
                crate::io::atomic::remove_paths(&found)?;
                self.remove_temporaries()?;
            }
            _ => {}
        }
        std::fs::create_dir_all(&self.root).map_err(|e| DrapeError::io(&self.root, e))
    }

    /// On a resume of a capture of `frames` frames, checks that this run writes the same
    /// per-frame outputs as the interrupted one: each of `outputs` is a folder of `OUT`
    /// (`meshes/`, `registered/`), the flag that writes it, and whether this run gives the
    /// flag. While frames remain, a folder that the interrupted run wrote must be asked for
    /// again (else it would hold only the frames before the interruption); one it did not write
    /// cannot be started once frames are done (they would have none). The frames done are the
    /// journal's lines; the error names the flag and what to do.
    pub fn check_resumed_outputs(
        &self,
        frames: usize,
        outputs: &[(PathBuf, &str, bool)],
    ) -> Result<()> {
        let done = std::fs::read_to_string(self.progress())
            .map(|t| t.lines().filter(|l| !l.trim().is_empty()).count())
            .unwrap_or(0);
        for (dir, flag, asked) in outputs {
            let written = dir.is_dir();
            let name = dir.file_name().unwrap_or_default().to_string_lossy();
            let message = match (written, *asked) {
                (true, false) if done < frames => format!(
                    "the interrupted run wrote {name}/ ({flag}): resume with {flag} too, so \
                     that every frame has its file there"
                ),
                (false, true) if done > 0 => format!(
                    "the interrupted run did not write {name}/: {flag} now would leave the \
                     {done} frames done without their file there; resume without {flag}, or \
                     start again with --force"
                ),
                _ => continue,
            };
            return Err(DrapeError::FolderInUse {
                path: self.root.clone(),
                message,
            });
        }
        Ok(())
    }

    /// Deletes temporary files of interrupted atomic writes of the capture's files in `OUT`.
    fn remove_temporaries(&self) -> Result<()> {
        let Ok(dir) = std::fs::read_dir(&self.root) else {
            return Ok(());
        };
        for entry in dir.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if ENTRIES
                .iter()
                .any(|e| name.starts_with(&format!(".{e}.tmp")))
            {
                let p = entry.path();
                std::fs::remove_file(&p).map_err(|e| DrapeError::io(&p, e))?;
            }
        }
        Ok(())
    }

    /// Reads `OUT/report.json` in full; errors name the file.
    pub fn read_report(&self) -> Result<CaptureReport> {
        let path = self.report();
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(DrapeError::Sequence {
                    path,
                    message: self.missing_report(),
                })
            }
            Err(e) => return Err(DrapeError::io(&path, e)),
        };
        serde_json::from_str(&text).map_err(|e| {
            DrapeError::format(&path, None, format!("not a drape capture report: {e}"))
        })
    }

    /// Why `OUT/report.json` is missing, for the error: an interrupted capture (its checkpoint
    /// is there, and how to finish it), or no capture at all.
    pub fn missing_report(&self) -> String {
        if self.state().is_file() || self.progress().is_file() {
            format!(
                "missing: the capture in {} was interrupted (its checkpoint is there); finish \
                 it with `drape capture SEQ -o {} --resume` and the same options",
                self.root.display(),
                self.root.display()
            )
        } else {
            "missing (not a capture folder written by `drape capture`?)".into()
        }
    }

    /// Reads the outline of `OUT/report.json` (the fields other commands need), tolerating
    /// reports of other drape versions; `None` when there is no report. Errors name the file.
    pub fn read_outline(&self) -> Result<Option<ReportOutline>> {
        let path = self.report();
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(DrapeError::io(&path, e)),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| DrapeError::format(&path, None, format!("not a drape report: {e}")))
    }
}

/// The fields of `report.json` that other commands read (see [`OutputFolder::read_outline`]).
#[derive(Debug, Clone, Deserialize)]
pub struct ReportOutline {
    /// The captured sequence folder, as given to `drape capture`.
    #[serde(default)]
    pub sequence: Option<PathBuf>,
    /// `"range"` or `"clouds"`.
    #[serde(default)]
    pub layout: Option<String>,
    /// The reading options.
    #[serde(default)]
    pub read: Option<ReadSettings>,
    /// Whether every frame was processed.
    #[serde(default)]
    pub complete: Option<bool>,
    /// Every frame processed, in order.
    pub frames: Vec<OutlineFrame>,
}

/// One frame of a [`ReportOutline`].
#[derive(Debug, Clone, Deserialize)]
pub struct OutlineFrame {
    /// Position in the sequence.
    pub index: usize,
    /// The input file's stem.
    #[serde(default)]
    pub name: String,
    /// Fitted, carried or skipped.
    pub status: FrameStatus,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_replaces_and_resumes() {
        let tmp = tempfile::tempdir().unwrap();
        let out = OutputFolder::new(tmp.path().join("out"));
        out.prepare(Reuse::Refuse).unwrap();
        assert!(out.root().is_dir() && !out.holds_capture());
        std::fs::create_dir_all(out.frames_dir()).unwrap();
        std::fs::write(out.frame_mesh(7), "x").unwrap();
        std::fs::write(out.report(), "{}").unwrap();
        std::fs::write(out.root().join(".report.json.tmp123"), "x").unwrap();
        std::fs::write(out.root().join("notes.txt"), "mine").unwrap();
        let e = out.prepare(Reuse::Refuse).unwrap_err().to_string();
        assert!(e.contains("--force") && e.contains("--resume"), "{e}");
        assert!(
            out.frame_mesh(7).exists(),
            "a refusal leaves the folder untouched"
        );
        let e = out.prepare(Reuse::Resume).unwrap_err().to_string();
        assert!(e.contains("state.json") && e.contains("--force"), "{e}");
        std::fs::write(out.state(), "{}").unwrap();
        out.prepare(Reuse::Resume).unwrap();
        assert!(out.frame_mesh(7).exists());
        out.prepare(Reuse::Replace).unwrap();
        let left: Vec<String> = std::fs::read_dir(out.root())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(left, vec!["notes.txt".to_string()]);
        assert_eq!(out.frame_mesh(12), tmp.path().join("out/frames/000012.obj"));
    }
}
