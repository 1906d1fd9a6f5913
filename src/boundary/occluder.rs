//! Objects held against the sheet (a hand, a tool) inside the sheet's depth-continuous region.
//!
//! The depth-jump ratio that splits a range image into components (3 %: 3 cm at 1 m) separates
//! the sheet from the wall, but not from the fingers that hold it 1-3 cm in front: without a
//! mask, or with a rough one, the hand joins the sheet's component, its contour is taken as the
//! sheet's edge and the mesh is pulled onto it. Inside the chosen component drape therefore
//! looks for **steps**, depth discontinuities smaller than the jump ratio:
//!
//! 1. A pixel is **cut** when a pixel of the component within [`STEP_REACH`] of it (a 5x5
//!    window) is nearer by more than the step ratio of its depth ([`step_ratio`]: 0.8 %, 8 mm
//!    at 1 m, the ratio of the occlusion contours and hidden vertices, on a camera of focal
//!    length [`STEP_FOCAL`] or longer; as many pixel footprints, 4.2, on a wider one). The
//!    component without its cut pixels falls into 4-connected **parts**; the largest is the
//!    sheet's.
//! 2. Another part of at least [`MIN_OCCLUDER_PIXELS`], and at least [`MIN_THICKNESS`] times
//!    as many pixels as it has on its silhouette against the background (not the one- or
//!    two-pixel rim of an edge that curls towards the sensor; [`Step::min_thickness`] sets
//!    the factor), is an **attached occluder** when it
//!    cuts at least [`MIN_FRONT_STEPS`] pixels across a discontinuity, and [`FRONT_FACTOR`]
//!    times as many as it has pixels next to a cut pixel nearer than they are. A cut pixel is
//!    cut *by* the part of its nearest non-cut pixel within reach, and *across a
//!    discontinuity* when the surface one pixel beyond it (away from that pixel) is in the
//!    region and changes by at most half the step's depth per pixel of reach: the sheet under
//!    a finger. The steep band where a roll or fold turns from the sensor cuts pixels too, but
//!    the surface beyond keeps falling away as steeply, and the parts beyond the band lie
//!    behind it: they stay the sheet's.
//! 3. An occluder takes in the cut pixels and small parts 4-connected to it that do not continue
//!    the sheet's surface (no pixel of the largest part near them at their depth): its own
//!    flanks, cut by a nearer part of the same hand.
//!
//! The caller takes the occluders' pixels out of the sheet's region; their depths stay valid
//! measurements, so the sheet's contour next to them is classified as occlusion
//! ([`super::contour`]) and the mesh vertices behind them are hidden
//! (`cost::visibility`). Without steps, or without a part that qualifies, the region is
//! left as it was.
//!
//! Not handled: a sheet folded over itself (its front flap is in front of the rest along a
//! step, and is taken for an occluder when smaller), and an occluder whose outline on the sheet
//! has no step (pressed flat onto it). At the sensor's noise the cut is rare (a neighbour
//! nearer by 0.8 % is 5.7 sigma of a difference at 1 m, 2.8 sigma at 2 m); parts split off by
//! noise are small and have as many steps behind as in front.

use super::depth_levels::DepthLevels;
use super::runs::Runs;

/// A pixel is cut when a pixel within [`STEP_REACH`] is nearer by more than this share of its
/// depth (at least: see [`step_ratio`]).
pub const STEP_RATIO: f64 = 0.008;
/// ... and, on a camera wider than this focal length (pixels), by more than the same number of
/// pixel footprints (the depth over the focal length, `z / f`) as [`STEP_RATIO`] is at this
/// one: 4.2. A smooth surface rises by `2 tan(a)` footprints over the reach of two pixels at a
/// tilt `a` from the image plane, so the step is a slope of 64 degrees on every camera of this
/// focal length or wider. A plain ratio would cut the steep flank of a bent sheet at 56 degrees
/// on a camera of 365 px (a Kinect v2's depth camera, whose pixel is 2.7 mm wide at 1 m) and
/// take it for an object in front (measured: a 484-pixel "occluder" on frame 22 of a generated
/// `bend` at 512x424 px, 13 mm of drift). Longer focal lengths keep [`STEP_RATIO`]: the sensor's
/// noise, not the slope, bounds the step there.
pub const STEP_FOCAL: f64 = 525.0;
/// ... and by more than this many times the sensor's depth noise (its standard deviation, as
/// `super::depth_noise` measures it): the nearest of a window's 24 neighbours is about 2 sigma
/// nearer by chance, so a step of 6 sigma is rare noise (at the default 1 mm at 1 m, the 0.8 %
/// decides; at a stereo sensor's 3 mm, 18 mm).
pub const STEP_NOISE: f64 = 6.0;
/// Chebyshev radius, pixels, of the window a cut looks in.
pub const STEP_REACH: usize = 2;
/// Smallest part taken as an occluder, pixels.
pub const MIN_OCCLUDER_PIXELS: usize = 20;
/// An occluder holds at least this many pixels per pixel of its silhouette against the
/// background (its thickness there: a finger or a palm passes, the one- or two-pixel rim of an
/// edge that curls towards the sensor does not).
pub const MIN_THICKNESS: usize = 3;
/// Fewest front steps along an occluder's border.
pub const MIN_FRONT_STEPS: usize = 8;
/// An occluder is in front at least this many times as often as behind.
pub const FRONT_FACTOR: usize = 4;

