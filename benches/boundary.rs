//! Time of the boundary stage alone: `boundary::range::range_frame` on one decoded 640x480
//! frame (segmentation, region choice, speckle removal, outer contour, contour classes, points).
//!
//! Run with `cargo bench --bench boundary` (well under a minute). Setup generates three frames
//! of the `bend` sequence in a temporary folder and decodes their depth and mask PNGs once, so
//! only `range_frame` is measured, with the CLI's defaults (stride 2):
//! - `mask`: the generated mask (the sequence as `drape capture` reads it by default);
//! - `no_mask`: the same frame with `--no-mask` (the region is chosen among all components);
//! - `near_box_no_mask`: a box nearer than the sheet, no mask (`drape synth --near-box`).
//!
//! And the same stage for point clouds, `Sequence::load` of one whole-scene PLY cloud
//! (`drape synth bend --scene-clouds`, every valid pixel of the 640x480 frame, about 300k
//! points; read with `--layout clouds`), which also parses the file: the sheet's cluster, the
//! direction grid, held objects and the outline on the surface:
//! - `scene_clouds`: the sheet in front of the wall;
//! - `scene_clouds_hand`: with a hand at a corner (`--hand`).

use criterion::{Criterion, Throughput};
use drape::boundary::range::range_frame;
use drape::io::depth::DepthImage;
use drape::io::intrinsics::Intrinsics;
use drape::io::mask::decode_mask_png;
use drape::io::sequence::{Layout, ReadOptions, Sequence};
use drape::synth::{generate, write, SynthKind, SynthOptions};
use std::path::Path;
use std::time::Duration;

/// The frame of the generated sequences that is measured (the sheet well bent).
const FRAME: usize = 2;

/// Depth and mask of frame [`FRAME`] of a generated `bend` sequence written to `dir`.
fn frame(dir: &Path, options: &SynthOptions) -> (DepthImage, Vec<u8>, Intrinsics) {
    let seq = generate(SynthKind::Bend, options).expect("generate");
    write(&seq, dir).expect("write the sequence");
    let name = format!("{FRAME:06}.png");
    let bytes = std::fs::read(dir.join("depth").join(&name)).expect("depth PNG");
    let depth = DepthImage::decode_png(&bytes).expect("decode depth");
    let bytes = std::fs::read(dir.join("mask").join(&name)).expect("mask PNG");
    let (_, _, mask) = decode_mask_png(&bytes).expect("decode mask");
    (depth, mask, options.camera)
}

fn main() {
    let dir = tempfile::tempdir().expect("temporary folder");
    let plain = SynthOptions {
        frames: FRAME + 1,
        ..SynthOptions::default()
    };
    let mut near = plain.clone();
    near.scene.near_box = true;
    let (depth, mask, k) = frame(&dir.path().join("bend"), &plain);
    let (near_depth, _, _) = frame(&dir.path().join("near"), &near);
    let mut scene = plain.clone();
    scene.scene.scene_clouds = true;
    let mut scene_hand = scene.clone();
    scene_hand.scene.hand = true;
    let clouds = ReadOptions {
        layout: Layout::Clouds,
        ..ReadOptions::default()
    };
    let cloud_sequence = |name: &str, options: &SynthOptions| {
        let path = dir.path().join(name);
        write(
            &generate(SynthKind::Bend, options).expect("generate"),
            &path,
        )
        .expect("write");
        Sequence::open(&path, clouds.clone()).expect("open the clouds")
    };
    let scene_seq = cloud_sequence("scene", &scene);
    let hand_seq = cloud_sequence("scene_hand", &scene_hand);
    let opts = ReadOptions::default();
    let mut c = Criterion::default()
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1))
        .configure_from_args();
    let mut group = c.benchmark_group("range_frame_640x480");
    group.throughput(Throughput::Elements(1));
    group.bench_function("mask", |b| {
        b.iter(|| range_frame(&depth, Some(&mask), &k, &opts))
    });
    group.bench_function("no_mask", |b| {
        b.iter(|| range_frame(&depth, None, &k, &opts))
    });
    group.bench_function("near_box_no_mask", |b| {
        b.iter(|| range_frame(&near_depth, None, &k, &opts))
    });
    group.finish();
    let mut group = c.benchmark_group("cloud_frame_640x480");
    group.throughput(Throughput::Elements(1));
    group.sample_size(20);
    group.bench_function("scene_clouds", |b| {
        b.iter(|| scene_seq.load(FRAME).expect("load"))
    });
    group.bench_function("scene_clouds_hand", |b| {
        b.iter(|| hand_seq.load(FRAME).expect("load"))
    });
    group.finish();
    c.final_summary();
}
