//! The generated sequences are pinned: the README's accuracy tables are measured on `drape
//! synth` output, so a change of the generator (its surfaces, sensor model, noise draw, scene or
//! colour) must be seen, not found later as an unexplained change of a table. Each case hashes
//! one frame's content (depth values, masks, cloud points and flags, colour bytes, and the truth
//! mesh, points rounded to 0.1 micrometre so that the last bit of a libm function cannot move
//! it) with the input fingerprints' hash and compares it with the value recorded here.
//!
//! When this test fails after a deliberate change of the generator, re-measure every table of
//! the README that uses the changed kinds, then record the new values (the failure message
//! prints them all).

use super::{generate_frame, named, SynthKind};
use crate::io::fingerprint::hash_bytes;
use serde_json::{json, Value};

/// The hash of frame `index` of `kind` generated with `options` (names of `drape synth`).
fn frame_hash(kind: SynthKind, index: usize, options: &[(&str, Value)]) -> u64 {
    let pairs = std::iter::once(("frames", json!(30))).chain(options.iter().cloned());
    let opts = named::from_pairs(pairs).expect("options");
    let f = generate_frame(kind, &opts, index).expect("frame");
    let mut content: Vec<u8> = f.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
    content.extend_from_slice(&f.mask);
    content.extend_from_slice(&f.silhouette);
    let rounded = |p: &[f64; 3]| p.map(|v| ((v * 1e7).round() as i64).to_le_bytes());
    for (p, &b) in f.points.iter().zip(&f.boundary) {
        content.extend(rounded(p).iter().flatten());
        content.push(b as u8);
    }
    if let Some(c) = &f.color {
        content.extend_from_slice(c);
    }
    for p in &f.truth.positions {
        content.extend(rounded(p).iter().flatten());
    }
    hash_bytes(&content)
}

#[test]
fn generated_frames_are_the_recorded_ones() {
    let t = json!(true);
    // (kind, options by their `drape synth` names, recorded hash of frame 7 of 30).
    let cases: Vec<(&str, Vec<(&str, Value)>, u64)> = vec![
        ("flat", vec![], 0x0142f094205d74ca),
        ("bend", vec![], 0xf2f8c60eff550baa),
        ("wave", vec![], 0xfd7cb4282e53fa9d),
        ("curl", vec![], 0x5f4f6a2131f19895),
        ("isowave", vec![], 0x5ae8c2f60fedaff9),
        ("blanket", vec![], 0xab3ebfa99c7a4df3),
        ("roll", vec![], 0x473d070cbaa796e0),
        ("bend", vec![("seed", json!(2))], 0x2163915efad8c41c),
        ("bend", vec![("hand", t.clone())], 0x527a90b3dfe86a1b),
        (
            "bend",
            vec![("hand", t.clone()), ("second-hand", t.clone())],
            0xb767005b1749380b,
        ),
        ("bend", vec![("box-mask", json!(40))], 0x8b51eb7745444a95),
        ("bend", vec![("near-box", t.clone())], 0xe4cd4df1e42606f9),
        (
            "bend",
            vec![("scene-clouds", t.clone())],
            0x53e9677e93f0ac8b,
        ),
        (
            "bend",
            vec![("sparse-cloud", json!(1500))],
            0x03af8556dfc0fda7,
        ),
        ("bend", vec![("color", t.clone())], 0x457bdbb635e67636),
        (
            "blanket",
            vec![("color", t.clone()), ("sensor", json!("stereo"))],
            0xaeff3e6bd0a84e5a,
        ),
    ];
    let mut report = String::new();
    let mut changed = Vec::new();
    for (name, options, recorded) in &cases {
        let kind: SynthKind = serde_json::from_value(json!(name)).expect("a synth kind");
        let label = options.iter().fold(name.to_string(), |l, (o, v)| match v {
            Value::Bool(true) => format!("{l} --{o}"),
            Value::String(text) => format!("{l} --{o} {text}"),
            other => format!("{l} --{o} {other}"),
        });
        let now = frame_hash(kind, 7, options);
        report.push_str(&format!("{label}: 0x{now:016x}\n"));
        if now != *recorded {
            changed.push(label);
        }
    }
    assert!(
        changed.is_empty(),
        "the generated data changed for {changed:?} (frame 7 of 30): re-measure the README's \
         tables on them, then record the new values:\n{report}"
    );
}
