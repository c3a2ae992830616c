//! One top-view image from a field of cells, with the side-view
//! renderer's optics and detector (`render::optics`, `render::camera`):
//! every membrane a line splatted with the Gaussian PSF (σ² = σ_psf² +
//! w_line²/12 + p²/12), its peak `membrane_photons` × the cell's
//! brightness, so a shared contact (both outlines drawn) is one line twice
//! as bright; each cell's inside glow (`cells`) filled on the pixel centres
//! inside its outline and blurred by the PSF; debris as blobs; then
//! background, Poisson and read noise and quantisation by the camera.
//! One page (the section at the cover slip). Noise draws come from one
//! `ChaCha8Rng` seeded with the job's seed: the same job gives the same bytes.

use super::field::TopViewScene;
use super::geometry::scan_fill;
use crate::analysis::enhance::gaussian_blur;
use crate::error::Result;
use crate::raster::Gray;
use crate::render::camera::Camera;
use crate::render::optics::{Blob, Canvas, Optics};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Everything one top-view image is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct TopViewJob {
    /// The cells.
    pub scene: TopViewScene,
    /// Debris blobs (image µm).
    pub(crate) debris: Vec<Blob>,
    /// Optics.
    pub optics: Optics,
    /// Detector.
    pub camera: Camera,
    /// Seed of the noise.
    pub(crate) seed: u64,
}

impl TopViewJob {
    /// The expected signal photons per pixel (no background).
    pub(crate) fn expected_signal(&self) -> Canvas {
        let cam = &self.camera;
        let p = cam.pixel_um;
        let (w, h) = (cam.width_px, cam.height_px);
        let mut canvas = Canvas::new(w, h);
        let sigma = self.optics.sigma_px(p, 0.0);
        let density = self.optics.line_density_px(p, 0.0);
        let mut fill = Gray::zeros(w, h);
        for cell in &self.scene.cells {
            let px: Vec<[f64; 2]> = cell
                .outline_um
                .iter()
                .map(|q| [q[0] / p, q[1] / p])
                .collect();
            canvas.draw_closed(&px, sigma, density * cell.brightness);
            let photons = self.optics.membrane_photons * cell.brightness;
            for (row, c0, c1) in scan_fill(&px, w, h) {
                for col in c0..=c1 {
                    let g = cell.glow_at([col as f64 * p, row as f64 * p]);
                    fill.data[row * w + col] += (g * photons) as f32;
                }
            }
        }
        gaussian_blur(&mut fill, self.optics.psf_sigma_um / p);
        for (v, g) in canvas.data.iter_mut().zip(&fill.data) {
            *v += g;
        }
        for b in &self.debris {
            canvas.draw_blob(
                [b.centre_um[0] / p, b.centre_um[1] / p],
                b.radius_um / p,
                sigma,
                b.photons,
            );
        }
        canvas
    }

    /// Render the page (ADU, row-major).
    pub fn render(&self) -> Result<Vec<u16>> {
        self.optics.validate()?;
        self.camera.validate()?;
        let signal = self.expected_signal();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        Ok(self.camera.digitize(&signal.data, &mut rng))
    }
}
