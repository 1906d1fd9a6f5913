//! Tests of initialisation and tracking on small in-memory sheets with known shape.

use super::init::developed_size;
use super::problem::StageTimes;
use super::{CaptureOptions, Tracker};
use crate::frame::Frame;
use crate::grid::vec3;

/// A sheet of size w x h (material coords s in [0,w], t in [0,h]) rolled around an axis along t
/// with bend angle `angle` (radians of arc), then moved by `shift`. Sampled every `step`.
pub(crate) fn bent_sheet(w: f64, h: f64, angle: f64, shift: [f64; 3], step: f64) -> Frame {
    let map = |s: f64, t: f64| -> [f64; 3] {
        let (x, z) = if angle.abs() < 1e-9 {
            (s - w / 2.0, 0.0)
        } else {
            let radius = w / angle;
            let phi = (s - w / 2.0) / radius;
            (radius * phi.sin(), radius * (1.0 - phi.cos()))
        };
        vec3::add([x, t - h / 2.0, 1.0 - z], shift)
    };
    let (ns, nt) = ((w / step).round() as usize, (h / step).round() as usize);
    let mut frame = Frame::default();
    for i in 0..=nt {
        for j in 0..=ns {
            let p = map(j as f64 * w / ns as f64, i as f64 * h / nt as f64);
            if i == 0 || j == 0 || i == nt || j == ns {
                frame.boundary.push(p);
            } else {
                frame.interior.push(p);
            }
        }
    }
    frame
}

#[test]
fn bent_first_frame_gives_a_full_size_mesh() {
    let (w, h) = (0.32, 0.24);
    let frame = bent_sheet(w, h, 1.8, [0.0; 3], 0.004);
    let mut tracker = Tracker::new(CaptureOptions::default()).unwrap();
    let result = tracker.track(0, "bent", &frame, StageTimes::default());
    let grid = result.grid.unwrap();
    let size = developed_size(&grid, &result.inlier);
    // The plane-projected rectangle is 2 r sin(angle/2) = 0.278 m wide: 13% short of 0.32 m.
    assert!(
        (size[0] - w).abs() < 0.02 * w,
        "developed width {} vs {w}",
        size[0]
    );
    assert!(
        (size[1] - h).abs() < 0.02 * h,
        "developed height {} vs {h}",
        size[1]
    );
    let (edges, rest) = tracker.rest_lengths().unwrap();
    let row_rest = rest[edges.iter().position(|&(a, b)| b == a + 1).unwrap()];
    assert!((row_rest * (grid.cols - 1) as f64 - w).abs() < 0.02 * w);
    assert!(
        result.summary.rms_residual < 0.002,
        "rms residual {}",
        result.summary.rms_residual
    );
}

#[test]
fn tracks_a_fast_translation_without_lag() {
    let (w, h) = (0.32, 0.24);
    let mut tracker = Tracker::new(CaptureOptions::default()).unwrap();
    let mut last = None;
    for k in 0..6 {
        let shift = [0.0, 0.0, -0.03 * k as f64];
        let frame = bent_sheet(w, h, 1.0, shift, 0.004);
        let r = tracker.track(k, "f", &frame, StageTimes::default());
        assert_eq!(
            r.summary.status,
            crate::fit::FrameStatus::Fitted,
            "frame {k}"
        );
        last = Some((r, shift));
    }
    let (r, shift) = last.unwrap();
    let truth = bent_sheet(w, h, 1.0, shift, 0.004);
    let index = crate::geometry::closest::PointIndex::new(truth.all_points().copied().collect());
    let grid = r.grid.unwrap();
    let worst = grid
        .positions
        .iter()
        .map(|p| index.nearest(p).unwrap().1.sqrt())
        .fold(0.0f64, f64::max);
    assert!(
        worst < 0.003,
        "largest vertex distance to the moved sheet {worst}"
    );
}
