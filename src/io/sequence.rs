//! A sequence folder: which layout it holds, its frames in order, and loading one frame.
//!
//! Two layouts are recognised, from what is in the folder `SEQ`:
//!
//! - **Range images**: `SEQ/intrinsics.json` (Open3D `PinholeCameraIntrinsic`), `SEQ/depth/*.png`
//!   (16-bit, `value / depth_scale` = metres, 0 = no measurement) and optionally `SEQ/mask/*.png`
//!   (non-zero = surface of interest), a mask matched to its depth image by file stem.
//! - **Point clouds**: `SEQ/clouds/*.ply`, with an optional per-vertex `boundary` property.
//!
//! When both `depth/` and `clouds/` exist, range images are used unless [`ReadOptions::layout`]
//! asks for clouds. Frames are in natural order of file names (`frame2` before `frame10`);
//! files whose names start with a dot are skipped. The boundary points E_D come from
//! [`crate::boundary::range`] and [`crate::boundary::cloud`].

use crate::boundary::cloud::cloud_segmentation;
use crate::boundary::range::range_frame;
use crate::error::{DrapeError, Result};
use crate::frame::Frame;
use crate::io::depth::read_depth;
use crate::io::intrinsics::Intrinsics;
use crate::io::mask::read_mask;
use crate::io::natural_sort::sort_paths;
use crate::io::ply::read_cloud;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Fewest points (interior and boundary) a frame needs to be fitted.
pub const MIN_POINTS: usize = 50;

/// Which layout to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Layout {
    /// Range images when `depth/` exists, else point clouds.
    #[default]
    Auto,
    /// Range images only (`depth/` must exist).
    Range,
    /// Point clouds only (`clouds/` must exist).
    Clouds,
}

/// The layout a sequence was found to hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LayoutKind {
    /// `depth/*.png` range images with `intrinsics.json`.
    Range,
    /// `clouds/*.ply` point clouds.
    Clouds,
}

/// How to read a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReadOptions {
    /// Layout to read (default: detect).
    pub layout: Layout,
    /// Raw depth units per metre (default 1000: millimetres, as in Open3D).
    pub depth_scale: f64,
    /// Use `mask/` when it exists (default true).
    pub use_mask: bool,
    /// Keep every `stride`-th pixel in x and y for interior points; boundary points are all
    /// kept (default 1).
    pub stride: usize,
    /// Pixels farther than this, in metres, are ignored (default: none).
    pub max_depth: Option<f64>,
    /// Neighbouring pixels are on the same surface when `|z1 - z2| <= jump_ratio * min(z1, z2)`
    /// (default 0.03).
    pub jump_ratio: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            layout: Layout::Auto,
            depth_scale: 1000.0,
            use_mask: true,
            stride: 1,
            max_depth: None,
            jump_ratio: 0.03,
        }
    }
}

impl ReadOptions {
    /// Checks every field; the error names the field (as on the command line) and the constraint.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, message: String| {
            Err(DrapeError::InvalidOption { field, message })
        };
        if !(self.depth_scale.is_finite() && self.depth_scale > 0.0) {
            return bad(
                "depth-scale",
                format!("must be a positive number, got {}", self.depth_scale),
            );
        }
        if self.stride == 0 {
            return bad("stride", "must be at least 1".into());
        }
        if let Some(m) = self.max_depth {
            if !(m.is_finite() && m > 0.0) {
                return bad(
                    "max-depth",
                    format!("must be a positive number of metres, got {m}"),
                );
            }
        }
        if !(self.jump_ratio.is_finite() && self.jump_ratio > 0.0) {
            return bad(
                "jump-ratio",
                format!("must be a positive number, got {}", self.jump_ratio),
            );
        }
        Ok(())
    }
}

/// The files of one frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameSource {
    /// Position in the sequence, from 0.
    pub index: usize,
    /// File stem of the depth image or cloud (`frame0007` for `depth/frame0007.png`).
    pub name: String,
    /// The depth PNG or PLY file.
    pub path: PathBuf,
    /// The mask PNG, for range images with a mask.
    pub mask: Option<PathBuf>,
}

/// A sequence folder, opened: its layout, camera and frames in order.
#[derive(Debug, Clone)]
pub struct Sequence {
    /// The sequence folder.
    pub root: PathBuf,
    /// The layout found.
    pub kind: LayoutKind,
    /// The camera, for range images (and for clouds when `intrinsics.json` is present).
    pub intrinsics: Option<Intrinsics>,
    /// The frames, in natural order of file names.
    pub frames: Vec<FrameSource>,
    /// The options the sequence was opened with.
    pub options: ReadOptions,
}

