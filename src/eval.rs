//! Scoring a capture against the ground truth of a generated sequence ([`crate::synth`]).
//!
//! Three measures per frame, all in the sequence's units (metres):
//! - **RMS error**: root mean square distance from the captured vertices to the true surface
//!   (the dense truth mesh).
//! - **Completeness**: share of the truth's material sample points (the dense truth vertices)
//!   within `completeness_threshold` of the captured surface (the captured grid's triangles).
//! - **Drift**: each captured vertex is tied to the material point it sat on in frame 0 (its
//!   closest point on truth mesh 0, as a triangle and barycentric coordinates); its drift at frame
//!   k is its distance to where that material point truly is at frame k. RMS and max per frame.
//!
//! A frame is *lost* when the capture did not fit it (its status in `report.json` is not
//! `"fitted"`) or wrote no mesh for it. Lost frames are listed and left out of the summary.

use crate::error::{DrapeError, Result};
use crate::geometry::triangle::TriangleMesh;
use crate::grid::{vec3, Grid};
use crate::io::obj::read_grid;
use crate::synth::write::read_truth;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Settings of the scoring.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalOptions {
    /// Distance within which a true sample point counts as covered by the capture, metres
    /// (default 0.005).
    pub completeness_threshold: f64,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            completeness_threshold: 0.005,
        }
    }
}

impl EvalOptions {
    /// Checks every field; the error names the field and the broken constraint.
    pub fn validate(&self) -> Result<()> {
        let t = self.completeness_threshold;
        if !(t.is_finite() && t > 0.0) {
            return Err(DrapeError::InvalidOption {
                field: "completeness-threshold",
                message: format!("{t} must be a positive distance"),
            });
        }
        Ok(())
    }
}

/// The scores of one frame. Distances in metres; `None` where the measure does not apply.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameScore {
    /// Frame index.
    pub index: usize,
    /// True when the frame was lost (not fitted, or no mesh): no measure is computed.
    pub lost: bool,
    /// RMS distance of the captured vertices to the true surface.
    pub rms: Option<f64>,
    /// Largest distance of a captured vertex to the true surface.
    pub max: Option<f64>,
    /// Share (0 to 1) of true sample points within the threshold of the captured surface.
    pub completeness: Option<f64>,
    /// RMS drift of the captured vertices from their frame-0 material points; `None` when frame 0
    /// is lost or this frame's grid has another vertex count than frame 0's.
    pub drift_rms: Option<f64>,
    /// Largest drift of a captured vertex.
    pub drift_max: Option<f64>,
    /// Mean signed distance of the captured grid's border (its corners left out) from the
    /// sheet's true edge, along the true surface's outward direction there: negative where the
    /// mesh ends inside the sheet, positive where it overshoots ([`edge_offset`]).
    pub edge_offset: Option<f64>,
}

/// Aggregates over the frames that were not lost. Distances in metres; `None` without such frames.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalSummary {
    /// Frames scored (not lost).
    pub scored_frames: usize,
    /// Frames lost.
    pub lost_frames: usize,
    /// Mean over frames of the per-frame RMS error.
    pub rms_mean: Option<f64>,
    /// Largest per-frame RMS error.
    pub rms_max: Option<f64>,
    /// Mean over frames of the completeness.
    pub completeness_mean: Option<f64>,
    /// Smallest completeness of a frame.
    pub completeness_min: Option<f64>,
    /// Mean over frames of the per-frame RMS drift.
    pub drift_mean: Option<f64>,
    /// Largest drift of any vertex in any frame.
    pub drift_max: Option<f64>,
    /// Mean over frames of the border's edge offset ([`FrameScore::edge_offset`]).
    pub edge_offset_mean: Option<f64>,
    /// The frame edge offset furthest from zero, sign kept.
    pub edge_offset_worst: Option<f64>,
}

