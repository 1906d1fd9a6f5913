//! Growing the first frame's grid out to the data's boundary along the surface.
//!
//! The plane-projected rectangle of [`super::init::place_grid`] is too small on a bent sheet
//! (its chord, not its arc), and the fit without inextensibility that measures the developed
//! size does not always close the gap: a boundary point several centimetres beyond the grid's
//! border is an X84 outlier of the boundary term and pulls nothing. So after that fit, the
//! gap on each of the grid's four sides is measured from the boundary points themselves: each
//! boundary point whose closest vertex lies on a side (its corners excluded) gives its offset
//! beyond that vertex along the grid's outward direction there, and the side's gap is the
//! median (boundary points off the sheet, [`on_sheet`], left out). Where a gap is large, every
//! row (then every column) is resampled evenly along its own polyline, continued along its end
//! segment, over the extended arc ([`extend`]), and the fit is run again from there
//! (`super::placement`).

use crate::geometry::closest::PointIndex;
use crate::grid::{vec3, Grid};

/// Fewest boundary points a side needs for its gap to be measured.
pub const MIN_SIDE_POINTS: usize = 5;

/// A boundary point counts in [`side_gaps`] only within this many data spacings of the nearest
/// surface point ([`on_sheet`]).
pub const ON_SHEET_SPACINGS: f64 = 3.0;

/// The boundary points within [`ON_SHEET_SPACINGS`] data spacings of a point of `interior`
/// (all of them when `interior` has no spacing). Flagged clouds carry boundary flags on flying
/// points and on a mask's spill onto the wall, centimetres off the sheet (measured: half the
/// flagged points of a generated `bend` cloud, 36 mm off at the median); the size-measuring fit
/// rejects them as X84 outliers, and they must not count as the sheet's edge here either.
pub fn on_sheet(boundary: &[[f64; 3]], interior: &PointIndex) -> Vec<[f64; 3]> {
    let Some(spacing) = interior.spacing() else {
        return boundary.to_vec();
    };
    let limit = (ON_SHEET_SPACINGS * spacing).powi(2);
    boundary
        .iter()
        .filter(|p| interior.nearest(p).is_some_and(|(_, d2)| d2 <= limit))
        .copied()
        .collect()
}

/// The grid's four sides, in the order of [`side_gaps`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    FirstColumn,
    LastColumn,
    FirstRow,
    LastRow,
}

/// The median offset of the boundary points beyond each side of `grid` along its outward
/// direction (data units; negative where the grid overshoots): first column, last column, first
/// row, last row. `None` for a side with fewer than [`MIN_SIDE_POINTS`] boundary points (hidden
/// behind a hand, out of view).
pub fn side_gaps(grid: &Grid, boundary: &[[f64; 3]]) -> [Option<f64>; 4] {
    let (rows, cols) = (grid.rows, grid.cols);
    let index = PointIndex::new(grid.positions.clone());
    let mut offsets: [Vec<f64>; 4] = Default::default();
    for p in boundary {
        let Some((v, _)) = index.nearest(p) else {
            continue;
        };
        let (r, c) = (v / cols, v % cols);
        let side = match (r, c) {
            (r, _) if r == 0 || r + 1 == rows => {
                if c == 0 || c + 1 == cols {
                    continue;
                }
                if r == 0 {
                    Side::FirstRow
                } else {
                    Side::LastRow
                }
            }
            (_, 0) => Side::FirstColumn,
            (_, c) if c + 1 == cols => Side::LastColumn,
            _ => continue,
        };
        let inward = match side {
            Side::FirstColumn => grid.at(r, 1),
            Side::LastColumn => grid.at(r, cols - 2),
            Side::FirstRow => grid.at(1, c),
            Side::LastRow => grid.at(rows - 2, c),
        };
        let x = grid.at(r, c);
        let outward = vec3::normalize(vec3::sub(x, inward));
        offsets[side as usize].push(vec3::dot(vec3::sub(*p, x), outward));
    }
    offsets.map(|mut o| {
        if o.len() < MIN_SIDE_POINTS {
            None
        } else {
            crate::stats::median_in_place(&mut o)
        }
    })
}