/// Flags (1) of the pixels of attached occluders (module docs) in the region whose raw depths
/// are `z` (`h` x `w`, 0 outside the region: best its bounding box), or `None` when there is
/// none. `step` holds the step's share of the depth ([`step_ratio`] of the camera) and the
/// sensor's depth noise in the same raw units (0 when unknown).
pub fn attached_occluders(z: &[u16], w: usize, h: usize, step: Step) -> Option<Vec<u8>> {
    if w == 0 || h == 0 || z.len() != w * h {
        return None;
    }
    occluders_in(z, w, h, step)
}

/// What counts as a depth step (a share of the depth, and a multiple of the sensor's noise),
/// and how thick a part in front must be to be an occluder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Share of the depth ([`step_ratio`]).
    pub ratio: f64,
    /// The sensor's depth noise, raw units (0 when unknown).
    pub noise: f64,
    /// An occluder holds at least this many pixels per pixel of its silhouette against the
    /// background ([`MIN_THICKNESS`] on range images).
    pub min_thickness: usize,
    /// The depth levels' spacing ([`super::depth_levels`]; the default: plain rounding).
    pub levels: DepthLevels,
}

impl Step {
    /// The smallest step at depth `z` (raw units): [`Step::ratio`] of the depth and
    /// [`STEP_NOISE`] times the noise, the larger, plus what the depth levels' spacing adds
    /// beyond the unit's rounding (a slope seen in terraces differs by up to one level more).
    pub fn at(self, z: f64) -> f64 {
        (self.ratio * z).max(STEP_NOISE * self.noise) + self.levels.excess(z)
    }
}

/// The step's share of the depth on a camera of focal length `focal` (pixels; the smaller of
/// `fx` and `fy`): [`STEP_RATIO`], scaled up by `STEP_FOCAL / focal` on a wider camera.
pub fn step_ratio(focal: f64) -> f64 {
    if focal > 0.0 && focal.is_finite() {
        STEP_RATIO * (STEP_FOCAL / focal).max(1.0)
    } else {
        STEP_RATIO
    }
}

/// [`attached_occluders`] past the argument checks.
fn occluders_in(z: &[u16], w: usize, h: usize, step: Step) -> Option<Vec<u8>> {
    let cut = cut_pixels(z, w, h, step);
    if !cut.iter().any(|&c| c != 0) {
        return None;
    }
    let (part, sizes) = parts(z, &cut, w, h);
    let main = (0..sizes.len()).max_by_key(|&i| (sizes[i], std::cmp::Reverse(i)))?;
    if !(0..sizes.len()).any(|i| i != main && sizes[i] >= MIN_OCCLUDER_PIXELS) {
        // One part only (the cut pixels are the rings around noise spikes): nothing in front.
        return None;
    }
    let (front, behind) = step_sides(z, &cut, &part, sizes.len(), (w, h), step);
    let rims = rim_pixels(z, &part, sizes.len(), w, h);
    let occluder: Vec<bool> = (0..sizes.len())
        .map(|i| {
            i != main
                && sizes[i] >= MIN_OCCLUDER_PIXELS
                && sizes[i] >= step.min_thickness * rims[i]
                && front[i] >= MIN_FRONT_STEPS
                && front[i] >= FRONT_FACTOR * behind[i]
        })
        .collect();
    if !occluder.iter().any(|&o| o) {
        return None;
    }
    let mut flags: Vec<u8> = part
        .iter()
        .map(|&p| (p != NO_PART && occluder[p as usize]) as u8)
        .collect();
    grow_into_flanks(z, (&part, &sizes, main), &mut flags, (w, h), step);
    Some(flags)
}

