//! Boundary targets moved out where an edge has turned away from the sensor, on dense grids
//! (drape's addition, not in the paper; README, Grid size).
//!
//! **Why.** A range image's boundary points are the last pixels that see the sheet, inside its
//! edge by about one pixel footprint measured along the surface, `z / (f cos a)`, with `a` the
//! angle by which the edge has turned from facing the sensor (the part of the outward direction
//! across the ray is `cos a`, whichever way along the ray it points; `super::footprint`).
//! Measured on the generated sequences: 0.9-1.3 footprints at every turn from 0 to 70 degrees,
//! half a footprint from sampling at pixel centres and the rest from flying pixels and the
//! mask's bites (README, Grid size). The grid's rest lengths take the first frame's inset. When
//! an edge then turns away (a page curling up to 70 degrees), its boundary points move inwards
//! on the material by `(z / f) (1 / cos a - 1)`, 4 mm at 70 degrees at 1 m, and the border
//! follows them: the mesh stops short of the curled edge. A dense border follows the points
//! closely (its vertices one to three pixels apart): on 60 `curl` frames the 64x64 and 128x128
//! meshes covered less of the sheet than the 15x20 one (99.87 and 99.79 % against 99.90 %).
//!
//! **What.** At the start of a frame's fit, each border vertex's outward direction `o` along the
//! sheet (across each side it lies on: one at a side, two at a corner) gives its turn `a`
//! (from the frame's starting mesh, held while LM runs, as the footprint term's basis is). Past
//! [`START_DEGREES`] the vertex's boundary target is its closest boundary point moved out along
//! `o` by `ramp(a) (z / f) (1 / cos a - 1)`: `ramp` rises linearly from 0 at [`START_DEGREES`] to
//! 1 at [`END_DEGREES`], and `a` is taken at most [`END_DEGREES`] (near the 78 degrees where the
//! sensor stops seeing the sheet, the contour is no longer an edge's; `super::grazing`). `z` is
//! the vertex's depth and `f` the mean of the camera's two focal lengths.
//!
//! A vertex that the starting mesh hides (`super::visibility`: under a hand, behind the sheet's
//! front, out of view), or one next to it, keeps its target: there the mesh's own turn says
//! nothing of a footprint.
//!
//! Below [`START_DEGREES`] nothing moves, and the term is the plain boundary attraction to the
//! bit. The dead zone is there because the eval's RMS counts a border past the true edge and not
//! one short of it: moving every edge out by its footprint's growth was measured worse on RMS
//! (docs/accuracy-history.md, "Why the curled edge falls short").
//!
//! **Where.** Range images (the footprint is a pixel's); grids of 700 vertices or more, the
//! grid being fitted (the size from which `crate::fit::coarse` fits grids coarse-to-fine; the
//! rule holds with `--coarse-to-fine off` too; the coarse grids keep the plain targets and see
//! the moved ones through the fine gradient, as they see the free-space term); frames without
//! the footprint-weighted boundary of colour frames (`super::footprint`, which weights the pull
//! across such an edge down instead). At 15x20 it was measured too and left off: better on
//! `curl` on every figure, but the roll's figures moved both ways by seed (README, Grid size).
//!
//! **Limits.** The growth is counted from an edge facing the sensor: a sequence whose first
//! frame already has an edge turned past 60 degrees (a roll) has that frame's inset in its rest
//! lengths and has the targets moved out on top of it. The closest points, X84 and the lost-fit
//! rule measure distances to the unmoved targets (the largest move, `2.9 z / f`, is 5.5 mm at
//! 1 m, far under the X84 floor of one 15x20 spacing).

use crate::grid::vec3;

/// From this turn of an edge away from the sensor, degrees, its boundary targets move out.
pub const START_DEGREES: f64 = 60.0;

/// From this turn on the full footprint growth is taken, and the turn is not counted further.
pub const END_DEGREES: f64 = 75.0;

/// `cos a` for the unit outward direction `o` at `p` (camera at the origin): the part of `o`
/// across the ray (the square root of the footprint term's factor).
fn across(o: [f64; 3], p: [f64; 3]) -> f64 {
    super::footprint::across_factor(o, p).sqrt()
}

/// How far the boundary target of a vertex at depth `z` moves out across an edge whose
/// outward direction has `cos_a` across the ray, for a camera of focal length `focal` pixels
/// (module docs); 0 below [`START_DEGREES`].
pub fn outward_shift(cos_a: f64, z: f64, focal: f64) -> f64 {
    let a = cos_a.clamp(0.0, 1.0).acos().to_degrees().min(END_DEGREES);
    let ramp = ((a - START_DEGREES) / (END_DEGREES - START_DEGREES)).clamp(0.0, 1.0);
    if ramp == 0.0 {
        return 0.0;
    }
    ramp * (z / focal) * (1.0 / a.to_radians().cos() - 1.0)
}

/// Per vertex of the `rows x cols` grid at `x` (camera coordinates, row-major), the offset of
/// its boundary target (module docs), or `None` when no border vertex has turned past
/// [`START_DEGREES`]. `focal` is the range image's focal length in pixels.
pub fn target_offsets(
    x: &[[f64; 3]],
    rows: usize,
    cols: usize,
    focal: f64,
) -> Option<Vec<[f64; 3]>> {
    let mut offsets = vec![[0.0; 3]; rows * cols];
    let mut moved = false;
    for r in 0..rows {
        for c in 0..cols {
            let (row_side, col_side) = (r == 0 || r + 1 == rows, c == 0 || c + 1 == cols);
            if !(row_side || col_side) {
                continue;
            }
            let i = r * cols + c;
            let Some(axes) = super::footprint::border_axes(x, rows, cols, r, c, |_, _| 1.0) else {
                continue;
            };
            // The outward directions: the first axis, and the second at a corner.
            let outward = if row_side && col_side { 2 } else { 1 };
            for &(o, _) in &axes[..outward] {
                let shift = outward_shift(across(o, x[i]), x[i][2], focal);
                if shift > 0.0 {
                    offsets[i] = vec3::add(offsets[i], vec3::scale(o, shift));
                    moved = true;
                }
            }
        }
    }
    moved.then_some(offsets)
}

