//! Synthetic confocal images of RBC doublets and rouleaux with known truth
//! (`rouleau render`), so the image side can be tested against it (paper,
//! "synthetic images rendered from simulations"; docs/design.md, "The image side").
//!
//! - [`shapes`]: parametric side views of doublets and rouleaux, interfaces
//!   defined exactly as sines of a chosen class and amplitude;
//! - [`optics`]: membranes as lines blurred by a Gaussian PSF, defocus;
//! - [`camera`]: placement, background, Poisson + read noise, quantisation;
//! - [`compose`]: one image or stack from placed objects, and its truth;
//! - [`truth`]: the JSON sidecar;
//! - [`set`]: a whole seeded test set with a `truth.csv` index;
//! - [`top_view`]: top views of sedimented cells for the aggregation index.

pub(crate) mod camera;
pub mod compose;
pub mod design_set;
pub(crate) mod optics;
pub mod set;
pub mod shapes;
pub mod top_view;
pub mod truth;

pub use camera::{Camera, Placement};
pub use compose::{ExactAggregate, LoneCell, PlacedAggregate, RenderJob, Rendered, StackSpec};
pub use optics::{Blob, Optics};
pub use shapes::{AggregateSpec, CellSpec, InterfaceClass, InterfaceSpec};
