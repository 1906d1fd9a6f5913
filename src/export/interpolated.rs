//! `drape interpolate`'s output: every time step of a capture and the in-betweens as
//! `NNNNNN.obj`, with `index.json` (moved from `interpolate`: the writers live in `export`).

use crate::error::{DrapeError, Result};
use crate::interpolate::{Isometric, IsometricOptions, Method, SampleKind, Timeline};
use serde::{Deserialize, Serialize};

/// One mesh written by [`write_interpolated`], as listed in `index.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IndexEntry {
    /// Position in the output, from 0 (the file is `NNNNNN.obj`).
    pub index: usize,
    /// File name in the output folder.
    pub file: String,
    /// Time in time steps of the capture (fractional for in-betweens).
    pub time: f64,
    /// Captured, filled or in between.
    pub kind: SampleKind,
    /// True when the mesh stands for a time step whose frame is missing from the capture.
    pub filled: bool,
    /// The capture's frame indices the mesh was blended from (equal for a captured mesh).
    pub frames: [usize; 2],
    /// Blend parameter between them.
    pub t: f64,
    /// Mean over vertices of |stretch| against the rest lengths, when the developed size is known.
    pub mean_abs_stretch: Option<f64>,
}

/// `index.json` of an interpolated sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Index {
    /// drape's version.
    pub drape_version: String,
    /// The capture folder read.
    pub capture: std::path::PathBuf,
    /// How in-betweens and missing frames were computed.
    pub method: Method,
    /// In-betweens per pair of consecutive time steps.
    pub steps: usize,
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// Time steps of the capture.
    pub time_steps: usize,
    /// Time steps without a fitted mesh, filled.
    pub filled_time_steps: Vec<usize>,
    /// Every mesh written, in order.
    pub meshes: Vec<IndexEntry>,
}

/// Writes every time step of `timeline` and `steps` in-betweens after each (all but the last) as
/// `dir/NNNNNN.obj`, numbered continuously, and `dir/index.json`. `size` is the developed size
/// (needed by [`Method::Isometric`]; gives the stretch figures). `capture` is recorded only.
pub fn write_interpolated(
    dir: &std::path::Path,
    capture: &std::path::Path,
    timeline: &Timeline,
    size: Option<[f64; 2]>,
    steps: usize,
    method: Method,
    options: IsometricOptions,
) -> Result<Index> {
    if steps > 10_000 {
        let message = format!("{steps} in-betweens per pair is more than 10000");
        return Err(DrapeError::InvalidOption {
            field: "steps",
            message,
        });
    }
    let (rows, cols) = timeline.shape();
    let mut isometric = match (method, size) {
        (Method::Linear, _) => None,
        (Method::Isometric, Some(s)) => Some(Isometric::new(rows, cols, s, options)?),
        (Method::Isometric, None) => {
            let message = "the capture report has no developed size (rest lengths)".into();
            return Err(DrapeError::InvalidOption {
                field: "method",
                message,
            });
        }
    };
    std::fs::create_dir_all(dir).map_err(|e| DrapeError::io(dir, e))?;
    let mut index = Index {
        drape_version: env!("CARGO_PKG_VERSION").to_string(),
        capture: capture.to_path_buf(),
        method,
        steps,
        rows,
        cols,
        time_steps: timeline.len(),
        filled_time_steps: timeline.missing(),
        meshes: Vec::new(),
    };
    let mut objs = crate::io::obj::GridWriter::default();
    for (k, s) in timeline.samples(steps).into_iter().enumerate() {
        let grid = timeline.mesh(&s, isometric.as_mut())?;
        let file = crate::capture::output_folder::frame_file(k, "obj");
        objs.write(&dir.join(&file), &grid)?;
        let stretch = size.map(|s| {
            let v = super::vertex_stretch(&grid, s);
            v.iter().map(|x| x.abs()).sum::<f64>() / v.len() as f64
        });
        let frame = |step: usize| timeline.frames[step].expect("a fitted step has a frame");
        index.meshes.push(IndexEntry {
            index: k,
            file,
            time: s.time,
            kind: s.kind,
            filled: s.kind == SampleKind::Filled,
            frames: [frame(s.before), frame(s.after)],
            t: s.t,
            mean_abs_stretch: stretch,
        });
    }
    let path = dir.join("index.json");
    let text = serde_json::to_string_pretty(&index)
        .map_err(|e| DrapeError::format(&path, None, e.to_string()))?;
    crate::io::atomic::write_atomic(&path, text.as_bytes())?;
    Ok(index)
}
