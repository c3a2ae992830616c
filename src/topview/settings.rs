//! Settings of the top-view analysis (`rouleau mai`), physical lengths in
//! µm converted to pixels with each file's own pixel size. Defaults match
//! the paper's imaging (0.25 µm pixels, a confocal PSF of σ ≈ 0.2 µm,
//! RBCs 7–8.5 µm across) and its 1 µm contact criterion.

use super::criterion::ContactCriterion;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Everything `rouleau mai` can be told.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaiSettings {
    /// The contact criterion.
    pub criterion: ContactCriterion,
    /// Border rule: a cell counts when its centroid lies at least this far
    /// inside the field (µm); about half a cell, so a counted cell's
    /// neighbours are in view.
    pub guard_um: f64,
    /// Gaussian smoothing before membrane detection (µm).
    pub smooth_sigma_um: f64,
    /// Ridge strength that starts a membrane, in noise units (hysteresis high).
    pub ridge_high: f64,
    /// Ridge strength a membrane is followed down to (hysteresis low).
    pub ridge_low: f64,
    /// Smallest area of a cell's inside (µm²; a rouleau cell on its side
    /// shows ≈ 3–8 µm² inside its membrane).
    pub min_inside_um2: f64,
    /// Largest area of one inside (µm²; an RBC of 9 µm holds ≈ 55 µm²
    /// inside its membrane; two insides joined through a faint shared line
    /// are cut apart first).
    pub max_inside_um2: f64,
    /// Smallest solidity (area / convex hull) of a flat cell's inside
    /// (`segment::is_inside`): gaps between cells are bounded by arcs
    /// bulging into them and fall below.
    pub min_solidity: f64,
    /// Side of the tiles of the background estimate (µm).
    pub background_tile_um: f64,
}

impl Default for MaiSettings {
    fn default() -> Self {
        MaiSettings {
            criterion: ContactCriterion::default(),
            guard_um: 4.0,
            smooth_sigma_um: 0.25,
            ridge_high: 4.0,
            ridge_low: 1.5,
            min_inside_um2: 1.0,
            max_inside_um2: 70.0,
            min_solidity: 0.84,
            background_tile_um: 12.0,
        }
    }
}

impl MaiSettings {
    /// Reject values outside their domain.
    pub fn validate(&self) -> Result<()> {
        self.criterion.validate()?;
        let positive = [
            ("--guard-um", self.guard_um, true),
            ("smooth_sigma_um", self.smooth_sigma_um, false),
            ("ridge_high", self.ridge_high, false),
            ("ridge_low", self.ridge_low, false),
            ("min_inside_um2", self.min_inside_um2, false),
            ("background_tile_um", self.background_tile_um, false),
        ];
        for (name, v, zero_ok) in positive {
            if !(v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0))) {
                return Err(Error::invalid(
                    name,
                    v,
                    if zero_ok {
                        "must be ≥ 0"
                    } else {
                        "must be > 0"
                    },
                ));
            }
        }
        if self.ridge_low > self.ridge_high {
            return Err(Error::invalid(
                "ridge_low",
                self.ridge_low,
                "must not exceed ridge_high",
            ));
        }
        if !(self.max_inside_um2 > self.min_inside_um2) {
            return Err(Error::invalid(
                "max_inside_um2",
                self.max_inside_um2,
                "must exceed min_inside_um2",
            ));
        }
        if !(0.0..=1.0).contains(&self.min_solidity) {
            return Err(Error::invalid(
                "min_solidity",
                self.min_solidity,
                "must be in [0, 1]",
            ));
        }
        Ok(())
    }
}
