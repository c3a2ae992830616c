//! ImageJ's binary ROI format (`.roi`, as written by ImageJ's RoiEncoder
//! and read by its RoiDecoder; the layout is the one the RoiDecoder API
//! documentation publishes): a 64-byte big-endian header, the
//! coordinates, a second 64-byte header and the name.
//!
//! Header: `Iout`, version, type, the integer bounds (top, left, bottom,
//! right), the point count, stroke colour, options, the stack position and
//! the offset of the second header. Coordinates: x then y as 16-bit
//! offsets from (left, top), followed — with the sub-pixel option — by x
//! then y as absolute 32-bit floats, which ImageJ reads in preference.
//! Second header: channel, slice and frame positions (1-based, 0 = all),
//! then the name's offset and length (UTF-16 characters).
//!
//! Coordinates are ImageJ's: the origin is the top-left corner of the
//! top-left pixel, so the centre of pixel (i, j) is (i + 0.5, j + 0.5).
//! [`Roi::from_centres`] takes rouleau's pixel-centre coordinates and adds
//! the half pixel.

use crate::error::{Error, Result};

/// File format version written (ImageJ 1.52+ reads it; sub-pixel floats since 222).
pub(crate) const VERSION: u16 = 228;
/// Option bit: float coordinates follow the integer ones.
pub(crate) const SUB_PIXEL_RESOLUTION: u16 = 128;
/// Offset of the second header's field in the main header.
const HEADER2_OFFSET_AT: usize = 60;

/// The ROI kinds rouleau writes, with ImageJ's type codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RoiKind {
    /// A closed outline (type 0): cell outlines, once the analysis records them.
    #[allow(dead_code)]
    Polygon,
    /// An open line through the points (type 5).
    Polyline,
    /// Separate points (multi-point, type 10).
    Points,
}

impl RoiKind {
    /// ImageJ's type code.
    pub(crate) fn code(self) -> u8 {
        match self {
            RoiKind::Polygon => 0,
            RoiKind::Polyline => 5,
            RoiKind::Points => 10,
        }
    }
}

/// Stack position in ImageJ's hyperstack terms, each 1-based (0: all).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct StackPosition {
    /// Channel.
    pub(crate) channel: u32,
    /// z-slice.
    pub(crate) slice: u32,
    /// Time frame.
    pub(crate) frame: u32,
}

/// One ROI.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Roi {
    /// Name shown in the ROI Manager.
    pub(crate) name: String,
    /// Kind.
    pub(crate) kind: RoiKind,
    /// Points in ImageJ coordinates (pixel corners at integers).
    pub(crate) points: Vec<[f32; 2]>,
    /// Stroke colour, ARGB.
    pub(crate) stroke_argb: u32,
    /// Position in a stack (all zero for a single image).
    pub(crate) position: StackPosition,
}

impl Roi {
    /// A ROI from points in rouleau's convention (pixel centres at
    /// integers): half a pixel is added to each coordinate.
    pub(crate) fn from_centres(
        name: String,
        kind: RoiKind,
        centres: &[[f64; 2]],
        stroke_argb: u32,
        position: StackPosition,
    ) -> Self {
        Roi {
            name,
            kind,
            points: centres
                .iter()
                .map(|p| [(p[0] + 0.5) as f32, (p[1] + 0.5) as f32])
                .collect(),
            stroke_argb,
            position,
        }
    }

    /// The `.roi` file bytes.
    pub(crate) fn encode(&self) -> Result<Vec<u8>> {
        let bad = |m: String| Error::output(format!("ROI {}", self.name), m);
        let n = self.points.len();
        if n == 0 || n > u16::MAX as usize {
            return Err(bad(format!("{n} points (1..=65535)")));
        }
        if self.points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(bad("a coordinate is not finite".into()));
        }
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for p in &self.points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let (left, top) = (lo[0].floor(), lo[1].floor());
        let (right, bottom) = (hi[0].ceil(), hi[1].ceil());
        let fits = |v: f32| (i16::MIN as f32..=i16::MAX as f32).contains(&v);
        if ![left, top, right, bottom].into_iter().all(fits) {
            return Err(bad("coordinates outside ImageJ's 16-bit bounds".into()));
        }
        let header2_at = 64 + 4 * n + 8 * n;
        let name: Vec<u16> = self.name.encode_utf16().collect();
        let mut b = vec![0u8; header2_at + 64 + 2 * name.len()];
        b[0..4].copy_from_slice(b"Iout");
        put16(&mut b, 4, VERSION);
        b[6] = self.kind.code();
        put16(&mut b, 8, top as i16 as u16);
        put16(&mut b, 10, left as i16 as u16);
        put16(&mut b, 12, bottom as i16 as u16);
        put16(&mut b, 14, right as i16 as u16);
        put16(&mut b, 16, n as u16);
        put32(&mut b, 40, self.stroke_argb);
        put16(&mut b, 50, SUB_PIXEL_RESOLUTION);
        put32(&mut b, HEADER2_OFFSET_AT, header2_at as u32);
        for (i, p) in self.points.iter().enumerate() {
            put16(&mut b, 64 + 2 * i, (p[0] - left) as i16 as u16);
            put16(&mut b, 64 + 2 * (n + i), (p[1] - top) as i16 as u16);
            put32(&mut b, 64 + 4 * n + 4 * i, p[0].to_bits());
            put32(&mut b, 64 + 8 * n + 4 * i, p[1].to_bits());
        }
        let h2 = header2_at;
        put32(&mut b, h2, self.position.channel);
        put32(&mut b, h2 + 4, self.position.slice);
        put32(&mut b, h2 + 8, self.position.frame);
        put32(&mut b, h2 + 12, (h2 + 64) as u32);
        put32(&mut b, h2 + 16, name.len() as u32);
        for (i, c) in name.iter().enumerate() {
            put16(&mut b, h2 + 64 + 2 * i, *c);
        }
        Ok(b)
    }
}

