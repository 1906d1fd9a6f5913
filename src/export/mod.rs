//! Files for other tools: the sequence as an animated glTF binary, per-frame PLY meshes with
//! per-vertex properties, and registered point clouds; plus the [`timeline`] that fills missing
//! time steps for the outputs that need one mesh per time step.
//!
//! Each output is a plain writer function (usable on its own) and a [`crate::capture::FrameSink`]
//! in [`sinks`], so a capture can write it as it goes.

pub mod gltf;
pub mod interpolated;
pub mod ply_mesh;
pub mod registered;
pub mod sinks;
pub use crate::interpolate::timeline;

use crate::error::Result;
use crate::fit::init::regular_rest_lengths;
use crate::grid::{vec3, Grid};
use crate::interpolate::SampleKind;
use std::path::{Path, PathBuf};
use timeline::Timeline;

pub use gltf::GlbOptions;
pub use interpolated::{write_interpolated, Index, IndexEntry};

/// Local stretch per vertex (length R*C): the mean over the vertex's 8-neighbour edges of
/// `current length / rest length - 1`, with the rest lengths of a flat regular grid of developed
/// size `[width, height]` (as in the capture: `width/(C-1)` along rows, `height/(R-1)` along
/// columns, the hypotenuse on diagonals). 0 = unstretched, -0.1 = edges 10% short.
pub fn vertex_stretch(grid: &Grid, size: [f64; 2]) -> Vec<f64> {
    let n = grid.len();
    let (mut sum, mut count) = (vec![0.0; n], vec![0usize; n]);
    for ((a, b), rest) in grid
        .edges()
        .into_iter()
        .zip(regular_rest_lengths(grid, size))
    {
        let s = vec3::dist(grid.positions[a], grid.positions[b]) / rest - 1.0;
        for v in [a, b] {
            sum[v] += s;
            count[v] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 })
        .collect()
}

/// What [`export_glb`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct GlbSummary {
    /// The file written.
    pub path: PathBuf,
    /// Time steps animated (one node each).
    pub time_steps: usize,
    /// Time steps filled by linear interpolation (or held at the ends), each with its frame
    /// index in the capture (`None` for a gap in the numbering).
    pub filled: Vec<(usize, Option<usize>)>,
    /// Frames per second of the animation.
    pub fps: f64,
    /// Size of the file, bytes.
    pub bytes: usize,
}

/// Writes the whole timeline as an animated glTF binary at `path` (see [`gltf`]): one mesh per
/// time step, missing time steps filled linearly between their nearest fitted neighbours and
/// flagged in each node's `extras`.
pub fn export_glb(path: &Path, timeline: &Timeline, options: &GlbOptions) -> Result<GlbSummary> {
    options.validate()?;
    let texture = options.texture.as_deref().map(gltf::read_png).transpose()?;
    let mut frames = Vec::with_capacity(timeline.len());
    for k in 0..timeline.len() {
        let s = timeline.sample(k as f64);
        let grid = timeline.mesh(&s, None)?;
        let source = |step: usize| timeline.frames[step];
        let extras = serde_json::json!({
            "time_step": k,
            "frame": timeline.frames[k],
            "name": timeline.names[k],
            "filled": s.kind == SampleKind::Filled,
            "source_frames": [source(s.before), source(s.after)],
            "t": s.t,
        });
        frames.push(gltf::GlbFrame { grid, extras });
    }
    let bytes = gltf::write_glb(path, &frames, options.fps, texture.as_deref())?;
    Ok(GlbSummary {
        path: path.to_path_buf(),
        time_steps: timeline.len(),
        filled: timeline
            .missing()
            .into_iter()
            .map(|k| (k, timeline.frames[k]))
            .collect(),
        fps: options.fps,
        bytes,
    })
}

#[cfg(test)]
mod tests;