/// The scores of a whole capture.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// The options the scores were computed with.
    pub options: EvalOptions,
    /// One entry per truth frame, in order.
    pub frames: Vec<FrameScore>,
    /// Indices of the lost frames.
    pub lost: Vec<usize>,
    /// Aggregates.
    pub summary: EvalSummary,
}

/// Scores the capture in `out` (`out/frames/NNNNNN.obj`, `out/report.json`) against the
/// generated sequence in `seq` (`seq/truth.json`, `seq/truth/NNNNNN.obj`).
///
/// A frame is scored when its OBJ exists and `report.json` lists it with status `"fitted"`;
/// without a `report.json`, every frame with an OBJ is scored.
///
/// Refused, with a message saying why: a `seq` without `truth.json` (only `drape synth` writes
/// ground truth), and a report that lists another number of frames than the truth (a capture of
/// another sequence, of a part of it, or a capture that stopped early), so a subset is never
/// scored as if it were the whole.
pub fn evaluate(seq: &Path, out: &Path, opts: &EvalOptions) -> Result<EvalReport> {
    opts.validate()?;
    if seq.is_dir() && !seq.join("truth.json").is_file() {
        return Err(DrapeError::Sequence {
            path: seq.to_path_buf(),
            message: "holds no truth.json: drape eval needs a sequence folder written by \
                      `drape synth` (captures of other data have no ground truth; judge them by \
                      fit_quality in report.json)"
                .into(),
        });
    }
    let (info, truth) = read_truth(seq)?;
    let folder = crate::capture::output_folder::OutputFolder::new(out);
    let fitted = read_statuses(&folder)?;
    if let Some((listed, complete)) = fitted.as_ref().map(|f| (f.1, f.2)) {
        if listed != info.frames {
            let stopped = if complete == Some(false) {
                " (the capture stopped early: complete is false)"
            } else {
                ""
            };
            return Err(DrapeError::format(
                folder.report(),
                None,
                format!(
                    "the capture has {listed} frames{stopped}, {} has {}: not a capture of the \
                     whole sequence, refused rather than scoring a subset",
                    seq.join("truth.json").display(),
                    info.frames
                ),
            ));
        }
    }
    let fitted = fitted.map(|f| f.0);
    let captured: Vec<Option<Grid>> = (0..info.frames)
        .into_par_iter()
        .map(|k| {
            let path = folder.frame_mesh(k);
            let good = fitted.as_ref().is_none_or(|f| f.contains(&k));
            if !good || !path.exists() {
                return Ok(None);
            }
            read_grid(&path).map(Some)
        })
        .collect::<Result<_>>()?;
    Ok(score_frames(&truth, &captured, opts))
}

/// The indices of the frames `report.json` marks `"fitted"`, the number of frames it lists and
/// its `complete` flag; `None` when there is no report.
type Statuses = (Vec<usize>, usize, Option<bool>);

fn read_statuses(folder: &crate::capture::output_folder::OutputFolder) -> Result<Option<Statuses>> {
    Ok(folder.read_outline()?.map(|r| {
        let fitted = r
            .frames
            .iter()
            .filter(|f| f.status == crate::fit::FrameStatus::Fitted)
            .map(|f| f.index)
            .collect();
        (fitted, r.frames.len(), r.complete)
    }))
}

/// Where each vertex of the frame-0 capture sits on truth mesh 0: (face, barycentric) per vertex.
type Anchors = Vec<(usize, [f64; 3])>;