/// Part label of a pixel that is in no part (outside the region, or cut).
const NO_PART: u32 = u32::MAX;

/// Step 1: 1 for the region's pixels with a pixel of the region within [`STEP_REACH`] nearer by
/// more than the step.
fn cut_pixels(z: &[u16], w: usize, h: usize, step: Step) -> Vec<u8> {
    let far: Vec<u16> = z
        .iter()
        .map(|&d| if d == 0 { u16::MAX } else { d })
        .collect();
    let nearest = window_min(&far, w, h, STEP_REACH);
    z.iter()
        .zip(&nearest)
        .map(|(&d, &n)| (d != 0 && (d - n.min(d)) as f64 > step.at(d as f64)) as u8)
        .collect()
}

/// The minimum of `values` (`h` x `w`) over the `(2r + 1)^2` window around each pixel, clipped
/// to the image: rows, then columns, each pass over plain slices so that it vectorises.
pub(crate) fn window_min(values: &[u16], w: usize, h: usize, r: usize) -> Vec<u16> {
    let mut rows = vec![u16::MAX; w * h];
    let mut padded = vec![u16::MAX; w + 2 * r];
    for v in 0..h {
        padded[r..r + w].copy_from_slice(&values[v * w..(v + 1) * w]);
        let dst = &mut rows[v * w..(v + 1) * w];
        dst.copy_from_slice(&padded[..w]);
        for shift in 1..=2 * r {
            for (m, &d) in dst.iter_mut().zip(&padded[shift..shift + w]) {
                *m = (*m).min(d);
            }
        }
    }
    let mut out = vec![u16::MAX; w * h];
    for v in 0..h {
        let dst = &mut out[v * w..(v + 1) * w];
        for y in v.saturating_sub(r)..(v + r + 1).min(h) {
            for (n, &x) in dst.iter_mut().zip(&rows[y * w..(y + 1) * w]) {
                *n = (*n).min(x);
            }
        }
    }
    out
}

/// The index of pixel `(u, v)` of a `w` x `h` image, or `None` outside it.
fn pixel_index(u: isize, v: isize, w: usize, h: usize) -> Option<usize> {
    (u >= 0 && v >= 0 && (u as usize) < w && (v as usize) < h).then(|| v as usize * w + u as usize)
}

/// The 4-connected parts of the region's pixels that are not cut: a label per pixel (the
/// part's root run, [`NO_PART`] elsewhere) and the size of each part (by label; 0 for labels
/// that are not roots).
fn parts(z: &[u16], cut: &[u8], w: usize, h: usize) -> (Vec<u32>, Vec<usize>) {
    let core: Vec<u8> = z
        .iter()
        .zip(cut)
        .map(|(&d, &c)| ((d != 0) & (c == 0)) as u8)
        .collect();
    let runs = Runs::of_byte(&core, w, h, 1);
    let mut label = vec![NO_PART; w * h];
    for (v, r, (s, e)) in runs.iter() {
        label[v * w + s..v * w + e].fill(r as u32);
    }
    (label, runs.root_sizes())
}

/// Per part, its pixels with a 4-neighbour outside the region (its silhouette against the
/// background; its border with cut pixels, the sheet's or noise spikes', does not count).
fn rim_pixels(z: &[u16], part: &[u32], count: usize, w: usize, h: usize) -> Vec<usize> {
    let mut rims = vec![0usize; count];
    for p in 0..w * h {
        if part[p] != NO_PART && neighbours(p, w, h).any(|q| z[q] == 0) {
            rims[part[p] as usize] += 1;
        }
    }
    rims
}

/// The 4-neighbours of pixel `i` in a `w` x `h` image.
fn neighbours(i: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (u, v) = (i % w, i / w);
    [
        (u > 0).then(|| i - 1),
        (u + 1 < w).then(|| i + 1),
        (v > 0).then(|| i - w),
        (v + 1 < h).then(|| i + w),
    ]
    .into_iter()
    .flatten()
}

