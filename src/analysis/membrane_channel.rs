//! Which channel of a multi-channel file is the membrane stain: the one
//! whose pages are made of thin bright ridges.
//!
//! Measure: the Hessian of the page smoothed at the membrane scale (σ =
//! max(1 px, 0.25 µm), the width of a confocal membrane line), with
//! eigenvalues λ₋ ≤ λ₊ at each pixel. A bright ridge has a strongly
//! negative λ₋ across it and weaker positive side lobes; a step edge (the
//! rim of a cell in transmitted light), noise and smooth shading give
//! negative and positive curvature in equal measure, and dark outlines
//! more positive than negative. The score is the asymmetry
//! (N − P) / (N + P) with N = Σ max(0, −λ₋)², P = Σ max(0, λ₊)²: about
//! 0.41 for an ideal Gaussian line profile (the share of a Gaussian's
//! second derivative's energy in its central lobe, 0.704, minus the rest),
//! 0 for edges and noise, negative for dark lines. This is the ridge
//! measure of Frangi et al. (MICCAI 1998) and Lindeberg (IJCV 1998)
//! reduced to its sign balance, which needs no contrast threshold.

use super::enhance::gaussian_blur;
use crate::raster::Gray;

/// Scores closer than this make a choice worth a warning.
pub(crate) const UNCERTAIN: f64 = 0.05;

/// Membrane-likeness of a page, in [−1, 1] (see the module header).
pub(crate) fn ridge_score(page: &Gray, pixel_um: f64) -> f64 {
    let (w, h) = (page.width, page.height);
    if w < 7 || h < 7 {
        return 0.0;
    }
    let mut g = page.clone();
    gaussian_blur(&mut g, (0.25 / pixel_um).max(1.0));
    let at = |x: usize, y: usize| g.data[y * w + x] as f64;
    let (mut n, mut p) = (0.0, 0.0);
    for y in 2..h - 2 {
        for x in 2..w - 2 {
            let c = at(x, y);
            let ixx = at(x + 1, y) - 2.0 * c + at(x - 1, y);
            let iyy = at(x, y + 1) - 2.0 * c + at(x, y - 1);
            let ixy =
                (at(x + 1, y + 1) - at(x + 1, y - 1) - at(x - 1, y + 1) + at(x - 1, y - 1)) / 4.0;
            let mean = 0.5 * (ixx + iyy);
            let r = (0.25 * (ixx - iyy).powi(2) + ixy * ixy).sqrt();
            let (lo, hi) = (mean - r, mean + r);
            n += (-lo).max(0.0).powi(2);
            p += hi.max(0.0).powi(2);
        }
    }
    if n + p > 0.0 {
        (n - p) / (n + p)
    } else {
        0.0
    }
}

/// The channel with the highest score, and a warning when the runner-up is
/// within [`UNCERTAIN`].
pub(crate) fn pick(scores: &[f64]) -> (usize, Option<String>) {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    let best = order.first().copied().unwrap_or(0);
    let note = order.get(1).and_then(|&second| {
        (scores[best] - scores[second] < UNCERTAIN).then(|| {
            let list: Vec<String> = scores
                .iter()
                .enumerate()
                .map(|(c, s)| format!("c{c} {s:.3}"))
                .collect();
            format!(
                "membrane channel uncertain (ridge scores {}); took channel {best}",
                list.join(", ")
            )
        })
    });
    (best, note)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn picture(f: impl Fn(f64, f64) -> f64) -> Gray {
        let (w, h) = (80, 80);
        let mut g = Gray::zeros(w, h);
        for y in 0..h {
            for x in 0..w {
                g.data[y * w + x] = f(x as f64, y as f64) as f32;
            }
        }
        g
    }

    #[test]
    fn lines_score_high_edges_and_dark_lines_do_not() {
        // A bright ring of σ 1 px (a membrane at 0.25 µm pixels).
        let ring = picture(|x, y| {
            let d = ((x - 40.0).hypot(y - 40.0) - 20.0) / 1.0;
            100.0 + 1000.0 * (-0.5 * d * d).exp()
        });
        // A disc with a soft edge (transmitted light: a cell's rim as a step).
        let disc = picture(|x, y| {
            let d = (x - 40.0).hypot(y - 40.0) - 20.0;
            1000.0 - 300.0 / (1.0 + (-d / 1.5).exp())
        });
        // A dark ring on a bright field.
        let dark = picture(|x, y| {
            let d = (x - 40.0).hypot(y - 40.0) - 20.0;
            1000.0 - 500.0 * (-0.5 * d * d).exp()
        });
        let (r, e, k) = (
            ridge_score(&ring, 0.25),
            ridge_score(&disc, 0.25),
            ridge_score(&dark, 0.25),
        );
        // The Gaussian line's analytic asymmetry at total σ √2 px, loosely (2D, sampling).
        assert!((0.3..0.6).contains(&r), "ring {r}");
        assert!(e.abs() < 0.15, "edge {e}");
        assert!(k < -0.3, "dark ring {k}");
        assert_eq!(pick(&[e, r]), (1, None));
        let (c, note) = pick(&[0.30, 0.32]);
        assert_eq!(c, 1);
        assert!(note.unwrap().contains("uncertain"));
    }
}
