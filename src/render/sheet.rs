//! Contact sheets: a few frames of a sequence side by side in one image, for a quick look.

use image::{imageops, Rgb, RgbImage};

/// How a contact sheet is laid out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SheetOptions {
    /// Number of frames shown (default 6), evenly spaced over the sequence.
    pub frames: usize,
    /// Tiles per row (default 3).
    pub columns: usize,
    /// Tiles wider than this are scaled down to it, pixels (default 320).
    pub tile_width: u32,
    /// Space between and around tiles, pixels (default 4).
    pub gap: u32,
    /// Colour of the gaps, 8-bit RGB (default black).
    pub background: [u8; 3],
}

impl Default for SheetOptions {
    fn default() -> Self {
        SheetOptions {
            frames: 6,
            columns: 3,
            tile_width: 320,
            gap: 4,
            background: [0, 0, 0],
        }
    }
}

/// `n` positions evenly spaced over `0..len`, first and last included, no repeats (fewer when
/// `len < n`).
pub fn evenly_spaced(len: usize, n: usize) -> Vec<usize> {
    if len == 0 || n == 0 {
        return Vec::new();
    }
    if n == 1 {
        return vec![0];
    }
    let mut out: Vec<usize> = (0..n)
        .map(|i| (i as f64 * (len - 1) as f64 / (n - 1) as f64).round() as usize)
        .collect();
    out.dedup();
    out
}

/// Scales `image` down (never up) so that it is at most `max_width` pixels wide.
pub fn fit_width(image: &RgbImage, max_width: u32) -> RgbImage {
    if image.width() <= max_width.max(1) {
        return image.clone();
    }
    let w = max_width.max(1);
    let h = ((image.height() as u64 * w as u64) / image.width() as u64).max(1) as u32;
    imageops::resize(image, w, h, imageops::FilterType::Triangle)
}

/// The contact sheet of `tiles` in reading order, each scaled to `options.tile_width` at most,
/// `options.columns` per row (fewer when there are fewer tiles). The cell size is that of the
/// largest scaled tile; smaller tiles sit at their cell's top-left. An empty list gives a
/// 1 x 1 image of the background colour.
pub fn contact_sheet(tiles: &[RgbImage], options: &SheetOptions) -> RgbImage {
    if tiles.is_empty() {
        return RgbImage::from_pixel(1, 1, Rgb(options.background));
    }
    let scaled: Vec<RgbImage> = tiles
        .iter()
        .map(|t| fit_width(t, options.tile_width))
        .collect();
    let columns = options.columns.clamp(1, scaled.len());
    let rows = scaled.len().div_ceil(columns);
    let cell_w = scaled.iter().map(|t| t.width()).max().unwrap_or(0);
    let cell_h = scaled.iter().map(|t| t.height()).max().unwrap_or(0);
    let g = options.gap;
    let width = columns as u32 * (cell_w + g) + g;
    let height = rows as u32 * (cell_h + g) + g;
    let mut sheet = RgbImage::from_pixel(width, height, Rgb(options.background));
    for (i, t) in scaled.iter().enumerate() {
        let (col, row) = ((i % columns) as u32, (i / columns) as u32);
        let (x, y) = (g + col * (cell_w + g), g + row * (cell_h + g));
        imageops::replace(&mut sheet, t, x as i64, y as i64);
    }
    sheet
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spacing_and_layout() {
        assert_eq!(evenly_spaced(30, 6), [0, 6, 12, 17, 23, 29]);
        assert_eq!(evenly_spaced(3, 6), [0, 1, 2]);
        assert_eq!(evenly_spaced(5, 1), [0]);
        assert!(evenly_spaced(0, 6).is_empty());
        let tile = RgbImage::from_pixel(640, 480, Rgb([200, 0, 0]));
        let tiles = vec![tile; 5];
        let s = contact_sheet(&tiles, &SheetOptions::default());
        assert_eq!(s.dimensions(), (3 * 324 + 4, 2 * 244 + 4));
        assert_eq!(s.get_pixel(4 + 100, 4 + 100).0, [200, 0, 0]);
        assert_eq!(s.get_pixel(2 * 324 + 100, 248 + 100).0, [0, 0, 0]);
        assert_eq!(
            contact_sheet(&[], &SheetOptions::default()).dimensions(),
            (1, 1)
        );
    }
}
