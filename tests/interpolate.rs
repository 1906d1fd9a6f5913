//! In-between meshes: linear against isometric on sheets whose linear blend shrinks, filling of
//! missing time steps, and `drape interpolate` on a generated capture.

use drape::export::vertex_stretch;
use drape::export::Index;
use drape::grid::{vec3, Grid};
use drape::interpolate::{linear, Isometric, IsometricOptions, SampleKind, Timeline};
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;

const ROWS: usize = 9;
const COLS: usize = 12;
const SPACING: f64 = 0.02;

fn size() -> [f64; 2] {
    [SPACING * (COLS - 1) as f64, SPACING * (ROWS - 1) as f64]
}

/// A grid whose vertex (r, c) is `f(x, y)` with x, y its flat position (metres).
fn sheet(f: impl Fn(f64, f64) -> [f64; 3]) -> Grid {
    let mut g = Grid::zeros(ROWS, COLS);
    for r in 0..ROWS {
        for c in 0..COLS {
            g.positions[r * COLS + c] = f(c as f64 * SPACING, r as f64 * SPACING);
        }
    }
    g
}

fn flat() -> Grid {
    sheet(|x, y| [x, y, 1.0])
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn mean_abs(v: &[f64]) -> f64 {
    v.iter().map(|x| x.abs()).sum::<f64>() / v.len() as f64
}

/// Linear and isometric in-betweens of `a` and `b` at t = 1/4, 1/2, 3/4: returns the mean
/// stretch of the linear blend and the mean |stretch| of the isometric one at t = 1/2, and checks
/// t = 0 and t = 1 give the inputs.
fn compare(name: &str, a: &Grid, b: &Grid) -> (f64, f64) {
    let mut iso = Isometric::new(ROWS, COLS, size(), IsometricOptions::default()).unwrap();
    assert_eq!(iso.blend(a, b, 0.0).unwrap().0, *a);
    assert_eq!(iso.blend(a, b, 1.0).unwrap().0, *b);
    let mut middle = (0.0, 0.0);
    for t in [0.25, 0.5, 0.75] {
        let lin = vertex_stretch(&linear(a, b, t), size());
        let (g, summary) = iso.blend(a, b, t).unwrap();
        let s = vertex_stretch(&g, size());
        eprintln!(
            "{name} t={t}: linear mean stretch {:.2}%, isometric mean |stretch| {:.3}% \
             (max {:.3}%, {:?})",
            100.0 * mean(&lin),
            100.0 * mean_abs(&s),
            100.0 * s.iter().fold(0.0f64, |m, x| m.max(x.abs())),
            summary.map(|s| (s.termination, s.iterations))
        );
        assert!(
            mean_abs(&s) < 0.01,
            "{name} t={t}: isometric stretch {}",
            mean_abs(&s)
        );
        // The soft target holds: the result stays near the blend (within a fifth of the width).
        let blend = linear(a, b, t);
        let rms = (g.positions.iter().zip(&blend.positions))
            .map(|(p, q)| vec3::norm2(vec3::sub(*p, *q)))
            .sum::<f64>()
            .sqrt()
            / (g.len() as f64).sqrt();
        assert!(
            rms < 0.2 * size()[0],
            "{name} t={t}: {rms} m from the blend"
        );
        if t == 0.5 {
            middle = (mean(&lin), mean_abs(&s));
        }
    }
    middle
}

#[test]
fn isometric_keeps_edge_lengths_where_linear_shrinks_a_rotation() {
    // The same sheet turned through 90 degrees about its middle column line (the y axis).
    let cx = size()[0] / 2.0;
    let b = sheet(|x, y| [cx, y, 1.0 + (x - cx)]);
    let (linear, isometric) = compare("rotation", &flat(), &b);
    assert!(linear < -0.10, "linear blend stretch {linear}");
    assert!(isometric < 0.01);
}

#[test]
fn isometric_keeps_edge_lengths_where_linear_shrinks_a_bend() {
    // The sheet rolled into a half cylinder (180 degrees of arc) across its width.
    let w = size()[0];
    let radius = w / PI;
    let b = sheet(|x, y| {
        let phi = x / radius;
        [radius * (1.0 - phi.cos()), y, 1.0 - radius * phi.sin()]
    });
    let (linear, isometric) = compare("bend", &flat(), &b);
    assert!(linear < -0.05, "linear blend stretch {linear}");
    assert!(isometric < 0.01);
}

#[test]
fn timeline_fills_gaps_and_unfitted_frames() {
    let names: Vec<String> = ["f0", "f1", "f3", "f4"].map(String::from).to_vec();
    let (a, b) = (flat(), sheet(|x, y| [x, y, 1.3]));
    let meshes = vec![Some(a.clone()), None, Some(b.clone()), Some(b.clone())];
    let tl = Timeline::new(&names, meshes).unwrap();
    assert_eq!(tl.len(), 5);
    assert_eq!(tl.missing(), vec![1, 2]);
    assert_eq!(tl.frames, vec![Some(0), Some(1), None, Some(2), Some(3)]);
    let s = tl.sample(1.0);
    assert_eq!((s.before, s.after, s.kind), (0, 3, SampleKind::Filled));
    assert!((s.t - 1.0 / 3.0).abs() < 1e-12);
    let g = tl.mesh(&tl.sample(2.0), None).unwrap();
    assert!(
        (g.positions[0][2] - 1.2).abs() < 1e-12,
        "{:?}",
        g.positions[0]
    );
    assert_eq!(tl.sample(3.0).kind, SampleKind::Captured);
    assert_eq!(tl.sample(3.5).kind, SampleKind::InBetween);
    let samples = tl.samples(2);
    assert_eq!(samples.len(), 5 + 4 * 2);
    assert_eq!(samples[1].time, 1.0 / 3.0);
    // Frames before the first fit are held from it.
    let held = Timeline::new(&names, vec![None, None, Some(a.clone()), Some(b)]).unwrap();
    let s = held.sample(0.0);
    assert_eq!((s.before, s.after, s.kind), (3, 3, SampleKind::Filled));
    assert_eq!(held.mesh(&s, None).unwrap(), a);
    assert!(Timeline::new(&names, vec![None; 4]).is_err());
    let small = Grid::zeros(3, 3);
    assert!(Timeline::new(&names[..2], vec![Some(flat()), Some(small)]).is_err());
}

fn drape(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(args)
        .output()
        .expect("run drape");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "drape {args:?}: {text}");
    text
}

