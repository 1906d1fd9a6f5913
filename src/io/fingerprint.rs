//! Fingerprints of input files: a fast 64-bit hash of their bytes, so that `--resume` can tell
//! whether the frames already fitted are still the same files. Not cryptographic: it tells
//! accidental changes apart (another sequence, a re-exported frame), not deliberate collisions.

use crate::error::{DrapeError, Result};
use std::path::Path;

const PRIME: u64 = 0x0000_0100_0000_01b3;
const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a over 64-bit little-endian words (the tail byte by byte), with the length mixed in and
/// a final avalanche (splitmix64's finaliser).
pub fn hash_bytes(bytes: &[u8]) -> u64 {
    let mut h = OFFSET ^ (bytes.len() as u64).wrapping_mul(PRIME);
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        let x = u64::from_le_bytes(w.try_into().expect("8 bytes"));
        h = (h ^ x).wrapping_mul(PRIME);
        h ^= h >> 29;
    }
    for &b in words.remainder() {
        h = (h ^ b as u64).wrapping_mul(PRIME);
    }
    h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^ (h >> 31)
}

/// The fingerprint of a frame's files (the depth image or cloud, then the mask if any), as 16
/// hex digits. Errors name the file that cannot be read.
pub fn fingerprint_files(paths: &[&Path]) -> Result<String> {
    let mut h = OFFSET;
    for p in paths {
        let bytes = std::fs::read(p).map_err(|e| DrapeError::io(*p, e))?;
        h = (h ^ hash_bytes(&bytes)).wrapping_mul(PRIME);
    }
    Ok(format!("{h:016x}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_changed_byte_changes_the_hash() {
        let mut data: Vec<u8> = (0..10_007u32).map(|i| (i * 31 % 251) as u8).collect();
        let a = hash_bytes(&data);
        assert_eq!(a, hash_bytes(&data.clone()));
        for i in [0, 5, 4096, 10_006] {
            data[i] ^= 1;
            assert_ne!(hash_bytes(&data), a, "byte {i}");
            data[i] ^= 1;
        }
        assert_ne!(hash_bytes(&data[..10_006]), a);
        assert_ne!(hash_bytes(&[]), hash_bytes(&[0]));
    }
}
