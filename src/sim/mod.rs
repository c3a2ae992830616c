//! The 2D vesicle simulator (paper, "Modelling and numerical methods").

pub mod geometry;
pub mod lennard_jones;
pub mod shapes;