/// A regular grid along `grid`'s surface, grown by `gaps` (first column, last column, first
/// row, last row; negative gaps shrink it): every row is resampled evenly over an arc of
/// `width + gaps[0] + gaps[1]` centred on its own arc midpoint shifted by
/// `(gaps[1] - gaps[0]) / 2`, then every column likewise over `height + gaps[2] + gaps[3]`,
/// where `width` and `height` are the median arc lengths of the grid's rows and columns. Past a
/// polyline's ends it is continued along its end segments. Evening the rows out squares the
/// corners that a fit without inextensibility rounds inwards.
pub fn extend(grid: &Grid, gaps: [f64; 4]) -> Grid {
    let (rows, cols) = (grid.rows, grid.cols);
    let mut out = grid.clone();
    let row_lines: Vec<Vec<[f64; 3]>> = (0..rows)
        .map(|r| (0..cols).map(|c| grid.at(r, c)).collect())
        .collect();
    for (r, line) in even_out(&row_lines, gaps[0], gaps[1])
        .into_iter()
        .enumerate()
    {
        out.positions[r * cols..(r + 1) * cols].copy_from_slice(&line);
    }
    let col_lines: Vec<Vec<[f64; 3]>> = (0..cols)
        .map(|c| (0..rows).map(|r| out.at(r, c)).collect())
        .collect();
    for (c, line) in even_out(&col_lines, gaps[2], gaps[3])
        .into_iter()
        .enumerate()
    {
        for (r, p) in line.into_iter().enumerate() {
            out.positions[r * cols + c] = p;
        }
    }
    out
}

/// Each of `lines` resampled evenly over an arc of their median length plus `before` and
/// `after`, centred on its own arc midpoint shifted by `(after - before) / 2` ([`extend`]).
fn even_out(lines: &[Vec<[f64; 3]>], before: f64, after: f64) -> Vec<Vec<[f64; 3]>> {
    let mut lengths: Vec<f64> = lines.iter().map(|l| length(l)).collect();
    let span = crate::stats::median_in_place(&mut lengths).unwrap_or(0.0) + before + after;
    lines
        .iter()
        .map(|line| {
            let l = length(line);
            let mid = 0.5 * l + 0.5 * (after - before);
            resample(line, 0.5 * span - mid, mid + 0.5 * span - l)
        })
        .collect()
}

fn length(line: &[[f64; 3]]) -> f64 {
    line.windows(2).map(|w| vec3::dist(w[0], w[1])).sum()
}

