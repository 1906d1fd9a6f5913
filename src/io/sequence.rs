//! A sequence folder: which layout it holds, its frames in order, and loading one frame.
//!
//! Two layouts are recognised, from what is in the folder `SEQ`:
//!
//! - **Range images**: `SEQ/intrinsics.json` (Open3D `PinholeCameraIntrinsic`), `SEQ/depth/*.png`
//!   (16-bit, `value / depth_scale` = metres, 0 = no measurement) and optionally `SEQ/mask/*.png`
//!   (non-zero = surface of interest), a mask matched to its depth image by file stem, and
//!   optionally `SEQ/color/*.png`, colour images registered to the depth images
//!   ([`crate::io::color`]), matched by file stem in the same way.
//! - **Point clouds**: `SEQ/clouds/*.ply`, with an optional per-vertex `boundary` property.
//!
//! When both `depth/` and `clouds/` exist, range images are used unless [`ReadOptions::layout`]
//! asks for clouds. Frames are in natural order of file names (`frame2` before `frame10`);
//! files whose names start with a dot are skipped. Reading a frame and finding its boundary points
//! E_D is the next stage's work: `Sequence::load` is defined in `crate::input`.

use crate::error::{DrapeError, Result};
use crate::io::intrinsics::Intrinsics;
use crate::io::natural_sort::sort_paths;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
    /// kept (default 2). Lowered on a frame whose surface would keep fewer than
    /// [`crate::boundary::range::MIN_THINNED_POINTS`] points.
    pub stride: usize,
    /// Pixels farther than this, in metres, are ignored (default: none). For clouds: points whose
    /// z coordinate is larger, in the file's units.
    pub max_depth: Option<f64>,
    /// Pixels nearer than this, in metres, are ignored (default: none). For clouds: points whose
    /// z coordinate is smaller, in the file's units.
    #[serde(default)]
    pub min_depth: Option<f64>,
    /// Range images: only pixels with `x0 <= u < x1` and `y0 <= v < y1` are used,
    /// `[x0, y0, x1, y1]` (default: the whole image).
    #[serde(default)]
    pub roi: Option<[usize; 4]>,
    /// Neighbouring pixels are on the same surface when `|z1 - z2| <= jump_ratio * min(z1, z2)`
    /// (default 0.03).
    pub jump_ratio: f64,
    /// Use `color/` when it exists (default true).
    #[serde(default = "yes")]
    pub use_color: bool,
    /// Range images: when the measured depth noise is above 1.5 mm, average the interior points'
    /// depths over a few pixels and take the boundary points' from local planes
    /// (`boundary::depth_noise`; default true; false keeps the raw depths, as the paper).
    #[serde(default = "yes")]
    pub depth_smoothing: bool,
    /// Range images: average the interior depths over at least `2 r + 1` pixels square, `r`
    /// this radius (0 to [`MOST_SMOOTHING_RADIUS`]), whatever the measured
    /// noise; 0 (the default) averages by the noise alone. It lowers the RMS to the true
    /// surface at 1 mm of noise by 18-42 % on the generated sequences (README, "Depth noise").
    #[serde(default)]
    pub min_smoothing_radius: usize,
}

/// The largest radius over which range images' depths are averaged, pixels (a 5x5 window:
/// about 9 mm at 1 m with a 525 px focal length, under a 15x20 grid's spacing on a 0.32 m
/// sheet; `boundary::depth_noise`).
pub const MOST_SMOOTHING_RADIUS: usize = 2;

