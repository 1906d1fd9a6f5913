//! Writing a generated sequence to disk, in the layout the capture reads plus the ground truth.
//!
//! ```text
//! dir/intrinsics.json        Open3D pinhole intrinsics
//! dir/depth/NNNNNN.png       16-bit grayscale depth, millimetres, 0 = no measurement
//! dir/mask/NNNNNN.png        8-bit mask of the sheet, 0 or 255
//! dir/clouds/NNNNNN.ply      the point cloud (metres) with a uchar `boundary` flag
//! dir/truth/NNNNNN.obj       the dense true surface, a `# drape grid R C` OBJ (metres)
//! dir/truth.json             TruthInfo: kind, frame count, sheet size, grid size, settings
//! ```
//!
//! `NNNNNN` is the frame index, zero-padded to six digits, from `000000`. Every file is written
//! atomically; `truth.json` is written last, so its presence means the sequence is complete.

use super::{SynthKind, SynthSequence, DEPTH_SCALE};
use crate::error::{DrapeError, Result};
use crate::grid::Grid;
use crate::io::atomic::write_atomic;
use image::{ImageBuffer, ImageFormat, Luma, Pixel, PixelWithColorType};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::Cursor;
use std::path::Path;

/// The contents of `truth.json`: what [`crate::eval`] needs to score a capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthInfo {
    /// The motion (`"flat"`, `"bend"` or `"wave"`).
    pub kind: SynthKind,
    /// Number of frames; truth files `truth/000000.obj` onwards.
    pub frames: usize,
    /// Sheet size along `s` (the truth grid's columns), metres.
    pub sheet_width: f64,
    /// Sheet size along `t` (the truth grid's rows), metres.
    pub sheet_height: f64,
    /// Rows of each truth grid.
    pub truth_rows: usize,
    /// Columns of each truth grid.
    pub truth_cols: usize,
    /// Depth image units per metre (1000: millimetres).
    pub depth_scale: f64,
    /// Seed of the sensor artefacts.
    pub seed: u64,
    /// Whether sensor artefacts were simulated.
    pub noise: bool,
    /// Depth noise at 1 m, millimetres (standard deviation; only with `noise`).
    pub depth_noise_mm: f64,
    /// Spacing of the depth levels at 1 m, millimetres (disparity quantisation,
    /// [`super::SynthOptions::depth_step_mm`]; 0: millimetres only, and in files written before it).
    #[serde(default)]
    pub depth_step_mm: f64,
    /// Whether a wall stands behind the sheet.
    pub background: bool,
    /// Depth of the wall, metres; `null` without one.
    pub wall_depth: Option<f64>,
    /// Hand, objects, rough mask, whole-scene or sparse clouds.
    #[serde(default)]
    pub scene: super::scene::Scene,
    /// Distance of the sheet's nominal centre from the camera, metres
    /// ([`super::SynthOptions::distance`]; 1 in files written before it).
    #[serde(default = "super::nominal_distance")]
    pub distance: f64,
    /// The motion's turn about the optical axis, degrees ([`super::SynthOptions::turn`]).
    #[serde(default)]
    pub turn: f64,
}

impl TruthInfo {
    /// The description of a generated sequence.
    pub fn of(seq: &SynthSequence) -> TruthInfo {
        let o = &seq.options;
        TruthInfo {
            kind: seq.kind,
            frames: seq.frames.len(),
            sheet_width: o.sheet_width,
            sheet_height: o.sheet_height,
            truth_rows: o.truth_rows,
            truth_cols: o.truth_cols,
            depth_scale: DEPTH_SCALE,
            seed: o.seed,
            noise: o.noise,
            depth_noise_mm: o.depth_noise_mm,
            depth_step_mm: o.depth_step_mm,
            background: o.background,
            wall_depth: o.wall_depth(),
            scene: o.scene.clone(),
            distance: o.distance,
            turn: o.turn,
        }
    }

    /// Reads a `truth.json`.
    pub fn load(path: &Path) -> Result<TruthInfo> {
        let text = std::fs::read_to_string(path).map_err(|e| DrapeError::io(path, e))?;
        serde_json::from_str(&text)
            .map_err(|e| DrapeError::format(path, None, format!("not a drape truth.json: {e}")))
    }
}

