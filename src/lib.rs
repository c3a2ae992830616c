//! # rouleau
//!
//! Contact-zone amplitudes, shape classes and interaction energies of
//! aggregated red blood cells, after Flormann et al., "The buckling
//! instability of aggregating red blood cells", Sci. Rep. 2017.
//!
//! The library is split by part:
//! - [`model`]: versioned physical parameter sets (`models/*.toml`);
//! - [`theory`]: the paper's analytical buckling model (Supplementary, "Analytical model");
//! - [`sim`]: the 2D vesicle simulator (spectral geometry, fast equilibrium path, Stokes relaxation; Lennard-Jones conversions);
//! - [`render`]: synthetic confocal images of doublets and rouleaux with known truth,
//!   and top views of sedimented cells ([`render::top_view`]);
//! - [`topview`]: top views of sedimented cells → the microscopic aggregation index;
//! - [`report`]: plots and tables written for people and other tools;
//! - [`cluster`]: sharded jobs as Slurm job arrays (scripts, manifest, reruns);
//! - [`error`]: the library error type.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate: it rejects NaN as well as non-positive values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops read more clearly than iterator chains in the small dense linear algebra here.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod cluster;
pub mod error;
pub mod inverse;
pub mod io;
pub mod limits;
pub mod measure;
pub mod model;
pub mod progress;
pub mod raster;
pub mod render;
pub mod report;
pub mod sim;
pub(crate) mod simd;
pub mod theory;
pub mod topview;
pub mod workflow;

pub use error::{Error, Result};
