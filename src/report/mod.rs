//! Outputs for people and other tools: plots (PNG + SVG) and tables.

pub mod invert_outputs;
pub mod plot;
pub mod theory_figures;
pub mod theory_table;
