//! The weights do not depend on the data's units, and a capture is deterministic.

use drape::fit::problem::StageTimes;
use drape::fit::{CaptureOptions, Tracker};
use drape::frame::Frame;
use drape::synth::{self, SynthKind, SynthOptions};

fn frames(kind: SynthKind, n: usize) -> Vec<Frame> {
    let opts = SynthOptions {
        frames: n,
        ..SynthOptions::default()
    };
    let seq = synth::generate(kind, &opts).unwrap();
    seq.frames
        .iter()
        .map(|f| {
            let mut frame = Frame::default();
            for (p, &b) in f.points.iter().zip(&f.boundary) {
                if b {
                    frame.boundary.push(*p)
                } else {
                    frame.interior.push(*p)
                }
            }
            frame
        })
        .collect()
}

fn track(frames: &[Frame]) -> Vec<Vec<[f64; 3]>> {
    let mut tracker = Tracker::new(CaptureOptions::default()).unwrap();
    frames
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let r = tracker.track(k, "f", f, StageTimes::default());
            assert_eq!(r.summary.status, drape::FrameStatus::Fitted, "frame {k}");
            r.grid.unwrap().positions
        })
        .collect()
}

#[test]
fn metres_and_millimetres_give_the_same_mesh_up_to_scale() {
    let metres = frames(SynthKind::Bend, 4);
    let millimetres: Vec<Frame> = metres.iter().map(|f| f.scaled(1000.0)).collect();
    let a = track(&metres);
    let b = track(&millimetres);
    let mut worst: f64 = 0.0;
    for (fa, fb) in a.iter().zip(&b) {
        for (p, q) in fa.iter().zip(fb) {
            for k in 0..3 {
                worst = worst.max((p[k] - q[k] / 1000.0).abs());
            }
        }
    }
    // Same iterations up to rounding: agreement far below the 1 mm sensor noise.
    assert!(worst < 1e-6, "metres vs millimetres differ by {worst} m");
}

#[test]
fn two_runs_give_identical_meshes() {
    let f = frames(SynthKind::Flat, 3);
    assert_eq!(track(&f), track(&f));
}
