//! The directories of a TIFF and their pixels, through the `tiff` crate:
//! 1–64-bit integer and 32/64-bit float samples, uncompressed, LZW,
//! Deflate, PackBits, JPEG and Zstd (the crate's `zstd` feature); each
//! sample of a pixel (RGB, 2-channel, planar or interleaved) is a channel.
//! Other codecs are refused by name (LZMA, WebP, JPEG 2000, JPEG XL, LERC).
//!
//! Only the main directory chain is read: sub-IFDs (OME-TIFF pyramids) are
//! never followed, and directories marked reduced-resolution or mask
//! (NewSubfileType bits 0/2, OldSubfileType 2: LSM thumbnails, pyramid
//! levels) are listed as skipped. A palette image (Photometric 3, Fiji's
//! 8-bit exports with a LUT) is read as its indices — the index is the
//! intensity — by presenting its Photometric entry as BlackIsZero to the
//! decoder (the `tiff` crate refuses palette images).
//!
//! Bounded: a directory's decoded size is checked against
//! [`MAX_PLANE_PIXELS`] and, uncompressed, against the file's length,
//! before anything is allocated; the chain stops at [`MAX_PAGES`].

use super::source::{ReadSeek, MAX_PLANE_PIXELS};
use crate::raster::Gray;
use std::io::{Read, Seek, SeekFrom};
use tiff::decoder::ifd::Value;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::ColorType;

/// Directories beyond this are not read (a guard against corrupt chains).
pub(crate) const MAX_PAGES: usize = 100_000;

/// One directory of the main chain.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TiffDir {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) samples: usize,
    /// Reduced-resolution or mask directory (skipped).
    pub(crate) reduced: bool,
    /// Why the directory cannot be read, when it cannot.
    pub(crate) error: Option<String>,
}

/// What the first directory says beside its pixels.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct TiffHead {
    pub(crate) description: Option<String>,
    pub(crate) xres: Option<f64>,
    pub(crate) yres: Option<f64>,
    pub(crate) unit: Option<u16>,
    /// CZ_LSMINFO (tag 34412), raw.
    pub(crate) lsm: Option<Vec<u8>>,
}

/// Byte order and classic/Big TIFF, from the header.
#[derive(Debug, Clone, Copy)]
struct Layout {
    little: bool,
    big: bool,
}

/// An open TIFF.
pub(crate) struct TiffFile {
    dec: Decoder<Patched>,
    len: u64,
    pub(crate) dirs: Vec<TiffDir>,
    pub(crate) head: TiffHead,
    /// Why the directory chain stopped early, when it did.
    pub(crate) chain_error: Option<String>,
    cache: Option<(usize, Vec<Gray>)>,
}

/// A reader that shows a few patched bytes over the file.
pub(crate) struct Patched {
    inner: Box<dyn ReadSeek>,
    pos: u64,
    patches: Vec<(u64, [u8; 2])>,
}

impl Read for Patched {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &(at, b) in &self.patches {
            for (k, &v) in b.iter().enumerate() {
                let p = at + k as u64;
                if p >= self.pos && p < self.pos + n as u64 {
                    buf[(p - self.pos) as usize] = v;
                }
            }
        }
        self.pos += n as u64;
        Ok(n)
    }
}

impl Seek for Patched {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.inner.seek(to)?;
        Ok(self.pos)
    }
}

fn limits() -> Limits {
    let mut l = Limits::default();
    l.decoding_buffer_size = MAX_PLANE_PIXELS * 8;
    l.ifd_value_size = 64 << 20;
    l.intermediate_buffer_size = 1 << 30;
    l
}

fn codec_name(c: u16) -> Option<&'static str> {
    Some(match c {
        34925 => "LZMA",
        50001 | 34927 => "WebP",
        33003 | 33004 | 33005 | 34712 => "JPEG 2000",
        50002 | 52546 => "JPEG XL",
        34887..=34889 => "LERC",
        _ => return None,
    })
}

/// Whether the first bytes are a TIFF's (classic or BigTIFF).
pub(crate) fn is_tiff(b: &[u8]) -> bool {
    b.len() >= 4
        && (b[..4] == *b"II*\0"
            || b[..4] == *b"MM\0*"
            || b[..4] == *b"II+\0"
            || b[..4] == *b"MM\0+")
}

