//! Writing grayscale images: TIFF (8/16-bit, single or multi-page, via the
//! `tiff` crate) and PNG (via `image`).
//!
//! Pixel size goes where standard readers look for it:
//! - `XResolution`/`YResolution` = pixels per unit as an exact rational —
//!   for a pixel of p µm, 10⁴/p px/cm, 25 400/p px/inch or 1/p px/µm,
//!   found by continued fractions, so decimal pixel sizes such as 0.205 µm
//!   (2 000 000/41 px/cm) round-trip exactly — with `ResolutionUnit` 3 (cm),
//!   2 (inch) or 1 (none, for px/µm);
//! - an ImageJ `ImageDescription`: `ImageJ=1.11a`, `images=N`, `slices=N`
//!   (a z-stack), `unit=…`, `spacing=<z step in that unit>`, `loop=false`.
//!
//! The ImageJ `unit=` names the unit of XResolution (ImageJ reads
//! XResolution as pixels per `unit`, overriding ResolutionUnit; so do
//! ImageJ-style readers). So it always matches the tags: `unit=cm` with
//! px/cm, `unit=inch` with px/inch, and `unit=micron` with px/µm and
//! ResolutionUnit none — the last is exactly what ImageJ itself writes.
//! Writing `unit=micron` beside px/cm tags would make ImageJ read the pixel
//! 10⁴ times too small. Every page of a stack carries the same resolution
//! tags; the description is on the first page only, as ImageJ writes it.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::io::Cursor;
use std::path::Path;
use tiff::encoder::colortype::{Gray16, Gray8};
use tiff::encoder::{Compression, DeflateLevel, Rational, TiffEncoder};
use tiff::tags::{ResolutionUnit, Tag};

/// TIFF compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TiffCompression {
    /// Uncompressed.
    None,
    /// LZW.
    Lzw,
    /// Deflate (zlib), default level.
    #[default]
    Deflate,
}

impl TiffCompression {
    /// Parse `none`, `lzw` or `deflate`.
    pub fn parse(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "none" | "uncompressed" => Ok(TiffCompression::None),
            "lzw" => Ok(TiffCompression::Lzw),
            "deflate" | "zip" => Ok(TiffCompression::Deflate),
            _ => Err(Error::invalid(
                "--compression",
                s,
                "expected none, lzw or deflate",
            )),
        }
    }

    /// Name in truth files.
    pub fn as_str(&self) -> &'static str {
        match self {
            TiffCompression::None => "none",
            TiffCompression::Lzw => "lzw",
            TiffCompression::Deflate => "deflate",
        }
    }

    fn to_tiff(self) -> Compression {
        match self {
            TiffCompression::None => Compression::Uncompressed,
            TiffCompression::Lzw => Compression::Lzw,
            TiffCompression::Deflate => Compression::Deflate(DeflateLevel::Balanced),
        }
    }
}

/// Unit of the resolution tags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ResUnit {
    /// Pixels per centimetre, `ResolutionUnit` = 3 (default).
    #[default]
    Centimeter,
    /// Pixels per inch, `ResolutionUnit` = 2.
    Inch,
    /// Pixels per micron with `ResolutionUnit` = 1 (none), as ImageJ writes it.
    ImageJ,
}

impl ResUnit {
    /// Name in truth files (`cm`, `inch`, `imagej`).
    pub fn as_str(&self) -> &'static str {
        match self {
            ResUnit::Centimeter => "cm",
            ResUnit::Inch => "inch",
            ResUnit::ImageJ => "imagej",
        }
    }
}

/// Everything written beside the pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiffMeta {
    /// Pixel size (µm).
    pub pixel_um: f64,
    /// z step between pages of a stack (µm), when the pages are a z-stack.
    pub z_step_um: Option<f64>,
    /// Unit of the resolution tags.
    pub unit: ResUnit,
    /// Compression.
    pub compression: TiffCompression,
}

/// Grayscale pages of one image or stack.
#[derive(Debug, Clone, Copy)]
pub struct Pages<'a> {
    /// Pages, each row-major `width × height` samples (8-bit values must be ≤ 255).
    pub data: &'a [Vec<u16>],
    /// Width (columns).
    pub width: u32,
    /// Height (rows).
    pub height: u32,
    /// Bits per sample: 8 or 16.
    pub bits: u8,
}

