//! Pixel size of an image, and where it came from (`pixel_size_source`).
//!
//! Precedence: `--pixel-um` (`flag`) > an ImageJ description with a length
//! unit (`imagej`: ImageJ stores pixels per unit in XResolution and the unit
//! in `unit=`; `spacing=` is the z step, kept as `z_spacing_um`) > the TIFF
//! resolution tags with a physical ResolutionUnit, inch or centimetre
//! (`tiff`) > the model default, 0.25 µm, the paper's 4 px/µm (`default`).

use serde::{Deserialize, Serialize};

/// Where a pixel size came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PixelSizeSource {
    /// TIFF XResolution + ResolutionUnit (inch or cm).
    Tiff,
    /// ImageJ description (`unit=`) with XResolution.
    Imagej,
    /// `--pixel-um` on the command line.
    Flag,
    /// The model default.
    Default,
}

impl PixelSizeSource {
    /// Table name.
    pub fn as_str(&self) -> &'static str {
        match self {
            PixelSizeSource::Tiff => "tiff",
            PixelSizeSource::Imagej => "imagej",
            PixelSizeSource::Flag => "flag",
            PixelSizeSource::Default => "default",
        }
    }
}

/// What an ImageJ description says.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImagejInfo {
    /// Length of the unit in µm (`unit=micron` → 1), when recognised.
    pub unit_um: Option<f64>,
    /// `spacing=` (z step) in µm, when a unit is known.
    pub z_spacing_um: Option<f64>,
    /// `images=`.
    pub images: Option<usize>,
    /// `channels=`.
    pub channels: Option<usize>,
}

/// Parse an ImageJ ImageDescription (`ImageJ=...` then `key=value` lines).
/// Returns `None` when the text is not an ImageJ description.
pub fn parse_imagej_description(text: &str) -> Option<ImagejInfo> {
    if !text.trim_start().starts_with("ImageJ") {
        return None;
    }
    let mut info = ImagejInfo::default();
    let mut spacing = None;
    for line in text.lines() {
        let Some((k, v)) = line.split_once('=') else {
            continue;
        };
        let v = v.trim();
        match k.trim() {
            "unit" => info.unit_um = unit_in_um(v),
            "spacing" => spacing = v.parse::<f64>().ok(),
            "images" => info.images = v.parse().ok(),
            "channels" => info.channels = v.parse().ok(),
            _ => {}
        }
    }
    info.z_spacing_um = info.unit_um.zip(spacing).map(|(u, s)| u * s);
    Some(info)
}

/// Length of a unit name in µm.
pub fn unit_in_um(unit: &str) -> Option<f64> {
    match unit.trim().trim_matches('"').to_ascii_lowercase().as_str() {
        "micron" | "microns" | "um" | "µm" | "μm" | "\\u00b5m" | "micrometer" | "micrometre" => {
            Some(1.0)
        }
        "nm" | "nanometer" | "nanometre" => Some(1e-3),
        "inch" | "in" => Some(25_400.0),
        "mm" | "millimeter" | "millimetre" => Some(1e3),
        "cm" => Some(1e4),
        "m" | "meter" | "metre" => Some(1e6),
        _ => None,
    }
}

/// Pixel size from TIFF tags: XResolution (pixels per unit), ResolutionUnit
/// (1 none, 2 inch, 3 cm) and the ImageJ description if any.
pub fn from_tiff_tags(
    x_resolution: Option<f64>,
    resolution_unit: Option<u16>,
    imagej: Option<&ImagejInfo>,
) -> Option<(f64, PixelSizeSource)> {
    let xres = x_resolution.filter(|r| r.is_finite() && *r > 0.0)?;
    if let Some(unit) = imagej.and_then(|i| i.unit_um) {
        return Some((unit / xres, PixelSizeSource::Imagej));
    }
    match resolution_unit.unwrap_or(2) {
        2 => Some((25_400.0 / xres, PixelSizeSource::Tiff)),
        3 => Some((10_000.0 / xres, PixelSizeSource::Tiff)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imagej_description_and_tags() {
        let d = "ImageJ=1.54f\nimages=5\nslices=5\nunit=micron\nspacing=0.5\nloop=false\n";
        let info = parse_imagej_description(d).unwrap();
        assert_eq!(info.unit_um, Some(1.0));
        assert_eq!(info.z_spacing_um, Some(0.5));
        assert_eq!(info.images, Some(5));
        let (p, s) = from_tiff_tags(Some(4.0), Some(1), Some(&info)).unwrap();
        assert!((p - 0.25).abs() < 1e-12 && s == PixelSizeSource::Imagej);
        // 40000 px/cm = 0.25 µm.
        let (p, s) = from_tiff_tags(Some(40_000.0), Some(3), None).unwrap();
        assert!((p - 0.25).abs() < 1e-12 && s == PixelSizeSource::Tiff);
        // Unit "none" and no ImageJ unit: no physical size.
        assert!(from_tiff_tags(Some(4.0), Some(1), None).is_none());
        assert!(parse_imagej_description("hello").is_none());
        assert_eq!(unit_in_um("nm"), Some(1e-3));
    }
}
