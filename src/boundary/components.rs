//! Steps 1 to 3 of a range image's rules ([`super::range`]): the candidate pixels and their
//! depths, their depth-continuous components, the component taken as the sheet by the rules
//! of [`super::region`], and that component without the objects held against it
//! ([`super::occluder`]). Components are horizontal runs of pixels joined across rows
//! ([`super::runs`]).

use super::occluder;
use super::region::{choose, Candidate, Region};
use super::runs::{skip, Runs};
use crate::io::depth::DepthImage;
use crate::io::sequence::ReadOptions;

/// Step 1: the valid raw depths (in the depth range and the region of interest; 0 = not valid)
/// and the candidates' (valid and inside the mask, when one is given; 0 = not a candidate),
/// both `h` x `w`. Mask pixels beyond the mask's length count as outside it.
pub(super) fn candidate_depths(
    depth: &DepthImage,
    mask: Option<&[u8]>,
    opts: &ReadOptions,
) -> (Vec<u16>, Vec<u16>) {
    let (w, h) = (depth.width, depth.height);
    let (min_raw, max_raw) = (min_raw_depth(opts), max_raw_depth(opts));
    let [x0, y0, x1, y1] = opts.roi.unwrap_or([0, 0, w, h]);
    let mut valid = vec![0u16; w * h];
    for (v, dst) in valid.chunks_exact_mut(w).enumerate() {
        if v < y0 || v >= y1 {
            continue;
        }
        let src = depth.data.get(v * w..).unwrap_or(&[]);
        let src = &src[..src.len().min(w)];
        // Only the columns of the region of interest (a branch-free loop that vectorises).
        let (a, b) = (x0.min(src.len()), x1.min(src.len()));
        for (d, &s) in dst[a..b.max(a)].iter_mut().zip(&src[a..b.max(a)]) {
            *d = s & (((s >= min_raw) & (s <= max_raw)) as u16).wrapping_neg();
        }
    }
    let mut z = valid.clone();
    if let Some(m) = mask {
        // Branch-free (the loop vectorises): a zero mask byte clears all 16 bits.
        for (d, &mv) in z.iter_mut().zip(m) {
            *d &= ((mv != 0) as u16).wrapping_neg();
        }
        let covered = m.len().min(z.len());
        z[covered..].fill(0);
    }
    (valid, z)
}

/// Step 2: the 4-connected components of the candidates `z` (`h` x `w` raw depths, 0 = none) in
/// which neighbours are joined when their depths are continuous (`jump` is the depth-jump ratio),
/// as horizontal runs joined across rows.
pub(super) fn depth_components(z: &[u16], w: usize, h: usize, jump: f32) -> Runs {
    let cont = |a: u16, b: u16| (a.abs_diff(b) as f32) <= jump * a.min(b) as f32;
    let mut code = vec![0u8; w];
    Runs::build(
        h,
        |v, spans| {
            run_codes(&z[v * w..(v + 1) * w], &mut code, jump);
            let mut u = skip(&code, 0, 0);
            while u < w {
                let start = u;
                u = skip(&code, u + 1, 2);
                spans.push((start as u32, u as u32));
                u = skip(&code, u, 0);
            }
        },
        |v, x0, x1| {
            let (above, row) = (&z[(v - 1) * w..v * w], &z[v * w..(v + 1) * w]);
            above[x0..x1]
                .iter()
                .zip(&row[x0..x1])
                .any(|(&a, &b)| cont(a, b))
        },
    )
}

/// The smallest raw depth value within `min_depth` (1: 0 is no measurement).
fn min_raw_depth(opts: &ReadOptions) -> u16 {
    let Some(m) = opts.min_depth else {
        return 1;
    };
    let r = (m * opts.depth_scale).ceil();
    if r >= u16::MAX as f64 {
        u16::MAX
    } else {
        (r as u16).max(1)
    }
}

