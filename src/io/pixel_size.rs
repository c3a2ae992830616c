//! Pixel size of an image, where it came from (`pixel_size_source`), and
//! whether what a file states is a calibration at all.
//!
//! Precedence: `--pixel-um` (`flag`) > the microscope's own metadata (`lif`:
//! the LIF XML, Length/(N−1) per dimension as Leica's software reads it;
//! `lsm`: Zeiss CZ_LSMINFO voxel sizes; `ome`: OME-XML PhysicalSizeX/Y with
//! their units) > an ImageJ description with a length unit (`imagej`:
//! XResolution read as pixels per `unit`) > the TIFF resolution tags with a
//! physical ResolutionUnit (`tiff`) > the model default (`default`, 0.25 µm:
//! the paper's 4 px/µm).
//!
//! What is not a calibration (each becomes a warning when nothing better is
//! found): a resolution in inch at ≤ 600 dpi, or the same density in cm
//! (72/96/300 dpi are what screen, print and photo software write when they
//! know nothing; a confocal pixel of 0.1–1 µm is 25 000–250 000 dpi); an
//! XResolution without a unit (ResolutionUnit absent or "none" and no ImageJ
//! unit); and any pixel outside 0.01–10 µm (below the optics, above a cell).
//! Two accepted statements that differ by more than 1 % are a warning naming
//! both; the one of higher precedence is used.

use serde::{Deserialize, Serialize};

/// Where a pixel size came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PixelSizeSource {
    /// TIFF XResolution + ResolutionUnit (inch or cm).
    Tiff,
    /// ImageJ description (`unit=`) with XResolution.
    Imagej,
    /// OME-XML PhysicalSizeX/Y.
    Ome,
    /// Zeiss LSM (CZ_LSMINFO voxel sizes).
    Lsm,
    /// Leica LIF XML.
    Lif,
    /// `--pixel-um` on the command line.
    Flag,
    /// The model default.
    Default,
}

impl PixelSizeSource {
    /// Table name.
    pub(crate) fn as_str(&self) -> &'static str {
        match self {
            PixelSizeSource::Tiff => "tiff",
            PixelSizeSource::Imagej => "imagej",
            PixelSizeSource::Ome => "ome",
            PixelSizeSource::Lsm => "lsm",
            PixelSizeSource::Lif => "lif",
            PixelSizeSource::Flag => "flag",
            PixelSizeSource::Default => "default",
        }
    }
}

/// Smallest pixel taken as a calibration (µm).
pub(crate) const MIN_PIXEL_UM: f64 = 0.01;
/// Largest pixel taken as a calibration (µm).
pub(crate) const MAX_PIXEL_UM: f64 = 10.0;
/// Resolutions at or below this many pixels per inch are placeholders.
pub(crate) const PLACEHOLDER_DPI: f64 = 600.0;
/// Relative difference above which two statements disagree.
const DISAGREE: f64 = 0.01;

/// A pixel size a file states, accepted as a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Stated {
    /// Who states it.
    pub(crate) source: PixelSizeSource,
    /// Pixel width (µm).
    pub(crate) x_um: f64,
    /// Pixel height (µm); for an x–z picture, the z step.
    pub(crate) y_um: f64,
}

/// What a file says about its pixel size, before judging.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Evidence {
    /// Statements accepted as calibrations.
    pub(crate) stated: Vec<Stated>,
    /// Statements that are not calibrations, said plainly.
    pub(crate) rejected: Vec<String>,
    /// z step (µm), when the file states one.
    pub(crate) z_um: Option<f64>,
}

impl Evidence {
    /// Offer a statement: kept when both sizes are in 0.01–10 µm, else
    /// recorded as rejected (`what` names where it was found).
    pub(crate) fn offer(&mut self, source: PixelSizeSource, x_um: f64, y_um: f64, what: &str) {
        let ok = |p: f64| p.is_finite() && (MIN_PIXEL_UM..=MAX_PIXEL_UM).contains(&p);
        if ok(x_um) && ok(y_um) {
            self.stated.push(Stated { source, x_um, y_um });
        } else {
            self.rejected.push(format!(
                "{what} gives a pixel of {} µm, outside {MIN_PIXEL_UM}–{MAX_PIXEL_UM} µm",
                if x_um == y_um || !y_um.is_finite() {
                    short(x_um)
                } else {
                    format!("{} x {}", short(x_um), short(y_um))
                }
            ));
        }
    }

