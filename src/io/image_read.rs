//! Every plane of a file's first series in one list — the simple view of
//! an image file for callers that want pages, not series and channels
//! (benchmarks, round-trip checks). Reading itself is [`super::source`]:
//! TIFF family through the `tiff` crate (`image` reads only a TIFF's first
//! page and fails on f32 grayscale), LIF by hand, PNG through `image`.
//!
//! A file that cannot be read at all is one error; each plane that fails
//! to decode is its own error (file and page), and the other planes are kept.

use super::pixel_size::PixelSizeSource;
use super::source::{ImageSource, PlaneIndex};
use crate::error::{Error, Result};
use crate::raster::Gray;
use std::path::Path;

/// The planes of one image file's first series and its pixel size.
#[derive(Debug)]
pub struct ImageFile {
    /// Every plane (channel fastest, then z, t, tile), decoded or the error it gave.
    pub pages: Vec<Result<Gray>>,
    /// Pixel size (µm).
    pub pixel_um: f64,
    /// Where the pixel size came from.
    pub pixel_size_source: PixelSizeSource,
    /// z step of a stack (µm), when the file states it.
    pub z_spacing_um: Option<f64>,
}

/// Read `path`. `pixel_um_flag` overrides the file's pixel size;
/// `default_pixel_um` applies when neither is known.
pub fn read_image_file(
    path: &Path,
    pixel_um_flag: Option<f64>,
    default_pixel_um: f64,
) -> Result<ImageFile> {
    let src = ImageSource::open(path, pixel_um_flag, default_pixel_um)?;
    all_planes(src)
}

/// Decode an image held in memory (`path` names it in errors).
pub fn decode_image_bytes(
    bytes: &[u8],
    path: &Path,
    pixel_um_flag: Option<f64>,
    default_pixel_um: f64,
) -> Result<ImageFile> {
    let src = ImageSource::from_bytes(bytes.to_vec(), path, pixel_um_flag, default_pixel_um)?;
    all_planes(src)
}

fn all_planes(mut src: ImageSource) -> Result<ImageFile> {
    let Some(s) = src.series.first().cloned() else {
        return Err(Error::Image {
            file: src.path.clone(),
            page: None,
            message: "no image in the file".into(),
        });
    };
    if let Some(p) = &s.problem {
        return Err(Error::Image {
            file: src.path.clone(),
            page: None,
            message: p.clone(),
        });
    }
    let d = s.dims;
    let mut pages = Vec::new();
    for tile in 0..d.tiles {
        for t in 0..d.t {
            for z in 0..d.z {
                for channel in 0..d.channels {
                    let at = PlaneIndex {
                        channel,
                        z,
                        t,
                        tile,
                    };
                    let page = pages.len();
                    pages.push(src.read_plane(0, at).map_err(|e| match e {
                        Error::Image { file, message, .. } => Error::Image {
                            file,
                            page: Some(page),
                            message,
                        },
                        other => other,
                    }));
                }
            }
        }
    }
    Ok(ImageFile {
        pages,
        pixel_um: s.calibration.pixel_um,
        pixel_size_source: s.calibration.source,
        z_spacing_um: s.calibration.z_um,
    })
}