/// Scores captured grids against the truth, frame by frame (`captured[k]` is `None` for a lost
/// frame; missing trailing entries are lost too). `truth` grids are in metres and share one shape.
pub fn score_frames(truth: &[Grid], captured: &[Option<Grid>], opts: &EvalOptions) -> EvalReport {
    let anchors: Option<Anchors> = match (truth.first(), captured.first()) {
        (Some(t0), Some(Some(c0))) => {
            let mesh = TriangleMesh::from_grid(t0);
            c0.positions
                .par_iter()
                .map(|&p| mesh.nearest(p).map(|n| (n.face, n.barycentric)))
                .collect()
        }
        _ => None,
    };
    let shape0 = truth.first().map(|t| (t.rows, t.cols));
    let frames: Vec<FrameScore> = truth
        .par_iter()
        .enumerate()
        .map(|(k, t)| {
            let same_shape = Some((t.rows, t.cols)) == shape0;
            let anchors = anchors.as_ref().filter(|_| same_shape);
            match captured.get(k).and_then(|c| c.as_ref()) {
                Some(c) => score_frame(k, t, c, anchors, opts),
                None => FrameScore {
                    index: k,
                    lost: true,
                    rms: None,
                    max: None,
                    completeness: None,
                    drift_rms: None,
                    drift_max: None,
                    edge_offset: None,
                },
            }
        })
        .collect();
    let lost: Vec<usize> = frames.iter().filter(|f| f.lost).map(|f| f.index).collect();
    let summary = summarise(&frames);
    EvalReport {
        options: opts.clone(),
        frames,
        lost,
        summary,
    }
}

fn score_frame(
    k: usize,
    truth: &Grid,
    captured: &Grid,
    anchors: Option<&Anchors>,
    opts: &EvalOptions,
) -> FrameScore {
    let truth_mesh = TriangleMesh::from_grid(truth);
    let errors: Vec<f64> = captured
        .positions
        .iter()
        .filter_map(|&p| truth_mesh.nearest(p).map(|n| n.distance))
        .collect();
    let captured_mesh = TriangleMesh::from_grid(captured);
    let covered = truth
        .positions
        .iter()
        .filter(|&&p| {
            captured_mesh
                .nearest(p)
                .is_some_and(|n| n.distance <= opts.completeness_threshold)
        })
        .count();
    let completeness =
        (!truth.positions.is_empty()).then(|| covered as f64 / truth.positions.len() as f64);
    let drift: Option<Vec<f64>> =
        anchors
            .filter(|a| a.len() == captured.positions.len())
            .map(|a| {
                let faces = truth.faces();
                a.iter()
                    .zip(&captured.positions)
                    .map(|(&(face, w), &p)| {
                        let corners = faces[face].map(|i| truth.positions[i]);
                        vec3::dist(p, crate::geometry::triangle::barycentric_point(corners, w))
                    })
                    .collect()
            });
    FrameScore {
        index: k,
        lost: false,
        rms: rms(&errors),
        max: max(&errors),
        completeness,
        drift_rms: drift.as_deref().and_then(rms),
        drift_max: drift.as_deref().and_then(max),
        edge_offset: edge_offset(truth, captured),
    }
}

