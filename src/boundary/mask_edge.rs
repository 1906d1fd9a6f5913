//! Where the mask's contour lies inside the sheet's depth edge.
//!
//! A mask registered from a colour camera a few pixels off bites into the sheet along the sides
//! it moves away from: there the contour pixels have more of the sheet beyond them (valid pixels
//! at a continuous depth, outside the mask), and the sheet's edge is where that depth ends.
//! Outwards the depth edge already clips a mask that spills onto the background
//! (`boundary::range`, rule 2); inwards nothing did, so the grid's border and the first frame's
//! developed size followed the mask into the sheet (measured on generated 60-frame sequences
//! with the mask shifted by 2-4 pixels: mean completeness 97.6-99.0 % against 99.9 % with the
//! sensor's own mask).
//!
//! The rule, per frame, on the physical-edge contour pixels
//! ([`super::contour::ContourClass::Edge`]):
//!
//! 1. **Inset of a contour pixel** in each of the four directions whose first neighbour is not
//!    sheet: walking outwards over valid pixels (the mask not consulted), the number of steps
//!    taken before the depth stops being continuous: no measurement, or a step backwards by
//!    more than [`OCCLUSION_RATIO`] of the depth (8 mm at 1 m, where a sheet turned 60 degrees
//!    from the ray steps 3 mm a pixel), onto the wall or a flying pixel. A walk that ends on a
//!    step forwards by as much (a finger lying on the sheet, which the depth-jump ratio joins to
//!    it) gives no inset: beyond is an occlusion, not the edge. Nor does a walk that leaves the
//!    view or takes [`REACH`] steps without meeting a depth edge: there the mask is the only
//!    edge there is (a sheet lying on a table).
//! 2. **Inset sides.** A side (the outward direction +u, -u, +v or -v) is inset on the frame when
//!    the mean inset of its contour pixels is at least [`MEAN_INSET`] pixel and the opposite
//!    side's is under [`ON_EDGE_MEAN`] (the mask bites into the sheet on one side and spills
//!    onto the wall on the other: it is shifted), each over at least [`MIN_SIDE`] pixels with an
//!    inset. A mask that follows the depth edge up to its noise leaves most insets at 0: on the
//!    generated sensor's masks (jittered by up to 2 pixels, bitten by blobs) 85 % of the insets
//!    are 0, 12 % 1 pixel and 3 % more, and over the 60 frames of `flat`, `bend` and `curl` no
//!    side's mean passes 0.48 pixel; so no side of theirs is inset and their boundary points
//!    are the ones they were. A mask shifted by 3 pixels gives 1.16-2.23 on the side it bites
//!    into and at most 0.15 on the opposite side; one shifted by 2 pixels 0.46-2.05 and at most
//!    0.56. Nothing is moved where opposite sides are both inset: a mask eroded all round
//!    (0.73-2.51 pixels on every side at 2 pixels) looks the same as a true mask inside a depth
//!    edge that the sensor widens onto the background (structured-light and stereo sensors
//!    fatten the foreground at depth edges), where moving the points out would put them beyond
//!    the sheet; nor where the opposite side is not seen. The frame's region then reports the
//!    inset ([`inset_all_round`]), and the capture summary warns when most frames have one.
//! 3. **Moved points.** On an inset side, a contour pixel with an inset of one pixel or more in
//!    that direction, and none of 0 in another, gives its boundary point at the last pixel
//!    before the depth edge (the largest inset over its inset sides), at that pixel's depth.

use super::contour::{ContourContext, OCCLUSION_RATIO};

/// Most pixels walked outwards from a contour pixel to the depth edge.
pub const REACH: usize = 6;
/// Fewest contour pixels with an inset for a side to be judged.
pub const MIN_SIDE: usize = 10;
/// Mean inset of a side's contour pixels from which the side is inset, pixels.
pub const MEAN_INSET: f64 = 0.75;
/// Mean inset of a side's contour pixels below which the side lies on the depth edge, pixels.
pub const ON_EDGE_MEAN: f64 = 0.5;

/// The four outward directions `(du, dv)`: +u, -u, +v, -v.
pub const DIRECTIONS: [(isize, isize); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];

/// A contour pixel's inset in each of the [`DIRECTIONS`], pixels (module docs, rule 1); `None`
/// where the direction is not outward or has no depth edge within reach.
pub type Insets = [Option<u8>; 4];

