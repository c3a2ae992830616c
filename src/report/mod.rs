//! Outputs for people and other tools: plots (PNG + SVG), tables and overlays.

pub mod design_plots;
pub mod design_summary;
pub mod invert_outputs;
pub mod mai_overlay;
pub mod mai_plot;
pub mod mai_tables;
pub mod overlay;
pub mod plot;
pub mod results_table;
pub mod theory_figures;
pub mod theory_table;