/// The resolution tag value for `pixel_um` in `unit`, as an exact rational
/// (to 1e-12 relative) with numerator and denominator in u32.
pub(crate) fn resolution_rational(pixel_um: f64, unit: ResUnit) -> Result<(u32, u32)> {
    if !(pixel_um.is_finite() && pixel_um > 0.0) {
        return Err(Error::invalid("pixel_um", pixel_um, "must be > 0"));
    }
    let per_unit = match unit {
        ResUnit::Centimeter => 1.0e4 / pixel_um,
        ResUnit::Inch => 25_400.0 / pixel_um,
        ResUnit::ImageJ => 1.0 / pixel_um,
    };
    best_rational(per_unit).ok_or_else(|| {
        Error::invalid(
            "pixel_um",
            pixel_um,
            "resolution does not fit a TIFF rational",
        )
    })
}

/// Continued-fraction approximation of x > 0 with u32 terms, stopping when exact to 1e-12.
fn best_rational(x: f64) -> Option<(u32, u32)> {
    let (mut h0, mut h1) = (0u64, 1u64);
    let (mut k0, mut k1) = (1u64, 0u64);
    let mut r = x;
    let mut best = None;
    for _ in 0..40 {
        let a = r.floor();
        if a > u32::MAX as f64 {
            break;
        }
        let a = a as u64;
        let (h2, k2) = (a * h1 + h0, a * k1 + k0);
        if h2 > u32::MAX as u64 || k2 > u32::MAX as u64 {
            break;
        }
        best = Some((h2 as u32, k2 as u32));
        if ((h2 as f64 / k2 as f64) - x).abs() <= 1e-12 * x {
            break;
        }
        (h0, h1, k0, k1) = (h1, h2, k1, k2);
        let frac = r - a as f64;
        if frac <= 0.0 {
            break;
        }
        r = 1.0 / frac;
    }
    best.filter(|&(n, d)| n > 0 && d > 0)
}

/// The ImageJ description for `pages` pages whose resolution tags are in `unit`.
pub(crate) fn imagej_description(pages: usize, z_step_um: Option<f64>, unit: ResUnit) -> String {
    let mut s = String::from("ImageJ=1.11a\n");
    if pages > 1 {
        s.push_str(&format!("images={pages}\nslices={pages}\n"));
    }
    let (name, um_per_unit) = match unit {
        ResUnit::Centimeter => ("cm", 1.0e4),
        ResUnit::Inch => ("inch", 25_400.0),
        ResUnit::ImageJ => ("micron", 1.0),
    };
    s.push_str(&format!("unit={name}\n"));
    if let Some(dz) = z_step_um {
        s.push_str(&format!("spacing={}\n", dz / um_per_unit));
    }
    if pages > 1 {
        s.push_str("loop=false\n");
    }
    s
}

/// Encode pages as a TIFF in memory.
pub fn encode_tiff(pages: Pages<'_>, meta: &TiffMeta) -> Result<Vec<u8>> {
    let n = pages.data.len();
    if n == 0 {
        return Err(Error::invalid("pages", 0, "nothing to write"));
    }
    let expected = pages.width as usize * pages.height as usize;
    if let Some(p) = pages.data.iter().position(|p| p.len() != expected) {
        return Err(Error::invalid(
            "pages",
            p,
            format!(
                "page {p} has {} samples, expected {expected}",
                pages.data[p].len()
            ),
        ));
    }
    if pages.bits != 8 && pages.bits != 16 {
        return Err(Error::invalid("bits", pages.bits, "must be 8 or 16"));
    }
    let (rn, rd) = resolution_rational(meta.pixel_um, meta.unit)?;
    let unit = match meta.unit {
        ResUnit::Centimeter => ResolutionUnit::Centimeter,
        ResUnit::Inch => ResolutionUnit::Inch,
        ResUnit::ImageJ => ResolutionUnit::None,
    };
    let description = imagej_description(n, meta.z_step_um, meta.unit);
    let mut buf = Cursor::new(Vec::new());
    let err = |e: tiff::TiffError| Error::invalid("tiff", "encoder", e.to_string());
    let mut enc = TiffEncoder::new(&mut buf)
        .map_err(err)?
        .with_compression(meta.compression.to_tiff());
    for (k, page) in pages.data.iter().enumerate() {
        macro_rules! write_page {
            ($color:ty, $data:expr) => {{
                let mut img = enc
                    .new_image::<$color>(pages.width, pages.height)
                    .map_err(err)?;
                img.resolution(unit, Rational { n: rn, d: rd });
                if k == 0 {
                    img.encoder()
                        .write_tag(Tag::ImageDescription, description.as_str())
                        .map_err(err)?;
                }
                img.encoder()
                    .write_tag(Tag::Software, "rouleau render")
                    .map_err(err)?;
                img.write_data($data).map_err(err)?;
            }};
        }
        if pages.bits == 8 {
            let bytes: Vec<u8> = page.iter().map(|&v| v.min(255) as u8).collect();
            write_page!(Gray8, &bytes);
        } else {
            write_page!(Gray16, page);
        }
    }
    Ok(buf.into_inner())
}

