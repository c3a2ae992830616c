//! Outputs for people and other tools: plots (PNG + SVG), tables and overlays.

pub(crate) mod cells_table;
pub mod design_plots;
pub mod design_summary;
pub mod groups_table;
pub mod invert_outputs;
pub mod mai_overlay;
pub mod mai_plot;
pub mod mai_tables;
pub(crate) mod overlay;
pub(crate) mod plot;
pub mod results_table;
pub mod sim_plots;
pub mod sweep_plot;
pub mod theory_figures;
pub mod theory_table;
