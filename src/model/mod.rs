//! Versioned physical parameter sets (`models/*.toml`).
//!
//! [`RbcModel`] holds the cell, adhesion, fluid and imaging parameters of
//! Flormann et al. (2017), "Modelling and numerical methods"; its `Default`
//! equals `models/rbc.toml`. [`AgentMapping`] holds a concentration → ε_ad
//! mapping such as the paper's dextran-70 heuristic (`models/dextran70.toml`).
//! Unknown keys in a TOML file are an error, so a typo never silently falls
//! back to a default.

mod agent;
mod rbc;

pub use agent::{AgentMapping, MappingVariant};
pub use rbc::{
    check_tau, positive, AdhesionParams, CellParams, D0Reading, FluidParams, ImagingParams,
    RangeParams, RbcModel,
};

use crate::error::{Error, Result};
use std::path::Path;

/// Read and parse a TOML file into `T`, naming the file in any error.
pub(crate) fn load_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    toml::from_str(&text).map_err(|e| Error::Model {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
