//! Synthetic top views of sedimented red blood cells with known truth, for
//! the microscopic aggregation index (`rouleau mai`; paper, "Microscopic
//! aggregation index": cells at 10 % haematocrit sedimented onto a cover
//! slip, imaged from below with a membrane dye, 144 × 144 µm² at 4 px/µm,
//! ≈ 2.9 × 10⁴ cells/mm²).
//!
//! - [`cells`]: what a cell looks like from below (bright rim, dimmer
//!   glowing inside; tilted, crenated, on edge; per-cell brightness);
//! - [`field`]: the objects of a field (flat clusters whose contacts are one
//!   shared line, rouleaux on their side, near-miss pairs, single cells)
//!   and their dense packing ([`packing`]), on [`geometry`];
//! - [`draw`]: the image, with the side-view renderer's optics and camera;
//! - [`truth`]: contacts, clusters and MAI measured on the exact geometry
//!   with the analysis's own contact criterion, and the border rule;
//! - [`set`]: seeded sets (`rouleau render --mai-set`) and the
//!   concentration series with a design (`--mai-series`), images with JSON
//!   sidecars and truth tables.

pub mod cells;
pub mod draw;
pub mod field;
pub mod geometry;
pub mod packing;
pub mod set;
pub mod truth;
