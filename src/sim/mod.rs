//! The 2D vesicle simulator (paper, "Modelling and numerical methods").
//!
//! Numerical kernels here index several arrays in one loop; clippy's
//! range-loop lint is off for the module for that reason.
#![allow(clippy::needless_range_loop)]

pub(crate) mod adhesion;
pub mod aggregate;
pub(crate) mod bending;
pub(crate) mod contact;
pub mod equilibrium;
pub mod geometry;
pub mod hysteresis;
pub(crate) mod lennard_jones;
pub mod shapes;
pub mod simulate;
pub mod stepper;
pub(crate) mod stokes;
pub mod stop;
pub mod sweep;
pub(crate) mod tension;
