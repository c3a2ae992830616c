//! The 2D vesicle simulator (paper, "Modelling and numerical methods").

pub mod lennard_jones;
