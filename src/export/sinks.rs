//! The export writers as capture sinks: `drape capture --glb --ply --registered`.

use super::gltf::{read_png, GlbOptions};
use super::ply_mesh::{read_mesh, write_mesh};
use super::registered::{register, write_registered};
use super::timeline::Timeline;
use super::{export_glb, vertex_stretch, GlbSummary};
use crate::capture::{CaptureReport, FrameSink};
use crate::error::{DrapeError, Result};
use crate::fit::init::developed_size;
use crate::fit::{FrameResult, FrameStatus};
use crate::frame::Frame;
use crate::grid::Grid;
use std::path::{Path, PathBuf};

fn create_dir(dir: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| DrapeError::io(dir, e))?;
    Ok(dir.to_path_buf())
}

/// The path `DIR/NNNNNN.ply` of frame `index`.
pub fn ply_path(dir: &Path, index: usize) -> PathBuf {
    dir.join(crate::capture::output_folder::frame_file(index, "ply"))
}

/// Writes `DIR/NNNNNN.ply` ([`super::ply_mesh`]) for every frame with a mesh (fitted or carried;
/// a carried frame has no inlier and a NaN distance).
///
/// The rest lengths behind the stretch are known for certain only at the end (the report's
/// developed size): until then frames are written against the developed size measured on the
/// first mesh this writer sees, and [`FrameSink::finish`] rewrites the stretch of every frame's
/// file in `DIR` against the report's (files from an earlier, resumed run included).
#[derive(Debug)]
pub struct PlyMeshWriter {
    dir: PathBuf,
    size: Option<[f64; 2]>,
}

impl PlyMeshWriter {
    /// Creates (if needed) the folder `dir`.
    pub fn new(dir: &Path) -> Result<PlyMeshWriter> {
        Ok(PlyMeshWriter {
            dir: create_dir(dir)?,
            size: None,
        })
    }
}

impl FrameSink for PlyMeshWriter {
    fn write_frame(&mut self, result: &FrameResult, _frame: Option<&Frame>) -> Result<()> {
        let Some(grid) = &result.grid else {
            return Ok(());
        };
        let size = *self
            .size
            .get_or_insert_with(|| developed_size(grid, &result.inlier));
        let index = result.summary.index;
        let stretch = vertex_stretch(grid, size);
        let path = ply_path(&self.dir, index);
        write_mesh(&path, grid, &result.inlier, &result.distance, &stretch)
    }

    fn finish(&mut self, report: &CaptureReport) -> Result<()> {
        let Some(size) = report.developed_size else {
            return Ok(());
        };
        for f in report
            .frames
            .iter()
            .filter(|f| f.status != FrameStatus::Skipped)
        {
            let path = ply_path(&self.dir, f.index);
            if !path.exists() {
                continue;
            }
            let mut m = read_mesh(&path)?;
            let positions = std::mem::take(&mut m.grid.positions);
            // Positions were stored as f32; the stretch is recomputed from them.
            let grid = Grid {
                positions,
                ..m.grid
            };
            m.stretch = vertex_stretch(&grid, size);
            write_mesh(&path, &grid, &m.inlier, &m.distance, &m.stretch)?;
        }
        self.size = Some(size);
        Ok(())
    }
}

/// Writes `DIR/NNNNNN.ply` ([`super::registered`]) for every fitted frame: its data points with
/// (u, v) on the fitted sheet. Carried and skipped frames have no fit of their own: no file.
#[derive(Debug)]
pub struct RegisteredWriter {
    dir: PathBuf,
}

impl RegisteredWriter {
    /// Creates (if needed) the folder `dir`.
    pub fn new(dir: &Path) -> Result<RegisteredWriter> {
        Ok(RegisteredWriter {
            dir: create_dir(dir)?,
        })
    }
}

impl FrameSink for RegisteredWriter {
    fn write_frame(&mut self, result: &FrameResult, frame: Option<&Frame>) -> Result<()> {
        match (&result.grid, frame, result.summary.status) {
            (Some(grid), Some(frame), FrameStatus::Fitted) => {
                let path = ply_path(&self.dir, result.summary.index);
                write_registered(&path, &register(grid, frame))
            }
            _ => Ok(()),
        }
    }
}

/// Collects the fitted meshes (R*C*3 numbers a frame) and writes the animated glTF binary at
/// the end ([`export_glb`]) for every frame of the report; missing frames are filled linearly and
/// flagged. A resumed capture passes only the frames fitted since the restart: the others are
/// read from the folder given to [`GlbWriter::with_frames_dir`] (`OUT/frames`).
#[derive(Debug)]
pub struct GlbWriter {
    path: PathBuf,
    options: GlbOptions,
    frames_dir: Option<PathBuf>,
    meshes: Vec<Option<Grid>>,
    /// What was written, after [`FrameSink::finish`].
    pub summary: Option<GlbSummary>,
}

impl GlbWriter {
    /// Checks the options (and reads the texture) now, so a bad one fails before the capture.
    pub fn new(path: &Path, options: GlbOptions) -> Result<GlbWriter> {
        options.validate()?;
        if let Some(t) = &options.texture {
            read_png(t)?;
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            create_dir(dir)?;
        }
        Ok(GlbWriter {
            path: path.to_path_buf(),
            options,
            frames_dir: None,
            meshes: Vec::new(),
            summary: None,
        })
    }

    /// Reads fitted frames this writer was not given (a resumed capture) from `dir`.
    pub fn with_frames_dir(mut self, dir: &Path) -> GlbWriter {
        self.frames_dir = Some(dir.to_path_buf());
        self
    }
}

impl FrameSink for GlbWriter {
    fn write_frame(&mut self, result: &FrameResult, _frame: Option<&Frame>) -> Result<()> {
        let k = result.summary.index;
        if self.meshes.len() <= k {
            self.meshes.resize(k + 1, None);
        }
        if result.summary.status == FrameStatus::Fitted {
            self.meshes[k] = result.grid.clone();
        }
        Ok(())
    }

    fn finish(&mut self, report: &CaptureReport) -> Result<()> {
        let mut collected = std::mem::take(&mut self.meshes);
        let mut meshes = Vec::with_capacity(report.frames.len());
        for f in &report.frames {
            let mesh = collected.get_mut(f.index).and_then(Option::take);
            meshes.push(match (mesh, f.status, &self.frames_dir) {
                (Some(g), _, _) => Some(g),
                (None, FrameStatus::Fitted, Some(dir)) => Some(crate::io::obj::read_grid(
                    &crate::capture::ObjWriter::path(dir, f.index),
                )?),
                (None, FrameStatus::Fitted, None) => {
                    let m = "this fitted frame was not passed to the writer (a resumed capture?) \
                             and no frames folder was given";
                    return Err(DrapeError::format(&self.path, Some(f.index), m));
                }
                _ => None,
            });
        }
        let names: Vec<String> = report.frames.iter().map(|f| f.name.clone()).collect();
        let timeline = Timeline::new(&names, meshes)
            .map_err(|e| DrapeError::format(&self.path, None, e.to_string()))?;
        self.summary = Some(export_glb(&self.path, &timeline, &self.options)?);
        Ok(())
    }
}
