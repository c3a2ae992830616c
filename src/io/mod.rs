//! Reading and writing files other tools share with rouleau.

pub mod atomic;
pub mod contours;
pub mod tiff_write;
