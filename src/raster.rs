//! Plain raster types of the image side: a grayscale page in f32 and a
//! binary mask, both row-major with x = column, y = row, origin top-left.

/// A grayscale image (one page of a file), intensities as read (not rescaled).
#[derive(Debug, Clone, PartialEq)]
pub struct Gray {
    /// Width in pixels (columns).
    pub width: usize,
    /// Height in pixels (rows).
    pub height: usize,
    /// Row-major intensities, `width * height` of them.
    pub data: Vec<f32>,
}

impl Gray {
    /// A `width` × `height` image of zeros.
    pub fn zeros(width: usize, height: usize) -> Self {
        Gray {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    /// Intensity at column `x`, row `y`.
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Smallest and largest finite intensity (`None` when there is none).
    pub fn range(&self) -> Option<(f32, f32)> {
        let (lo, hi) = self
            .data
            .iter()
            .filter(|v| v.is_finite())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        (lo <= hi).then_some((lo, hi))
    }
}

/// A binary image: 1 = foreground, 0 = background.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major 0/1 values.
    pub data: Vec<u8>,
}

impl Mask {
    /// An all-background mask.
    pub(crate) fn new(width: usize, height: usize) -> Self {
        Mask {
            width,
            height,
            data: vec![0; width * height],
        }
    }

    /// Whether (x, y) is foreground; false outside the image.
    pub(crate) fn get(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && self.data[y as usize * self.width + x as usize] != 0
    }

    /// Set (x, y) (must be inside).
    #[cfg(test)]
    pub(crate) fn set(&mut self, x: usize, y: usize, on: bool) {
        self.data[y * self.width + x] = on as u8;
    }

    /// Number of foreground pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&v| v != 0).count()
    }

    /// Linear indices of the foreground pixels, in raster order. Masks are
    /// mostly background, so the scan skips 32 zero bytes at a time and
    /// picks the non-zero bytes of an 8-byte word out of a bit mask.
    pub(crate) fn foreground(&self) -> Vec<usize> {
        let mut out = Vec::new();
        let d = &self.data;
        let mut i = 0;
        while let Some(b) = d.get(i..i + 8) {
            if d.get(i..i + 32).is_some_and(all_zero) {
                i += 32;
                continue;
            }
            let mut m = nonzero_bytes(word(b));
            while m != 0 {
                out.push(i + m.trailing_zeros() as usize / 8);
                m &= m - 1;
            }
            i += 8;
        }
        out.extend((i..d.len()).filter(|&j| d[j] != 0));
        out
    }
}

/// Eight bytes as one little-endian word (byte k in bits 8k..8k+8).
#[inline]
fn word(b: &[u8]) -> u64 {
    u64::from_le_bytes(b.try_into().unwrap_or([1; 8]))
}

/// The top bit of each non-zero byte of `w`: `(b & 0x7f) + 0x7f` carries
/// into the top bit exactly when the low seven bits are not all zero, and
/// never into the next byte.
#[inline]
fn nonzero_bytes(w: u64) -> u64 {
    const LOW7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    (((w & LOW7) + LOW7) | w) & !LOW7
}

/// Whether a block of (a multiple of 8) bytes is all zero.
#[inline]
pub(crate) fn all_zero(b: &[u8]) -> bool {
    b.chunks_exact(8).fold(0, |acc, c| acc | word(c)) == 0
}

/// The 8 neighbour offsets (dx, dy), 4-neighbours first.
pub(crate) const NEIGHBOURS_8: [(i64, i64); 8] = [
    (1, 0),
    (0, 1),
    (-1, 0),
    (0, -1),
    (1, 1),
    (-1, 1),
    (-1, -1),
    (1, -1),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foreground_equals_a_plain_scan_on_random_masks() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(41);
        for _ in 0..500 {
            let (w, h) = (rng.random_range(1..90), rng.random_range(1..20));
            let p: f64 = rng.random_range(0.0..0.5);
            let mut m = Mask::new(w, h);
            for v in m.data.iter_mut() {
                // Any non-zero byte, the top-bit ones (0x80) included.
                if rng.random_bool(p) {
                    *v = [1, 0x80, 0x7f, 0xff, rng.random_range(1..=255)][rng.random_range(0..5)];
                }
            }
            let naive: Vec<usize> = (0..m.data.len()).filter(|&i| m.data[i] != 0).collect();
            assert_eq!(m.foreground(), naive);
        }
    }

    #[test]
    fn foreground_lists_every_set_pixel_in_raster_order() {
        // Odd length (a remainder after the 8-byte chunks), sparse and dense runs.
        let mut m = Mask::new(13, 7);
        for i in 0..m.data.len() {
            m.data[i] = (i % 11 == 3 || (40..52).contains(&i) || i == 90) as u8;
        }
        let naive: Vec<usize> = (0..m.data.len()).filter(|&i| m.data[i] != 0).collect();
        assert_eq!(m.foreground(), naive);
        assert_eq!(m.foreground().len(), m.count());
    }
}