/// Clears the offsets ([`target_offsets`]) of the vertices that are `hidden` (one flag per
/// vertex) or next to one, which keep their targets: under a hand the mesh's own turn says
/// nothing of a footprint. Returns whether any offset is left.
pub fn hold_hidden(offsets: &mut [[f64; 3]], rows: usize, cols: usize, hidden: &[bool]) -> bool {
    let near_hidden = |r: usize, c: usize| {
        (r.saturating_sub(1)..(r + 2).min(rows)).any(|rr| {
            (c.saturating_sub(1)..(c + 2).min(cols))
                .any(|cc| hidden.get(rr * cols + cc) == Some(&true))
        })
    };
    for (i, o) in offsets.iter_mut().enumerate() {
        if *o != [0.0; 3] && near_hidden(i / cols, i % cols) {
            *o = [0.0; 3];
        }
    }
    offsets.iter().any(|o| *o != [0.0; 3])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shift_is_the_footprints_growth_past_the_ramp() {
        let (z, f) = (1.0, 500.0);
        assert_eq!(outward_shift(1.0, z, f), 0.0);
        assert_eq!(outward_shift(59.9f64.to_radians().cos(), z, f), 0.0);
        let at = |deg: f64| outward_shift(deg.to_radians().cos(), z, f);
        // Half way up the ramp, half the growth.
        let mid = 67.5f64.to_radians().cos();
        assert!((at(67.5) - 0.5 * (z / f) * (1.0 / mid - 1.0)).abs() < 1e-12);
        // From the ramp's end the full growth, counted up to it.
        let end = (z / f) * (1.0 / END_DEGREES.to_radians().cos() - 1.0);
        assert!((at(75.0) - end).abs() < 1e-12 && (at(85.0) - end).abs() < 1e-12);
        assert!((at(89.9) - end).abs() < 1e-12, "{}", at(89.9));
        // Twice as far, twice the footprint.
        assert!((outward_shift(0.2, 2.0, f) - 2.0 * outward_shift(0.2, 1.0, f)).abs() < 1e-15);
    }

    /// A 5x7 grid 1 m in front of the camera, 6 cm between columns and 4 cm between rows, its
    /// last column folded back about the column before by `degrees` (a flap).
    fn flap(degrees: f64) -> Vec<[f64; 3]> {
        let mut x = Vec::new();
        for r in 0..5 {
            for c in 0..7 {
                x.push([0.06 * (c as f64 - 3.0), 0.04 * (r as f64 - 2.0), 1.0]);
            }
        }
        let (cos, sin) = (degrees.to_radians().cos(), degrees.to_radians().sin());
        for r in 0..5 {
            let hinge = x[r * 7 + 5];
            x[r * 7 + 6] = [hinge[0] + 0.06 * cos, hinge[1], hinge[2] + 0.06 * sin];
        }
        x
    }

    #[test]
    fn only_an_edge_turned_away_has_its_targets_moved_outwards() {
        assert!(target_offsets(&flap(0.0), 5, 7, 500.0).is_none());
        // Folded by 40 degrees, the flap's vertices turn under 50 degrees from their rays.
        assert!(target_offsets(&flap(40.0), 5, 7, 500.0).is_none());
        let x = flap(65.0);
        let offsets = target_offsets(&x, 5, 7, 500.0).unwrap();
        for r in 0..5 {
            for c in 0..7 {
                let (i, o) = (r * 7 + c, offsets[r * 7 + c]);
                if c < 6 {
                    assert_eq!(o, [0.0; 3], "{r},{c}");
                    continue;
                }
                // Outwards along the flap (at the corners too: their other side faces the
                // sensor), by the footprint's growth at the vertex's turn, about 72 degrees
                // from its ray.
                let dir = vec3::normalize(vec3::sub(x[i], x[i - 1]));
                let turn = across(dir, x[i]).acos().to_degrees();
                assert!((70.0..74.0).contains(&turn), "{turn}");
                let want = outward_shift(across(dir, x[i]), x[i][2], 500.0);
                assert!(want > 1e-3, "{want}");
                assert!(
                    vec3::norm(vec3::sub(o, vec3::scale(dir, want))) < 1e-3 * want,
                    "{o:?}"
                );
            }
        }
        // A degenerate mesh (every vertex at one point) and one behind the camera move nothing.
        assert!(target_offsets(&vec![[0.0, 0.0, 1.0]; 35], 5, 7, 500.0).is_none());
        let behind: Vec<[f64; 3]> = x.iter().map(|p| [p[0], p[1], -p[2]]).collect();
        assert!(target_offsets(&behind, 5, 7, 500.0).is_none());
        // A vertex hidden next to the flap's edge (under a hand): it and its neighbours keep
        // their targets, the rest of the edge still moves.
        let mut hidden = vec![false; 35];
        hidden[2 * 7 + 5] = true;
        let mut held = offsets.clone();
        assert!(hold_hidden(&mut held, 5, 7, &hidden));
        for r in 0..5 {
            let moved = vec3::norm(held[r * 7 + 6]) > 0.0;
            assert_eq!(moved, !(1..=3).contains(&r), "row {r}");
        }
    }
}
