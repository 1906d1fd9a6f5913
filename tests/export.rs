//! Files for other tools on a small generated capture with a carried frame and a gap in the
//! numbering: the GLB (Khronos validator, read back with the gltf crate), PLY meshes with
//! per-vertex properties, registered point clouds, and `drape export`.
//!
//! The validator runs when node and `.ci/node_modules/gltf-validator` are present (`.ci/run`
//! installs it). Without them the validator checks are skipped with a notice, except under
//! `.ci/run` or CI (`DRAPE_REQUIRE_GLTF_VALIDATOR=1` or `CI=true`), where they fail.

use drape::capture::{self, CaptureReport, FrameSink, ObjWriter};
use drape::export::gltf::{write_glb, GlbFrame};
use drape::export::ply_mesh::read_mesh;
use drape::export::registered::read_registered;
use drape::export::sinks::{GlbWriter, PlyMeshWriter, RegisteredWriter};
use drape::export::{vertex_stretch, GlbOptions};
use drape::fit::{CaptureOptions, FrameResult, FrameStatus};
use drape::grid::Grid;
use drape::io::sequence::{ReadOptions, Sequence};
use drape::synth::{self, SynthKind, SynthOptions};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// A capture of a clean 6-frame flat sequence at 320x240 whose frame 2 is blank (carried) and
/// frame 4 missing (a gap): 5 frames captured, 6 time steps, 2 filled.
struct Fixture {
    out: PathBuf,
    results: Vec<FrameResult>,
    report: CaptureReport,
}

struct Record(Vec<FrameResult>);

impl FrameSink for Record {
    fn write_frame(&mut self, r: &FrameResult, _: Option<&drape::Frame>) -> drape::Result<()> {
        self.0.push(r.clone());
        Ok(())
    }
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("export-fixture");
        let _ = std::fs::remove_dir_all(&dir);
        let (seq, out) = (dir.join("seq"), dir.join("out"));
        let opts = SynthOptions {
            frames: 6,
            noise: false,
            camera: drape::Intrinsics {
                width: 320,
                height: 240,
                fx: 262.5,
                fy: 262.5,
                cx: 159.5,
                cy: 119.5,
            },
            ..SynthOptions::default()
        };
        synth::write(&synth::generate(SynthKind::Flat, &opts).unwrap(), &seq).unwrap();
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(320, 240)
            .save(seq.join("depth/000002.png"))
            .unwrap();
        for sub in ["depth/000004.png", "mask/000004.png", "clouds/000004.ply"] {
            std::fs::remove_file(seq.join(sub)).unwrap();
        }
        let s = Sequence::open(&seq, ReadOptions::default()).unwrap();
        let options = CaptureOptions {
            rows: 9,
            cols: 12,
            ..CaptureOptions::default()
        };
        let mut objs = ObjWriter::new(&out.join("frames")).unwrap();
        let mut meshes = PlyMeshWriter::new(&out.join("meshes")).unwrap();
        let mut registered = RegisteredWriter::new(&out.join("registered")).unwrap();
        let mut glb = GlbWriter::new(&out.join("sequence.glb"), GlbOptions::default()).unwrap();
        let mut record = Record(Vec::new());
        let report = capture::run(
            &s,
            options,
            &mut [
                &mut objs,
                &mut meshes,
                &mut registered,
                &mut glb,
                &mut record,
            ],
            &mut |_| {},
        )
        .unwrap();
        capture::write_report(&out.join("report.json"), &report).unwrap();
        let g = glb.summary.as_ref().unwrap();
        assert_eq!(
            (g.time_steps, g.filled.clone()),
            (6, vec![(2, Some(2)), (4, None)])
        );
        Fixture {
            out,
            results: record.0,
            report,
        }
    })
}

