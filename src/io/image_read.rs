//! Reading confocal images: TIFF single images and multi-page stacks
//! through the `tiff` crate directly (8/16/32-bit integer and 32/64-bit
//! float grayscale, RGB averaged to gray; uncompressed, LZW, Deflate,
//! PackBits; decoder limits raised for large stacks), PNG through `image`.
//! DESIGN.md, "Libraries": `image` reads only a TIFF's first page and fails
//! on f32 grayscale, hence `tiff`.
//!
//! The format is told by the file's first bytes, not its name. A file that
//! cannot be read at all is one error; in a stack, each page that fails to
//! decode is its own error (file and page), and the other pages are kept.

use super::pixel_size::{from_tiff_tags, parse_imagej_description, PixelSizeSource};
use crate::error::{Error, Result};
use crate::raster::Gray;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::ColorType;

/// The pages of one image file and its pixel size.
#[derive(Debug)]
pub struct ImageFile {
    /// The file.
    pub path: PathBuf,
    /// Every page, decoded or the error that page gave.
    pub pages: Vec<Result<Gray>>,
    /// Pixel size (µm).
    pub pixel_um: f64,
    /// Where the pixel size came from.
    pub pixel_size_source: PixelSizeSource,
    /// z step of a stack (µm), from an ImageJ description.
    pub z_spacing_um: Option<f64>,
}

/// Pages beyond this are not read (a guard against corrupt IFD chains).
const MAX_PAGES: usize = 100_000;

/// Read `path`. `pixel_um_flag` overrides the file's pixel size;
/// `default_pixel_um` applies when neither is known.
pub fn read_image_file(
    path: &Path,
    pixel_um_flag: Option<f64>,
    default_pixel_um: f64,
) -> Result<ImageFile> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode_image_bytes(&bytes, path, pixel_um_flag, default_pixel_um)
}

/// Decode an image held in memory (`path` names it in errors).
pub fn decode_image_bytes(
    bytes: &[u8],
    path: &Path,
    pixel_um_flag: Option<f64>,
    default_pixel_um: f64,
) -> Result<ImageFile> {
    let err = |m: String| Error::Image {
        file: path.to_path_buf(),
        page: None,
        message: m,
    };
    if bytes.is_empty() {
        return Err(err("empty file (0 bytes)".into()));
    }
    let (pages, found, z_spacing_um) = if is_tiff(bytes) {
        read_tiff(bytes, path)?
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        (vec![read_png(bytes).map_err(err)], None, None)
    } else {
        let head: String = bytes
            .iter()
            .take(8)
            .map(|&b| if b.is_ascii_graphic() { b as char } else { '.' })
            .collect();
        return Err(err(format!(
            "not a TIFF or PNG file (starts with \"{head}\")"
        )));
    };
    let (pixel_um, pixel_size_source) = match (pixel_um_flag, found) {
        (Some(p), _) => (p, PixelSizeSource::Flag),
        (None, Some(f)) => f,
        (None, None) => (default_pixel_um, PixelSizeSource::Default),
    };
    Ok(ImageFile {
        path: path.to_path_buf(),
        pages,
        pixel_um,
        pixel_size_source,
        z_spacing_um,
    })
}

fn is_tiff(b: &[u8]) -> bool {
    b.len() >= 4
        && (b[..4] == *b"II*\0"
            || b[..4] == *b"MM\0*"
            || b[..4] == *b"II+\0"
            || b[..4] == *b"MM\0+")
}

type TiffPages = (
    Vec<Result<Gray>>,
    Option<(f64, PixelSizeSource)>,
    Option<f64>,
);

fn read_tiff(bytes: &[u8], path: &Path) -> Result<TiffPages> {
    let page_err = |page: Option<usize>, m: String| Error::Image {
        file: path.to_path_buf(),
        page,
        message: m,
    };
    let mut limits = Limits::default();
    limits.decoding_buffer_size = 1 << 32;
    limits.ifd_value_size = 64 << 20;
    limits.intermediate_buffer_size = 1 << 30;
    let mut dec = Decoder::new(Cursor::new(bytes))
        .map_err(|e| page_err(None, format!("not a readable TIFF: {e}")))?
        .with_limits(limits);
    let description = match dec.find_tag(Tag::ImageDescription) {
        Ok(Some(tiff::decoder::ifd::Value::Ascii(s))) => Some(s),
        _ => None,
    };
    let imagej = description.as_deref().and_then(parse_imagej_description);
    let xres = match dec.find_tag(Tag::XResolution) {
        Ok(Some(tiff::decoder::ifd::Value::Rational(n, d))) if d != 0 => Some(n as f64 / d as f64),
        Ok(Some(v)) => v.into_f64().ok(),
        _ => None,
    };
    let unit = dec
        .find_tag_unsigned::<u16>(Tag::ResolutionUnit)
        .ok()
        .flatten();
    let found = from_tiff_tags(xres, unit, imagej.as_ref());
    let mut pages = Vec::new();
    loop {
        let index = pages.len();
        pages.push(read_tiff_page(&mut dec).map_err(|m| page_err(Some(index), m)));
        if !dec.more_images() || pages.len() >= MAX_PAGES {
            break;
        }
        if let Err(e) = dec.next_image() {
            pages.push(Err(page_err(
                Some(index + 1),
                format!("cannot read the page's directory: {e}"),
            )));
            break;
        }
    }
    Ok((pages, found, imagej.and_then(|i| i.z_spacing_um)))
}

fn read_tiff_page<R: std::io::Read + std::io::Seek>(
    dec: &mut Decoder<R>,
) -> std::result::Result<Gray, String> {
    let (w, h) = dec.dimensions().map_err(|e| e.to_string())?;
    if w == 0 || h == 0 {
        return Err(format!("zero-size image ({w}x{h})"));
    }
    let channels = match dec.colortype().map_err(|e| e.to_string())? {
        ColorType::Gray(8 | 16 | 32 | 64) => 1,
        ColorType::RGB(8 | 16) => 3,
        other => {
            return Err(format!(
                "unsupported pixel type {other:?} (grayscale expected)"
            ))
        }
    };
    let data = dec
        .read_image()
        .map_err(|e| format!("cannot decode pixels: {e}"))?;
    let mut values: Vec<f32> = match data {
        DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f32::from).collect(),
        _ => return Err("unsupported sample format".into()),
    };
    let (w, h) = (w as usize, h as usize);
    if values.len() < w * h * channels {
        return Err(format!(
            "truncated pixel data ({} of {} samples)",
            values.len(),
            w * h * channels
        ));
    }
    let data = if channels == 1 {
        values.truncate(w * h);
        values
    } else {
        values
            .chunks_exact(channels)
            .take(w * h)
            .map(|c| c.iter().sum::<f32>() / channels as f32)
            .collect()
    };
    Ok(Gray {
        width: w,
        height: h,
        data,
    })
}

fn read_png(bytes: &[u8]) -> std::result::Result<Gray, String> {
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| format!("cannot decode PNG: {e}"))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 || h == 0 {
        return Err(format!("zero-size image ({w}x{h})"));
    }
    let data: Vec<f32> = match img {
        image::DynamicImage::ImageLuma8(b) => b.into_raw().into_iter().map(f32::from).collect(),
        image::DynamicImage::ImageLuma16(b) => b.into_raw().into_iter().map(f32::from).collect(),
        other => other.to_luma32f().into_raw(),
    };
    Ok(Gray {
        width: w,
        height: h,
        data,
    })
}
