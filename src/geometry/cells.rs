//! A uniform grid of cubic cells over 3D points, hashed: the points of a cell and its
//! neighbours in O(1), built in one pass. What the cloud rules use instead of a k-d tree when
//! they need every point binned but only a few queries (the spacing of 300k whole-scene
//! points from 2000 samples) or voxel connectivity.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};

/// A cell's integer coordinates.
pub type CellKey = [i64; 3];

/// The offsets of a cell's 27 neighbours, itself included, in (x, y, z) lexicographic order.
pub const NEIGHBOURS: [CellKey; 27] = {
    let mut out = [[0i64; 3]; 27];
    let mut k = 0;
    while k < 27 {
        out[k] = [
            (k / 9) as i64 - 1,
            ((k / 3) % 3) as i64 - 1,
            (k % 3) as i64 - 1,
        ];
        k += 1;
    }
    out
};

/// A hasher for integer keys: each written word is mixed by the SplitMix64 finaliser. The
/// standard library's SipHash protects against adversarial keys, which grid cells are not, at
/// several times the cost.
#[derive(Debug, Default, Clone, Copy)]
struct MixHasher(u64);

impl Hasher for MixHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }

    fn write_u64(&mut self, x: u64) {
        let mut z = (self.0 ^ x).wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        self.0 = z ^ (z >> 31);
    }
}

/// A cell key in a map: compared whole, hashed as one word (the three coordinates' low bits
/// packed), so that a lookup costs one mixing round instead of four.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Packed(CellKey);

impl Hash for Packed {
    fn hash<H: Hasher>(&self, state: &mut H) {
        let [x, y, z] = self.0.map(|c| c as u64);
        state.write_u64(x ^ (y << 21) ^ (z << 42));
    }
}

/// A hash map keyed by cells, with [`MixHasher`].
type CellMap<V> = HashMap<Packed, V, BuildHasherDefault<MixHasher>>;

/// The points binned into cells of edge `size`: cell ids in order of first appearance.
#[derive(Debug, Clone)]
pub struct Cells {
    /// The cell edge.
    pub size: f64,
    /// Cell id of each cell key.
    ids: CellMap<usize>,
    /// Key of each cell id.
    pub keys: Vec<CellKey>,
    /// Cell id of each point.
    pub cell_of_point: Vec<usize>,
    /// The least and greatest key coordinates per axis (`lo > hi` when there are no points).
    pub lo: CellKey,
    /// See `lo`.
    pub hi: CellKey,
    /// The points of cell `c` are `members[start[c]..start[c + 1]]`, in input order.
    start: Vec<usize>,
    members: Vec<usize>,
}

impl Cells {
    /// Bins `points` into cells of edge `size` (> 0).
    pub fn new(points: &[[f64; 3]], size: f64) -> Cells {
        let mut cells = Cells::keys_only(points, size);
        let n = cells.keys.len();
        let mut start = vec![0usize; n + 1];
        for &c in &cells.cell_of_point {
            start[c + 1] += 1;
        }
        for c in 0..n {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut members = vec![0usize; points.len()];
        for (i, &c) in cells.cell_of_point.iter().enumerate() {
            members[fill[c]] = i;
            fill[c] += 1;
        }
        cells.start = start;
        cells.members = members;
        cells
    }

    /// As [`Cells::new`] without the lists of each cell's points ([`Cells::points_in`] finds
    /// none): the cells, their keys and each point's cell.
    pub fn keys_only(points: &[[f64; 3]], size: f64) -> Cells {
        let mut ids = CellMap::with_capacity_and_hasher(points.len() / 8, Default::default());
        let mut keys = Vec::new();
        // Points that follow each other (a sensor's scan lines) mostly share a cell: the last
        // cell found is tried before the map.
        let mut last: Option<(CellKey, usize)> = None;
        let cell_of_point: Vec<usize> = points
            .iter()
            .map(|p| {
                let k = key_of(p, size);
                if let Some((lk, id)) = last {
                    if lk == k {
                        return id;
                    }
                }
                let id = *ids.entry(Packed(k)).or_insert_with(|| {
                    keys.push(k);
                    keys.len() - 1
                });
                last = Some((k, id));
                id
            })
            .collect();
        let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
        for k in &keys {
            for a in 0..3 {
                lo[a] = lo[a].min(k[a]);
                hi[a] = hi[a].max(k[a]);
            }
        }
        Cells {
            size,
            ids,
            keys,
            cell_of_point,
            lo,
            hi,
            start: Vec::new(),
            members: Vec::new(),
        }
    }

    /// The key of the cell holding `p`.
    pub fn key(&self, p: &[f64; 3]) -> CellKey {
        key_of(p, self.size)
    }

    /// The id of the cell with key `k`, if it holds points.
    pub fn id_of(&self, k: &CellKey) -> Option<usize> {
        self.ids.get(&Packed(*k)).copied()
    }

    /// The indices of the points in the cell with key `k` (empty when there is none).
    pub fn points_in(&self, k: &CellKey) -> &[usize] {
        match self.ids.get(&Packed(*k)) {
            Some(&c) if c + 1 < self.start.len() => &self.members[self.start[c]..self.start[c + 1]],
            _ => &[],
        }
    }

    /// The largest number of points in one cell.
    pub fn max_occupancy(&self) -> usize {
        self.start
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0)
    }
}

fn key_of(p: &[f64; 3], size: f64) -> CellKey {
    // `floor` by truncation (a call into libm otherwise, on the baseline x86-64 target).
    p.map(|c| {
        let t = c / size;
        let i = t as i64;
        i - ((i as f64) > t) as i64
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_point_is_found_in_its_own_cell() {
        let points: Vec<[f64; 3]> = (0..200)
            .map(|i| {
                let t = i as f64 * 0.37;
                [t.sin(), t.cos() * 0.5, -0.25 * t]
            })
            .collect();
        let cells = Cells::new(&points, 0.3);
        let mut seen = vec![0; points.len()];
        for (i, p) in points.iter().enumerate() {
            let members = cells.points_in(&cells.key(p));
            assert!(members.contains(&i));
            assert!(members.windows(2).all(|w| w[0] < w[1]));
            seen[i] += 1;
        }
        let total: usize = cells.keys.iter().map(|k| cells.points_in(k).len()).sum();
        assert_eq!(total, points.len());
        assert!(cells.points_in(&[1000, 0, 0]).is_empty());
        assert!(cells.max_occupancy() >= 1);
    }
}