    /// Offer the TIFF resolution tags: X/YResolution in pixels per unit,
    /// ResolutionUnit 1 none, 2 inch, 3 cm (`None`: the tag is absent).
    pub(crate) fn offer_tiff_tags(
        &mut self,
        xres: Option<f64>,
        yres: Option<f64>,
        unit: Option<u16>,
    ) {
        let Some(x) = xres.filter(|r| r.is_finite() && *r > 0.0) else {
            return;
        };
        let y = yres.filter(|r| r.is_finite() && *r > 0.0).unwrap_or(x);
        let per_inch = match unit {
            Some(2) => 1.0,
            Some(3) => 2.54,
            other => {
                let what = if other.is_none() {
                    "without ResolutionUnit"
                } else {
                    "with ResolutionUnit none"
                };
                self.rejected.push(format!(
                    "XResolution {} {what} is not a length calibration",
                    short(x)
                ));
                return;
            }
        };
        let dpi = x * per_inch;
        if dpi <= PLACEHOLDER_DPI {
            self.rejected.push(format!(
                "TIFF resolution {} dpi is a screen/print placeholder, not a microscope calibration",
                short(dpi)
            ));
            return;
        }
        let um = if per_inch == 1.0 { 25_400.0 } else { 10_000.0 };
        self.offer(
            PixelSizeSource::Tiff,
            um / x,
            um / y,
            "the TIFF resolution tags",
        );
    }
}

/// The pixel size used for a series, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Pixel width (µm).
    pub pixel_um: f64,
    /// Pixel height (µm): equal to `pixel_um` unless the pixels are not square.
    pub pixel_y_um: f64,
    /// z step (µm), when stated.
    pub z_um: Option<f64>,
    /// Where `pixel_um` came from.
    pub source: PixelSizeSource,
    /// What the reader doubts: rejected or disagreeing statements.
    pub warnings: Vec<String>,
}

impl Calibration {
    /// Whether the pixels are square (within 1 %).
    pub fn is_square(&self) -> bool {
        rel_diff(self.pixel_um, self.pixel_y_um) <= DISAGREE
    }
}

/// Judge `evidence`: `flag` overrides, else the accepted statement of
/// highest precedence, else `default_um`. With a flag, a non-square file
/// keeps its aspect ratio (the flag sets the width).
pub(crate) fn resolve(evidence: &Evidence, flag: Option<f64>, default_um: f64) -> Calibration {
    let mut stated = evidence.stated.clone();
    stated.sort_by_key(|s| rank(s.source));
    let best = stated.first().copied();
    let mut warnings = Vec::new();
    let (pixel_um, pixel_y_um, source) = match (flag, best) {
        (Some(p), Some(b)) => {
            if rel_diff(p, b.x_um) > DISAGREE {
                warnings.push(format!(
                    "--pixel-um {} overrides the file's {} µm ({})",
                    short(p),
                    short(b.x_um),
                    b.source.as_str()
                ));
            }
            (p, p * b.y_um / b.x_um, PixelSizeSource::Flag)
        }
        (Some(p), None) => (p, p, PixelSizeSource::Flag),
        (None, Some(b)) => (b.x_um, b.y_um, b.source),
        (None, None) => {
            for r in &evidence.rejected {
                warnings.push(format!("{r}; used the default {} µm", short(default_um)));
            }
            (default_um, default_um, PixelSizeSource::Default)
        }
    };
    if let Some(b) = best {
        for s in stated.iter().skip(1) {
            if s.source != b.source && rel_diff(s.x_um, b.x_um) > DISAGREE {
                warnings.push(format!(
                    "pixel size disagrees: {} says {} µm, {} says {} µm; {} taken",
                    b.source.as_str(),
                    short(b.x_um),
                    s.source.as_str(),
                    short(s.x_um),
                    b.source.as_str()
                ));
            }
        }
    }
    Calibration {
        pixel_um,
        pixel_y_um,
        z_um: evidence.z_um,
        source,
        warnings,
    }
}

fn rank(s: PixelSizeSource) -> u8 {
    match s {
        PixelSizeSource::Flag => 0,
        PixelSizeSource::Lif | PixelSizeSource::Lsm | PixelSizeSource::Ome => 1,
        PixelSizeSource::Imagej => 2,
        PixelSizeSource::Tiff => 3,
        PixelSizeSource::Default => 4,
    }
}