/// Runs the Khronos validator on `path`; returns its report, or `None` when it is not installed
/// and not required.
fn validate(path: &Path) -> Option<Value> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let installed = root.join(".ci/node_modules/gltf-validator").is_dir();
    let node = Command::new("node").arg("--version").output();
    if !installed || !node.is_ok_and(|o| o.status.success()) {
        let flag =
            |k: &str| std::env::var(k).is_ok_and(|v| !v.is_empty() && v != "0" && v != "false");
        let message = "the Khronos glTF validator is not installed (needs node): run .ci/run, or \
             npm install --prefix .ci --no-save --no-package-lock gltf-validator@2.0.0-dev.3.10";
        if flag("DRAPE_REQUIRE_GLTF_VALIDATOR") || flag("CI") {
            panic!("{message}");
        }
        eprintln!("NOTICE: skipping the glTF validator: {message}");
        return None;
    }
    let o = Command::new("node")
        .arg(root.join(".ci/validate-gltf.mjs"))
        .arg(path)
        .output()
        .expect("run node");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let report: Value = serde_json::from_str(&stdout).unwrap_or_else(|_| {
        panic!(
            "validator output: {stdout}{}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
    let issues = &report["issues"];
    eprintln!(
        "validator on {}: {} errors, {} warnings, {} infos, {} hints",
        path.display(),
        issues["numErrors"],
        issues["numWarnings"],
        issues["numInfos"],
        issues["numHints"]
    );
    assert_eq!(issues["numErrors"], 0, "{:#}", issues["messages"]);
    assert!(o.status.success());
    Some(report)
}

/// The JSON chunk of a GLB file.
fn glb_json(bytes: &[u8]) -> Value {
    assert_eq!(&bytes[..4], b"glTF");
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    serde_json::from_slice(&bytes[20..20 + len]).unwrap()
}

#[test]
fn glb_passes_the_khronos_validator() {
    let f = fixture();
    if let Some(r) = validate(&f.out.join("sequence.glb")) {
        assert_eq!(r["info"]["animationCount"], 1, "{:#}", r["info"]);
    }
}

#[test]
fn glb_reads_back_with_one_node_per_time_step() {
    let f = fixture();
    let bytes = std::fs::read(f.out.join("sequence.glb")).unwrap();
    let doc = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = doc.blob.as_deref().unwrap();
    assert_eq!(doc.nodes().count(), 1 + 6);
    assert_eq!(doc.meshes().count(), 6);
    let n = 9 * 12;
    for mesh in doc.meshes() {
        let p = mesh.primitives().next().unwrap();
        assert_eq!(p.get(&gltf::Semantic::Positions).unwrap().count(), n);
        assert_eq!(p.get(&gltf::Semantic::Normals).unwrap().count(), n);
        assert_eq!(p.get(&gltf::Semantic::TexCoords(0)).unwrap().count(), n);
        assert_eq!(p.indices().unwrap().count(), 2 * 8 * 11 * 3);
    }
    let anim = doc.animations().next().unwrap();
    assert_eq!(anim.channels().count(), 6);
    for (k, ch) in anim.channels().enumerate() {
        assert_eq!(ch.target().node().index(), k + 1);
        assert_eq!(ch.target().property(), gltf::animation::Property::Scale);
        assert_eq!(
            ch.sampler().interpolation(),
            gltf::animation::Interpolation::Step
        );
        let max = ch.sampler().input().max().unwrap();
        assert!((max[0].as_f64().unwrap() - 6.0 / 25.0).abs() < 1e-6);
    }
    // Positions of time step k are the capture's meshes; step 4 (the gap) is the linear blend
    // of steps 3 and 5, step 2 (carried) of steps 1 and 3.
    let positions = |k: usize| -> Vec<[f32; 3]> {
        let mesh = doc.meshes().nth(k).unwrap();
        let p = mesh.primitives().next().unwrap();
        p.reader(|_| Some(blob)).read_positions().unwrap().collect()
    };
    let obj = |frame: usize| {
        drape::io::obj::read_grid(&f.out.join(format!("frames/{frame:06}.obj"))).unwrap()
    };
    let close = |a: &[[f32; 3]], b: &Grid| {
        a.iter()
            .zip(&b.positions)
            .all(|(p, q)| (0..3).all(|i| (p[i] as f64 - q[i]).abs() < 1e-6))
    };
    for (step, frame) in [(0, 0), (1, 1), (3, 3), (5, 4)] {
        assert!(close(&positions(step), &obj(frame)), "step {step}");
    }
    let blend = drape::interpolate::linear(&obj(3), &obj(4), 0.5);
    assert!(close(&positions(4), &blend));
    assert!(close(
        &positions(2),
        &drape::interpolate::linear(&obj(1), &obj(3), 0.5)
    ));
    let json = glb_json(&bytes);
    for k in 0..6 {
        let extras = &json["nodes"][k + 1]["extras"];
        assert_eq!(extras["time_step"], k);
        assert_eq!(extras["filled"], k == 2 || k == 4, "{extras}");
    }
    assert_eq!(json["nodes"][5]["extras"]["frame"], Value::Null);
    assert_eq!(
        json["nodes"][5]["extras"]["source_frames"],
        serde_json::json!([3, 4])
    );
}

#[test]
fn export_command_writes_a_textured_glb() {
    let f = fixture();
    let png = f.out.join("checker.png");
    image::RgbImage::from_fn(16, 8, |x, y| {
        image::Rgb([255 * ((x + y) % 2) as u8, 128, 40])
    })
    .save(&png)
    .unwrap();
    let glb = f.out.join("textured.glb");
    let o = Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(["export", f.out.to_str().unwrap(), "--fps", "10", "-o"])
        .args([glb.as_os_str(), "--texture".as_ref(), png.as_os_str()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("6 time steps at 10 fps"), "{text}");
    assert!(
        text.contains("2 (carried frame 000002)") && text.contains("4 (gap"),
        "{text}"
    );
    validate(&glb);
    let doc = gltf::Gltf::from_slice(&std::fs::read(&glb).unwrap()).unwrap();
    assert_eq!(doc.images().count(), 1);
    let material = doc.materials().next().unwrap();
    assert!(material
        .pbr_metallic_roughness()
        .base_color_texture()
        .is_some());
    let anim = doc.animations().next().unwrap();
    let max = anim
        .channels()
        .next()
        .unwrap()
        .sampler()
        .input()
        .max()
        .unwrap();
    assert!((max[0].as_f64().unwrap() - 0.6).abs() < 1e-6);
}

#[test]
fn glb_of_hundreds_of_frames_validates() {
    // More time steps than the ~256 morph targets viewers allow: one node each.
    let frames: Vec<GlbFrame> = (0..300)
        .map(|k| {
            let mut g = Grid::zeros(4, 5);
            for (i, p) in g.positions.iter_mut().enumerate() {
                let (r, c) = ((i / 5) as f64, (i % 5) as f64);
                *p = [c * 0.1, r * 0.1, 1.0 + 0.05 * (c + k as f64 * 0.1).sin()];
            }
            GlbFrame {
                grid: g,
                extras: serde_json::json!({"time_step": k}),
            }
        })
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("long.glb");
    write_glb(&path, &frames, 30.0, None).unwrap();
    validate(&path);
    let doc = gltf::Gltf::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(doc.nodes().count(), 301);
    assert_eq!(doc.animations().next().unwrap().channels().count(), 300);
}

#[test]
fn ply_meshes_parse_back_with_their_properties() {
    let f = fixture();
    let size = f.report.developed_size.unwrap();
    for r in &f.results {
        let path = f.out.join(format!("meshes/{:06}.ply", r.summary.index));
        let header = std::fs::read(&path).unwrap();
        let header = String::from_utf8_lossy(&header[..400]);
        for line in [
            "element vertex 108",
            "property float x",
            "property float u",
            "property uchar inlier",
            "property float distance",
            "property float stretch",
            "element face 176",
            "property list uchar int vertex_indices",
        ] {
            assert!(header.contains(line), "{line} missing in {header}");
        }
        let cloud = drape::io::ply::read_cloud(&path).unwrap();
        let grid = r.grid.as_ref().unwrap();
        assert_eq!(cloud.points.len(), grid.len());
        let m = read_mesh(&path).unwrap();
        assert_eq!(m.faces, grid.faces());
        for (p, q) in cloud.points.iter().zip(&grid.positions) {
            assert!((0..3).all(|i| (p[i] - q[i]).abs() < 1e-6));
        }
        // The stretch was rewritten against the report's developed size at the end.
        for (a, b) in m.stretch.iter().zip(vertex_stretch(&m.grid, size)) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
        let mean_abs = m.stretch.iter().map(|s| s.abs()).sum::<f64>() / m.stretch.len() as f64;
        assert!(mean_abs < 0.02, "flat sheet stretched by {mean_abs}");
        if r.summary.status == FrameStatus::Fitted {
            assert_eq!(m.inlier, r.inlier);
            for (a, b) in m.distance.iter().zip(&r.distance) {
                assert!((a - b).abs() <= 1e-6 * b.max(1.0));
            }
        } else {
            assert_eq!(r.summary.status, FrameStatus::Carried);
            assert!(m.inlier.iter().all(|&k| !k) && m.distance.iter().all(|d| d.is_nan()));
        }
    }
}

#[test]
fn registered_clouds_put_points_on_the_sheet() {
    let f = fixture();
    let seq = Sequence::open(&f.report.sequence, ReadOptions::default()).unwrap();
    for r in &f.results {
        let path = f.out.join(format!("registered/{:06}.ply", r.summary.index));
        if r.summary.status != FrameStatus::Fitted {
            assert!(
                !path.exists(),
                "{} written for a carried frame",
                path.display()
            );
            continue;
        }
        let frame = seq.load(r.summary.index).unwrap().frame;
        let c = read_registered(&path).unwrap();
        assert_eq!(c.points.len(), frame.len());
        assert_eq!(
            c.boundary.iter().filter(|&&b| b).count(),
            frame.boundary.len()
        );
        assert_eq!(
            drape::io::ply::read_cloud(&path).unwrap().points.len(),
            frame.len()
        );
        assert!(c.uv.iter().flatten().all(|x| (0.0..=1.0).contains(x)));
        let (lo, hi) =
            c.uv.iter()
                .fold(([1.0f64; 2], [0.0f64; 2]), |(lo, hi), uv| {
                    (
                        [lo[0].min(uv[0]), lo[1].min(uv[1])],
                        [hi[0].max(uv[0]), hi[1].max(uv[1])],
                    )
                });
        assert!(
            lo[0] < 0.05 && lo[1] < 0.05 && hi[0] > 0.95 && hi[1] > 0.95,
            "{lo:?} {hi:?}"
        );
        let mut d: Vec<f64> = (0..c.points.len())
            .filter(|&i| !c.boundary[i])
            .map(|i| c.distance[i])
            .collect();
        d.sort_by(f64::total_cmp);
        let (median, p95) = (d[d.len() / 2], d[d.len() * 95 / 100]);
        eprintln!(
            "frame {}: distance median {median:.5} m, 95% {p95:.5} m",
            r.summary.index
        );
        assert!(median < 1e-3 && p95 < 2e-3, "median {median}, 95% {p95}");
    }
}

#[test]
fn bad_inputs_are_errors_naming_the_problem() {
    let tmp = tempfile::tempdir().unwrap();
    let bad_fps = GlbOptions {
        fps: 0.0,
        texture: None,
    };
    let e = GlbWriter::new(&tmp.path().join("a.glb"), bad_fps).unwrap_err();
    assert!(e.to_string().contains("fps"), "{e}");
    let not_png = tmp.path().join("texture.png");
    std::fs::write(&not_png, b"not an image").unwrap();
    let options = GlbOptions {
        texture: Some(not_png),
        ..GlbOptions::default()
    };
    let e = GlbWriter::new(&tmp.path().join("a.glb"), options).unwrap_err();
    assert!(e.to_string().contains("texture.png"), "{e}");
    let e = drape::interpolate::Timeline::from_capture(tmp.path()).unwrap_err();
    assert!(e.to_string().contains("report.json"), "{e}");
    for args in [
        vec!["export", tmp.path().to_str().unwrap()],
        vec![
            "interpolate",
            tmp.path().to_str().unwrap(),
            "--steps",
            "2",
            "-o",
            "x",
        ],
        vec!["export", fixture().out.to_str().unwrap(), "--fps", "-3"],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_drape"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && !err.contains("panicked"),
            "{args:?}: {err}"
        );
        assert!(err.contains("error"), "{args:?}: {err}");
    }
}

#[test]
fn capture_command_writes_every_output() {
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    let drape = |args: &[&std::ffi::OsStr]| {
        let o = Command::new(env!("CARGO_BIN_EXE_drape"))
            .args(args)
            .output()
            .unwrap();
        let text =
            String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{text}");
        text
    };
    let s = |x: &str| std::ffi::OsString::from(x);
    drape(&[
        &s("synth"),
        &s("flat"),
        seq.as_os_str(),
        &s("--frames"),
        &s("3"),
        &s("--clean"),
    ]);
    let text = drape(&[
        &s("capture"),
        seq.as_os_str(),
        &s("-o"),
        out.as_os_str(),
        &s("--grid"),
        &s("7x9"),
        &s("--glb"),
        &s("--ply"),
        &s("--registered"),
    ]);
    assert!(
        text.contains("3 time steps at 25 fps") && text.contains("0 filled"),
        "{text}"
    );
    assert!(
        text.contains("meshes") && text.contains("registered"),
        "{text}"
    );
    for k in 0..3 {
        let m = read_mesh(&out.join(format!("meshes/{k:06}.ply"))).unwrap();
        assert_eq!((m.grid.rows, m.grid.cols), (7, 9));
        let c = read_registered(&out.join(format!("registered/{k:06}.ply"))).unwrap();
        assert!(c.points.len() > 1000);
    }
    validate(&out.join("sequence.glb"));
    // Resuming a finished capture fits nothing again: the GLB is rebuilt from OUT/frames.
    std::fs::remove_file(out.join("sequence.glb")).unwrap();
    let mut args = vec![
        s("capture"),
        seq.into_os_string(),
        s("-o"),
        out.clone().into(),
    ];
    args.extend(["--grid", "7x9", "--glb", "--ply", "--resume"].map(s));
    let text = drape(&args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>());
    assert!(text.contains("3 time steps at 25 fps"), "{text}");
    let doc = gltf::Gltf::from_slice(&std::fs::read(out.join("sequence.glb")).unwrap()).unwrap();
    assert_eq!(doc.meshes().count(), 3);
}
