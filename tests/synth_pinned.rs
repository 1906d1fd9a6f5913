//! The generated sequences are pinned: the README's accuracy tables are measured on `drape
//! synth` output, so a change of the generator (its surfaces, sensor model, noise draw, scene or
//! colour) must be seen, not found later as an unexplained change of a table. Each case hashes
//! one frame's content (depth values, masks, cloud points and flags, colour bytes, and the truth
//! mesh, points rounded to 0.1 micrometre so that the last bit of a libm function cannot move
//! it) and compares it with the value recorded here.
//!
//! When this test fails after a deliberate change of the generator, re-measure every table of
//! the README that uses the changed kinds, then record the new values (the failure message
//! prints them all).

use drape::synth::{self, named, SynthKind};
use serde_json::{json, Value};

/// 64-bit FNV-1a.
struct Fnv(u64);

impl Fnv {
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x100000001b3);
        }
    }
    fn point(&mut self, p: [f64; 3]) {
        for v in p {
            self.bytes(&((v * 1e7).round() as i64).to_le_bytes());
        }
    }
}

/// The hash of frame `index` of `kind` generated with `options` (names of `drape synth`).
fn frame_hash(kind: SynthKind, index: usize, options: &[(&str, Value)]) -> u64 {
    let pairs = std::iter::once(("frames", json!(30))).chain(options.iter().cloned());
    let opts = named::from_pairs(pairs).expect("options");
    let f = synth::generate_frame(kind, &opts, index).expect("frame");
    let mut h = Fnv(0xcbf29ce484222325);
    for d in &f.depth {
        h.bytes(&d.to_le_bytes());
    }
    h.bytes(&f.mask);
    h.bytes(&f.silhouette);
    for (p, &b) in f.points.iter().zip(&f.boundary) {
        h.point(*p);
        h.bytes(&[b as u8]);
    }
    if let Some(c) = &f.color {
        h.bytes(c);
    }
    for p in &f.truth.positions {
        h.point(*p);
    }
    h.0
}

#[test]
fn generated_frames_are_the_recorded_ones() {
    use SynthKind::*;
    let t = json!(true);
    let cases: Vec<(&str, SynthKind, Vec<(&str, Value)>, u64)> = vec![
        ("flat", Flat, vec![], 0xc2b8daea01d848ab),
        ("bend", Bend, vec![], 0xbbbd735edafec55d),
        ("wave", Wave, vec![], 0xe4337999e3acd1ff),
        ("curl", Curl, vec![], 0xd1dc0ba5df2b3c98),
        ("isowave", IsoWave, vec![], 0xb31e407dab2bed4d),
        ("blanket", Blanket, vec![], 0x6f32494c4ebc0a54),
        ("roll", Roll, vec![], 0x2b9c48f782c60f5e),
        (
            "bend --seed 2",
            Bend,
            vec![("seed", json!(2))],
            0x62f0b23220d619bf,
        ),
        (
            "bend --hand",
            Bend,
            vec![("hand", t.clone())],
            0x3f77832da045cd5e,
        ),
        (
            "bend --box-mask 40",
            Bend,
            vec![("box-mask", json!(40))],
            0xd0f58c823e6a6fa5,
        ),
        (
            "bend --near-box",
            Bend,
            vec![("near-box", t.clone())],
            0x8b968375a0485896,
        ),
        (
            "bend --scene-clouds",
            Bend,
            vec![("scene-clouds", t.clone())],
            0x3b7dd3cd755f15ce,
        ),
        (
            "bend --sparse-cloud 1500",
            Bend,
            vec![("sparse-cloud", json!(1500))],
            0xed38ee35a7fd2e4c,
        ),
        (
            "bend --color",
            Bend,
            vec![("color", t.clone())],
            0xf20402570ba60684,
        ),
        (
            "blanket --color --sensor stereo",
            Blanket,
            vec![("color", t.clone()), ("sensor", json!("stereo"))],
            0xc3d303fbeefb5855,
        ),
    ];
    let mut report = String::new();
    let mut changed = Vec::new();
    for (name, kind, options, recorded) in &cases {
        let now = frame_hash(*kind, 7, options);
        report.push_str(&format!("{name}: 0x{now:016x}\n"));
        if now != *recorded {
            changed.push(*name);
        }
    }
    assert!(
        changed.is_empty(),
        "the generated data changed for {changed:?} (frame 7 of 30): re-measure the README's \
         tables on them, then record the new values:\n{report}"
    );
}
