//! Natural ordering of file names, so that `frame2.png` comes before `frame10.png`.
//!
//! Names are compared as runs of digits and runs of other characters. Digit runs compare by
//! numeric value (of any length, no overflow); other runs compare character by character,
//! ignoring ASCII case first. Names that are equal under these rules (`frame01` and `frame1`,
//! `A` and `a`) are ordered by plain string comparison, so the order is total and sorting is
//! deterministic.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

/// Compares two strings in natural order (see the module docs).
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    natural_cmp_loose(a, b).then_with(|| a.cmp(b))
}

/// Sorts paths in natural order of their file names (the full path breaks ties).
pub fn sort_paths(paths: &mut [PathBuf]) {
    paths.sort_by(|a, b| {
        natural_cmp(&file_name(a), &file_name(b)).then_with(|| a.as_os_str().cmp(b.as_os_str()))
    });
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Natural comparison without the final tie-break.
fn natural_cmp_loose(a: &str, b: &str) -> Ordering {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if a[i].is_ascii_digit() && b[j].is_ascii_digit() {
            let (ei, ej) = (digit_end(a, i), digit_end(b, j));
            let ord = compare_digits(&a[i..ei], &b[j..ej]);
            if ord != Ordering::Equal {
                return ord;
            }
            i = ei;
            j = ej;
        } else {
            let ord = a[i].to_ascii_lowercase().cmp(&b[j].to_ascii_lowercase());
            if ord != Ordering::Equal {
                return ord;
            }
            i += 1;
            j += 1;
        }
    }
    (a.len() - i).cmp(&(b.len() - j))
}

fn digit_end(s: &[u8], start: usize) -> usize {
    s[start..]
        .iter()
        .position(|c| !c.is_ascii_digit())
        .map_or(s.len(), |p| start + p)
}

/// Compares two runs of ASCII digits by value.
fn compare_digits(a: &[u8], b: &[u8]) -> Ordering {
    let strip = |s: &[u8]| -> usize { s.iter().take_while(|&&c| c == b'0').count() };
    let (a, b) = (&a[strip(a)..], &b[strip(b)..]);
    a.len().cmp(&b.len()).then_with(|| a.cmp(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_compare_by_value() {
        assert_eq!(natural_cmp("frame2", "frame10"), Ordering::Less);
        assert_eq!(natural_cmp("frame10", "frame2"), Ordering::Greater);
        assert_eq!(natural_cmp("f9.png", "f10.png"), Ordering::Less);
        assert_eq!(natural_cmp("a", "a"), Ordering::Equal);
        assert_eq!(natural_cmp("a1b2", "a1b10"), Ordering::Less);
        let huge = "x123456789012345678901234567890";
        assert_eq!(natural_cmp(huge, "x99"), Ordering::Greater);
    }

    #[test]
    fn ties_are_broken_deterministically() {
        assert_eq!(natural_cmp("frame01", "frame1"), Ordering::Less);
        assert_eq!(natural_cmp("frame1", "frame01"), Ordering::Greater);
        assert_ne!(natural_cmp("A", "a"), Ordering::Equal);
        assert_eq!(natural_cmp("abc", "ABD"), Ordering::Less);
        assert_eq!(natural_cmp("frame", "frame1"), Ordering::Less);
        assert_eq!(natural_cmp("", "0"), Ordering::Less);
    }

    #[test]
    fn sorts_paths_by_file_name() {
        let mut v: Vec<PathBuf> = [
            "d/frame10.png",
            "d/frame2.png",
            "d/frame1.png",
            "d/frame002.png",
        ]
        .iter()
        .map(PathBuf::from)
        .collect();
        sort_paths(&mut v);
        let names: Vec<_> = v.iter().map(|p| file_name(p)).collect();
        assert_eq!(
            names,
            ["frame1.png", "frame002.png", "frame2.png", "frame10.png"]
        );
    }

    #[test]
    fn non_ascii_does_not_panic() {
        assert_ne!(natural_cmp("é1", "é2"), Ordering::Greater);
        assert_eq!(natural_cmp("日本2", "日本10"), Ordering::Less);
    }
}