impl TiffFile {
    /// Walk the main directory chain.
    pub(crate) fn open(mut inner: Box<dyn ReadSeek>, len: u64) -> Result<TiffFile, String> {
        let mut magic = [0u8; 4];
        inner
            .seek(SeekFrom::Start(0))
            .and_then(|_| inner.read_exact(&mut magic))
            .and_then(|_| inner.seek(SeekFrom::Start(0)))
            .map_err(|e| format!("cannot read the TIFF header: {e}"))?;
        let layout = Layout {
            little: magic[0] == b'I',
            big: magic[2] == 0x2B || magic[3] == 0x2B,
        };
        let reader = Patched {
            inner,
            pos: 0,
            patches: Vec::new(),
        };
        let mut dec = Decoder::new(reader)
            .map_err(|e| format!("not a readable TIFF: {e}"))?
            .with_limits(limits());
        let head = read_head(&mut dec);
        let mut dirs = Vec::new();
        let mut chain_error = None;
        let mut patches = Vec::new();
        loop {
            let (dir, patch) = describe(&mut dec, layout);
            dirs.push(dir);
            patches.extend(patch);
            if !dec.more_images() || dirs.len() >= MAX_PAGES {
                break;
            }
            if let Err(e) = dec.next_image() {
                chain_error = Some(format!("directory {} cannot be read: {e}", dirs.len()));
                break;
            }
        }
        dec.inner().patches = patches;
        Ok(TiffFile {
            dec,
            len,
            dirs,
            head,
            chain_error,
            cache: None,
        })
    }

    /// Decode directory `index`: one page per sample.
    pub(crate) fn decode(&mut self, index: usize) -> Result<&[Gray], String> {
        if self.cache.as_ref().is_none_or(|c| c.0 != index) {
            self.cache = None;
            let pages = self.decode_uncached(index)?;
            self.cache = Some((index, pages));
        }
        Ok(self.cache.as_ref().map(|c| c.1.as_slice()).unwrap_or(&[]))
    }

    fn decode_uncached(&mut self, index: usize) -> Result<Vec<Gray>, String> {
        let dir = self
            .dirs
            .get(index)
            .ok_or_else(|| format!("directory {index} missing"))?;
        if let Some(e) = &dir.error {
            return Err(e.clone());
        }
        let (w, h, s) = (dir.width, dir.height, dir.samples);
        self.dec
            .seek_to_image(index)
            .map_err(|e| format!("cannot read the page's directory: {e}"))?;
        let compression = self
            .dec
            .find_tag_unsigned::<u16>(Tag::Compression)
            .ok()
            .flatten()
            .unwrap_or(1);
        if let Some(name) = codec_name(compression) {
            return Err(format!(
                "{name}-compressed (Compression {compression}), which this build does not decode; \
                 re-save it uncompressed or with LZW, Deflate or Zstd"
            ));
        }
        let bits = self
            .dec
            .find_tag_unsigned_vec::<u16>(Tag::BitsPerSample)
            .ok()
            .flatten()
            .and_then(|v| v.first().copied())
            .unwrap_or(1) as u64;
        let bytes = (w as u64 * h as u64 * s as u64 * bits).div_ceil(8);
        if compression == 1 && bytes > self.len {
            return Err(format!(
                "declares {w} x {h} x {s} samples of {bits} bits ({bytes} bytes), the file has {}",
                self.len
            ));
        }
        let mut result = DecodingResult::U8(Vec::new());
        let layout = self
            .dec
            .read_image_to_buffer(&mut result)
            .map_err(|e| format!("cannot decode pixels: {e}"))?;
        if result.as_buffer(0).as_bytes().len() < layout.complete_len {
            return Err("planar channels larger than the decoding budget".into());
        }
        let values: Vec<f32> = match result {
            DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
            DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
            DecodingResult::U32(v) => v.into_iter().map(|x| x as f32).collect(),
            DecodingResult::U64(v) => v.into_iter().map(|x| x as f32).collect(),
            DecodingResult::I8(v) => v.into_iter().map(f32::from).collect(),
            DecodingResult::I16(v) => v.into_iter().map(f32::from).collect(),
            DecodingResult::I32(v) => v.into_iter().map(|x| x as f32).collect(),
            DecodingResult::I64(v) => v.into_iter().map(|x| x as f32).collect(),
            DecodingResult::F32(v) => v,
            DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
            _ => return Err("unsupported sample format".into()),
        };
        let n = w * h;
        if values.len() < n * s {
            return Err(format!(
                "truncated pixel data ({} of {} samples)",
                values.len(),
                n * s
            ));
        }
        let planar = self
            .dec
            .find_tag_unsigned::<u16>(Tag::PlanarConfiguration)
            .ok()
            .flatten()
            == Some(2);
        Ok((0..s)
            .map(|k| Gray {
                width: w,
                height: h,
                data: if planar {
                    values[k * n..(k + 1) * n].to_vec()
                } else {
                    values.iter().skip(k).step_by(s).take(n).copied().collect()
                },
            })
            .collect())
    }
}