/// Reads `dir/truth.json` and the truth grids `dir/truth/NNNNNN.obj` of every frame (metres);
/// a grid whose shape differs from `truth.json`'s is a format error naming the file.
pub fn read_truth(dir: &Path) -> Result<(TruthInfo, Vec<Grid>)> {
    let info = TruthInfo::load(&dir.join("truth.json"))?;
    let shape = (info.truth_rows, info.truth_cols);
    let grids = (0..info.frames)
        .into_par_iter()
        .map(|k| {
            let path = dir.join("truth").join(frame_file(k, "obj"));
            let g = crate::io::obj::read_grid(&path)?;
            if (g.rows, g.cols) != shape {
                let msg = format!(
                    "truth grid is {}x{}, truth.json says {}x{}",
                    g.rows, g.cols, shape.0, shape.1
                );
                return Err(DrapeError::format(path, Some(k), msg));
            }
            Ok(g)
        })
        .collect::<Result<_>>()?;
    Ok((info, grids))
}

/// File name of frame `index` with extension `ext`: `000012.png` for 12 and `"png"` (the
/// naming of [`crate::capture::output_folder::frame_file`]).
pub fn frame_file(index: usize, ext: &str) -> String {
    crate::capture::output_folder::frame_file(index, ext)
}

/// The names directly under a generated sequence's folder that [`write()`] creates.
pub const SEQUENCE_ENTRIES: [&str; 6] = [
    "intrinsics.json",
    "depth",
    "mask",
    "clouds",
    "truth",
    "truth.json",
];

/// Makes `dir` ready for [`write()`] so that two sequences never mix: a folder that holds any
/// file or folder of a sequence is refused, naming `--force` (and left untouched), unless
/// `replace` is set, in which case those entries are deleted first (other files are left alone).
pub fn prepare_folder(dir: &Path, replace: bool) -> Result<()> {
    let found: Vec<_> = SEQUENCE_ENTRIES
        .iter()
        .map(|e| dir.join(e))
        .filter(|p| p.symlink_metadata().is_ok())
        .collect();
    if found.is_empty() {
        return Ok(());
    }
    if !replace {
        let names: Vec<String> = found
            .iter()
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect();
        return Err(DrapeError::FolderInUse {
            path: dir.to_path_buf(),
            message: format!(
                "already holds a sequence ({}); use --force to replace it",
                names.join(", ")
            ),
        });
    }
    crate::io::atomic::remove_paths(&found)
}

/// Writes `seq` under `dir` (created if missing) in the layout of the module documentation.
/// Errors name the file that could not be written.
pub fn write(seq: &SynthSequence, dir: &Path) -> Result<()> {
    for sub in ["depth", "mask", "clouds", "truth"] {
        let d = dir.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| DrapeError::io(&d, e))?;
    }
    write_atomic(
        &dir.join("intrinsics.json"),
        seq.intrinsics.to_json().as_bytes(),
    )?;
    let (w, h) = (seq.intrinsics.width, seq.intrinsics.height);
    seq.frames.par_iter().try_for_each(|f| -> Result<()> {
        let name = |sub: &str, ext: &str| dir.join(sub).join(frame_file(f.index, ext));
        write_png::<Luma<u16>>(&name("depth", "png"), f.index, w, h, &f.depth)?;
        write_png::<Luma<u8>>(&name("mask", "png"), f.index, w, h, &f.mask)?;
        let cloud = name("clouds", "ply");
        if f.boundary.len() != f.points.len() {
            let msg = format!(
                "{} boundary flags for {} points",
                f.boundary.len(),
                f.points.len()
            );
            return Err(DrapeError::format(cloud, Some(f.index), msg));
        }
        let flags = seq
            .options
            .scene
            .cloud_flags()
            .then_some(f.boundary.as_slice());
        crate::io::ply::write_cloud(&cloud, &f.points, flags)?;
        if let Some(rgb) = &f.color {
            let d = dir.join("color");
            std::fs::create_dir_all(&d).map_err(|e| DrapeError::io(&d, e))?;
            write_png::<image::Rgb<u8>>(&name("color", "png"), f.index, w, h, rgb)?;
        }
        crate::io::obj::write_grid(&name("truth", "obj"), &f.truth)
    })?;
    let info = serde_json::to_string_pretty(&TruthInfo::of(seq)).expect("plain data serialises");
    write_atomic(&dir.join("truth.json"), info.as_bytes())
}

