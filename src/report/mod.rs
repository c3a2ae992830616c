//! Outputs for people and other tools: plots (PNG + SVG), tables, overlays,
//! the self-contained `report.html` ([`html`]) and Fiji ROI sets ([`roi`]).

pub(crate) mod cells_table;
pub mod design_plots;
pub mod design_summary;
pub(crate) mod fit_path;
pub mod groups_table;
pub mod html;
pub mod invert_outputs;
pub mod mai_overlay;
pub mod mai_plot;
pub mod mai_tables;
pub(crate) mod output_names;
pub(crate) mod overlay;
pub(crate) mod plot;
pub(crate) mod posterior_outputs;
pub mod results_table;
pub(crate) mod roi;
pub mod sim_plots;
pub mod sweep_plot;
pub mod theory_figures;
pub mod theory_table;
