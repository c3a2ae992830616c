//! Reading and writing files other tools share with rouleau.

pub mod atomic;
pub mod contours;
pub mod image_read;
pub mod pixel_size;
pub mod record_csv;
pub mod tiff_write;
