//! Focus measure for choosing the best page of a stack (`--page best`):
//! the variance of the 4-neighbour Laplacian over the page's interior
//! (Pech-Pacheco et al. 2000). Defocus widens the PSF and dims the
//! membranes, and both lower the Laplacian's variance; the measure is
//! compared between pages of one stack only, so its scale does not matter.

use crate::raster::Gray;

/// Variance of the Laplacian of `img` (0 for images smaller than 3×3).
pub(crate) fn laplacian_variance(img: &Gray) -> f64 {
    let (w, h) = (img.width, img.height);
    if w < 3 || h < 3 {
        return 0.0;
    }
    let (mut s, mut s2, mut n) = (0.0f64, 0.0f64, 0.0f64);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            let d = &img.data;
            let l = (d[i - 1] + d[i + 1] + d[i - w] + d[i + w] - 4.0 * d[i]) as f64;
            if l.is_finite() {
                s += l;
                s2 += l * l;
                n += 1.0;
            }
        }
    }
    if n == 0.0 {
        return 0.0;
    }
    let m = s / n;
    (s2 / n - m * m).max(0.0)
}

/// Index of the page with the largest focus measure (the first on ties).
#[cfg(test)]
pub(crate) fn best_page(pages: &[&Gray]) -> Option<usize> {
    let scores: Vec<f64> = pages.iter().map(|p| laplacian_variance(p)).collect();
    (0..scores.len()).reduce(|a, b| if scores[b] > scores[a] { b } else { a })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sharp_beats_blurred() {
        let mut sharp = Gray::zeros(32, 32);
        for y in 0..32 {
            sharp.data[y * 32 + 16] = 100.0;
        }
        let mut blurred = sharp.clone();
        crate::analysis::enhance::gaussian_blur(&mut blurred, 2.0);
        assert!(laplacian_variance(&sharp) > laplacian_variance(&blurred));
        assert_eq!(best_page(&[&blurred, &sharp, &blurred]), Some(1));
        assert_eq!(laplacian_variance(&Gray::zeros(2, 2)), 0.0);
    }
}