/// One frame, read and split into interior and boundary points.
#[derive(Debug, Clone)]
pub struct LoadedFrame {
    /// The points: metres for range images, the file's units for clouds.
    pub frame: Frame,
    /// Time spent reading and decoding the files, seconds.
    pub read_seconds: f64,
    /// Time spent finding the surface and its boundary, seconds.
    pub boundary_seconds: f64,
    /// For range images, pixel `(u, v)` of each boundary point, same order as `frame.boundary`;
    /// empty for clouds.
    pub boundary_pixels: Vec<[u32; 2]>,
}

impl Sequence {
    /// Opens the sequence folder `root`: detects the layout, lists the frames, reads the
    /// intrinsics and matches masks. Errors name the path: folder missing, no layout found, an
    /// empty `depth/` or `clouds/`, `intrinsics.json` missing or malformed, a mask missing for a
    /// frame (when `mask/` exists and `use_mask` is set), invalid options.
    pub fn open(root: &Path, options: ReadOptions) -> Result<Sequence> {
        options.validate()?;
        let seq_err = |path: &Path, message: String| DrapeError::Sequence {
            path: path.to_path_buf(),
            message,
        };
        if !root.is_dir() {
            let what = if root.exists() {
                "is not a folder"
            } else {
                "does not exist"
            };
            return Err(seq_err(root, format!("sequence folder {what}")));
        }
        let (depth_dir, clouds_dir) = (root.join("depth"), root.join("clouds"));
        let kind = match options.layout {
            Layout::Range | Layout::Auto if depth_dir.is_dir() => LayoutKind::Range,
            Layout::Clouds | Layout::Auto if clouds_dir.is_dir() => LayoutKind::Clouds,
            Layout::Range => return Err(seq_err(&depth_dir, "no depth/ folder of range images".into())),
            Layout::Clouds => return Err(seq_err(&clouds_dir, "no clouds/ folder of PLY files".into())),
            Layout::Auto => {
                return Err(seq_err(
                    root,
                    "no sequence layout found: expected depth/*.png with intrinsics.json, or clouds/*.ply".into(),
                ))
            }
        };
        let (dir, ext) = match kind {
            LayoutKind::Range => (depth_dir, "png"),
            LayoutKind::Clouds => (clouds_dir, "ply"),
        };
        let files = list_files(&dir, ext)?;
        if files.is_empty() {
            return Err(seq_err(&dir, format!("the folder holds no .{ext} file")));
        }

        let intrinsics_path = root.join("intrinsics.json");
        let intrinsics = if intrinsics_path.is_file() {
            Some(Intrinsics::load(&intrinsics_path)?)
        } else if kind == LayoutKind::Range {
            return Err(seq_err(
                &intrinsics_path,
                "missing: range images need the camera intrinsics".into(),
            ));
        } else {
            None
        };

        let mask_dir = root.join("mask");
        let masks = if kind == LayoutKind::Range && options.use_mask && mask_dir.is_dir() {
            let mut by_stem = BTreeMap::new();
            for p in list_files(&mask_dir, "png")? {
                by_stem.entry(stem(&p)).or_insert(p);
            }
            Some(by_stem)
        } else {
            None
        };

        let mut frames = Vec::with_capacity(files.len());
        for (index, path) in files.into_iter().enumerate() {
            let name = stem(&path);
            let mask = match &masks {
                None => None,
                Some(by_stem) => match by_stem.get(&name) {
                    Some(m) => Some(m.clone()),
                    None => {
                        return Err(DrapeError::format(
                            mask_dir.join(format!("{name}.png")),
                            Some(index),
                            "mask missing for this frame (mask/ exists, so every depth image needs a mask of the same file stem)",
                        ))
                    }
                },
            };
            frames.push(FrameSource {
                index,
                name,
                path,
                mask,
            });
        }
        Ok(Sequence {
            root: root.to_path_buf(),
            kind,
            intrinsics,
            frames,
            options,
        })
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when the sequence has no frame (never the case for an opened sequence).
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Reads frame `k` and finds its surface and boundary points.
    ///
    /// A file that cannot be read is a [`DrapeError::Io`] or [`DrapeError::Format`] naming the
    /// file and frame; a frame with fewer than [`MIN_POINTS`] points or no boundary point is
    /// [`DrapeError::Unusable`].
    pub fn load(&self, k: usize) -> Result<LoadedFrame> {
        let src = self.frames.get(k).ok_or_else(|| DrapeError::Sequence {
            path: self.root.clone(),
            message: format!("frame {k} out of range ({} frames)", self.frames.len()),
        })?;
        let start = Instant::now();
        let (loaded, detail) = match self.kind {
            LayoutKind::Range => self.load_range(src, start)?,
            LayoutKind::Clouds => load_cloud(src, start)?,
        };
        let unusable = |message: String| DrapeError::Unusable {
            path: src.path.clone(),
            frame: k,
            message,
        };
        if loaded.frame.len() < MIN_POINTS {
            return Err(unusable(format!(
                "only {} surface points, at least {MIN_POINTS} needed ({detail})",
                loaded.frame.len()
            )));
        }
        if loaded.frame.boundary.is_empty() {
            return Err(unusable(format!(
                "no boundary point: the surface's outer contour is not visible ({detail})"
            )));
        }
        Ok(loaded)
    }

    fn load_range(&self, src: &FrameSource, start: Instant) -> Result<(LoadedFrame, String)> {
        let k = self
            .intrinsics
            .as_ref()
            .ok_or_else(|| DrapeError::Sequence {
                path: self.root.join("intrinsics.json"),
                message: "range images need the camera intrinsics".into(),
            })?;
        let depth = read_depth(&src.path, k).map_err(|e| with_frame(e, src.index))?;
        let mask = match &src.mask {
            Some(p) => Some(
                read_mask(p, depth.width, depth.height).map_err(|e| with_frame(e, src.index))?,
            ),
            None => None,
        };
        let read_seconds = start.elapsed().as_secs_f64();
        let t = Instant::now();
        let seg = range_frame(&depth, mask.as_deref(), k, &self.options);
        let boundary_seconds = t.elapsed().as_secs_f64();
        let detail = format!(
            "{} candidate pixels, {} surface pixels",
            seg.candidate_pixels, seg.surface_pixels
        );
        let loaded = LoadedFrame {
            frame: seg.frame,
            read_seconds,
            boundary_seconds,
            boundary_pixels: seg.boundary_pixels,
        };
        Ok((loaded, detail))
    }
}

fn load_cloud(src: &FrameSource, start: Instant) -> Result<(LoadedFrame, String)> {
    let cloud = read_cloud(&src.path).map_err(|e| with_frame(e, src.index))?;
    let read_seconds = start.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut frame = Frame::default();
    let detail = match &cloud.boundary {
        Some(flags) => {
            for (p, &b) in cloud.points.iter().zip(flags) {
                if b {
                    frame.boundary.push(*p)
                } else {
                    frame.interior.push(*p)
                }
            }
            format!("{} points, boundary from the file", cloud.points.len())
        }
        None => {
            let seg = cloud_segmentation(&cloud.points);
            for ((p, &keep), &b) in cloud.points.iter().zip(&seg.keep).zip(&seg.boundary) {
                match (keep, b) {
                    (true, true) => frame.boundary.push(*p),
                    (true, false) => frame.interior.push(*p),
                    _ => {}
                }
            }
            format!(
                "{} points read, {} outliers dropped",
                cloud.points.len(),
                cloud.points.len() - frame.len()
            )
        }
    };
    let boundary_seconds = t.elapsed().as_secs_f64();
    let loaded = LoadedFrame {
        frame,
        read_seconds,
        boundary_seconds,
        boundary_pixels: Vec::new(),
    };
    Ok((loaded, detail))
}

/// Ties a format error to frame `k`.
fn with_frame(e: DrapeError, k: usize) -> DrapeError {
    match e {
        DrapeError::Format { path, message, .. } => DrapeError::Format {
            path,
            frame: Some(k),
            message,
        },
        other => other,
    }
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Files of `dir` with extension `ext` (any case), not starting with a dot, in natural order.
fn list_files(dir: &Path, ext: &str) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| DrapeError::io(dir, e))? {
        let path = entry.map_err(|e| DrapeError::io(dir, e))?.path();
        let hidden = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with('.'));
        let matches = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case(ext));
        if matches && !hidden && path.is_file() {
            out.push(path);
        }
    }
    sort_paths(&mut out);
    Ok(out)
}
