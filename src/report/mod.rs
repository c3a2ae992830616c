//! Outputs for people and other tools: plots (PNG + SVG) and tables.

pub mod plot;
