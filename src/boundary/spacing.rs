//! The sampling spacing of a point cloud: what the cloud rules (the sheet's cluster, its outline
//! on the surface) measure their radii in.

use crate::geometry::cells::{CellKey, Cells};
use crate::geometry::closest::nearest_positive_squared;
use kiddo::ImmutableKdTree;

/// Points sampled to estimate the spacing.
const SPACING_SAMPLES: usize = 2000;

/// Median distance from a sample of up to 2000 of `points` (shape (n, 3)) to their nearest
/// point at a positive distance (a sample with three or more copies of itself counts none, as
/// among a k-d tree's four nearest); `None` when no sample has one. The neighbours are found in
/// hashed cells over all points, exactly; the k-d tree answers when the points crowd a cell.
pub fn median_spacing_3d(points: &[[f64; 3]]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let step = points.len().div_ceil(SPACING_SAMPLES);
    let samples = points.iter().step_by(step);
    let mut d: Vec<f64> = match cells_for(points) {
        Some(cells) => samples
            .filter_map(|q| nearest_positive(&cells, points, q))
            .collect(),
        None => {
            let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(points).ok()?;
            samples
                .filter_map(|q| nearest_positive_squared(&tree, q))
                .collect()
        }
    };
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    Some(median.sqrt()).filter(|s| s.is_finite() && *s > 0.0)
}

/// Cell edge in guessed spacings: about 36 points a cell on a surface, so that one ring of
/// neighbouring cells nearly always holds the nearest point and the cells' map stays small
/// (few samples are searched; binning every point is the cost).
const CELL_SPACINGS: f64 = 6.0;
/// Points per cell above which the cells are too coarse for the search (the k-d tree answers).
const MAX_CELL_POINTS: usize = 256;

/// Cells about [`CELL_SPACINGS`] spacings wide, the spacing guessed from the bulk's bounding box
/// as if the points covered its largest face evenly (or its longest edge); `None` when the
/// points are too unevenly spread for them ([`MAX_CELL_POINTS`]) or the box is degenerate.
fn cells_for(points: &[[f64; 3]]) -> Option<Cells> {
    // The extent of the bulk (2nd to 98th percentile of a sample), so that stray points far
    // away do not make the cells coarse.
    let step = points.len().div_ceil(SPACING_SAMPLES);
    let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
    for a in 0..3 {
        let mut c: Vec<f64> = points.iter().step_by(step).map(|p| p[a]).collect();
        let at = |c: &mut Vec<f64>, q: f64| {
            let i = ((q * (c.len() - 1) as f64).round() as usize).min(c.len() - 1);
            *c.select_nth_unstable_by(i, f64::total_cmp).1
        };
        lo[a] = at(&mut c, 0.02);
        hi[a] = at(&mut c, 0.98);
    }
    let mut e = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    e.sort_by(|a, b| b.total_cmp(a));
    let n = points.len() as f64;
    let size = CELL_SPACINGS * (e[0] * e[1] / n).sqrt().max(e[0] / n);
    if !(size.is_finite() && size > 0.0) || e[0] / size > 1e6 {
        return None;
    }
    let cells = Cells::new(points, size);
    (cells.max_occupancy() <= MAX_CELL_POINTS).then_some(cells)
}

/// The squared distance from `q` to its nearest point at a positive distance, as the k-d tree's
/// four nearest neighbours give it: `None` when four or more points (`q` among them) coincide
/// with `q` or no other point exists. Exact: cells are searched in rings of growing Chebyshev
/// radius `r` until the best distance is at most `r` cell edges, the least distance of any
/// point further out.
fn nearest_positive(cells: &Cells, points: &[[f64; 3]], q: &[f64; 3]) -> Option<f64> {
    let k = cells.key(q);
    let reach = (0..3)
        .map(|a| (k[a] - cells.lo[a]).max(cells.hi[a] - k[a]))
        .max()
        .unwrap_or(0);
    let mut tally = Tally::default();
    tally.add_cell(cells, points, q, k);
    for r in 1..=reach {
        if r > MAX_RINGS {
            // Far from every other point (a stray pixel): all points are looked at instead.
            tally = Tally::default();
            points.iter().for_each(|p| tally.add(p, q));
            break;
        }
        for dx in -r..=r {
            for dy in -r..=r {
                // Inside the ring's faces in x and y only the two z faces are new.
                let step = if dx.abs() == r || dy.abs() == r {
                    1
                } else {
                    2 * r
                };
                for dz in (-r..=r).step_by(step as usize) {
                    tally.add_cell(cells, points, q, [k[0] + dx, k[1] + dy, k[2] + dz]);
                }
            }
        }
        let bound = r as f64 * cells.size;
        if tally.best <= bound * bound {
            break;
        }
    }
    (tally.zeros < 4 && tally.best.is_finite()).then_some(tally.best)
}

