//! Reading and writing files other tools share with rouleau.
//!
//! Reading microscope files: [`source`] is the entry point (series,
//! channels, z, t, tiles, calibration, planes on demand) over [`tiff_pages`]
//! (with [`ome`], [`imagej`], [`lsm`] metadata), [`lif`] and PNG;
//! [`pixel_size`] judges calibrations, [`resample`] squares non-square
//! pixels, [`page_origin`] is the provenance every result row carries.
//! Writing for Fiji: [`imagej_roi`] (ROI sets in a stored [`zip_store`] archive).

pub mod atomic;
pub mod contours;
pub(crate) mod csv_text;
pub mod design;
pub mod image_read;
pub(crate) mod imagej;
pub(crate) mod imagej_roi;
pub(crate) mod lif;
pub(crate) mod lsm;
pub(crate) mod ome;
pub mod page_origin;
pub mod pixel_size;
pub(crate) mod record_csv;
pub(crate) mod resample;
pub mod source;
pub(crate) mod tiff_pages;
pub mod tiff_write;
pub(crate) mod zip_store;
