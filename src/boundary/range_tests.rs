//! Tests of the range image's rules ([`super::range`]) on generated depth images.

use super::range::*;
use crate::io::depth::DepthImage;
use crate::io::intrinsics::Intrinsics;
use crate::io::sequence::ReadOptions;

const W: usize = 320;
const H: usize = 240;

/// A rectangle rotated by 12 degrees, centre (160, 120), half-sizes 90 x 60 px.
struct Scene {
    depth: DepthImage,
    mask: Vec<u8>,
}

fn local(u: f64, v: f64) -> (f64, f64) {
    let (s, c) = 12f64.to_radians().sin_cos();
    let (dx, dy) = (u - 160.0, v - 120.0);
    (c * dx + s * dy, -s * dx + c * dy)
}

/// Distance inside the rectangle to its contour (negative outside), pixels.
fn inside_distance(u: f64, v: f64) -> f64 {
    let (x, y) = local(u, v);
    (90.0 - x.abs()).min(60.0 - y.abs())
}

/// Sheet depth in millimetres: a tilted plane around 1 m.
fn sheet_mm(u: f64, v: f64) -> f64 {
    1000.0 + 0.8 * (u - 160.0) + 0.4 * (v - 120.0)
}

fn in_hole(u: f64, v: f64) -> bool {
    let (x, y) = local(u, v);
    x.abs() <= 12.0 && y.abs() <= 8.0
}

fn scene() -> Scene {
    let mut depth = DepthImage::new(W, H);
    let mut mask = vec![0u8; W * H];
    for v in 0..H {
        for u in 0..W {
            let (uf, vf) = (u as f64, v as f64);
            let i = v * W + u;
            let d = inside_distance(uf, vf);
            let (x, y) = local(uf, vf);
            depth.data[i] = if d >= 0.0 {
                if in_hole(uf, vf) {
                    // Left half of the hole: no data; right half: the wall seen through it.
                    if x < 0.0 {
                        0
                    } else {
                        2000
                    }
                } else {
                    sheet_mm(uf, vf).round() as u16
                }
            } else if x > 90.0 && x <= 91.5 && y.abs() < 48.0 {
                // Flying pixels along the right edge, depth mixed between sheet and wall.
                1200 + (v as u16 * 37) % 600
            } else {
                2000
            };
            mask[i] = (d >= -3.0) as u8;
        }
    }
    Scene { depth, mask }
}

/// Default options but every pixel kept (the default stride thins the interior).
fn full() -> ReadOptions {
    ReadOptions {
        stride: 1,
        ..ReadOptions::default()
    }
}

fn camera() -> Intrinsics {
    Intrinsics {
        width: W,
        height: H,
        fx: 300.0,
        fy: 300.0,
        cx: 159.5,
        cy: 119.5,
    }
}

fn check_sheet(seg: &RangeSegmentation) {
    assert_eq!(seg.boundary_pixels.len(), seg.frame.boundary.len());
    // Pixels with a 4-neighbour outside form an 8-connected contour: about 600 * cos(12 deg)
    // = 587 pixels for this rectangle.
    assert!(
        seg.boundary_pixels.len() > 570,
        "{} boundary",
        seg.boundary_pixels.len()
    );
    for (px, p) in seg.boundary_pixels.iter().zip(&seg.frame.boundary) {
        let (u, v) = (px[0] as f64, px[1] as f64);
        let d = inside_distance(u, v);
        assert!(
            (0.0..=1.0).contains(&d),
            "boundary pixel {px:?} at {d} px from the contour"
        );
        assert!(
            (p[2] - sheet_mm(u, v) / 1000.0).abs() < 6e-4,
            "depth {} at {px:?}",
            p[2]
        );
        let (x, y) = local(u, v);
        assert!(
            x.abs() > 16.0 || y.abs() > 12.0,
            "boundary pixel {px:?} next to the hole"
        );
    }
    let area = 180.0 * 120.0 - 24.0 * 16.0;
    let n = seg.frame.len() as f64;
    assert!(
        (n - area).abs() < 0.03 * area,
        "{n} points for an area of {area}"
    );
    assert!(
        seg.frame.all_points().all(|p| p[2] < 1.2),
        "a wall or flying point is in the frame"
    );
}

#[test]
fn sheet_with_spilling_mask_and_flying_pixels() {
    let s = scene();
    let seg = range_frame(&s.depth, Some(&s.mask), &camera(), &full());
    check_sheet(&seg);
}