/// Rings of cells searched before every point is.
const MAX_RINGS: i64 = 4;

/// Points coinciding with a query, and the least positive squared distance to it.
struct Tally {
    zeros: usize,
    best: f64,
}

impl Default for Tally {
    fn default() -> Tally {
        Tally {
            zeros: 0,
            best: f64::INFINITY,
        }
    }
}

impl Tally {
    fn add(&mut self, p: &[f64; 3], q: &[f64; 3]) {
        let d = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
        if d > 0.0 {
            self.best = self.best.min(d);
        } else {
            self.zeros += 1;
        }
    }

    fn add_cell(&mut self, cells: &Cells, points: &[[f64; 3]], q: &[f64; 3], cell: CellKey) {
        for &i in cells.points_in(&cell) {
            self.add(&points[i], q);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform numbers in [0, 1) from an xorshift stream seeded with `state`.
    fn uniform(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn median_spacing_matches_a_brute_force_scan() {
        let mut next = uniform(0x9E37_79B9_7F4A_7C15);
        let points: Vec<[f64; 3]> = (0..500).map(|_| [next(), next(), 0.1 * next()]).collect();
        let mut brute: Vec<f64> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                points
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, q)| {
                        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                            .sqrt()
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        brute.sort_by(f64::total_cmp);
        let expected = brute[brute.len() / 2];
        let got = median_spacing_3d(&points).unwrap();
        assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
    }

    /// The k-d tree's answer for one sample: the first positive distance among its four
    /// nearest points (itself included).
    fn four_nearest_positive(points: &[[f64; 3]], q: &[f64; 3]) -> Option<f64> {
        let mut d: Vec<f64> = points
            .iter()
            .map(|p| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
            .collect();
        d.sort_by(f64::total_cmp);
        d.into_iter().take(4).find(|&d| d > 0.0)
    }

    #[test]
    fn the_cell_search_answers_as_the_four_nearest_do() {
        let mut next = uniform(0x2545_F491_4F6C_DD1D);
        // A bent sheet, a far wall, a few stray points, repeated points (up to 5 copies) and a
        // dense clump: every sample must get the brute-force answer.
        let mut points = Vec::new();
        for _ in 0..600 {
            let (u, v) = (next(), next());
            points.push([u, v, 0.3 * (3.0 * u).sin()]);
        }
        for _ in 0..800 {
            points.push([4.0 * next() - 2.0, 3.0 * next() - 1.5, 3.0]);
        }
        for _ in 0..5 {
            points.push([10.0 * next(), -5.0 * next(), 20.0 * next()]);
        }
        for copies in 1..=5 {
            let p = points[copies * 97];
            points.extend(std::iter::repeat_n(p, copies));
        }
        for _ in 0..50 {
            points.push([0.5 + 1e-4 * next(), 0.5 + 1e-4 * next(), 0.0]);
        }
        let cells = cells_for(&points).expect("cells");
        let mut nones = 0;
        for q in &points {
            let got = nearest_positive(&cells, &points, q);
            assert_eq!(got, four_nearest_positive(&points, q), "at {q:?}");
            nones += got.is_none() as usize;
        }
        // The 3, 4 and 5 copies (with the original: 4, 5 and 6 coincident points) have none.
        assert_eq!(nones, 4 + 5 + 6);
    }

    #[test]
    fn crowded_cells_fall_back_to_the_tree() {
        // 2000 points on a unit square and a clump of 500 within 1e-6 of one point: the cell
        // guessed from the square holds the whole clump.
        let mut points: Vec<[f64; 3]> = (0..2000)
            .map(|i| [(i % 50) as f64 / 50.0, (i / 50) as f64 / 40.0, 0.0])
            .collect();
        points.extend((0..500).map(|i| [0.5 + 2e-9 * i as f64, 0.5, 1e-9 * (i % 3) as f64]));
        assert!(cells_for(&points).is_none());
        let step = points.len().div_ceil(SPACING_SAMPLES);
        let mut brute: Vec<f64> = points
            .iter()
            .step_by(step)
            .filter_map(|q| four_nearest_positive(&points, q))
            .collect();
        let mid = brute.len() / 2;
        let expected = brute.select_nth_unstable_by(mid, f64::total_cmp).1.sqrt();
        assert_eq!(median_spacing_3d(&points), Some(expected));
    }

    #[test]
    fn degenerate_inputs_have_no_spacing() {
        assert_eq!(median_spacing_3d(&[]), None);
        assert_eq!(median_spacing_3d(&[[1.0, 2.0, 3.0]; 10]), None);
    }
}