fn read_index(dir: &Path) -> Index {
    serde_json::from_str(&std::fs::read_to_string(dir.join("index.json")).unwrap()).unwrap()
}

#[test]
fn interpolate_command_numbers_meshes_and_fills_a_gap() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    let p = |p: &Path| p.to_str().unwrap().to_string();
    drape(&["synth", "bend", &p(&seq), "--frames", "4", "--clean"]);
    // Frame 2 missing from the numbering: a gap the outputs fill.
    for sub in ["depth/000002.png", "mask/000002.png", "clouds/000002.ply"] {
        std::fs::remove_file(seq.join(sub)).unwrap();
    }
    drape(&["capture", &p(&seq), "-o", &p(&out), "--grid", "7x9", "-q"]);
    let (lin_dir, iso_dir) = (tmp.path().join("linear"), tmp.path().join("isometric"));
    let text = drape(&["interpolate", &p(&out), "--steps", "3", "-o", &p(&lin_dir)]);
    assert!(
        text.contains("13 meshes") && text.contains("1 filled"),
        "{text}"
    );
    let text = drape(&[
        "interpolate",
        &p(&out),
        "--steps",
        "3",
        "-o",
        &p(&iso_dir),
        "--method",
        "isometric",
    ]);
    assert!(text.contains("filled time steps: [2]"), "{text}");
    let (lin, iso) = (read_index(&lin_dir), read_index(&iso_dir));
    assert_eq!((lin.time_steps, lin.meshes.len()), (4, 4 + 3 * 3));
    assert_eq!(lin.filled_time_steps, vec![2]);
    for (k, m) in lin.meshes.iter().enumerate() {
        assert_eq!(m.file, format!("{k:06}.obj"));
        assert!(lin_dir.join(&m.file).exists());
        assert_eq!(m.filled, m.time == 2.0);
    }
    // Captured time steps are the capture's meshes, unchanged: frames 0, 1, 2 at steps 0, 1, 3.
    for (m, frame) in [
        (&lin.meshes[0], 0),
        (&lin.meshes[4], 1),
        (&lin.meshes[12], 2),
    ] {
        assert_eq!((m.kind, m.frames), (SampleKind::Captured, [frame, frame]));
        for dir in [&lin_dir, &iso_dir] {
            let a = std::fs::read_to_string(dir.join(&m.file)).unwrap();
            let b = std::fs::read_to_string(out.join(format!("frames/{frame:06}.obj"))).unwrap();
            assert_eq!(a, b);
        }
    }
    let filled = &lin.meshes[8];
    assert_eq!(
        (filled.kind, filled.frames, filled.t),
        (SampleKind::Filled, [1, 2], 0.5)
    );
    // The isometric in-betweens are no more stretched than the linear ones.
    let worst = |i: &Index| {
        i.meshes
            .iter()
            .filter(|m| m.kind != SampleKind::Captured)
            .filter_map(|m| m.mean_abs_stretch)
            .fold(0.0, f64::max)
    };
    eprintln!(
        "worst mean |stretch|: linear {}, isometric {}",
        worst(&lin),
        worst(&iso)
    );
    assert!(worst(&iso) <= worst(&lin) + 1e-4);
}
