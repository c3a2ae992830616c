//! Tables, overlays and plots written for people and other tools.

pub mod design_plots;
pub mod design_summary;
pub mod overlay;
pub mod results_table;