/// `line.len()` points evenly spaced along the polyline `line` from arc length `-before` to
/// `length + after`, continued along the end segments past either end.
fn resample(line: &[[f64; 3]], before: f64, after: f64) -> Vec<[f64; 3]> {
    let n = line.len();
    let mut arc = Vec::with_capacity(n);
    arc.push(0.0);
    for w in line.windows(2) {
        arc.push(arc[arc.len() - 1] + vec3::dist(w[0], w[1]));
    }
    let (start, end) = (-before, arc[n - 1] + after);
    (0..n)
        .map(|i| {
            let s = start + (end - start) * i as f64 / (n - 1) as f64;
            // The segment holding s; the first or last one when s lies beyond an end.
            let k = arc.partition_point(|&a| a <= s).clamp(1, n - 1) - 1;
            let t = (s - arc[k]) / (arc[k + 1] - arc[k]).max(f64::MIN_POSITIVE);
            vec3::add(line[k], vec3::scale(vec3::sub(line[k + 1], line[k]), t))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat `rows x cols` grid over `[x0, x1] x [0, h]` in the z = 1 plane.
    fn flat(rows: usize, cols: usize, x0: f64, x1: f64, h: f64) -> Grid {
        let mut g = Grid::zeros(rows, cols);
        for r in 0..rows {
            for c in 0..cols {
                let x = x0 + (x1 - x0) * c as f64 / (cols - 1) as f64;
                let y = h * r as f64 / (rows - 1) as f64;
                g.positions[r * cols + c] = [x, y, 1.0];
            }
        }
        g
    }

    /// The outline of `[x0, x1] x [0, h]` at z = 1, one point per millimetre.
    fn outline(x0: f64, x1: f64, h: f64) -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        let n = ((x1 - x0) * 1000.0) as usize;
        for i in 0..=n {
            let x = x0 + (x1 - x0) * i as f64 / n as f64;
            out.push([x, 0.0, 1.0]);
            out.push([x, h, 1.0]);
        }
        let m = (h * 1000.0) as usize;
        for j in 0..=m {
            let y = h * j as f64 / m as f64;
            out.push([x0, y, 1.0]);
            out.push([x1, y, 1.0]);
        }
        out
    }

    #[test]
    fn the_gaps_are_how_far_the_boundary_lies_beyond_each_side() {
        // Grid over x in [0.05, 0.28]; the sheet spans [0, 0.3] x [0, 0.2].
        let g = flat(9, 12, 0.05, 0.28, 0.2);
        let gaps = side_gaps(&g, &outline(0.0, 0.3, 0.2));
        let [a, b, c, d] = gaps.map(|g| g.expect("every side has boundary points"));
        assert!((a - 0.05).abs() < 1e-9, "first column gap {a}");
        assert!((b - 0.02).abs() < 1e-9, "last column gap {b}");
        assert!(c.abs() < 1e-9 && d.abs() < 1e-9, "row gaps {c} {d}");
    }

    #[test]
    fn a_side_without_boundary_points_has_no_gap() {
        let g = flat(9, 12, 0.0, 0.3, 0.2);
        let right_half: Vec<[f64; 3]> = outline(0.0, 0.3, 0.2)
            .into_iter()
            .filter(|p| p[0] > 0.2)
            .collect();
        let gaps = side_gaps(&g, &right_half);
        assert_eq!(gaps[0], None);
        assert!(gaps[1].is_some_and(|g| g.abs() < 1e-9));
    }

    #[test]
    fn extending_a_grid_by_its_gaps_covers_the_sheet() {
        let g = flat(9, 12, 0.05, 0.28, 0.2);
        let e = extend(&g, [0.05, 0.02, 0.0, 0.0]);
        let want = flat(9, 12, 0.0, 0.3, 0.2);
        for (p, q) in e.positions.iter().zip(&want.positions) {
            assert!(vec3::dist(*p, *q) < 1e-12, "{p:?} vs {q:?}");
        }
        // The extended grid has nothing left to grow by.
        let gaps = side_gaps(&e, &outline(0.0, 0.3, 0.2));
        assert!(gaps.iter().all(|g| g.is_some_and(|g| g.abs() < 1e-9)));
    }

    #[test]
    fn evening_out_squares_rounded_corners() {
        // The first and last rows 2 cm shorter at each end, as a fit without inextensibility
        // leaves them; with no gap, every row comes out over the median length, evenly spaced.
        let mut g = flat(5, 7, 0.0, 0.3, 0.2);
        for r in [0, 4] {
            for c in 0..7 {
                g.positions[r * 7 + c][0] = 0.02 + 0.26 * c as f64 / 6.0;
            }
        }
        let e = extend(&g, [0.0; 4]);
        let want = flat(5, 7, 0.0, 0.3, 0.2);
        for (p, q) in e.positions.iter().zip(&want.positions) {
            assert!(vec3::dist(*p, *q) < 1e-12, "{p:?} vs {q:?}");
        }
    }

    #[test]
    fn boundary_points_off_the_sheet_are_left_out() {
        // Interior points every 5 mm over the sheet; one boundary point on its edge, one 40 mm
        // behind it (a flying point).
        let mut interior = Vec::new();
        for i in 0..=60 {
            for j in 0..=40 {
                interior.push([0.005 * i as f64, 0.005 * j as f64, 1.0]);
            }
        }
        let index = PointIndex::new(interior);
        let kept = on_sheet(&[[0.3, 0.1, 1.0], [0.3, 0.1, 1.04]], &index);
        assert_eq!(kept, vec![[0.3, 0.1, 1.0]]);
    }

    #[test]
    fn resampling_follows_a_bent_polyline_and_continues_its_ends() {
        // An L: (0,0) -> (1,0) -> (1,1), arc length 2, extended by 0.5 at both ends.
        let line = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]];
        let out = resample(&line, 0.5, 0.5);
        let want = [[-0.5, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.5, 0.0]];
        for (p, q) in out.iter().zip(&want) {
            assert!(vec3::dist(*p, *q) < 1e-12, "{p:?} vs {q:?}");
        }
    }
}
