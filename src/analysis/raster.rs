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

    /// Linear indices of the foreground pixels, in raster order.
    pub fn foreground(&self) -> Vec<usize> {
        (0..self.data.len())
            .filter(|&i| self.data[i] != 0)
            .collect()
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
