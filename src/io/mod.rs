//! Reading and writing files other tools share with rouleau.

pub mod atomic;
pub mod contours;
pub(crate) mod csv_text;
pub mod image_read;
pub mod pixel_size;
pub mod tiff_write;
