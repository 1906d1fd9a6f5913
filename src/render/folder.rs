//! A capture folder as written by `drape capture`, opened for rendering.
//!
//! `OUT/report.json` says which sequence was captured, with which reading options, and what
//! happened to every frame; `OUT/frames/NNNNNN.obj` holds the mesh of every frame that has one
//! (fitted or carried; a skipped frame has none). Only the fields needed here are read from the
//! report, so reports of other drape versions open too.
//!
//! A relative sequence path in the report (the path given to `drape capture`) is resolved
//! against the current folder first, then against each folder above the capture folder, so
//! `OUT` can be rendered from another working folder.

use crate::error::{DrapeError, Result};
use crate::fit::FrameStatus;
use crate::grid::Grid;
use crate::io::intrinsics::Intrinsics;
use crate::io::sequence::{Layout, ReadOptions, Sequence};
use std::path::{Path, PathBuf};

/// One input frame of a capture.
#[derive(Debug, Clone, PartialEq)]
pub struct CapturedFrame {
    /// Position in the sequence, from 0 (the `NNNNNN` of the file names).
    pub index: usize,
    /// The input file's stem.
    pub name: String,
    /// Fitted, carried or skipped.
    pub status: FrameStatus,
    /// `OUT/frames/NNNNNN.obj`, for frames with a mesh (not skipped).
    pub mesh: Option<PathBuf>,
}

/// An opened capture folder.
#[derive(Debug, Clone)]
pub struct CaptureFolder {
    /// The capture folder `OUT`.
    pub root: PathBuf,
    /// The captured sequence folder (resolved as in the module docs; it may not exist).
    pub sequence: PathBuf,
    /// `"range"` or `"clouds"`, as in the report.
    pub layout: String,
    /// The reading options of the capture (defaults for a report without them).
    pub read: ReadOptions,
    /// Every input frame, in order.
    pub frames: Vec<CapturedFrame>,
}

impl CaptureFolder {
    /// Opens `OUT`: reads `OUT/report.json`, checks that every frame with a mesh has its OBJ.
    /// Errors name the file: folder or report missing, a report that is not drape's, a mesh
    /// missing, or no frame with a mesh at all.
    pub fn open(root: &Path) -> Result<CaptureFolder> {
        let seq_err = |path: &Path, message: String| DrapeError::Sequence {
            path: path.to_path_buf(),
            message,
        };
        if !root.is_dir() {
            return Err(seq_err(root, "capture folder does not exist".into()));
        }
        let folder = crate::capture::output_folder::OutputFolder::new(root);
        let report_path = folder.report();
        let raw = folder
            .read_outline()?
            .ok_or_else(|| seq_err(&report_path, folder.missing_report()))?;
        let sequence = raw.sequence.clone().ok_or_else(|| {
            DrapeError::format(&report_path, None, "not a drape report: no \"sequence\"")
        })?;
        let mut frames = Vec::with_capacity(raw.frames.len());
        for f in raw.frames {
            let mesh = if f.status == FrameStatus::Skipped {
                None
            } else {
                let p = folder.frame_mesh(f.index);
                if !p.is_file() {
                    return Err(DrapeError::format(
                        &p,
                        Some(f.index),
                        format!(
                            "mesh missing: the report says frame {} is {:?}",
                            f.index, f.status
                        ),
                    ));
                }
                Some(p)
            };
            frames.push(CapturedFrame {
                index: f.index,
                name: f.name,
                status: f.status,
                mesh,
            });
        }
        if frames.iter().all(|f| f.mesh.is_none()) {
            return Err(seq_err(
                &root.join("frames"),
                format!(
                    "no frame has a mesh ({} frames in the report)",
                    frames.len()
                ),
            ));
        }
        // Colour images are read whatever the capture did: the texture atlas needs them.
        let read = raw.read.map_or_else(ReadOptions::default, |r| ReadOptions {
            use_color: true,
            ..r.options()
        });
        Ok(CaptureFolder {
            root: root.to_path_buf(),
            sequence: resolve_sequence(root, &sequence),
            layout: raw.layout.unwrap_or_else(|| "range".into()),
            read,
            frames,
        })
    }

    /// The frames that have a mesh, in order.
    pub fn with_mesh(&self) -> impl Iterator<Item = &CapturedFrame> {
        self.frames.iter().filter(|f| f.mesh.is_some())
    }

    /// Reads the mesh of `frame`; errors name the file and the frame (also for a skipped frame).
    pub fn read_mesh(&self, frame: &CapturedFrame) -> Result<Grid> {
        let path = frame.mesh.as_ref().ok_or_else(|| {
            DrapeError::format(
                self.root.join("frames"),
                Some(frame.index),
                "the frame was skipped in the capture: it has no mesh",
            )
        })?;
        crate::io::obj::read_grid(path).map_err(|e| match e {
            DrapeError::Format { path, message, .. } => DrapeError::Format {
                path,
                frame: Some(frame.index),
                message,
            },
            other => other,
        })
    }

    /// The sequence's camera, from `SEQ/intrinsics.json`.
    pub fn intrinsics(&self) -> Result<Intrinsics> {
        let p = self.sequence.join("intrinsics.json");
        if !p.is_file() {
            return Err(DrapeError::Sequence {
                path: p,
                message: "missing: the sensor's camera is unknown (give the sequence folder with \
                          --sequence, or a viewpoint with --view)"
                    .into(),
            });
        }
        Intrinsics::load(&p)
    }

    /// Opens the captured sequence with the capture's reading options, range layout only.
    pub fn open_range_sequence(&self) -> Result<Sequence> {
        if self.layout != "range" {
            return Err(DrapeError::Sequence {
                path: self.root.join("report.json"),
                message: format!(
                    "the capture read the {} layout; this needs range images (depth/*.png)",
                    self.layout
                ),
            });
        }
        let read = ReadOptions {
            layout: Layout::Range,
            ..self.read
        };
        Sequence::open(&self.sequence, read)
    }
}

/// The report's sequence path as found from here (see the module docs).
fn resolve_sequence(root: &Path, sequence: &Path) -> PathBuf {
    if sequence.is_absolute() || sequence.exists() {
        return sequence.to_path_buf();
    }
    let base = std::fs::canonicalize(root).unwrap_or_else(|_| root.to_path_buf());
    base.ancestors()
        .map(|a| a.join(sequence))
        .find(|p| p.is_dir())
        .unwrap_or_else(|| sequence.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_and_empty_folders_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let e = CaptureFolder::open(&dir.path().join("nope")).unwrap_err();
        assert!(e.to_string().contains("does not exist"));
        let e = CaptureFolder::open(dir.path()).unwrap_err().to_string();
        assert!(e.contains("report.json"), "{e}");
        let report = r#"{"sequence":"s","frames":[{"index":0,"name":"a","status":"skipped"}]}"#;
        std::fs::write(dir.path().join("report.json"), report).unwrap();
        let e = CaptureFolder::open(dir.path()).unwrap_err().to_string();
        assert!(e.contains("no frame has a mesh"), "{e}");
        let report = r#"{"sequence":"s","frames":[{"index":0,"name":"a","status":"fitted"}]}"#;
        std::fs::write(dir.path().join("report.json"), report).unwrap();
        let e = CaptureFolder::open(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains("000000.obj") && e.contains("mesh missing"),
            "{e}"
        );
        std::fs::write(dir.path().join("report.json"), "{}").unwrap();
        let e = CaptureFolder::open(dir.path()).unwrap_err().to_string();
        assert!(e.contains("not a drape report"), "{e}");
    }
}
