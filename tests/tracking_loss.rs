//! Tracking health: a sequence with a burst of 10 empty frames and, later, a sudden jump of the
//! sheet. The empty frames are carried and reported, tracking re-initialises on the next usable
//! frame, the jump is noticed (and fitted without the temporal term), and the frames after each
//! event are accurate again.

mod common;

use common::*;
use drape::fit::{CaptureOptions, FrameStatus};
use drape::io::sequence::ReadOptions;
use drape::synth::{self, SynthKind, SynthOptions};

#[test]
fn empty_frames_and_a_jump_reinitialise_tracking() {
    let opts = SynthOptions {
        frames: 45,
        ..SynthOptions::default()
    };
    let full = synth::generate(SynthKind::Flat, &opts).unwrap();
    // 10 empty frames, then a jump of about 15 frames (30 cm, 40 degrees) of motion.
    let dir = tempfile::tempdir().unwrap();
    let (seq_dir, out) = (dir.path().join("seq"), dir.path().join("out"));
    gap_and_jump(full, &seq_dir);

    let report = capture_into(
        &seq_dir,
        &out,
        ReadOptions::default(),
        CaptureOptions::default(),
    );
    assert!(report.complete);
    for k in 10..20 {
        let f = &report.frames[k];
        assert_eq!(f.status, FrameStatus::Carried, "frame {k}");
        assert!(f.reason.as_deref().is_some_and(|r| !r.is_empty()));
    }
    let after_gap = &report.frames[20];
    assert_eq!(after_gap.status, FrameStatus::Fitted);
    assert!(
        after_gap.reinitialised.is_some(),
        "no re-initialisation after the empty frames"
    );
    let after_jump = &report.frames[25];
    assert_eq!(after_jump.status, FrameStatus::Fitted);
    assert!(
        after_jump
            .reinitialised
            .as_deref()
            .is_some_and(|r| r.contains("jump")),
        "{after_jump:?}"
    );
    for (k, f) in report.frames.iter().enumerate() {
        if f.reinitialised.is_some() {
            assert!(
                k == 20 || k == 25,
                "healthy frame {k} re-initialised: {:?}",
                f.reinitialised
            );
        }
    }

    let scores = score(&seq_dir, &out);
    assert_eq!(scores.summary.lost_frames, 10);
    for f in &scores.frames {
        if let Some(rms) = f.rms {
            assert!(
                rms < 0.0015,
                "frame {}: RMS {rms} m after tracking events",
                f.index
            );
        }
        if let Some(c) = f.completeness {
            assert!(c > 0.95, "frame {}: completeness {c}", f.index);
        }
    }
}

#[test]
fn a_sheet_that_moves_far_between_two_frames_is_re_found_where_it_went() {
    // Every third frame of the generated `flat` (about 66 mm and a few degrees between the
    // first two): the second frame has no constant-velocity prediction yet, point-to-point ICP
    // takes the motion out only a little at a time, and the fit is lost; the re-initialisation
    // moves the last mesh onto the data's centroid before its ICP (`fit::reinit`). Before that
    // candidate, the second frame stayed 9.1 mm RMS from the sheet, 88 % complete.
    let dir = tempfile::tempdir().unwrap();
    let (seq_dir, out) = (dir.path().join("seq"), dir.path().join("out"));
    write_picked_frames(
        SynthKind::Flat,
        SynthOptions::default(),
        &[0, 3, 6, 9],
        &seq_dir,
    );
    let report = capture_into(
        &seq_dir,
        &out,
        ReadOptions::default(),
        CaptureOptions::default(),
    );
    assert!(report.frames[1]
        .reinitialised
        .as_deref()
        .is_some_and(|r| r.contains("lost")));
    // Measured: 0.35 mm RMS and 100 % on the second frame; the third 0.67 mm and 98.5 %.
    for f in &score(&seq_dir, &out).frames {
        let (rms, c) = (f.rms.unwrap(), f.completeness.unwrap());
        assert!(rms < 0.8e-3, "frame {}: RMS {rms} m", f.index);
        assert!(c > 0.98, "frame {}: completeness {c}", f.index);
    }
}
