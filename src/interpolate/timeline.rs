//! A capture's fitted meshes on their time axis, and the filling of missing time steps.
//!
//! One time step per frame number, so a gap in the numbering (`f3`, `f5`) is a missing time step,
//! as is a frame that was carried or skipped. [`Timeline::sample`] says which fitted frames a time
//! falls between; a missing time step is filled from its nearest fitted neighbours (linearly, or
//! with [`crate::interpolate::Isometric`]) and flagged as filled. Outputs that need one mesh per
//! time step (the glTF animation, `drape interpolate`) go through here.

use crate::capture::CaptureReport;
use crate::error::{DrapeError, Result};
use crate::fit::FrameStatus;
use crate::grid::Grid;
use crate::interpolate::{linear, Isometric};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a sampled mesh stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleKind {
    /// A time step with a fitted mesh: the captured mesh itself.
    Captured,
    /// A time step whose frame is missing (gap in the numbering, carried or skipped frame),
    /// filled by interpolation between its nearest fitted neighbours, or held from the nearest
    /// one before the first or after the last fitted frame.
    Filled,
    /// A time between two time steps.
    InBetween,
}

/// Where the mesh at one time comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// The time, in time steps from the first (fractional for in-betweens).
    pub time: f64,
    /// The fitted time step at or before `time` (the nearest after it when there is none).
    pub before: usize,
    /// The fitted time step at or after `time` (the nearest before it when there is none).
    pub after: usize,
    /// Blend parameter between `before` (0) and `after` (1).
    pub t: f64,
    /// What the mesh stands for.
    pub kind: SampleKind,
}

/// A capture's fitted meshes on their time axis. See the module docs.
#[derive(Debug, Clone)]
pub struct Timeline {
    /// Per time step: the capture's frame index, `None` for a gap in the numbering.
    pub frames: Vec<Option<usize>>,
    /// Per time step: the frame's name, `None` for a gap in the numbering.
    pub names: Vec<Option<String>>,
    /// Per time step: the fitted mesh, `None` when the time step has none.
    pub meshes: Vec<Option<Grid>>,
    fitted: Vec<usize>,
}

/// Per frame name, its time step: the last run of digits in each name when every name has one,
/// they increase strictly, and they span at most `4 n + 16` steps (so a few missing frames are
/// gaps, while timestamps or unrelated numbers are not); otherwise the frames' positions.
pub fn time_steps(names: &[String]) -> Vec<usize> {
    let number = |s: &String| -> Option<u64> {
        let end = s.rfind(|c: char| c.is_ascii_digit())? + 1;
        let start = s[..end]
            .rfind(|c: char| !c.is_ascii_digit())
            .map_or(0, |i| i + 1);
        s[start..end.min(start + 18)].parse().ok()
    };
    let numbers: Option<Vec<u64>> = names.iter().map(number).collect();
    if let Some(n) = numbers.filter(|n| !n.is_empty()) {
        let increasing = n.windows(2).all(|w| w[0] < w[1]);
        if increasing && n[n.len() - 1] - n[0] <= 4 * n.len() as u64 + 16 {
            return n.iter().map(|&k| (k - n[0]) as usize).collect();
        }
    }
    (0..names.len()).collect()
}

impl Timeline {
    /// A timeline from one entry per captured frame: its name (see [`time_steps`]) and its mesh
    /// when it was fitted. Fails when no frame has a mesh or the meshes differ in size.
    pub fn new(names: &[String], meshes: Vec<Option<Grid>>) -> Result<Timeline> {
        let bad = |message: String| DrapeError::InvalidOption {
            field: "frames",
            message,
        };
        if names.len() != meshes.len() {
            return Err(bad(format!(
                "{} names for {} frames",
                names.len(),
                meshes.len()
            )));
        }
        let steps = time_steps(names);
        let len = steps.last().map_or(0, |s| s + 1);
        let mut timeline = Timeline {
            frames: vec![None; len],
            names: vec![None; len],
            meshes: vec![None; len],
            fitted: Vec::new(),
        };
        let mut shape = None;
        for (k, (step, mesh)) in steps.into_iter().zip(meshes).enumerate() {
            timeline.frames[step] = Some(k);
            timeline.names[step] = Some(names[k].clone());
            if let Some(g) = mesh {
                let (rows, cols) = *shape.get_or_insert((g.rows, g.cols));
                if (rows, cols) != (g.rows, g.cols) {
                    let m = format!("frame {k} is {}x{}, not {rows}x{cols}", g.rows, g.cols);
                    return Err(bad(m));
                }
                timeline.fitted.push(step);
                timeline.meshes[step] = Some(g);
            }
        }
        if timeline.fitted.is_empty() {
            return Err(bad("no frame of the sequence was fitted".into()));
        }
        Ok(timeline)
    }