/// The insets of contour pixel `(u, v)`; `view` is `[x0, y0, x1, y1]`, the pixels read.
pub fn insets(c: &ContourContext<'_>, u: usize, v: usize, view: [usize; 4]) -> Insets {
    let [x0, y0, x1, y1] = view;
    let in_view = |x: isize, y: isize| {
        x >= x0 as isize && y >= y0 as isize && x < x1 as isize && y < y1 as isize
    };
    let mut out = [None; 4];
    for (slot, (du, dv)) in out.iter_mut().zip(DIRECTIONS) {
        let at = |s: usize| (u as isize + du * s as isize, v as isize + dv * s as isize);
        let (x, y) = at(1);
        if !in_view(x, y) || c.is_surface(x as usize, y as usize) {
            continue;
        }
        let mut prev = c.z[v * c.w + u] as f64;
        for s in 1..=REACH {
            let (x, y) = at(s);
            if !in_view(x, y) {
                break;
            }
            let d = c.valid[y as usize * c.w + x as usize] as f64;
            let limit = OCCLUSION_RATIO * d.min(prev);
            if d > 0.0 && prev - d > limit {
                break; // something nearer: an occlusion, not the sheet's edge
            }
            if d <= 0.0 || d - prev > limit {
                *slot = Some((s - 1) as u8);
                break;
            }
            prev = d;
        }
    }
    out
}

/// The mean inset of each side's contour pixels (in the order of [`DIRECTIONS`]), pixels; `None`
/// for a side with fewer than [`MIN_SIDE`] pixels with an inset.
pub type SideMeans = [Option<f64>; 4];

/// The side means of a frame's physical-edge pixels' insets.
pub fn side_means<'a>(all: impl Iterator<Item = &'a Insets>) -> SideMeans {
    // Per side: the number of insets and their sum.
    let mut sums = [(0usize, 0usize); 4];
    for ins in all {
        for (sum, inset) in sums.iter_mut().zip(ins) {
            if let Some(s) = *inset {
                *sum = (sum.0 + 1, sum.1 + s as usize);
            }
        }
    }
    sums.map(|(n, total)| (n >= MIN_SIDE).then(|| total as f64 / n as f64))
}

/// The opposite side of each of [`DIRECTIONS`].
const OPPOSITE: [usize; 4] = [1, 0, 3, 2];

/// When opposite sides are both inset (module docs, rule 2: an eroded mask, or a depth edge the
/// sensor widened around a true mask), the smaller of their two means, pixels (the larger over
/// the two pairs); `None` otherwise.
pub fn inset_all_round(means: &SideMeans) -> Option<f64> {
    [0, 2]
        .into_iter()
        .filter_map(|i| Some(means[i]?.min(means[OPPOSITE[i]]?)))
        .filter(|&m| m >= MEAN_INSET)
        .reduce(f64::max)
}

/// Which sides of a frame are inset (module docs, rule 2).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InsetSides(pub [bool; 4]);

impl InsetSides {
    /// The inset sides judged from the side means: inset on one side and on the depth edge on
    /// the opposite one (the mask is shifted). Inset on both, or with the opposite side unseen,
    /// nothing is moved.
    pub fn of(means: &SideMeans) -> InsetSides {
        InsetSides(std::array::from_fn(|i| {
            means[i].is_some_and(|m| m >= MEAN_INSET)
                && means[OPPOSITE[i]].is_some_and(|m| m < ON_EDGE_MEAN)
        }))
    }

    /// True when some side is inset.
    pub fn any(&self) -> bool {
        self.0.iter().any(|&s| s)
    }

