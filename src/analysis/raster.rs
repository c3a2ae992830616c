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
    pub fn new(width: usize, height: usize) -> Self {
        Mask {
            width,
            height,
            data: vec![0; width * height],
        }
    }

    /// Whether (x, y) is foreground; false outside the image.
    pub fn get(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && self.data[y as usize * self.width + x as usize] != 0
    }

    /// Set (x, y) (must be inside).
    pub fn set(&mut self, x: usize, y: usize, on: bool) {
        self.data[y * self.width + x] = on as u8;
    }

    /// Number of foreground pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&v| v != 0).count()
    }

    /// Linear indices of the foreground pixels, in raster order. Masks are
    /// mostly background, so the scan skips eight zero bytes at a time.
    pub fn foreground(&self) -> Vec<usize> {
        let mut out = Vec::new();
        let mut chunks = self.data.chunks_exact(8);
        for (c, chunk) in chunks.by_ref().enumerate() {
            let word = u64::from_ne_bytes(chunk.try_into().unwrap_or([0; 8]));
            if word == 0 {
                continue;
            }
            out.extend((0..8).filter(|&k| chunk[k] != 0).map(|k| c * 8 + k));
        }
        let base = self.data.len() - chunks.remainder().len();
        out.extend((base..self.data.len()).filter(|&i| self.data[i] != 0));
        out
    }
}

/// The 8 neighbour offsets (dx, dy), 4-neighbours first.
pub const NEIGHBOURS_8: [(i64, i64); 8] = [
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
