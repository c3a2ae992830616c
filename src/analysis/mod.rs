//! The image side: pages of confocal images into measured contact zones
//! (segmentation, thinning, skeleton graph, cells and interfaces, contact
//! ends), one page at a time ([`pipeline`]) or a batch of files ([`batch`]).
//! The measurement itself is [`crate::measure`]'s, shared with the simulator.

pub mod aggregate;
pub mod batch;
pub mod components;
pub mod contact_end;
pub mod enhance;
pub mod focus;
pub mod grid_search;
pub mod mask_clean;
pub mod membrane_channel;
pub mod pipeline;
pub mod selection;
pub mod skeleton;
pub mod skeleton_graph;
pub mod stretch;
pub mod subpixel;
pub mod threshold;
pub mod valley_cut;

pub use pipeline::{analyze_page, AggregateResult, AnalyzeSettings, InterfaceResult, PageAnalysis};