#[test]
fn mixed_pixels_within_the_jump_ratio_are_dropped() {
    // Every third pixel just beyond the left edge is a flying pixel 15 mm behind the sheet:
    // within the jump ratio (3 %), it joins the sheet at its contour.
    let mut s = scene();
    let mut planted = 0;
    for v in 0..H {
        for u in 0..W {
            let (x, y) = local(u as f64, v as f64);
            if (-91.0..-90.0).contains(&x) && y.abs() < 48.0 && v % 3 == 0 {
                s.depth.data[v * W + u] = (sheet_mm(u as f64, v as f64) + 15.0).round() as u16;
                planted += 1;
            }
        }
    }
    let k = camera();
    let seg = range_frame(&s.depth, Some(&s.mask), &k, &full());
    assert!(
        seg.mixed_pixels * 10 >= planted * 9,
        "{} of {planted} dropped",
        seg.mixed_pixels
    );
    // Those left are the only points, boundary or data, off the sheet's plane.
    let off = seg
        .frame
        .all_points()
        .filter(|p| {
            let (u, v) = (k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy);
            (p[2] - sheet_mm(u.round(), v.round()) / 1000.0).abs() > 1e-3
        })
        .count();
    assert!(seg.mixed_pixels <= planted, "{} dropped", seg.mixed_pixels);
    assert!(
        off + seg.mixed_pixels <= planted,
        "{off} points off the sheet"
    );
    // The clean scene has none, and the same contour but for the planted pixels.
    let clean = range_frame(&scene().depth, Some(&s.mask), &k, &full());
    assert_eq!(clean.mixed_pixels, 0);
    let (n, n0) = (seg.frame.boundary.len(), clean.frame.boundary.len());
    assert!(
        n + planted >= n0 && n <= n0 + planted,
        "{n} boundary points, clean {n0}"
    );
}

#[test]
fn without_mask_the_sheet_wins_over_the_wall() {
    let s = scene();
    let seg = range_frame(&s.depth, None, &camera(), &full());
    check_sheet(&seg);
}

#[test]
fn stride_thins_the_interior_only() {
    let s = scene();
    let k = camera();
    let all = range_frame(&s.depth, Some(&s.mask), &k, &full());
    // (At 3 this surface would keep fewer than MIN_THINNED_POINTS: see the test below.)
    let opts = ReadOptions {
        stride: 2,
        ..full()
    };
    let thin = range_frame(&s.depth, Some(&s.mask), &k, &opts);
    assert_eq!(thin.boundary_pixels, all.boundary_pixels);
    let ratio = thin.frame.interior.len() as f64 / all.frame.interior.len() as f64;
    assert!((ratio - 1.0 / 4.0).abs() < 0.02, "{ratio}");
}

/// A 60x40 image of a sheet at 1 m over `columns` and rows 5-34, a wall at 2 m elsewhere,
/// and its camera.
fn sheet_on_wall(columns: std::ops::Range<usize>) -> (DepthImage, Intrinsics) {
    let mut depth = DepthImage::new(60, 40);
    for v in 0..40 {
        for u in 0..60 {
            let sheet = columns.contains(&u) && (5..35).contains(&v);
            depth.data[v * 60 + u] = if sheet { 1000 } else { 2000 };
        }
    }
    let k = Intrinsics {
        width: 60,
        height: 40,
        fx: 50.0,
        fy: 50.0,
        cx: 29.5,
        cy: 19.5,
    };
    (depth, k)
}

#[test]
fn max_depth_and_image_border() {
    // A sheet at 1 m covering the left part of the image, wall at 2 m, cut by max_depth.
    let (depth, k) = sheet_on_wall(0..30);
    let opts = ReadOptions {
        max_depth: Some(1.5),
        ..full()
    };
    let seg = range_frame(&depth, None, &k, &opts);
    assert_eq!(seg.candidate_pixels, 30 * 30);
    assert_eq!(seg.frame.len(), 30 * 30);
    for px in &seg.boundary_pixels {
        assert!(px[0] > 0, "pixel on the image border flagged: {px:?}");
        assert!(px[0] == 29 || px[1] == 5 || px[1] == 34, "{px:?}");
    }
    assert_eq!(seg.boundary_pixels.len(), 29 + 29 + 28);
    let none = ReadOptions {
        max_depth: Some(0.5),
        ..full()
    };
    assert!(range_frame(&depth, None, &k, &none).frame.is_empty());
}