fn put16(b: &mut [u8], at: usize, v: u16) {
    b[at..at + 2].copy_from_slice(&v.to_be_bytes());
}

fn put32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_be_bytes());
}

/// A RoiSet: the ROIs as `<name>.roi` entries of a stored ZIP archive, the
/// file ImageJ's ROI Manager opens (File › Open, or drag onto Fiji).
pub(crate) fn roi_set_zip(rois: &[Roi]) -> Result<Vec<u8>> {
    let entries = rois
        .iter()
        .map(|r| Ok((format!("{}.roi", r.name), r.encode()?)))
        .collect::<Result<Vec<_>>>()?;
    super::zip_store::zip_stored(&entries)
}

#[cfg(test)]
#[path = "../../tests/common/imagej_roi_reader.rs"]
pub(crate) mod reader;

#[cfg(test)]
mod tests {
    use super::reader::{read_roi, read_roi_set};
    use super::*;

    fn sample(kind: RoiKind) -> Roi {
        Roi::from_centres(
            "img_a0_i1_interface".into(),
            kind,
            &[[10.0, 20.25], [11.5, 21.0], [13.0, 19.75]],
            0xFFFF_DC00,
            StackPosition {
                channel: 2,
                slice: 3,
                frame: 1,
            },
        )
    }

    /// Every field the reader (written from the published layout) finds is
    /// the one written, the points half a pixel off rouleau's centres.
    #[test]
    fn a_roi_round_trips_through_the_reader() {
        for kind in [RoiKind::Polygon, RoiKind::Polyline, RoiKind::Points] {
            let roi = sample(kind);
            let back = read_roi(&roi.encode().unwrap()).unwrap();
            assert_eq!(back.name, roi.name);
            assert_eq!(back.type_code, kind.code());
            assert_eq!(back.version, VERSION);
            assert_eq!(back.stroke_argb, 0xFFFF_DC00);
            assert_eq!((back.channel, back.slice, back.frame), (2, 3, 1));
            assert_eq!(
                (back.left, back.top, back.right, back.bottom),
                (10, 20, 14, 22)
            );
            let want = [[10.5, 20.75], [12.0, 21.5], [13.5, 20.25]];
            assert_eq!(back.points.len(), 3);
            for (p, w) in back.points.iter().zip(want) {
                assert!((p[0] - w[0]).abs() < 1e-6 && (p[1] - w[1]).abs() < 1e-6);
            }
            // The integer coordinates agree with the floats to a pixel.
            for (p, q) in back.points.iter().zip(&back.integer_points) {
                assert!((p[0] - q[0] as f32).abs() < 1.0 && (p[1] - q[1] as f32).abs() < 1.0);
            }
        }
    }

    #[test]
    fn a_set_round_trips_in_order() {
        let rois = vec![sample(RoiKind::Polyline), {
            let mut r = sample(RoiKind::Points);
            r.name = "img_a0_i1_junctions".into();
            r
        }];
        let back = read_roi_set(&roi_set_zip(&rois).unwrap()).unwrap();
        let names: Vec<&str> = back.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            ["img_a0_i1_interface.roi", "img_a0_i1_junctions.roi"]
        );
        assert_eq!(back[1].1.type_code, 10);
    }

    #[test]
    fn empty_or_unbounded_rois_are_refused() {
        let mut r = sample(RoiKind::Polyline);
        r.points.clear();
        assert!(r.encode().is_err());
        r.points = vec![[f32::NAN, 0.0]];
        assert!(r.encode().is_err());
        r.points = vec![[1e6, 0.0]];
        assert!(r.encode().is_err());
    }
}