/// Step 2: per part, the cut pixels it cuts across a discontinuity (*front*: the part's nearest
/// pixel within [`STEP_REACH`] of the cut pixel is nearer by more than [`STEP_RATIO`], and the
/// surface one pixel beyond the cut pixel, away from it, is in the region and changes by at most
/// half the step's depth per pixel), and its pixels that have a 4-neighbouring cut pixel nearer
/// by more than half the step ratio (*behind*).
fn step_sides(
    z: &[u16],
    cut: &[u8],
    part: &[u32],
    count: usize,
    (w, h): (usize, usize),
    step: Step,
) -> (Vec<usize>, Vec<usize>) {
    let (mut front, mut behind) = (vec![0usize; count], vec![0usize; count]);
    let r = STEP_REACH as isize;
    let at = |u: isize, v: isize| pixel_index(u, v, w, h);
    for q in (0..w * h).filter(|&q| cut[q] != 0) {
        let (qu, qv) = ((q % w) as isize, (q / w) as isize);
        let zq = z[q] as f64;
        // The nearest part pixel within reach.
        let mut nearest: Option<(usize, isize, isize)> = None;
        for dv in -r..=r {
            for du in -r..=r {
                let Some(n) = at(qu + du, qv + dv) else {
                    continue;
                };
                if part[n] != NO_PART && nearest.is_none_or(|(m, _, _)| z[n] < z[m]) {
                    nearest = Some((n, du, dv));
                }
            }
        }
        if let Some((n, du, dv)) = nearest {
            let rise = zq - z[n] as f64;
            let beyond = at(qu - du.signum(), qv - dv.signum()).map(|b| z[b]);
            let reach = du.abs().max(dv.abs()) as f64;
            if rise > step.at(zq) {
                if let Some(zb) = beyond.filter(|&zb| zb != 0) {
                    if 2.0 * (zb as f64 - zq).abs() * reach <= rise {
                        front[part[n] as usize] += 1;
                    }
                }
            }
        }
        for p in neighbours(q, w, h) {
            if part[p] != NO_PART && z[p] as f64 - zq > 0.5 * step.at(z[p] as f64) {
                behind[part[p] as usize] += 1;
            }
        }
    }
    (front, behind)
}