#[test]
fn region_of_interest_edges_are_not_the_sheets_edge() {
    // A sheet at 1 m over columns 10-49 and rows 5-34 of a 60x40 image, wall at 2 m. A
    // region of interest over columns 20-59 and rows 0-29 cuts it at column 20 and row 29:
    // the sheet continues beyond the view there, as beyond the image's own border.
    let (depth, k) = sheet_on_wall(10..50);
    let opts = ReadOptions {
        max_depth: Some(1.5),
        roi: Some([20, 0, 60, 30]),
        ..full()
    };
    let seg = range_frame(&depth, None, &k, &opts);
    assert_eq!(seg.candidate_pixels, 30 * 25);
    assert_eq!(seg.frame.len(), 30 * 25);
    for px in &seg.boundary_pixels {
        assert!(
            px[0] > 20 && px[1] < 29,
            "pixel on the region's edge flagged: {px:?}"
        );
        assert!(px[0] == 49 || px[1] == 5, "{px:?}");
    }
    // The top edge (row 5, columns 21-49) and the right edge (column 49, rows 6-28).
    assert_eq!(seg.boundary_pixels.len(), 29 + 23);
}

#[test]
fn speckle_and_odd_inputs() {
    let mut depth = DepthImage::new(20, 20);
    for v in 5..15 {
        for u in 5..15 {
            depth.data[v * 20 + u] = 800;
        }
    }
    // A one-pixel spur sticking out of the square.
    depth.data[10 * 20 + 15] = 800;
    depth.data[10 * 20 + 16] = 800;
    let k = Intrinsics {
        width: 20,
        height: 20,
        fx: 20.0,
        fy: 20.0,
        cx: 9.5,
        cy: 9.5,
    };
    let seg = range_frame(&depth, Some(&[1; 7]), &k, &full());
    assert!(seg.frame.is_empty());
    let seg = range_frame(&depth, None, &k, &full());
    assert_eq!(seg.surface_pixels, 100 + 1);
    assert!(!seg.boundary_pixels.contains(&[16, 10]));
    let short = DepthImage {
        width: 20,
        height: 20,
        data: vec![500; 10],
    };
    assert_eq!(range_frame(&short, None, &k, &full()).candidate_pixels, 10);
    let empty = DepthImage::new(0, 0);
    assert!(range_frame(&empty, None, &k, &full()).frame.is_empty());
}

#[test]
fn a_bent_sheet_on_a_wide_camera_has_no_occluder() {
    // Frame 22 of a generated `bend` seen by a 512x424 camera of 365 px (a Kinect v2's
    // depth camera): its flank tilts past 56 degrees, which a step of 0.8 % of the depth
    // cuts on this camera; the step ratio scaled to the pixel footprint does not (before
    // it, 347 pixels of the sheet were taken out as an occluder, 13 mm of drift).
    use crate::synth::{generate_frame, SynthKind, SynthOptions};
    let k = Intrinsics {
        width: 512,
        height: 424,
        fx: 365.0,
        fy: 365.0,
        cx: 255.5,
        cy: 211.5,
    };
    let opts = SynthOptions {
        camera: k,
        ..SynthOptions::default()
    };
    let f = generate_frame(SynthKind::Bend, &opts, 22).expect("the frame");
    let depth = DepthImage {
        width: k.width,
        height: k.height,
        data: f.depth,
    };
    let seg = range_frame(&depth, Some(&f.mask), &k, &ReadOptions::default());
    let region = seg.region.expect("the sheet's region");
    assert_eq!(region.occluder, 0);
    assert!(region.size > 8000, "{} pixels", region.size);
}

#[test]
fn the_stride_keeps_a_small_surface_whole() {
    assert_eq!(thinned_stride(2, 20_000), 2);
    assert_eq!(thinned_stride(2, 4 * MIN_THINNED_POINTS), 2);
    assert_eq!(thinned_stride(2, 4 * MIN_THINNED_POINTS - 1), 1);
    assert_eq!(thinned_stride(3, 5 * MIN_THINNED_POINTS), 2);
    assert_eq!(thinned_stride(3, 100), 1);
    assert_eq!(thinned_stride(0, 100_000), 1);
    // The surface of the test scene (about 21,000 pixels) at a stride of 4 would keep about
    // 1,300 points: it is kept at 2, and every kept interior pixel is on that stride.
    let s = scene();
    let opts = ReadOptions {
        stride: 4,
        ..ReadOptions::default()
    };
    let seg = range_frame(&s.depth, Some(&s.mask), &camera(), &opts);
    assert_eq!(seg.stride, 2);
    let k = camera();
    let interior = seg.frame.interior.len();
    assert!(interior >= MIN_THINNED_POINTS, "{interior} interior points");
    for p in &seg.frame.interior {
        let (u, v) = k.pixel(*p).expect("in view");
        assert!(u % 2 == 0 && v % 2 == 0, "({u}, {v}) off the stride");
    }
}