/// The mean signed offset of `captured`'s border vertices (corners left out) from `truth`'s
/// edge: each vertex's nearest point on the truth grid's outer ring of segments, and its
/// offset from that point along the outward direction there (from the truth's next ring in,
/// interpolated along the segment), positive outwards. `None` for grids without a border
/// beyond their corners or a truth of fewer than 2 rows or columns.
pub fn edge_offset(truth: &Grid, captured: &Grid) -> Option<f64> {
    let (tr, tc) = (truth.rows, truth.cols);
    if tr < 2 || tc < 2 {
        return None;
    }
    // The ring's segments: (edge a, edge b, inner a, inner b).
    let mut segments = Vec::new();
    let mut side = |edge: Vec<[f64; 3]>, inner: Vec<[f64; 3]>| {
        for k in 0..edge.len() - 1 {
            segments.push((edge[k], edge[k + 1], inner[k], inner[k + 1]));
        }
    };
    let column = |c: usize| (0..tr).map(|r| truth.at(r, c)).collect::<Vec<_>>();
    let row = |r: usize| (0..tc).map(|c| truth.at(r, c)).collect::<Vec<_>>();
    side(column(0), column(1));
    side(column(tc - 1), column(tc - 2));
    side(row(0), row(1));
    side(row(tr - 1), row(tr - 2));
    let (rows, cols) = (captured.rows, captured.cols);
    let offsets: Vec<f64> = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| (r, c)))
        .filter(|&(r, c)| {
            let (on_row, on_col) = (r == 0 || r + 1 == rows, c == 0 || c + 1 == cols);
            on_row != on_col
        })
        .filter_map(|(r, c)| {
            let v = captured.at(r, c);
            let nearest = segments
                .iter()
                .map(|&(a, b, ia, ib)| {
                    let ab = vec3::sub(b, a);
                    let len2 = vec3::norm2(ab);
                    let t = if len2 > 0.0 {
                        (vec3::dot(vec3::sub(v, a), ab) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let e = vec3::add(a, vec3::scale(ab, t));
                    let inner = vec3::add(ia, vec3::scale(vec3::sub(ib, ia), t));
                    (vec3::dist(v, e), e, vec3::sub(e, inner))
                })
                .min_by(|x, y| x.0.total_cmp(&y.0))?;
            let (_, e, out) = nearest;
            let n = vec3::norm(out);
            (n > 0.0).then(|| vec3::dot(vec3::sub(v, e), out) / n)
        })
        .collect();
    mean(&offsets)
}

fn rms(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| (x.iter().map(|e| e * e).sum::<f64>() / x.len() as f64).sqrt())
}

fn max(x: &[f64]) -> Option<f64> {
    x.iter().copied().reduce(f64::max)
}

fn mean(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| x.iter().sum::<f64>() / x.len() as f64)
}

fn min(x: &[f64]) -> Option<f64> {
    x.iter().copied().reduce(f64::min)
}

fn summarise(frames: &[FrameScore]) -> EvalSummary {
    let collect =
        |f: fn(&FrameScore) -> Option<f64>| -> Vec<f64> { frames.iter().filter_map(f).collect() };
    let rms_values = collect(|f| f.rms);
    let completeness = collect(|f| f.completeness);
    let drift_rms = collect(|f| f.drift_rms);
    let drift_max = collect(|f| f.drift_max);
    let edge = collect(|f| f.edge_offset);
    EvalSummary {
        edge_offset_mean: mean(&edge),
        edge_offset_worst: edge
            .iter()
            .copied()
            .reduce(|a, b| if b.abs() > a.abs() { b } else { a }),
        scored_frames: frames.iter().filter(|f| !f.lost).count(),
        lost_frames: frames.iter().filter(|f| f.lost).count(),
        rms_mean: mean(&rms_values),
        rms_max: max(&rms_values),
        completeness_mean: mean(&completeness),
        completeness_min: min(&completeness),
        drift_mean: mean(&drift_rms),
        drift_max: max(&drift_max),
    }
}

