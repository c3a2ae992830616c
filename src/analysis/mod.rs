//! The image side: pages of confocal images into measured contact zones
//! (segmentation, thinning, skeleton graph, cells and interfaces, contact
//! ends), one page at a time ([`pipeline`]) or a batch of files ([`batch`]).
//! The measurement itself is [`crate::measure`]'s, shared with the simulator.

pub(crate) mod aggregate;
pub mod batch;
pub mod cell_outline;
pub(crate) mod components;
pub(crate) mod contact_end;
pub mod enhance;
pub(crate) mod flat_evidence;
pub(crate) mod focus;
pub(crate) mod fragments;
pub(crate) mod grid_search;
pub(crate) mod mask_clean;
pub(crate) mod membrane_channel;
pub(crate) mod outline_deblur;
pub(crate) mod pipeline;
pub mod selection;
pub mod skeleton;
pub(crate) mod skeleton_graph;
pub(crate) mod stretch;
pub(crate) mod subpixel;
pub mod threshold;
pub(crate) mod valley_cut;

pub use pipeline::{analyze_page, AggregateResult, AnalyzeSettings, InterfaceResult, PageAnalysis};