fn read_head(dec: &mut Decoder<Patched>) -> TiffHead {
    let rational = |v: Option<Value>| match v {
        Some(Value::Rational(n, d)) if d != 0 => Some(n as f64 / d as f64),
        Some(v) => v.into_f64().ok(),
        None => None,
    };
    let description = match dec.find_tag(Tag::ImageDescription) {
        Ok(Some(Value::Ascii(s))) => Some(s),
        _ => None,
    };
    let xres = rational(dec.find_tag(Tag::XResolution).ok().flatten());
    let yres = rational(dec.find_tag(Tag::YResolution).ok().flatten());
    let unit = dec
        .find_tag_unsigned::<u16>(Tag::ResolutionUnit)
        .ok()
        .flatten();
    let lsm = match dec.find_tag(Tag::Unknown(34412)) {
        Ok(Some(Value::List(items))) => items
            .into_iter()
            .map(|v| match v {
                Value::Byte(b) => Some(b),
                Value::SignedByte(b) => Some(b as u8),
                _ => None,
            })
            .collect::<Option<Vec<u8>>>(),
        // Written as one LONG: the record's offset.
        Ok(Some(Value::Unsigned(off) | Value::Ifd(off))) => {
            let mut b = vec![0u8; super::lsm::LSM_INFO_HEAD];
            let r = dec.inner();
            (r.seek(SeekFrom::Start(off as u64)).is_ok() && r.read_exact(&mut b).is_ok())
                .then_some(b)
        }
        _ => None,
    };
    TiffHead {
        description,
        xres,
        yres,
        unit,
        lsm,
    }
}

/// Describe the current directory; a palette directory also gives the
/// patch that presents it as grayscale.
fn describe(dec: &mut Decoder<Patched>, layout: Layout) -> (TiffDir, Option<(u64, [u8; 2])>) {
    let subfile = dec
        .find_tag_unsigned::<u32>(Tag::NewSubfileType)
        .ok()
        .flatten()
        .unwrap_or(0);
    let old = dec
        .find_tag_unsigned::<u16>(Tag::Unknown(255))
        .ok()
        .flatten();
    let reduced = subfile & 0b101 != 0 || old == Some(2);
    let photometric = dec
        .find_tag_unsigned::<u16>(Tag::PhotometricInterpretation)
        .ok()
        .flatten();
    let patch = if photometric == Some(3) {
        photometric_entry(dec, layout).map(|at| {
            let one = if layout.little {
                1u16.to_le_bytes()
            } else {
                1u16.to_be_bytes()
            };
            (at, one)
        })
    } else {
        None
    };
    let mut dir = TiffDir {
        width: 0,
        height: 0,
        samples: 1,
        reduced,
        error: None,
    };
    match dec.dimensions() {
        Ok((w, h)) if w > 0 && h > 0 => {
            dir.width = w as usize;
            dir.height = h as usize;
        }
        Ok((w, h)) => dir.error = Some(format!("zero-size image ({w}x{h})")),
        Err(e) => dir.error = Some(e.to_string()),
    }
    let samples = match (photometric, dec.colortype()) {
        (Some(3), _) => Ok(1),
        (_, Ok(ColorType::Gray(_))) => Ok(1),
        (_, Ok(ColorType::RGB(_) | ColorType::RGBA(_))) | (_, Ok(ColorType::GrayA(_))) => dec
            .find_tag_unsigned::<u16>(Tag::SamplesPerPixel)
            .ok()
            .flatten()
            .map(usize::from)
            .ok_or("no SamplesPerPixel".to_string()),
        (_, Ok(ColorType::Multiband { num_samples, .. })) => Ok(usize::from(num_samples)),
        (_, Ok(other)) => Err(format!("unsupported colour model {other:?}")),
        (_, Err(e)) => Err(format!("unsupported pixel type: {e}")),
    };
    match samples {
        Ok(s) if (1..=64).contains(&s) => dir.samples = s,
        Ok(s) => dir.error = Some(format!("{s} samples per pixel")),
        Err(e) => {
            dir.error.get_or_insert(e);
        }
    }
    if dir.error.is_none() && dir.width.saturating_mul(dir.height) > MAX_PLANE_PIXELS {
        dir.error = Some(format!(
            "{} x {} pixels is beyond the reader's budget of {MAX_PLANE_PIXELS} per plane",
            dir.width, dir.height
        ));
    }
    (dir, patch)
}

/// File offset of the current directory's PhotometricInterpretation value.
fn photometric_entry(dec: &mut Decoder<Patched>, layout: Layout) -> Option<u64> {
    let ifd = dec.ifd_pointer()?.0;
    let Layout { little, big } = layout;
    let r = dec.inner();
    let (count_len, entry_len, value_at) = if big { (8, 20, 12) } else { (2, 12, 8) };
    let mut c = [0u8; 8];
    r.seek(SeekFrom::Start(ifd)).ok()?;
    r.read_exact(&mut c[..count_len]).ok()?;
    let num = |b: &[u8]| b.iter().rev().fold(0u64, |a, &x| a << 8 | x as u64);
    let rev = |b: &[u8]| -> u64 {
        if little {
            num(b)
        } else {
            b.iter().fold(0u64, |a, &x| a << 8 | x as u64)
        }
    };
    let n = rev(&c[..count_len]).min(4096);
    let mut e = [0u8; 20];
    for k in 0..n {
        let at = ifd + count_len as u64 + k * entry_len;
        r.seek(SeekFrom::Start(at)).ok()?;
        r.read_exact(&mut e[..entry_len as usize]).ok()?;
        if rev(&e[..2]) == 262 {
            return Some(at + value_at);
        }
    }
    None
}