/// Step 3: the component taken as the sheet (a root run of `runs`) by the rules of
/// [`crate::boundary::region`], and its description (without contour counts). `z` holds the
/// candidates' raw depths, `valid` every valid pixel's (mask not applied), both `h` x `w`.
pub(super) fn choose_component(
    z: &[u16],
    valid: &[u16],
    w: usize,
    h: usize,
    runs: &Runs,
    sizes: &[usize],
    opts: &ReadOptions,
) -> (usize, Option<Region>) {
    let label = component_labels(runs, w, h);
    let (front, back) = jump_sides(valid, &label, w, h, opts.jump_ratio as f32, sizes.len());
    let border = border_counts(&label, w, h, sizes.len());
    let roots: Vec<usize> = (0..sizes.len()).filter(|&r| sizes[r] > 0).collect();
    let rim = (2 * (w + h)) as f64;
    let (area, offset) = areas_and_offsets(z, w, h, runs, sizes);
    let cands: Vec<Candidate> = roots
        .iter()
        .map(|&r| Candidate {
            size: sizes[r],
            area: area[r],
            offset: offset[r],
            front: front[r],
            back: back[r],
            border: border[r] as f64 / rim,
        })
        .collect();
    let Some((ci, runner)) = choose(&cands) else {
        return (0, None);
    };
    let root = roots[ci];
    let distance = median_depth(z, w, runs, root, sizes[root])
        .map_or(f64::NAN, |d| d as f64 / opts.depth_scale);
    let total: usize = sizes.iter().sum();
    let region = Region::of_choice(&cands, (ci, runner), distance, w * h, total);
    (root, Some(region))
}

/// Step 3b: the component `chosen` of `runs` without the objects held against it
/// ([`occluder`]; `z` holds the candidates' raw depths, `step` the camera's step ratio and the
/// sensor's noise in raw units): the runs of what is left, the root of
/// its largest component, and the number of occluder pixels taken out. Unchanged (0) when there
/// is no such object.
pub(super) fn without_attached_occluders(
    z: &[u16],
    w: usize,
    h: usize,
    (runs, chosen): (Runs, usize),
    jump: f32,
    step: occluder::Step,
) -> (Runs, usize, usize) {
    // The component's bounding box, as its own image.
    let spans = || runs.iter().filter(|&(_, r, _)| r == chosen);
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (v, _, (s, e)) in spans() {
        (x0, y0, x1, y1) = (x0.min(s), y0.min(v), x1.max(e), y1.max(v + 1));
    }
    if x0 >= x1 || y0 >= y1 {
        return (runs, chosen, 0);
    }
    let bw = x1 - x0;
    let mut crop = vec![0u16; bw * (y1 - y0)];
    for (v, _, (s, e)) in spans() {
        let row = (v - y0) * bw;
        crop[row + s - x0..row + e - x0].copy_from_slice(&z[v * w + s..v * w + e]);
    }
    let Some(flags) = occluder::attached_occluders(&crop, bw, y1 - y0, step) else {
        return (runs, chosen, 0);
    };
    let mut region = vec![0u16; w * h];
    let mut removed = 0;
    for (v, (c, f)) in crop
        .chunks_exact(bw)
        .zip(flags.chunks_exact(bw))
        .enumerate()
    {
        let dst = &mut region[(y0 + v) * w + x0..(y0 + v) * w + x1];
        for ((d, &c), &f) in dst.iter_mut().zip(c).zip(f) {
            *d = if f != 0 { 0 } else { c };
            removed += (f != 0 && c != 0) as usize;
        }
    }
    let rest = depth_components(&region, w, h, jump);
    let sizes = rest.root_sizes();
    let root = (0..sizes.len()).max_by_key(|&r| (sizes[r], std::cmp::Reverse(r)));
    (rest, root.unwrap_or(0), removed)
}