    /// Where contour pixel `(u, v)` with `insets` gives its boundary point: the last pixel before
    /// the depth edge (module docs, rule 3), or `None` to keep the pixel itself.
    pub fn moved(&self, u: usize, v: usize, insets: &Insets) -> Option<(usize, usize)> {
        if insets.contains(&Some(0)) {
            return None;
        }
        let (i, s) = (0..4)
            .filter(|&i| self.0[i])
            .filter_map(|i| insets[i].map(|s| (i, s)))
            .filter(|&(_, s)| s >= 1)
            .max_by_key(|&(i, s)| (s, std::cmp::Reverse(i)))?;
        let (du, dv) = DIRECTIONS[i];
        let s = s as isize;
        Some((
            (u as isize + du * s) as usize,
            (v as isize + dv * s) as usize,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::intrinsics::Intrinsics;

    /// A 40 x 30 frame: the sheet at 1000 (raw) in columns 10..30, wall at 1500 elsewhere but
    /// columns 0..4 (no measurement); the sheet's pixels (the mask) are columns `c0..c1`.
    fn frame(c0: usize, c1: usize) -> (Vec<u16>, Vec<u16>, Vec<u8>, usize, usize) {
        let (w, h) = (40, 30);
        let mut valid = vec![0u16; w * h];
        let mut z = vec![0u16; w * h];
        let mut surface = vec![0u8; (w + 2) * (h + 2)];
        for v in 0..h {
            for u in 4..w {
                valid[v * w + u] = if (10..30).contains(&u) { 1000 } else { 1500 };
                if (c0..c1).contains(&u) && (5..25).contains(&v) {
                    z[v * w + u] = 1000;
                    surface[(v + 1) * (w + 2) + u + 1] = 1;
                }
            }
        }
        (valid, z, surface, w, h)
    }

    fn context<'a>(
        f: &'a (Vec<u16>, Vec<u16>, Vec<u8>, usize, usize),
        k: &'a Intrinsics,
    ) -> ContourContext<'a> {
        ContourContext {
            valid: &f.0,
            surface: &f.2,
            z: &f.1,
            w: f.3,
            h: f.4,
            k,
            scale: 1000.0,
            jump: 0.03,
        }
    }

    #[test]
    fn insets_count_the_steps_to_the_depth_edge() {
        let k = Intrinsics {
            width: 40,
            height: 30,
            fx: 500.0,
            fy: 500.0,
            cx: 20.0,
            cy: 15.0,
        };
        let f = frame(13, 30);
        let c = context(&f, &k);
        let view = [0, 0, 40, 30];
        // Left side: the mask starts 3 pixels inside the sheet's depth edge (column 10).
        assert_eq!(insets(&c, 13, 10, view), [None, Some(3), None, None]);
        // Right side: on the depth edge.
        assert_eq!(insets(&c, 29, 10, view), [Some(0), None, None, None]);
        // Top and bottom rows: the sheet's depth goes on beyond the mask, past the reach.
        assert_eq!(insets(&c, 20, 5, view), [None, None, None, None]);
        // Something nearer where the walk ends (a finger beyond the mask): no inset.
        let mut f = f.clone();
        for v in 0..30 {
            f.0[v * 40 + 10] = 980;
        }
        let c = context(&f, &k);
        assert_eq!(insets(&c, 13, 10, view), [None; 4]);
        // A view that ends before the depth edge gives no inset.
        assert_eq!(insets(&c, 13, 10, [12, 0, 40, 30]), [None; 4]);
    }

    #[test]
    fn a_side_is_inset_when_its_mean_inset_is_and_the_opposite_side_is_on_the_edge() {
        let mut all = vec![[None, Some(2), None, None]; 8];
        all.extend(vec![[None, Some(0), None, None]; 4]);
        all.extend(vec![[Some(0), None, None, None]; 12]);
        all.extend(vec![[Some(1), None, None, None]; 4]);
        let sides = InsetSides::of(&side_means(all.iter()));
        // -u: 16 / 12 = 1.33 pixels; +u: 4 / 16 = 0.25.
        assert_eq!(sides, InsetSides([false, true, false, false]));
        assert_eq!(
            sides.moved(13, 10, &[None, Some(2), None, None]),
            Some((11, 10))
        );
        assert_eq!(sides.moved(13, 10, &[None, Some(2), Some(0), None]), None);
        assert_eq!(sides.moved(13, 10, &[Some(2), None, None, None]), None);
        // Opposite sides both inset (an eroded mask, or a widened depth edge): neither moves.
        let mut both = all.clone();
        both.extend(vec![[Some(2), None, None, None]; 30]);
        assert_eq!(
            InsetSides::of(&side_means(both.iter())),
            InsetSides([false; 4])
        );
        // -u 1.33 pixels, +u (16 x 0.25 + 30 x 2) / 46 = 1.39.
        let round = inset_all_round(&side_means(both.iter())).unwrap();
        assert!((round - 16.0 / 12.0).abs() < 1e-12, "{round}");
        assert_eq!(inset_all_round(&side_means(all.iter())), None);
        // The opposite side in between, or too small to tell: nothing moves either.
        let mut between = all.clone();
        between.extend(vec![[Some(1), None, None, None]; 8]);
        assert!(!InsetSides::of(&side_means(between.iter())).any());
        let unseen = [[None, Some(2), None, None]; 20];
        assert!(!InsetSides::of(&side_means(unseen.iter())).any());
        // Too few pixels to judge a side, or too few of them inset.
        let mut few = vec![[None, Some(2), None, None]; MIN_SIDE - 1];
        few.extend(vec![[Some(0), None, None, None]; 20]);
        assert!(!InsetSides::of(&side_means(few.iter())).any());
        let mut under = vec![[None, Some(1), None, None]; 7];
        under.extend(vec![[None, Some(0), None, None]; 3]);
        under.extend(vec![[Some(0), None, None, None]; 10]);
        assert!(!InsetSides::of(&side_means(under.iter())).any());
        under.push([None, Some(2), None, None]);
        assert!(InsetSides::of(&side_means(under.iter())).any());
    }
}