/// Encode one page as a grayscale PNG (8 or 16 bit).
pub fn encode_png(page: &[u16], width: u32, height: u32, bits: u8) -> Result<Vec<u8>> {
    use image::{ImageBuffer, Luma};
    let mut out = Cursor::new(Vec::new());
    let err = |e: image::ImageError| Error::invalid("png", "encoder", e.to_string());
    if bits == 8 {
        let bytes: Vec<u8> = page.iter().map(|&v| v.min(255) as u8).collect();
        let img: ImageBuffer<Luma<u8>, Vec<u8>> = ImageBuffer::from_raw(width, height, bytes)
            .ok_or_else(|| Error::invalid("png", "buffer", "size mismatch"))?;
        img.write_to(&mut out, image::ImageFormat::Png)
            .map_err(err)?;
    } else {
        let img: ImageBuffer<Luma<u16>, Vec<u16>> =
            ImageBuffer::from_raw(width, height, page.to_vec())
                .ok_or_else(|| Error::invalid("png", "buffer", "size mismatch"))?;
        img.write_to(&mut out, image::ImageFormat::Png)
            .map_err(err)?;
    }
    Ok(out.into_inner())
}

/// Write `pages` to `path` (whole or not at all): TIFF for `.tif`/`.tiff`,
/// PNG (single page only) for `.png`.
pub(crate) fn write_image(path: &Path, pages: Pages<'_>, meta: &TiffMeta) -> Result<()> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let bytes = match ext.as_str() {
        "tif" | "tiff" => encode_tiff(pages, meta)?,
        "png" => {
            if pages.data.len() != 1 {
                return Err(Error::output(
                    path,
                    format!(
                        "PNG holds one page; this image has {} (use .tif)",
                        pages.data.len()
                    ),
                ));
            }
            encode_png(&pages.data[0], pages.width, pages.height, pages.bits)?
        }
        _ => {
            return Err(Error::output(
                path,
                "unknown image extension (use .tif, .tiff or .png)",
            ))
        }
    };
    super::atomic::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimal_pixel_sizes_are_exact_rationals() {
        assert_eq!(
            resolution_rational(0.25, ResUnit::Centimeter).unwrap(),
            (40000, 1)
        );
        assert_eq!(
            resolution_rational(0.205, ResUnit::Centimeter).unwrap(),
            (2_000_000, 41)
        );
        assert_eq!(
            resolution_rational(0.25, ResUnit::Inch).unwrap(),
            (101_600, 1)
        );
        assert_eq!(resolution_rational(0.3, ResUnit::ImageJ).unwrap(), (10, 3));
        assert!(resolution_rational(0.0, ResUnit::Inch).is_err());
    }

    #[test]
    fn description_of_a_stack() {
        let d = imagej_description(5, Some(0.5), ResUnit::ImageJ);
        assert_eq!(
            d,
            "ImageJ=1.11a\nimages=5\nslices=5\nunit=micron\nspacing=0.5\nloop=false\n"
        );
        let d = imagej_description(1, None, ResUnit::Centimeter);
        assert_eq!(d, "ImageJ=1.11a\nunit=cm\n");
    }
}
