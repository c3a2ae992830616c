//! The red-blood-cell parameter set (paper, "Modelling and numerical methods").

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Schema version of `models/rbc.toml`; bump when a field changes meaning.
pub(crate) const RBC_MODEL_VERSION: u32 = 1;

/// A complete parameter set for one kind of cell in one medium.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RbcModel {
    /// Schema version (see [`RBC_MODEL_VERSION`]).
    pub(crate) version: u32,
    /// Short name of the parameter set.
    pub(crate) name: String,
    /// Membrane and shape.
    pub cell: CellParams,
    /// Lennard-Jones cell–cell interaction.
    pub(crate) adhesion: AdhesionParams,
    /// Suspending fluid.
    pub(crate) fluid: FluidParams,
    /// The ranges the paper explored (informative; used for plots and sweeps).
    pub(crate) ranges: RangeParams,
    /// Image-side defaults.
    pub imaging: ImagingParams,
}

/// Membrane and shape parameters of one cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellParams {
    /// Effective radius R0 = sqrt(S/π) in µm (paper: 3 µm).
    pub r0_um: f64,
    /// Bending rigidity κ_B in J (paper: 4e-19 J), Helfrich convention κ_B/2 ∮ c² dl.
    pub kappa_j: f64,
    /// Reduced area τ = 4πS/L² (paper's default 0.65; human RBCs 0.60–0.65).
    pub tau: f64,
}

/// Which distance the model's `d0_nm` denotes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum D0Reading {
    /// d0 is the zero-force distance of two flat membranes: σ = d0 / (231/160)^(1/6).
    #[default]
    ZeroForce,
    /// d0 is the minimum of the pair potential: σ = d0 / 2^(1/6) (the paper's
    /// other phrase, "the length corresponding to minimal potential").
    PotentialMinimum,
}

/// Lennard-Jones adhesion between membranes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdhesionParams {
    /// Characteristic LJ distance in nm (paper: 489 nm).
    pub(crate) d0_nm: f64,
    /// How `d0_nm` is read (default: zero-force distance of flat membranes).
    pub(crate) d0_reading: D0Reading,
    /// Initial surface-to-surface gap of aggregates in nm (paper: 600 nm).
    pub(crate) initial_gap_nm: f64,
}

/// The suspending fluid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidParams {
    /// Inner / outer viscosity (paper: 1).
    pub(crate) viscosity_ratio: f64,
    /// Outer viscosity in Pa·s (1 mPa·s; sets only the time scale).
    pub(crate) outer_viscosity_pa_s: f64,
}

/// Parameter ranges the paper explored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeParams {
    /// Reduced-area range [min, max] (paper: 0.40–0.65).
    pub(crate) tau: [f64; 2],
    /// Adhesion-energy range in µJ/m² (paper: 0–8.23).
    pub(crate) eps_ad_uj_m2: [f64; 2],
}

/// Image-side defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImagingParams {
    /// Pixel size in µm used when an image carries none (paper: 4 px/µm).
    pub pixel_um: f64,
}

impl Default for RbcModel {
    fn default() -> Self {
        RbcModel {
            version: RBC_MODEL_VERSION,
            name: "rbc".to_string(),
            cell: CellParams {
                r0_um: 3.0,
                kappa_j: 4e-19,
                tau: 0.65,
            },
            adhesion: AdhesionParams {
                d0_nm: 489.0,
                d0_reading: D0Reading::ZeroForce,
                initial_gap_nm: 600.0,
            },
            fluid: FluidParams {
                viscosity_ratio: 1.0,
                outer_viscosity_pa_s: 1e-3,
            },
            ranges: RangeParams {
                tau: [0.40, 0.65],
                eps_ad_uj_m2: [0.0, 8.23],
            },
            imaging: ImagingParams { pixel_um: 0.25 },
        }
    }
}

impl RbcModel {
    /// Load a model from a TOML file and validate it.
    pub fn load(path: &Path) -> Result<Self> {
        let model: RbcModel = super::load_toml(path)?;
        if model.version != RBC_MODEL_VERSION {
            return Err(Error::Model {
                path: path.to_path_buf(),
                message: format!(
                    "version {} is not supported (this build reads version {RBC_MODEL_VERSION})",
                    model.version
                ),
            });
        }
        model.validate().map_err(|e| Error::Model {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Ok(model)
    }

    /// The population's reduced-area range (`ranges.tau`).
    pub fn tau_range(&self) -> (f64, f64) {
        (self.ranges.tau[0], self.ranges.tau[1])
    }

    /// Load `path` if given, else the built-in default.
    pub fn load_or_default(path: Option<&Path>) -> Result<Self> {
        match path {
            Some(p) => Self::load(p),
            None => Ok(Self::default()),
        }
    }

    /// Check every value against its physical domain.
    pub fn validate(&self) -> Result<()> {
        positive("cell.r0_um", self.cell.r0_um)?;
        positive("cell.kappa_j", self.cell.kappa_j)?;
        check_tau("cell.tau", self.cell.tau)?;
        positive("adhesion.d0_nm", self.adhesion.d0_nm)?;
        positive("adhesion.initial_gap_nm", self.adhesion.initial_gap_nm)?;
        positive("fluid.viscosity_ratio", self.fluid.viscosity_ratio)?;
        positive(
            "fluid.outer_viscosity_pa_s",
            self.fluid.outer_viscosity_pa_s,
        )?;
        positive("imaging.pixel_um", self.imaging.pixel_um)?;
        ordered("ranges.tau", self.ranges.tau)?;
        ordered("ranges.eps_ad_uj_m2", self.ranges.eps_ad_uj_m2)?;
        Ok(())
    }

    /// Perimeter L = 2π R0 / √τ in µm of a cell of this model's R0 at reduced area `tau`.
    pub fn perimeter_um(&self, tau: f64) -> f64 {
        2.0 * std::f64::consts::PI * self.cell.r0_um / tau.sqrt()
    }
}

/// Reject a non-finite or non-positive value.
pub fn positive(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, value, "must be a finite number > 0"))
    }
}

/// Reject a reduced area outside the open interval (0, 1).
pub fn check_tau(name: &str, tau: f64) -> Result<()> {
    if tau.is_finite() && tau > 0.0 && tau < 1.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            tau,
            "a reduced area must lie in (0, 1)",
        ))
    }
}

fn ordered(name: &str, range: [f64; 2]) -> Result<()> {
    if range[0].is_finite() && range[1].is_finite() && range[0] <= range[1] {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            format!("[{}, {}]", range[0], range[1]),
            "must be [min, max] with min <= max",
        ))
    }
}