    /// Reads a capture folder: `DIR/report.json` and the fitted frames' `DIR/frames/NNNNNN.obj`
    /// (carried frames count as missing). Errors name the file.
    pub fn from_capture(dir: &Path) -> Result<(Timeline, CaptureReport)> {
        let folder = crate::capture::output_folder::OutputFolder::new(dir);
        let path = folder.report();
        let report = folder.read_report()?;
        let (rows, cols) = (report.options.rows, report.options.cols);
        let mut meshes = Vec::with_capacity(report.frames.len());
        for f in &report.frames {
            if f.status != FrameStatus::Fitted {
                meshes.push(None);
                continue;
            }
            let obj = folder.frame_mesh(f.index);
            let g = crate::io::obj::read_grid(&obj)?;
            if (g.rows, g.cols) != (rows, cols) {
                let m = format!("{}x{} mesh in a {rows}x{cols} capture", g.rows, g.cols);
                return Err(DrapeError::format(&obj, Some(f.index), m));
            }
            meshes.push(Some(g));
        }
        let names: Vec<String> = report.frames.iter().map(|f| f.name.clone()).collect();
        let timeline = Timeline::new(&names, meshes)
            .map_err(|e| DrapeError::format(&path, None, e.to_string()))?;
        Ok((timeline, report))
    }

    /// Number of time steps, from the first frame to the last.
    pub fn len(&self) -> usize {
        self.meshes.len()
    }

    /// True when the timeline has no time step (never, for one built by [`Timeline::new`]).
    pub fn is_empty(&self) -> bool {
        self.meshes.is_empty()
    }

    /// Grid size `(rows, cols)` of the meshes.
    pub fn shape(&self) -> (usize, usize) {
        let g = self.meshes[self.fitted[0]].as_ref().expect("fitted step");
        (g.rows, g.cols)
    }

    /// Time steps without a fitted mesh.
    pub fn missing(&self) -> Vec<usize> {
        (0..self.len())
            .filter(|&k| self.meshes[k].is_none())
            .collect()
    }

    /// Where the mesh at `time` (in time steps, clamped to the timeline) comes from.
    pub fn sample(&self, time: f64) -> Sample {
        let time = time.clamp(0.0, (self.len() - 1) as f64);
        let i = self.fitted.partition_point(|&s| (s as f64) <= time);
        let (first, last) = (self.fitted[0], self.fitted[self.fitted.len() - 1]);
        let before = if i == 0 { first } else { self.fitted[i - 1] };
        let after = match self.fitted.get(i) {
            _ if before as f64 == time => before,
            Some(&s) => s,
            None => last,
        };
        let t = if after > before {
            (time - before as f64) / (after - before) as f64
        } else {
            0.0
        };
        let kind = if time.fract() != 0.0 {
            SampleKind::InBetween
        } else if self.meshes[time as usize].is_some() {
            SampleKind::Captured
        } else {
            SampleKind::Filled
        };
        Sample {
            time,
            before,
            after,
            t,
            kind,
        }
    }

    /// Every time step, and `steps` evenly spaced times between each two consecutive ones.
    pub fn samples(&self, steps: usize) -> Vec<Sample> {
        let mut out = Vec::with_capacity(self.len() + (self.len() - 1) * steps);
        for k in 0..self.len() {
            out.push(self.sample(k as f64));
            if k + 1 < self.len() {
                for j in 1..=steps {
                    out.push(self.sample(k as f64 + j as f64 / (steps + 1) as f64));
                }
            }
        }
        out
    }

    /// The mesh of `sample`, blended linearly or with `isometric` when given.
    pub fn mesh(&self, sample: &Sample, isometric: Option<&mut Isometric>) -> Result<Grid> {
        let a = self.meshes[sample.before].as_ref().expect("fitted step");
        let b = self.meshes[sample.after].as_ref().expect("fitted step");
        match isometric {
            _ if sample.before == sample.after => Ok(a.clone()),
            Some(iso) => Ok(iso.blend(a, b, sample.t)?.0),
            None => Ok(linear(a, b, sample.t)),
        }
    }
}