/// `true`, the serde default of the flags that are on by default.
pub(crate) fn yes() -> bool {
    true
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            layout: Layout::Auto,
            depth_scale: 1000.0,
            use_mask: true,
            stride: 2,
            max_depth: None,
            min_depth: None,
            roi: None,
            jump_ratio: 0.03,
            use_color: true,
            depth_smoothing: true,
            min_smoothing_radius: 0,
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
        if let Some(m) = self.min_depth {
            if !(m.is_finite() && m >= 0.0) {
                return bad(
                    "min-depth",
                    format!("must be a non-negative number of metres, got {m}"),
                );
            }
            if let Some(far) = self.max_depth.filter(|&far| far <= m) {
                return bad(
                    "min-depth",
                    format!("{m} must be smaller than --max-depth {far}"),
                );
            }
        }
        if let Some([x0, y0, x1, y1]) = self.roi {
            if x0 >= x1 || y0 >= y1 {
                return bad(
                    "roi",
                    format!("x0,y0,x1,y1 = {x0},{y0},{x1},{y1} needs x0 < x1 and y0 < y1"),
                );
            }
        }
        if !(self.jump_ratio.is_finite() && self.jump_ratio > 0.0) {
            return bad(
                "jump-ratio",
                format!("must be a positive number, got {}", self.jump_ratio),
            );
        }
        let most = MOST_SMOOTHING_RADIUS;
        if self.min_smoothing_radius > most {
            return bad(
                "min-smoothing-radius",
                format!(
                    "must be at most {most} (a {0}x{0} window), got {1}",
                    2 * most + 1,
                    self.min_smoothing_radius
                ),
            );
        }
        if self.min_smoothing_radius > 0 && !self.depth_smoothing {
            return bad(
                "min-smoothing-radius",
                "averages depths, which --no-depth-smoothing turns off: give one of the two".into(),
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
    /// The colour PNG, for range images with colour.
    pub color: Option<PathBuf>,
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
    /// What looked wrong in the folder without stopping the run, for the report's warnings:
    /// files of `mask/` or `color/` that match no frame (a frame's depth image missing?), a
    /// doubtful principal point.
    pub warnings: Vec<String>,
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
            Layout::Range => return Err(seq_err(&depth_dir, "no folder of range images".into())),
            Layout::Clouds => return Err(seq_err(&clouds_dir, "no folder of PLY clouds".into())),
            Layout::Auto => {
                let expected = "expected depth/*.png with intrinsics.json, or clouds/*.ply";
                return Err(seq_err(
                    root,
                    format!("no sequence layout found: {expected}"),
                ));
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

        if let (Some([_, _, x1, y1]), Some(k), LayoutKind::Range) = (options.roi, &intrinsics, kind)
        {
            if x1 > k.width || y1 > k.height {
                return Err(DrapeError::InvalidOption {
                    field: "roi",
                    message: format!(
                        "x1,y1 = {x1},{y1} is beyond the {}x{} images of {}",
                        k.width,
                        k.height,
                        intrinsics_path.display()
                    ),
                });
            }
        }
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

        let color_dir = root.join("color");
        let colors = if kind == LayoutKind::Range && options.use_color && color_dir.is_dir() {
            let mut by_stem = BTreeMap::new();
            for p in list_files(&color_dir, "png")? {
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
                        let why = "mask/ exists, so every depth image needs a mask of its stem";
                        return Err(DrapeError::format(
                            mask_dir.join(format!("{name}.png")),
                            Some(index),
                            format!("mask missing for this frame ({why})"),
                        ));
                    }
                },
            };
            let color = match &colors {
                None => None,
                Some(by_stem) => match by_stem.get(&name) {
                    Some(c) => Some(c.clone()),
                    None => {
                        let why = "color/ exists, so every depth image needs a colour image of its stem (or --no-color)";
                        return Err(DrapeError::format(
                            color_dir.join(format!("{name}.png")),
                            Some(index),
                            format!("colour image missing for this frame ({why})"),
                        ));
                    }
                },
            };
            frames.push(FrameSource {
                index,
                name,
                path,
                mask,
                color,
            });
        }
        let mut warnings: Vec<String> = intrinsics
            .as_ref()
            .filter(|_| kind == LayoutKind::Range)
            .and_then(Intrinsics::doubt)
            .map(|d| format!("{}: {d}", intrinsics_path.display()))
            .into_iter()
            .collect();
        for (dir, files) in [(&mask_dir, &masks), (&color_dir, &colors)] {
            if let Some(w) = files.as_ref().and_then(|f| unmatched(dir, f, &frames)) {
                warnings.push(w);
            }
        }
        Ok(Sequence {
            root: root.to_path_buf(),
            kind,
            intrinsics,
            frames,
            options,
            warnings,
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
}

/// A warning naming the files of `dir` (by stem) that match none of `frames`, when there are any.
fn unmatched(
    dir: &Path,
    by_stem: &BTreeMap<String, PathBuf>,
    frames: &[FrameSource],
) -> Option<String> {
    let names: std::collections::HashSet<&str> = frames.iter().map(|f| f.name.as_str()).collect();
    let extra: Vec<&PathBuf> = by_stem
        .iter()
        .filter(|(s, _)| !names.contains(s.as_str()))
        .map(|(_, p)| p)
        .collect();
    let first = extra.first()?;
    let listed: Vec<String> = extra
        .iter()
        .take(5)
        .map(|p| {
            p.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    Some(format!(
        "{} holds {} file(s) matching no depth image by stem ({}{}): is a frame's depth image \
         missing? They are not used, and output frames are numbered over the depth images only",
        first.parent().unwrap_or(dir).display(),
        extra.len(),
        listed.join(", "),
        if extra.len() > 5 { ", ..." } else { "" }
    ))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::depth::DepthImage;
    use crate::io::mask::write_mask;
    use crate::io::ply::write_cloud;
    use std::fs;

    const W: usize = 64;
    const H: usize = 48;

    /// A 30 x 20 px sheet at 1 m in front of a wall at 2 m.
    fn depth_frame() -> DepthImage {
        let mut d = DepthImage::new(W, H);
        for v in 0..H {
            for u in 0..W {
                let sheet = (10..40).contains(&u) && (14..34).contains(&v);
                d.data[v * W + u] = if sheet { 1000 } else { 2000 };
            }
        }
        d
    }

    /// Default options but every pixel kept (the default stride thins the interior).
    fn full() -> ReadOptions {
        ReadOptions {
            stride: 1,
            ..ReadOptions::default()
        }
    }

    fn intrinsics() -> Intrinsics {
        Intrinsics {
            width: W,
            height: H,
            fx: 60.0,
            fy: 60.0,
            cx: 31.5,
            cy: 23.5,
        }
    }

    fn range_folder(frames: &[&str]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        fs::create_dir(dir.path().join("depth")).unwrap();
        fs::write(dir.path().join("intrinsics.json"), intrinsics().to_json()).unwrap();
        for name in frames {
            depth_frame()
                .write(&dir.path().join("depth").join(format!("{name}.png")))
                .unwrap();
        }
        dir
    }

    #[test]
    fn range_layout_in_natural_order_with_masks() {
        let dir = range_folder(&["frame10", "frame2", "frame1"]);
        fs::write(dir.path().join("depth").join("notes.txt"), "ignored").unwrap();
        let seq = Sequence::open(dir.path(), full()).unwrap();
        assert_eq!(seq.kind, LayoutKind::Range);
        assert_eq!(seq.len(), 3);
        let names: Vec<_> = seq.frames.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["frame1", "frame2", "frame10"]);
        assert!(seq.frames.iter().all(|f| f.mask.is_none()));
        let f = seq.load(0).unwrap();
        assert_eq!(f.frame.len(), 30 * 20);
        assert_eq!(f.boundary_pixels.len(), 2 * (30 + 20) - 4);
        assert!(f.frame.all_points().all(|p| (p[2] - 1.0).abs() < 1e-12));
        assert!(f.read_seconds >= 0.0 && f.boundary_seconds >= 0.0);
        assert!(matches!(seq.load(3), Err(DrapeError::Sequence { .. })));

        // Masks: one per frame by stem; a missing one names the frame.
        let mask_dir = dir.path().join("mask");
        fs::create_dir(&mask_dir).unwrap();
        // A coarse mask: the sheet grown by 2 px, but missing the sheet's right part.
        let left_half: Vec<u8> = (0..W * H)
            .map(|i| ((8..25).contains(&(i % W)) && (12..36).contains(&(i / W))) as u8)
            .collect();
        for name in ["frame1", "frame10"] {
            write_mask(&mask_dir.join(format!("{name}.png")), W, H, &left_half).unwrap();
        }
        match Sequence::open(dir.path(), full()) {
            Err(DrapeError::Format {
                path,
                frame: Some(1),
                ..
            }) => assert!(path.ends_with("mask/frame2.png")),
            other => panic!("expected a missing-mask error, got {other:?}"),
        }
        write_mask(&mask_dir.join("frame2.png"), W, H, &left_half).unwrap();
        let seq = Sequence::open(dir.path(), full()).unwrap();
        let f = seq.load(0).unwrap();
        assert_eq!(f.frame.len(), 15 * 20);
        let no_mask = ReadOptions {
            use_mask: false,
            ..full()
        };
        assert_eq!(
            Sequence::open(dir.path(), no_mask)
                .unwrap()
                .load(0)
                .unwrap()
                .frame
                .len(),
            600
        );

        // A mask of the wrong size is a format error naming the frame.
        write_mask(
            &mask_dir.join("frame2.png"),
            W / 2,
            H,
            &left_half[..W * H / 2],
        )
        .unwrap();
        let seq = Sequence::open(dir.path(), full()).unwrap();
        assert!(matches!(
            seq.load(1),
            Err(DrapeError::Format { frame: Some(1), .. })
        ));
    }

    #[test]
    fn unusable_and_unreadable_frames() {
        let dir = range_folder(&["a", "b", "c"]);
        let depth = dir.path().join("depth");
        DepthImage::new(W, H).write(&depth.join("b.png")).unwrap();
        fs::write(depth.join("c.png"), b"truncated").unwrap();
        let seq = Sequence::open(dir.path(), full()).unwrap();
        assert!(seq.load(0).is_ok());
        let reason = seq
            .load(1)
            .unwrap()
            .unusable
            .expect("an empty frame is unusable");
        assert!(
            reason.starts_with("frame 1 (") && reason.contains("b.png"),
            "{reason}"
        );
        match seq.load(2) {
            Err(e @ DrapeError::Format { frame: Some(2), .. }) => {
                assert!(e.to_string().contains("c.png"))
            }
            other => panic!("{other:?}"),
        }
        // A sheet filling the whole view has no visible contour.
        let mut full = DepthImage::new(W, H);
        full.data.fill(1000);
        full.write(&depth.join("b.png")).unwrap();
        let reason = seq.load(1).unwrap().unusable.expect("no contour: unusable");
        assert!(reason.contains("boundary"), "{reason}");
        // A depth image of the wrong size.
        DepthImage::new(W + 1, H)
            .write(&depth.join("b.png"))
            .unwrap();
        assert!(matches!(
            seq.load(1),
            Err(DrapeError::Format { frame: Some(1), .. })
        ));
    }

    #[test]
    fn clouds_layout_with_and_without_boundary() {
        let dir = tempfile::tempdir().unwrap();
        let clouds = dir.path().join("clouds");
        fs::create_dir(&clouds).unwrap();
        let pts: Vec<[f64; 3]> = (0..600)
            .map(|i| [(i % 30) as f64 * 0.01, (i / 30) as f64 * 0.01, 0.5])
            .collect();
        let flags: Vec<bool> = (0..600).map(|i| i % 30 == 0).collect();
        write_cloud(&clouds.join("f1.ply"), &pts, Some(&flags)).unwrap();
        let mut with_outlier = pts.clone();
        with_outlier.push([5.0, 5.0, 0.5]);
        write_cloud(&clouds.join("f0.ply"), &with_outlier, None).unwrap();
        let seq = Sequence::open(dir.path(), full()).unwrap();
        assert_eq!(seq.kind, LayoutKind::Clouds);
        assert!(seq.intrinsics.is_none());
        let f0 = seq.load(0).unwrap();
        assert_eq!(f0.frame.len(), 600, "the outlier is dropped");
        // Boundary cells may hold one or two rows of samples; on an exact lattice some samples
        // of the outer ring can share a cell with the next row inside, so not all are flagged.
        let nb = f0.frame.boundary.len();
        assert!((60..=4 * 96).contains(&nb), "{nb} boundary points");
        let mut sides = [false; 4];
        for p in &f0.frame.boundary {
            let d = [p[0], 0.29 - p[0], p[1], 0.19 - p[1]];
            assert!(d.iter().any(|&x| x < 0.025), "boundary point {p:?} inside");
            for (s, x) in sides.iter_mut().zip(d) {
                *s |= x < 0.005;
            }
        }
        assert_eq!(sides, [true; 4]);
        assert!(f0.boundary_pixels.is_empty());
        let f1 = seq.load(1).unwrap();
        assert_eq!(f1.frame.boundary.len(), 20);
        assert_eq!(f1.frame.interior.len(), 580);

        // Both layouts: range wins unless clouds are asked for.
        let both = range_folder(&["x"]);
        fs::create_dir(both.path().join("clouds")).unwrap();
        write_cloud(&both.path().join("clouds").join("x.ply"), &pts, None).unwrap();
        assert_eq!(
            Sequence::open(both.path(), full()).unwrap().kind,
            LayoutKind::Range
        );
        let clouds_opt = ReadOptions {
            layout: Layout::Clouds,
            ..full()
        };
        let seq = Sequence::open(both.path(), clouds_opt).unwrap();
        assert_eq!(seq.kind, LayoutKind::Clouds);
        assert!(seq.intrinsics.is_some());
        let range_opt = ReadOptions {
            layout: Layout::Range,
            ..full()
        };
        assert!(Sequence::open(dir.path(), range_opt).is_err());
    }

    #[test]
    fn folder_errors_name_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let msg = |r: Result<Sequence>| r.unwrap_err().to_string();
        let missing = dir.path().join("nope");
        assert!(msg(Sequence::open(&missing, full())).contains("nope"));
        let root_msg = msg(Sequence::open(dir.path(), full()));
        assert!(root_msg.contains(&*dir.path().to_string_lossy()) && root_msg.contains("layout"));
        fs::create_dir(dir.path().join("depth")).unwrap();
        let empty = msg(Sequence::open(dir.path(), full()));
        assert!(empty.contains("depth") && empty.contains(".png"), "{empty}");
        depth_frame()
            .write(&dir.path().join("depth").join("f.png"))
            .unwrap();
        let no_k = msg(Sequence::open(dir.path(), full()));
        assert!(no_k.contains("intrinsics.json"), "{no_k}");
        fs::write(dir.path().join("intrinsics.json"), "{\"width\": 3}").unwrap();
        let bad_k = msg(Sequence::open(dir.path(), full()));
        assert!(bad_k.contains("intrinsics.json"), "{bad_k}");
    }

    #[test]
    fn options_validate_and_name_the_field() {
        assert!(ReadOptions::default().validate().is_ok());
        let cases = [
            (
                ReadOptions {
                    depth_scale: 0.0,
                    ..Default::default()
                },
                "depth-scale",
            ),
            (
                ReadOptions {
                    stride: 0,
                    ..Default::default()
                },
                "stride",
            ),
            (
                ReadOptions {
                    max_depth: Some(f64::NAN),
                    ..Default::default()
                },
                "max-depth",
            ),
            (
                ReadOptions {
                    jump_ratio: -1.0,
                    ..Default::default()
                },
                "jump-ratio",
            ),
        ];
        for (o, name) in cases {
            match o.validate() {
                Err(DrapeError::InvalidOption { field, .. }) => assert_eq!(field, name),
                other => panic!("{name}: {other:?}"),
            }
        }
    }
}
