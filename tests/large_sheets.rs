//! Sheets larger than the default, whose folds do not grow with them (`fit::folds`): the first
//! frame lowers the bending weight when the data lie farther from the mesh than the noise
//! explains, and keeps it otherwise. Short (4-frame) versions of the README's 60-frame
//! measurements ("Sheet size and the bending weight").

mod common;

use common::*;
use drape::fit::problem::StageTimes;
use drape::fit::CaptureOptions;
use drape::fit::Tracker;
use drape::io::sequence::{ReadOptions, Sequence};
use drape::synth::{self, SynthKind};

/// Captures 4 frames of `kind` on a `sheet` (metres, `WxH`) with `options`; returns the
/// (RMS, completeness, drift, worst drift) figures and the report's warnings.
fn capture(
    kind: SynthKind,
    sheet: &str,
    options: CaptureOptions,
) -> ((f64, f64, f64, f64), Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let (seq, out) = (dir.path().join("seq"), dir.path().join("out"));
    let pairs = [
        ("frames", serde_json::json!(4)),
        ("sheet", serde_json::json!(sheet)),
    ];
    let opts = synth::named::from_pairs(pairs).unwrap();
    synth::write(&synth::generate(kind, &opts).unwrap(), &seq).unwrap();
    let report = capture_into(&seq, &out, ReadOptions::default(), options);
    let name = format!("{kind} {sheet} fold bending {}", options.fold_bending);
    (figures(&name, &score(&seq, &out)), report.warnings)
}

fn kept() -> CaptureOptions {
    CaptureOptions {
        fold_bending: false,
        ..CaptureOptions::default()
    }
}

#[test]
fn a_wave_on_a_large_sheet_lowers_the_bending_and_is_followed() {
    // Measured: 2.81 mm RMS and 94.4 % with the sheet's own bending, 0.75 mm and 99.7 % lowered.
    let (given, w) = capture(SynthKind::IsoWave, "0.6x0.45", kept());
    assert!(w.iter().all(|w| !w.contains("folds")), "{w:?}");
    assert!(
        given.0 > 0.002,
        "the given bending flattens the wave: RMS {} m",
        given.0
    );
    let (lowered, w) = capture(SynthKind::IsoWave, "0.6x0.45", CaptureOptions::default());
    let note: Vec<&String> = w.iter().filter(|w| w.contains("folds smaller")).collect();
    assert_eq!(note.len(), 1, "{w:?}");
    assert!(note[0].contains("lowered 1 -> 0.08"), "{note:?}");
    assert!(lowered.0 < 0.001, "RMS {} m", lowered.0);
    assert!(lowered.1 > 0.995, "completeness {}", lowered.1);
}

#[test]
fn sheets_whose_folds_grow_with_them_keep_the_bending() {
    // A flat and a bent sheet of the same size, and the wave on the default sheet: the data
    // are within the noise of the mesh, nothing is lowered and the meshes are the same.
    for (kind, sheet) in [
        (SynthKind::Flat, "0.6x0.45"),
        (SynthKind::Bend, "0.6x0.45"),
        (SynthKind::IsoWave, "0.32x0.24"),
    ] {
        let (auto, w) = capture(kind, sheet, CaptureOptions::default());
        assert!(
            w.iter().all(|w| !w.contains("folds")),
            "{kind} {sheet}: {w:?}"
        );
        let (given, _) = capture(kind, sheet, kept());
        assert_eq!(auto, given, "{kind} {sheet}");
    }
}

#[test]
fn a_resumed_capture_keeps_the_lowered_bending() {
    let dir = tempfile::tempdir().unwrap();
    let pairs = [
        ("frames", serde_json::json!(4)),
        ("sheet", serde_json::json!("0.6x0.45")),
    ];
    let opts = synth::named::from_pairs(pairs).unwrap();
    synth::write(
        &synth::generate(SynthKind::IsoWave, &opts).unwrap(),
        dir.path(),
    )
    .unwrap();
    let seq = Sequence::open(dir.path(), ReadOptions::default()).unwrap();
    let frames: Vec<_> = (0..seq.len()).map(|k| seq.load(k).unwrap().frame).collect();
    let options = CaptureOptions::default();
    let run = |tracker: &mut Tracker, range: std::ops::Range<usize>| -> Vec<Vec<[f64; 3]>> {
        range
            .map(|k| {
                let r = tracker.track(k, &seq.frames[k].name, &frames[k], StageTimes::default());
                r.grid.unwrap().positions
            })
            .collect()
    };
    let mut whole = Tracker::new(options).unwrap();
    let all = run(&mut whole, 0..seq.len());
    assert!(whole.folds_note().is_some());
    let mut first = Tracker::new(options).unwrap();
    let mut resumed = run(&mut first, 0..2);
    let mut bad = first.state();
    bad.bending_factor = 0.0;
    let err = Tracker::new(options).unwrap().restore(&bad).unwrap_err();
    assert!(err.to_string().contains("bending factor 0"), "{err}");
    let mut second = Tracker::new(options).unwrap();
    second.restore(&first.state()).unwrap();
    assert_eq!(second.folds_note(), whole.folds_note());
    resumed.extend(run(&mut second, 2..seq.len()));
    assert!(all == resumed, "restored after frame 1: other meshes");
}