/// Step 3: the occluders (`flags`) take in, 4-connected to them, the cut pixels and the parts
/// smaller than [`MIN_OCCLUDER_PIXELS`] that do not continue the sheet: no pixel of the main
/// part within [`STEP_REACH`] + 1 of them has a depth within the step ratio of theirs (the sheet
/// under a finger's edge is cut too, but its own surface is next to it; a finger's flank, cut by
/// a nearer finger or the palm, has only the sheet's farther surface around it).
fn grow_into_flanks(
    z: &[u16],
    (part, sizes, main): (&[u32], &[usize], usize),
    flags: &mut [u8],
    (w, h): (usize, usize),
    step: Step,
) {
    let r = STEP_REACH as isize + 1;
    let continues_sheet = |j: usize| {
        let (u, v) = ((j % w) as isize, (j / w) as isize);
        let zj = z[j] as f64;
        (-r..=r).any(|dv| {
            (-r..=r).any(|du| {
                pixel_index(u + du, v + dv, w, h).is_some_and(|m| {
                    part[m] == main as u32 && (z[m] as f64 - zj).abs() <= step.at(zj)
                })
            })
        })
    };
    let takeable = |j: usize| {
        z[j] != 0
            && match part[j] {
                NO_PART => true,
                p => p as usize != main && sizes[p as usize] < MIN_OCCLUDER_PIXELS,
            }
    };
    let mut stack: Vec<usize> = (0..w * h).filter(|&i| flags[i] != 0).collect();
    while let Some(i) = stack.pop() {
        for j in neighbours(i, w, h) {
            if flags[j] == 0 && takeable(j) && !continues_sheet(j) {
                flags[j] = 1;
                stack.push(j);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 80;
    const H: usize = 60;

    /// The step of a 525 px camera at a sensor noise of `noise` raw units.
    fn step(noise: f64) -> Step {
        Step {
            ratio: STEP_RATIO,
            noise,
            min_thickness: MIN_THICKNESS,
            levels: DepthLevels::default(),
        }
    }

    /// A sheet at 1 m (1 mm per pixel across, a gentle slope down the rows) with `extra` drawn
    /// over it: `(u, v)` -> a raw depth replacing the sheet's, or 0 for none.
    fn image(extra: impl Fn(usize, usize) -> u16) -> Vec<u16> {
        let mut z = vec![0u16; W * H];
        for v in 5..H - 5 {
            for u in 5..W - 5 {
                let sheet = 1000 + (v as u16) / 4;
                let e = extra(u, v);
                z[v * W + u] = if e != 0 { e } else { sheet };
            }
        }
        z
    }

    #[test]
    fn a_finger_in_front_is_an_occluder_and_the_sheet_is_not() {
        // A finger 20 mm in front across the sheet's corner, running out of the region.
        let finger = |u: usize, v: usize| {
            if (20..26).contains(&v) && u < 30 {
                985
            } else {
                0
            }
        };
        let z = image(finger);
        let flags = attached_occluders(&z, W, H, step(1.0)).expect("the finger is found");
        for v in 0..H {
            for u in 0..W {
                let on_finger = z[v * W + u] != 0 && finger(u, v) != 0;
                assert_eq!(flags[v * W + u] != 0, on_finger, "pixel ({u}, {v})");
            }
        }
        // The plain sheet, with a noise spike and a shallow bump: nothing.
        let plain = image(|u, v| match (u, v) {
            (40, 30) => 980,
            (50..=52, 40..=42) => 1007,
            _ => 0,
        });
        assert_eq!(attached_occluders(&plain, W, H, step(1.0)), None);
        // At a noise of 4 mm the 20 mm step is within 6 sigma: not a step.
        assert_eq!(attached_occluders(&z, W, H, step(4.0)), None);
    }

    #[test]
    fn a_steep_band_leaves_the_part_beyond_it_to_the_sheet() {
        // From column 40 on the sheet falls away steeply (a roll turning from the sensor: 12 mm
        // per pixel for five columns), then goes on flat, behind.
        let z = image(|u, _| match u {
            40..=44 => 1000 + 12 * (u as u16 - 39),
            45.. => 1060,
            _ => 0,
        });
        assert_eq!(attached_occluders(&z, W, H, step(1.0)), None);
        // The same band rising towards the sensor ends on a ledge in front: a step, but the
        // surface beyond each cut pixel falls as steeply as the step, so it is not an occluder.
        let ledge = image(|u, _| match u {
            40..=44 => 1000 - 12 * (u as u16 - 39),
            45.. => 940,
            _ => 0,
        });
        assert_eq!(attached_occluders(&ledge, W, H, step(1.0)), None);
    }

    #[test]
    fn the_step_is_as_many_footprints_on_a_wider_camera() {
        // 8 mm at 1 m on a 525 px camera and longer ones; on a 365 px one (2.74 mm per pixel at
        // 1 m) the same 4.2 footprints, 11.5 mm.
        assert_eq!(step_ratio(525.0), STEP_RATIO);
        assert_eq!(step_ratio(1050.0), STEP_RATIO);
        assert!((step_ratio(365.0) * 1000.0 - 11.507).abs() < 1e-3);
        assert!((step_ratio(365.0) * 365.0 - 4.2).abs() < 1e-12);
        assert_eq!(step_ratio(0.0), STEP_RATIO);
        assert_eq!(step_ratio(f64::NAN), STEP_RATIO);
        // The noise bound still applies: 6 sigma of 3 mm is 18 mm.
        let stereo = Step {
            ratio: step_ratio(365.0),
            noise: 3.0,
            min_thickness: MIN_THICKNESS,
            levels: DepthLevels::default(),
        };
        assert_eq!(stereo.at(1000.0), 18.0);
        // A structured-light sensor's levels 2.9 mm apart at 1 m add 1.9 mm beyond rounding.
        let kinect = Step {
            levels: DepthLevels {
                per_square_depth: 2.9e-6,
                median_depth: 1000.0,
                unit: 1.0,
            },
            ..step(1.0)
        };
        assert!((kinect.at(1000.0) - 9.9).abs() < 1e-9);
    }

    #[test]
    fn an_occluder_takes_in_its_own_flanks() {
        // A palm 40 mm in front and a finger 20 mm in front joined to it: the finger's pixels
        // next to the palm are cut (the palm is nearer), and go with the hand.
        let hand = |u: usize, v: usize| match (u, v) {
            (5..=14, 15..=30) => 960,
            (15..=35, 20..=25) => 985,
            _ => 0,
        };
        let z = image(hand);
        let flags = attached_occluders(&z, W, H, step(1.0)).expect("the hand is found");
        let taken = (0..W * H).filter(|&i| flags[i] != 0).count();
        let drawn = (0..W * H).filter(|&i| hand(i % W, i / W) != 0).count();
        assert_eq!(taken, drawn);
    }
}
