//! Horizontal runs of pixels joined into 4-connected components: the labelling the range-image
//! rules share (depth-continuous components, the region outside the sheet, the parts of the
//! sheet's region around an object held against it).

/// Horizontal runs of pixels, row by row, joined into 4-connected components by a union-find
/// over runs. A run's parent always has a smaller index, so one ordered pass flattens the forest.
pub(crate) struct Runs {
    /// Columns `[start, end)` of each run; rows in order.
    span: Vec<(u32, u32)>,
    /// Row of each run.
    row: Vec<u32>,
    /// Root run of each run's component (after `build`).
    parent: Vec<u32>,
}

impl Runs {
    /// `row_runs(v, spans)` appends the runs of row `v` (ascending, disjoint); `joined(v, x0, x1)`
    /// says whether rows `v - 1` and `v` connect somewhere in columns `[x0, x1)`, where a run of
    /// each row overlaps.
    #[inline]
    pub(crate) fn build(
        rows: usize,
        mut row_runs: impl FnMut(usize, &mut Vec<(u32, u32)>),
        joined: impl Fn(usize, usize, usize) -> bool,
    ) -> Runs {
        let mut runs = Runs {
            span: Vec::new(),
            row: Vec::new(),
            parent: Vec::new(),
        };
        let mut previous = 0..0;
        for v in 0..rows {
            let first = runs.span.len();
            row_runs(v, &mut runs.span);
            let current = first..runs.span.len();
            runs.row.resize(current.end, v as u32);
            runs.parent.extend(current.clone().map(|i| i as u32));
            let (mut i, mut j) = (previous.start, current.start);
            while i < previous.end && j < current.end {
                let ((sa, ea), (sb, eb)) = (runs.span[i], runs.span[j]);
                let (x0, x1) = (sa.max(sb), ea.min(eb));
                if x0 < x1 && joined(v, x0 as usize, x1 as usize) {
                    runs.union(i as u32, j as u32);
                }
                if ea <= eb {
                    i += 1;
                } else {
                    j += 1;
                }
            }
            previous = current;
        }
        for i in 0..runs.parent.len() {
            runs.parent[i] = runs.parent[runs.parent[i] as usize];
        }
        runs
    }

    /// The 4-connected components of the pixels equal to `byte` in `image`, `rows` rows of `w`
    /// bytes that are each 0 or 1.
    #[inline]
    pub(crate) fn of_byte(image: &[u8], w: usize, rows: usize, byte: u8) -> Runs {
        let other = 1 - byte;
        Runs::build(
            rows,
            |v, spans| {
                let row = &image[v * w..(v + 1) * w];
                let mut u = skip(row, 0, other);
                while u < w {
                    let start = u;
                    u = skip(row, u, byte);
                    spans.push((start as u32, u as u32));
                    u = skip(row, u, other);
                }
            },
            |_, _, _| true,
        )
    }

    fn find(&mut self, mut a: u32) -> u32 {
        while self.parent[a as usize] != a {
            let grand = self.parent[self.parent[a as usize] as usize];
            self.parent[a as usize] = grand;
            a = grand;
        }
        a
    }

    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        self.parent[ra.max(rb) as usize] = ra.min(rb);
    }

    /// `(row, root, (start, end))` of every run, columns as `usize`.
    pub(crate) fn iter(&self) -> impl Iterator<Item = (usize, usize, (usize, usize))> + '_ {
        let rows = self.row.iter().zip(&self.parent).zip(&self.span);
        rows.map(|((&v, &r), &(s, e))| (v as usize, r as usize, (s as usize, e as usize)))
    }

    /// Pixels per root run (0 for runs that are not roots).
    pub(crate) fn root_sizes(&self) -> Vec<usize> {
        let mut sizes = vec![0usize; self.span.len()];
        for (_, r, (s, e)) in self.iter() {
            sizes[r] += e - s;
        }
        sizes
    }
}

/// First index from `u` on where `buf` differs from `byte` (or `buf.len()`), 8 bytes at a time.
pub(crate) fn skip(buf: &[u8], mut u: usize, byte: u8) -> usize {
    let word = u64::from_ne_bytes([byte; 8]);
    while let Some(chunk) = buf.get(u..u + 8) {
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(chunk);
        if u64::from_ne_bytes(bytes) != word {
            break;
        }
        u += 8;
    }
    while buf.get(u) == Some(&byte) {
        u += 1;
    }
    u
}
