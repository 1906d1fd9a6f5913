//! Unit tests of the export writers and the timeline's rules.

use super::gltf::{glb_bytes, visibility, GlbFrame};
use super::ply_mesh::{read_mesh, write_mesh};
use super::registered::{read_registered, register, write_registered};
use super::timeline::time_steps;
use super::vertex_stretch;
use crate::frame::Frame;
use crate::grid::Grid;

/// A flat `rows x cols` grid of spacing `h` at depth 1.
fn flat(rows: usize, cols: usize, h: f64) -> Grid {
    let mut g = Grid::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            g.positions[r * cols + c] = [c as f64 * h, r as f64 * h, 1.0];
        }
    }
    g
}

fn names(n: &[&str]) -> Vec<String> {
    n.iter().map(|s| s.to_string()).collect()
}

#[test]
fn export_time_steps_follow_frame_numbers() {
    assert_eq!(time_steps(&names(&["f000", "f001", "f003"])), vec![0, 1, 3]);
    assert_eq!(
        time_steps(&names(&["scan_7_depth", "scan_9_depth"])),
        vec![0, 2]
    );
    // No number, numbers not increasing, or timestamps: positions.
    assert_eq!(time_steps(&names(&["a", "b"])), vec![0, 1]);
    assert_eq!(time_steps(&names(&["f10", "f2"])), vec![0, 1]);
    assert_eq!(
        time_steps(&names(&["1699999999123", "1699999999456"])),
        vec![0, 1]
    );
    assert!(time_steps(&[]).is_empty());
}

#[test]
fn export_visibility_shows_one_node_per_time_step() {
    let (t, s) = visibility(0, 3, 10.0);
    assert_eq!(t, vec![0.0, 0.1, 0.3]);
    assert_eq!(s, vec![1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let (t, s) = visibility(1, 3, 10.0);
    assert_eq!(t, vec![0.0, 0.1, 0.2, 0.3]);
    assert_eq!(
        s.chunks(3).map(|c| c[0]).collect::<Vec<_>>(),
        vec![0.0, 1.0, 0.0, 0.0]
    );
    // The last one stays on at the end, for viewers that stop there.
    let (t, s) = visibility(2, 3, 10.0);
    assert_eq!(t.len(), 3);
    assert_eq!(
        s.chunks(3).map(|c| c[0]).collect::<Vec<_>>(),
        vec![0.0, 1.0, 1.0]
    );
}

#[test]
fn export_glb_refuses_bad_frames() {
    let frame = |g: Grid| GlbFrame {
        grid: g,
        extras: serde_json::Value::Null,
    };
    assert!(glb_bytes(&[], 25.0, None).is_err());
    let mixed = [frame(flat(3, 4, 0.1)), frame(flat(4, 4, 0.1))];
    assert!(glb_bytes(&mixed, 25.0, None).is_err());
    let mut nan = flat(3, 4, 0.1);
    nan.positions[5][1] = f64::NAN;
    assert!(glb_bytes(&[frame(nan)], 25.0, None).is_err());
    let one = glb_bytes(&[frame(flat(3, 4, 0.1))], 25.0, None).unwrap();
    assert_eq!(&one[..4], b"glTF");
    assert_eq!(one.len() % 4, 0);
    assert_eq!(
        u32::from_le_bytes(one[8..12].try_into().unwrap()) as usize,
        one.len()
    );
}

#[test]
fn export_stretch_of_a_scaled_grid() {
    let g = flat(4, 5, 0.11);
    for s in vertex_stretch(&g, [0.4, 0.3]) {
        assert!((s - 0.1).abs() < 1e-12, "{s}");
    }
    for s in vertex_stretch(&g, [0.44, 0.33]) {
        assert!(s.abs() < 1e-12);
    }
}

#[test]
fn export_ply_mesh_round_trip_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.ply");
    let g = flat(3, 4, 0.1);
    let inlier: Vec<bool> = (0..12).map(|i| i % 3 != 0).collect();
    let distance: Vec<f64> = (0..12).map(|i| i as f64 * 1e-3).collect();
    let stretch: Vec<f64> = (0..12).map(|i| i as f64 * -0.01).collect();
    write_mesh(&path, &g, &inlier, &distance, &stretch).unwrap();
    let m = read_mesh(&path).unwrap();
    assert_eq!((m.grid.rows, m.grid.cols, m.faces.len()), (3, 4, 12));
    assert_eq!(m.inlier, inlier);
    assert!((m.distance[7] - 7e-3).abs() < 1e-9 && (m.stretch[5] + 0.05).abs() < 1e-7);
    assert_eq!(crate::io::ply::read_cloud(&path).unwrap().points.len(), 12);
    // A frame without a fit of its own: no inlier, distance NaN.
    write_mesh(&path, &g, &[], &[], &stretch).unwrap();
    let m = read_mesh(&path).unwrap();
    assert!(m.inlier.iter().all(|&k| !k) && m.distance.iter().all(|d| d.is_nan()));
    let e = write_mesh(&path, &g, &inlier[..3], &distance, &stretch).unwrap_err();
    assert!(
        e.to_string().contains("m.ply") && e.to_string().contains("inlier"),
        "{e}"
    );
    assert!(write_mesh(&path, &g, &[], &[], &stretch[..2]).is_err());
    std::fs::write(&path, b"ply\nformat ascii 1.0\nend_header\n").unwrap();
    assert!(read_mesh(&path).is_err());
}

#[test]
fn export_registered_points_get_the_uv_below_them() {
    let g = flat(3, 5, 0.1);
    let frame = Frame {
        flagged_boundary: false,
        noise: None,
        interior: vec![[0.2, 0.1, 1.003], [0.1, 0.05, 0.99]],
        boundary: vec![[0.0, 0.0, 1.0], [0.5, 0.3, 1.0]],
        camera: None,
        observed: None,
    };
    let c = register(&g, &frame);
    assert_eq!(c.boundary, vec![false, false, true, true]);
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
    assert!(close(c.uv[0], [0.5, 0.5]) && (c.distance[0] - 0.003).abs() < 1e-9);
    assert!(close(c.uv[1], [0.25, 0.25]) && (c.distance[1] - 0.01).abs() < 1e-9);
    assert!(close(c.uv[2], [0.0, 0.0]) && close(c.uv[3], [1.0, 1.0]));
    assert!((c.distance[3] - (0.1f64 * 0.1 + 0.1 * 0.1).sqrt()).abs() < 1e-9);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.ply");
    write_registered(&path, &c).unwrap();
    let back = read_registered(&path).unwrap();
    assert_eq!(back.boundary, c.boundary);
    assert!((back.uv[1][0] - 0.25).abs() < 1e-7);
    assert_eq!(
        crate::io::ply::read_cloud(&path).unwrap().boundary,
        Some(c.boundary)
    );
}