impl EvalReport {
    /// A short table of the summary, distances in millimetres, completeness in percent.
    pub fn summary_text(&self) -> String {
        let s = &self.summary;
        let mm = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{:.2}", v * 1000.0));
        let pc = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{:.1}", v * 100.0));
        let mut out = format!(
            "frames {} scored, {} lost\n",
            s.scored_frames, s.lost_frames
        );
        let mut row = |label: &str, mean: String, worst: String| {
            let _ = writeln!(out, "{label:<26}{mean:>10}{worst:>10}");
        };
        row("", "mean".into(), "worst".into());
        row("rms error (mm)", mm(s.rms_mean), mm(s.rms_max));
        let threshold = self.options.completeness_threshold * 1000.0;
        let label = format!("completeness @{threshold:.1} mm (%)");
        row(&label, pc(s.completeness_mean), pc(s.completeness_min));
        row("drift (mm)", mm(s.drift_mean), mm(s.drift_max));
        row(
            "border past true edge (mm)",
            mm(s.edge_offset_mean),
            mm(s.edge_offset_worst),
        );
        if !self.lost.is_empty() {
            let list: Vec<String> = self.lost.iter().map(|k| k.to_string()).collect();
            let _ = writeln!(out, "lost frames: {}", list.join(", "));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::surface::SurfaceFrame;
    use crate::synth::write::frame_file;
    use crate::synth::SynthKind;

    fn truth(kind: SynthKind, frames: usize) -> Vec<Grid> {
        (0..frames)
            .map(|k| SurfaceFrame::new(kind, k, 0.32, 0.24).grid(49, 65))
            .collect()
    }

    /// Every 4th row and column of a 49 x 65 grid: a 13 x 17 grid on the same material points.
    fn subsample(g: &Grid) -> Grid {
        let mut positions = Vec::new();
        for r in (0..g.rows).step_by(4) {
            for c in (0..g.cols).step_by(4) {
                positions.push(g.at(r, c));
            }
        }
        Grid {
            rows: 13,
            cols: 17,
            positions,
        }
    }

    #[test]
    fn the_truth_scores_perfectly() {
        for kind in SynthKind::ALL {
            let t = truth(kind, 6);
            let c: Vec<Option<Grid>> = t.iter().map(|g| Some(subsample(g))).collect();
            let r = score_frames(&t, &c, &EvalOptions::default());
            assert!(r.lost.is_empty());
            for f in &r.frames {
                assert!(
                    f.rms.unwrap() < 1e-9 && f.drift_max.unwrap() < 1e-9,
                    "{kind}: {f:?}"
                );
                assert_eq!(f.completeness, Some(1.0), "{kind}");
                assert!(f.edge_offset.unwrap().abs() < 1e-9, "{kind}: {f:?}");
            }
            assert_eq!(r.summary.scored_frames, 6);
        }
    }

    #[test]
    fn a_border_one_truth_spacing_inside_the_edge() {
        // The 49 x 65 truth's points one spacing (5 mm) in from every side, as a 5 x 5 grid.
        let (rows, cols) = ([1, 12, 24, 36, 47], [1, 16, 32, 48, 63]);
        for kind in [SynthKind::Flat, SynthKind::Bend] {
            let t = truth(kind, 3);
            let c: Vec<Option<Grid>> = t
                .iter()
                .map(|g| {
                    let positions = rows
                        .iter()
                        .flat_map(|&r| cols.iter().map(move |&c| g.at(r, c)))
                        .collect();
                    Some(Grid {
                        rows: 5,
                        cols: 5,
                        positions,
                    })
                })
                .collect();
            let r = score_frames(&t, &c, &EvalOptions::default());
            for f in &r.frames {
                // On the bent sheet the inner ring's offset is a chord, a little shorter.
                let e = f.edge_offset.unwrap();
                assert!((e + 0.005).abs() < 2e-4, "{kind}: {e}");
                assert!(
                    f.rms.unwrap() < 1e-9,
                    "inside the sheet it is on the surface"
                );
            }
            let text = r.summary_text();
            let line = text
                .lines()
                .find(|l| l.starts_with("border past true edge (mm)"));
            assert!(line.is_some_and(|l| l.contains("-5.0")), "{text}");
        }
    }

    #[test]
    fn an_offset_of_one_centimetre() {
        let t = truth(SynthKind::Flat, 5);
        let c: Vec<Option<Grid>> = (0..5)
            .map(|k| {
                // The sheet's normal is the third column of the pose's rotation.
                let m = SurfaceFrame::new(SynthKind::Flat, k, 0.32, 0.24)
                    .pose()
                    .rotation;
                let normal = [m[0][2], m[1][2], m[2][2]];
                let mut g = subsample(&t[k]);
                for p in g.positions.iter_mut() {
                    *p = vec3::add(*p, vec3::scale(normal, 0.01));
                }
                Some(g)
            })
            .collect();
        let r = score_frames(&t, &c, &EvalOptions::default());
        for f in &r.frames {
            assert!((f.rms.unwrap() - 0.01).abs() < 1e-6, "{f:?}");
            assert!((f.drift_rms.unwrap() - 0.01).abs() < 1e-6, "{f:?}");
            assert_eq!(f.completeness, Some(0.0));
        }
        let wide = EvalOptions {
            completeness_threshold: 0.0101,
        };
        assert_eq!(
            score_frames(&t, &c, &wide).summary.completeness_min,
            Some(1.0)
        );
        assert!((r.summary.rms_mean.unwrap() - 0.01).abs() < 1e-6);
    }

    #[test]
    fn lost_frames_are_listed_and_left_out() {
        let t = truth(SynthKind::Wave, 4);
        let mut c: Vec<Option<Grid>> = t.iter().map(|g| Some(subsample(g))).collect();
        c[2] = None;
        c.truncate(3);
        let r = score_frames(&t, &c, &EvalOptions::default());
        assert_eq!(r.lost, vec![2, 3]);
        assert_eq!((r.summary.scored_frames, r.summary.lost_frames), (2, 2));
        let text = r.summary_text();
        assert!(
            text.contains("rms error (mm)") && text.contains("lost frames: 2, 3"),
            "{text}"
        );
        // Without frame 0 there is no drift.
        c[0] = None;
        let r = score_frames(&t, &c, &EvalOptions::default());
        assert!(r.frames[1].rms.is_some() && r.frames[1].drift_rms.is_none());
        assert!(serde_json::to_string(&r)
            .unwrap()
            .contains("\"completeness\""));
    }

    #[test]
    fn evaluate_reads_a_sequence_and_a_capture() {
        use crate::synth::{generate, write, SynthOptions};
        let opts = SynthOptions::quarter_resolution(3);
        let seq = generate(SynthKind::Bend, &opts).unwrap();
        let tmp = tempfile::TempDir::new().unwrap();
        let (dir, out) = (tmp.path().join("seq"), tmp.path().join("out"));
        write(&seq, &dir).unwrap();
        std::fs::create_dir_all(out.join("frames")).unwrap();
        for f in &seq.frames {
            let path = out.join("frames").join(frame_file(f.index, "obj"));
            crate::io::obj::write_grid(&path, &subsample(&f.truth)).unwrap();
        }
        let r = evaluate(&dir, &out, &EvalOptions::default()).unwrap();
        assert!(
            r.lost.is_empty() && r.summary.rms_max.unwrap() < 1e-6,
            "{r:?}"
        );
        let report = r#"{"frames": [{"index": 0, "status": "fitted"}, {"index": 1, "status": "skipped"},
                         {"index": 2, "status": "fitted"}]}"#;
        std::fs::write(out.join("report.json"), report).unwrap();
        let r = evaluate(&dir, &out, &EvalOptions::default()).unwrap();
        assert_eq!(r.lost, vec![1]);
        assert!(r.summary.drift_max.unwrap() < 1e-6);
        std::fs::write(out.join("report.json"), r#"{"frames": [{"index": 0}]}"#).unwrap();
        let e = evaluate(&dir, &out, &EvalOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("report.json") && e.contains("status"), "{e}");
        // A report of two frames against a truth of three: a subset, refused.
        let report = r#"{"complete": false, "frames": [{"index": 0, "status": "fitted"},
                         {"index": 1, "status": "fitted"}]}"#;
        std::fs::write(out.join("report.json"), report).unwrap();
        let e = evaluate(&dir, &out, &EvalOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 frames") && e.contains("subset"), "{e}");
        // A folder without ground truth.
        let e = evaluate(&out, &out, &EvalOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("truth.json") && e.contains("drape synth"), "{e}");
        let bad = EvalOptions {
            completeness_threshold: 0.0,
        };
        assert!(matches!(
            evaluate(&dir, &out, &bad),
            Err(DrapeError::InvalidOption { .. })
        ));
    }
}
