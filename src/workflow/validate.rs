//! Validation of the image pipeline's and the batch's settings, argmin
//! style: each parameter struct checks its own values (finite, in range,
//! unit in the message) where the library takes it, so the command line and
//! library callers get the same error ([`crate::limits`]).

use crate::analysis::batch::BatchSettings;
use crate::analysis::AnalyzeSettings;
use crate::error::{Error, Result};
use crate::limits::{check_above, check_in};

/// Widest Gaussian denoise (px): membranes are 2–3 px wide in confocal
/// sections, and a blur ten times wider leaves nothing to segment.
const MAX_BLUR_SIGMA_PX: f64 = 20.0;
/// Largest pixel size (µm): a cell is 8 µm across, so beyond this it is
/// less than a pixel.
const MAX_PIXEL_UM: f64 = 8.0;
/// Largest length or area bound (µm, µm²) that still means something for cells.
const MAX_LENGTH_UM: f64 = 1e3;

impl AnalyzeSettings {
    /// Whether every value is usable.
    pub fn validate(&self) -> Result<()> {
        check_above(
            "blur-sigma-px",
            self.blur_sigma_px,
            0.0,
            MAX_BLUR_SIGMA_PX,
            "px",
        )?;
        let [lo, hi] = self.stretch_percentiles;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi <= 100.0) {
            return Err(Error::invalid(
                "stretch-percentiles",
                format!("{lo}, {hi}"),
                "need 0 <= low < high <= 100 (%)",
            ));
        }
        check_in("noise-floor-sigmas", self.noise_floor_sigmas, 0.0, 1e3, "σ")?;
        let areas = [
            ("min-component-um2", self.min_component_um2),
            ("max-hole-um2", self.max_hole_um2),
            ("min-cell-area-um2", self.min_cell_area_um2),
        ];
        for (name, v) in areas {
            check_in(name, v, 0.0, MAX_LENGTH_UM * MAX_LENGTH_UM, "µm²")?;
        }
        check_in("prune-um", self.prune_um, 0.0, MAX_LENGTH_UM, "µm")?;
        check_in("flat-sagitta-px", self.flat_sagitta_px, 0.0, 1e4, "px")?;
        Ok(())
    }
}

impl BatchSettings {
    /// Whether every value is usable.
    pub fn validate(&self) -> Result<()> {
        if let Some(p) = self.pixel_um_flag {
            check_above("pixel-um", p, 0.0, MAX_PIXEL_UM, "µm")?;
        }
        check_above(
            "default pixel size",
            self.default_pixel_um,
            0.0,
            MAX_PIXEL_UM,
            "µm",
        )?;
        self.limits.validate()?;
        self.analyze.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_valid_and_a_bad_blur_is_named_with_its_unit() {
        BatchSettings::default().validate().unwrap();
        for sigma in [f64::NAN, f64::INFINITY, -1.0, 0.0, 1e6, 1e9] {
            let mut b = BatchSettings::default();
            b.analyze.blur_sigma_px = sigma;
            let e = b.validate().unwrap_err().to_string();
            assert!(e.contains("blur-sigma-px") && e.contains("px"), "{e}");
        }
        let b = BatchSettings {
            pixel_um_flag: Some(f64::NAN),
            ..Default::default()
        };
        assert!(b.validate().unwrap_err().to_string().contains("µm"));
    }
}