fn rel_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

/// A number in at most 6 significant digits, for messages.
pub(crate) fn short(v: f64) -> String {
    if v == 0.0 || (1e-3..1e9).contains(&v.abs()) {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.3e}")
    }
}

/// Length of a unit name in µm.
pub(crate) fn unit_in_um(unit: &str) -> Option<f64> {
    match unit.trim().trim_matches('"').to_ascii_lowercase().as_str() {
        "micron" | "microns" | "um" | "µm" | "μm" | "\\u00b5m" | "micrometer" | "micrometre" => {
            Some(1.0)
        }
        "nm" | "nanometer" | "nanometre" => Some(1e-3),
        "pm" | "picometer" | "picometre" => Some(1e-6),
        "å" | "angstrom" => Some(1e-4),
        "inch" | "in" => Some(25_400.0),
        "mm" | "millimeter" | "millimetre" => Some(1e3),
        "cm" | "centimeter" | "centimetre" => Some(1e4),
        "m" | "meter" | "metre" => Some(1e6),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use PixelSizeSource as S;

    fn tags(x: f64, unit: Option<u16>) -> Calibration {
        let mut e = Evidence::default();
        e.offer_tiff_tags(Some(x), None, unit);
        resolve(&e, None, 0.25)
    }

    #[test]
    fn tags_in_cm_and_inch_calibrate_placeholders_do_not() {
        // 40000 px/cm = 0.25 µm; 101600 dpi = 0.25 µm.
        let c = tags(40_000.0, Some(3));
        assert!((c.pixel_um - 0.25).abs() < 1e-12 && c.source == S::Tiff);
        assert!(c.warnings.is_empty());
        let c = tags(101_600.0, Some(2));
        assert!((c.pixel_um - 0.25).abs() < 1e-12 && c.source == S::Tiff);
        for (x, unit, word) in [
            (72.0, Some(2), "72 dpi"),
            (600.0, Some(2), "600 dpi"),
            (118.11, Some(3), "299.9994 dpi"),
            (4.0, Some(1), "ResolutionUnit none"),
            (4.0, None, "without ResolutionUnit"),
        ] {
            let c = tags(x, unit);
            assert_eq!(c.source, S::Default, "{x} {unit:?}");
            assert_eq!(c.pixel_um, 0.25);
            assert_eq!(c.warnings.len(), 1);
            assert!(c.warnings[0].contains(word), "{:?}", c.warnings);
        }
        // 1e8 px/cm = 0.0001 µm: absurd.
        let c = tags(1e8, Some(3));
        assert_eq!(c.source, S::Default);
        assert!(c.warnings[0].contains("outside"), "{:?}", c.warnings);
    }

    #[test]
    fn precedence_and_disagreement() {
        let mut e = Evidence::default();
        e.offer(S::Tiff, 0.25, 0.25, "tags");
        e.offer(S::Imagej, 0.2, 0.2, "imagej");
        e.offer(S::Ome, 0.2, 0.2, "ome");
        let c = resolve(&e, None, 0.1);
        assert_eq!((c.source, c.pixel_um), (S::Ome, 0.2));
        // The tags disagree with OME (ImageJ agrees): one warning naming both.
        assert_eq!(c.warnings.len(), 1, "{:?}", c.warnings);
        assert!(c.warnings[0].contains("ome says 0.2") && c.warnings[0].contains("tiff says 0.25"));
        let f = resolve(&e, Some(0.3), 0.1);
        assert_eq!((f.source, f.pixel_um), (S::Flag, 0.3));
        assert!(f.warnings[0].contains("overrides"));
        // Non-square: the flag sets the width and keeps the aspect.
        let mut xz = Evidence::default();
        xz.offer(S::Lif, 0.1, 0.3, "lif");
        let c = resolve(&xz, Some(0.2), 0.25);
        assert!(!c.is_square() && (c.pixel_y_um - 0.6).abs() < 1e-12);
    }

    #[test]
    fn units_and_numbers() {
        assert_eq!(unit_in_um("nm"), Some(1e-3));
        assert_eq!(unit_in_um("µm"), Some(1.0));
        assert_eq!(unit_in_um("pixel"), None);
        assert_eq!(short(0.25), "0.25");
        assert_eq!(short(72.0), "72");
        assert_eq!(short(1e-7), "1.000e-7");
    }
}