/// Per root run (`sizes` its pixels), its component's projected area in units of the raw
/// depth squared times a pixel's solid angle (the sum of `z^2` over its pixels), and how far
/// its mean pixel lies from the image's centre, over the image's width.
fn areas_and_offsets(
    z: &[u16],
    w: usize,
    h: usize,
    runs: &Runs,
    sizes: &[usize],
) -> (Vec<f64>, Vec<f64>) {
    let mut area = vec![0.0; sizes.len()];
    let mut sum = vec![[0.0f64; 2]; sizes.len()];
    for (v, r, (s, e)) in runs.iter() {
        let row = &z[v * w + s..v * w + e];
        area[r] += row.iter().map(|&d| (d as f64) * (d as f64)).sum::<f64>();
        let n = (e - s) as f64;
        sum[r][0] += n * (s + e - 1) as f64 / 2.0;
        sum[r][1] += n * v as f64;
    }
    let offset = sum
        .iter()
        .zip(sizes)
        .map(|(c, &n)| {
            let n = n.max(1) as f64;
            let (du, dv) = (
                c[0] / n - (w as f64 - 1.0) / 2.0,
                c[1] / n - (h as f64 - 1.0) / 2.0,
            );
            du.hypot(dv) / w as f64
        })
        .collect();
    (area, offset)
}

/// Label of a pixel outside every component in [`component_labels`].
const NO_COMPONENT: u32 = u32::MAX;

/// Per pixel (`h` x `w`), the root run of its component, or [`NO_COMPONENT`].
fn component_labels(runs: &Runs, w: usize, h: usize) -> Vec<u32> {
    let mut label = vec![NO_COMPONENT; w * h];
    for (v, r, (s, e)) in runs.iter() {
        label[v * w + s..v * w + e].fill(r as u32);
    }
    label
}

/// Per root run (`roots` entries), the contour steps where its component is the nearer side of
/// a depth jump and those where it is the farther side. A step is a pair of 4-neighbours, both
/// valid, whose depths are not continuous (`jump` ratio). The jumps of a row are flagged first
/// by a branch-free loop over plain slices (it vectorises); only the rare flagged pairs are
/// then looked up.
fn jump_sides(
    valid: &[u16],
    label: &[u32],
    w: usize,
    h: usize,
    jump: f32,
    roots: usize,
) -> (Vec<usize>, Vec<usize>) {
    let (mut front, mut back) = (vec![0usize; roots], vec![0usize; roots]);
    let mut count = |i: usize, j: usize| {
        let (near, far) = if valid[i] < valid[j] { (i, j) } else { (j, i) };
        if label[near] != NO_COMPONENT {
            front[label[near] as usize] += 1;
        }
        if label[far] != NO_COMPONENT {
            back[label[far] as usize] += 1;
        }
    };
    let mut flags = vec![0u8; w];
    for v in 0..h {
        let row = &valid[v * w..(v + 1) * w];
        if w > 1 {
            jump_flags(&row[..w - 1], &row[1..], &mut flags[..w - 1], jump);
            for u in flagged(&flags[..w - 1]) {
                count(v * w + u, v * w + u + 1);
            }
        }
        if v + 1 < h {
            let below = &valid[(v + 1) * w..(v + 2) * w];
            jump_flags(row, below, &mut flags, jump);
            for u in flagged(&flags) {
                count(v * w + u, (v + 1) * w + u);
            }
        }
    }
    (front, back)
}

/// `flags[u]` = 1 when `a[u]` and `b[u]` are both valid (non-zero) and their depths jump:
/// `|a - b| > jump * min(a, b)`.
fn jump_flags(a: &[u16], b: &[u16], flags: &mut [u8], jump: f32) {
    for ((f, &x), &y) in flags.iter_mut().zip(a).zip(b) {
        let continuous = (x.abs_diff(y) as f32) <= jump * x.min(y) as f32;
        *f = ((x != 0) & (y != 0) & !continuous) as u8;
    }
}

/// Indices of the non-zero bytes of `flags`, skipping zeros 8 at a time.
fn flagged(flags: &[u8]) -> impl Iterator<Item = usize> + '_ {
    let mut u = 0;
    std::iter::from_fn(move || {
        u = skip(flags, u, 0);
        (u < flags.len()).then(|| {
            u += 1;
            u - 1
        })
    })
}