/// Encodes a `w` x `h` single-channel image (row-major `data`) as PNG and writes it atomically.
fn write_png<P>(path: &Path, frame: usize, w: usize, h: usize, data: &[P::Subpixel]) -> Result<()>
where
    P: Pixel + PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let img: ImageBuffer<P, Vec<P::Subpixel>> =
        ImageBuffer::from_raw(w as u32, h as u32, data.to_vec()).ok_or_else(|| {
            DrapeError::format(
                path,
                Some(frame),
                format!("image has {} pixels, expected {w}x{h}", data.len()),
            )
        })?;
    let mut bytes = Vec::new();
    img.write_to(&mut Cursor::new(&mut bytes), ImageFormat::Png)
        .map_err(|e| DrapeError::io(path, std::io::Error::other(e)))?;
    write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::intrinsics::Intrinsics;
    use crate::synth::{generate, SynthOptions};

    #[test]
    fn round_trip() {
        let opts = SynthOptions::quarter_resolution(2);
        let seq = generate(SynthKind::Bend, &opts).unwrap();
        let tmp = tempfile::TempDir::new().unwrap();
        let dir = tmp.path().join("seq");
        write(&seq, &dir).unwrap();
        assert_eq!(
            Intrinsics::load(&dir.join("intrinsics.json")).unwrap(),
            seq.intrinsics
        );
        assert_eq!(
            TruthInfo::load(&dir.join("truth.json")).unwrap(),
            TruthInfo::of(&seq)
        );
        for f in &seq.frames {
            let depth = image::open(dir.join("depth").join(frame_file(f.index, "png"))).unwrap();
            let depth = match depth {
                image::DynamicImage::ImageLuma16(d) => d,
                other => panic!("depth decoded as {:?}", other.color()),
            };
            assert_eq!((depth.width(), depth.height()), (160, 120));
            assert_eq!(depth.into_raw(), f.depth);
            let mask = image::open(dir.join("mask").join(frame_file(f.index, "png"))).unwrap();
            assert_eq!(mask.into_luma8().into_raw(), f.mask);
            let g = crate::io::obj::read_grid(&dir.join("truth").join(frame_file(f.index, "obj")))
                .unwrap();
            assert_eq!((g.rows, g.cols), (f.truth.rows, f.truth.cols));
            for (a, b) in g.positions.iter().zip(&f.truth.positions) {
                assert!(crate::grid::vec3::dist(*a, *b) < 1e-6);
            }
            let ply = std::fs::read(dir.join("clouds").join(frame_file(f.index, "ply"))).unwrap();
            let header_end = ply.windows(11).position(|s| s == b"end_header\n").unwrap() + 11;
            assert_eq!(ply.len() - header_end, 13 * f.points.len());
        }
    }

    #[test]
    fn a_used_folder_is_refused_or_replaced() {
        let seq = generate(SynthKind::Flat, &SynthOptions::quarter_resolution(3)).unwrap();
        let tmp = tempfile::TempDir::new().unwrap();
        let dir = tmp.path().join("seq");
        prepare_folder(&dir, false).unwrap();
        write(&seq, &dir).unwrap();
        std::fs::write(dir.join("keep.txt"), "mine").unwrap();
        let e = prepare_folder(&dir, false).unwrap_err().to_string();
        assert!(e.contains("--force") && e.contains("truth.json"), "{e}");
        assert!(dir.join("depth").join(frame_file(2, "png")).exists());
        let short = generate(SynthKind::Flat, &SynthOptions::quarter_resolution(2)).unwrap();
        prepare_folder(&dir, true).unwrap();
        write(&short, &dir).unwrap();
        let depth = std::fs::read_dir(dir.join("depth")).unwrap().count();
        assert_eq!(depth, 2, "no stale frame is left");
        assert!(dir.join("keep.txt").exists());
    }

    #[test]
    fn write_errors_name_the_file() {
        let seq = generate(
            SynthKind::Flat,
            &SynthOptions {
                frames: 1,
                ..Default::default()
            },
        )
        .unwrap();
        let tmp = tempfile::TempDir::new().unwrap();
        let blocker = tmp.path().join("file");
        std::fs::write(&blocker, b"x").unwrap();
        let e = write(&seq, &blocker.join("seq")).unwrap_err().to_string();
        assert!(e.contains("file"), "{e}");
    }
}