/// Per root run (`roots` entries), the number of its pixels on the image's border (each border
/// pixel counted once).
fn border_counts(label: &[u32], w: usize, h: usize, roots: usize) -> Vec<usize> {
    let mut border = vec![0usize; roots];
    let mut add = |i: usize| {
        if label[i] != NO_COMPONENT {
            border[label[i] as usize] += 1;
        }
    };
    for v in 0..h {
        if v == 0 || v + 1 == h {
            (v * w..(v + 1) * w).for_each(&mut add);
        } else {
            add(v * w);
            if w > 1 {
                add(v * w + w - 1);
            }
        }
    }
    border
}

/// The largest raw depth value within `max_depth`.
fn max_raw_depth(opts: &ReadOptions) -> u16 {
    let Some(m) = opts.max_depth else {
        return u16::MAX;
    };
    let r = (m * opts.depth_scale).floor();
    if r >= u16::MAX as f64 {
        u16::MAX
    } else if r >= 0.0 {
        r as u16
    } else {
        0
    }
}

/// Run codes of one row of candidate depths: `code[u]` = 0 when pixel u is not a candidate, 1
/// when it starts a run, 2 when it continues the run of its left neighbour (depths continuous).
/// A separate function over plain slices, so that the loop vectorises.
fn run_codes(row: &[u16], code: &mut [u8], jump: f32) {
    if let (Some(c), Some(&d)) = (code.first_mut(), row.first()) {
        *c = (d != 0) as u8;
    }
    for ((c, &a), &b) in code.iter_mut().skip(1).zip(row).zip(row.iter().skip(1)) {
        let continuous = (a.abs_diff(b) as f32) <= jump * a.min(b) as f32;
        *c = (b != 0) as u8 * (1 + continuous as u8);
    }
}

/// Exact median raw depth of the component of root run `root` (`size` pixels): a histogram of
/// the high byte, then one of the low byte inside the median's bucket.
fn median_depth(z: &[u16], w: usize, runs: &Runs, root: usize, size: usize) -> Option<u16> {
    let spans = || runs.iter().filter(move |&(_, r, _)| r == root);
    let mut lanes = [[0u32; 256]; 4];
    for (v, _, (s, e)) in spans() {
        count_bytes(&z[v * w + s..v * w + e], &mut lanes, |d| {
            Some((d >> 8) as u8)
        });
    }
    let (bucket, below) = rank_bucket(&lanes, size / 2)?;
    let mut lanes = [[0u32; 256]; 4];
    for (v, _, (s, e)) in spans() {
        let in_bucket = |d: u16| (d >> 8 == bucket as u16).then_some(d as u8);
        count_bytes(&z[v * w + s..v * w + e], &mut lanes, in_bucket);
    }
    let (low, _) = rank_bucket(&lanes, size / 2 - below)?;
    Some(((bucket as u16) << 8) | low as u16)
}

/// Adds `key(d)` of every value to four interleaved byte histograms (so that runs of equal
/// values do not serialise the counting); values whose key is `None` are skipped.
fn count_bytes(values: &[u16], lanes: &mut [[u32; 256]; 4], key: impl Fn(u16) -> Option<u8>) {
    let [l0, l1, l2, l3] = lanes;
    let mut chunks = values.chunks_exact(4);
    for c in &mut chunks {
        for (lane, &d) in [&mut *l0, &mut *l1, &mut *l2, &mut *l3].into_iter().zip(c) {
            if let Some(b) = key(d) {
                lane[b as usize] += 1;
            }
        }
    }
    for &d in chunks.remainder() {
        if let Some(b) = key(d) {
            l0[b as usize] += 1;
        }
    }
}

/// The bin holding the value of rank `rank` (from 0) in the summed histograms, and the count
/// of values in the bins before it.
fn rank_bucket(lanes: &[[u32; 256]; 4], rank: usize) -> Option<(u8, usize)> {
    let mut seen = 0usize;
    for b in 0..256 {
        let c: usize = lanes.iter().map(|l| l[b] as usize).sum();
        if seen + c > rank {
            return Some((b as u8, seen));
        }
        seen += c;
    }
    None
}
