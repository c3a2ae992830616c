//! The reader entry point: one image file → its series, each with its
//! dimensions (channels, z, t, tiles; x–y or x–z view) and calibration,
//! and its planes read on demand.
//!
//! The format is told by the file's first bytes, not its name: TIFF (then,
//! by what its first directory carries, OME-TIFF [`super::ome`], Zeiss LSM
//! [`super::lsm`], ImageJ hyperstack [`super::imagej`], or plain), Leica
//! LIF ([`super::lif`]) and PNG. A plain TIFF whose directories share one
//! size is one series of z-planes with its samples as channels; one whose
//! sizes differ is one series per directory. A series that cannot be read
//! carries its `problem`; the file's other series are kept.

use super::imagej::{parse_imagej_description, ImagejInfo};
use super::lif::{is_lif, open_lif, LifFile, LifLayout};
use super::lsm::parse_lsm_info;
use super::ome::{is_ome_xml, parse_ome_xml};
use super::pixel_size::{resolve, Calibration, Evidence, PixelSizeSource};
use super::tiff_pages::{is_tiff, TiffFile};
use crate::error::{Error, Result};
use crate::raster::Gray;
use serde::Serialize;
use std::io::{BufReader, Cursor, Read, Seek};
use std::path::{Path, PathBuf};

/// Pixels per plane beyond which a plane is refused (1 GiB of f32).
pub(crate) const MAX_PLANE_PIXELS: usize = 1 << 28;

/// A reader the formats can seek in.
pub(crate) trait ReadSeek: Read + Seek + Send {}
impl<T: Read + Seek + Send> ReadSeek for T {}

/// The kind of file, as told by its content.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// TIFF without microscope metadata.
    Tiff,
    /// TIFF with an ImageJ description.
    Imagej,
    /// OME-TIFF.
    Ome,
    /// Zeiss LSM.
    Lsm,
    /// Leica LIF.
    Lif,
    /// PNG.
    Png,
}

/// What the picture's rows are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// Rows are y (a plane at one z).
    Xy,
    /// Rows are z (a side view).
    Xz,
}

/// Sizes of a series beyond its picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dims {
    /// Channels.
    pub channels: usize,
    /// z-planes.
    pub z: usize,
    /// Time points.
    pub t: usize,
    /// Tiles (mosaic positions, and any other counted dimension).
    pub tiles: usize,
}

impl Dims {
    /// Planes of one channel.
    pub fn planes_per_channel(&self) -> usize {
        self.z * self.t * self.tiles
    }
}

/// One plane of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlaneIndex {
    /// Channel.
    pub channel: usize,
    /// z-plane.
    pub z: usize,
    /// Time point.
    pub t: usize,
    /// Tile.
    pub tile: usize,
}

#[derive(Debug, Clone, PartialEq)]
enum Planes {
    /// (directory, sample) per plane, indexed c + C·(z + Z·(t + T·tile)).
    Tiff(Vec<Option<(usize, usize)>>),
    Lif(LifLayout),
    Png,
}

/// One series (image) of a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Position in the file (0-based).
    pub index: usize,
    /// Its name in the file (LIF element path, OME Image name), else empty.
    pub name: String,
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels; z steps in an x–z view).
    pub height: usize,
    /// Channels, z, t, tiles.
    pub dims: Dims,
    /// x–y or x–z.
    pub view: View,
    /// Pixel size and where it came from.
    pub calibration: Calibration,
    /// Channel names (LUT or OME name), where the file gives them.
    pub channel_names: Vec<String>,
    /// Why the series cannot be read, when it cannot.
    pub problem: Option<String>,
    planes: Planes,
}

enum Backend {
    Tiff(Box<TiffFile>),
    Lif(Box<LifFile>),
    Png(Gray),
}

/// An open image file.
pub struct ImageSource {
    /// The file.
    pub(crate) path: PathBuf,
    /// What it is.
    pub format: Format,
    /// Its series.
    pub series: Vec<Series>,
    /// Reduced-resolution directories (thumbnails, pyramid levels) not read.
    pub skipped_pages: usize,
    backend: Backend,
    /// Bounds on what is decoded, checked before each plane is allocated.
    limits: crate::limits::ReadLimits,
    /// Pixels decoded so far (against `limits.max_file_pixels`).
    decoded_pixels: u64,
}

impl std::fmt::Debug for ImageSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ImageSource")
            .field("path", &self.path)
            .field("format", &self.format)
            .field("series", &self.series)
            .field("skipped_pages", &self.skipped_pages)
            .finish()
    }
}

impl ImageSource {
    /// Open `path`. `pixel_um_flag` overrides the file's pixel size;
    /// `default_pixel_um` applies when the file states none.
    pub fn open(path: &Path, pixel_um_flag: Option<f64>, default_pixel_um: f64) -> Result<Self> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let len = f.metadata().map_err(|e| Error::io(path, e))?.len();
        Self::from_reader(
            Box::new(BufReader::new(f)),
            len,
            path,
            pixel_um_flag,
            default_pixel_um,
        )
    }

    /// Open a file held in memory (`path` names it in errors).
    pub fn from_bytes(
        bytes: Vec<u8>,
        path: &Path,
        pixel_um_flag: Option<f64>,
        default_pixel_um: f64,
    ) -> Result<Self> {
        let len = bytes.len() as u64;
        Self::from_reader(
            Box::new(Cursor::new(bytes)),
            len,
            path,
            pixel_um_flag,
            default_pixel_um,
        )
    }

    fn from_reader(
        mut reader: Box<dyn ReadSeek>,
        len: u64,
        path: &Path,
        flag: Option<f64>,
        default_um: f64,
    ) -> Result<Self> {
        let err = |m: String| Error::Image {
            file: path.to_path_buf(),
            page: None,
            message: m,
        };
        if len == 0 {
            return Err(err("empty file (0 bytes)".into()));
        }
        let mut head = [0u8; 16];
        let n = read_up_to(reader.as_mut(), &mut head).map_err(|e| Error::io(path, e))?;
        let head = &head[..n];
        let mut src = if is_tiff(head) {
            let tiff = TiffFile::open(reader, len).map_err(err)?;
            tiff_source(tiff, path, flag, default_um)
        } else if is_lif(head) {
            let (lif, found) = open_lif(reader, len).map_err(err)?;
            let series = found
                .into_iter()
                .enumerate()
                .map(|(index, s)| Series {
                    index,
                    name: s.name,
                    width: s.width,
                    height: s.height,
                    dims: s.dims,
                    view: s.view,
                    calibration: resolve(&s.evidence, flag, default_um),
                    channel_names: s.channel_names,
                    problem: s.layout.as_ref().err().cloned(),
                    planes: s
                        .layout
                        .map(Planes::Lif)
                        .unwrap_or(Planes::Tiff(Vec::new())),
                })
                .collect();
            ImageSource {
                path: PathBuf::new(),
                format: Format::Lif,
                series,
                skipped_pages: 0,
                backend: Backend::Lif(Box::new(lif)),
                limits: Default::default(),
                decoded_pixels: 0,
            }
        } else if head.starts_with(b"\x89PNG\r\n\x1a\n") {
            png_source(reader, len, flag, default_um).map_err(err)?
        } else {
            let shown: String = head
                .iter()
                .take(8)
                .map(|&b| if b.is_ascii_graphic() { b as char } else { '.' })
                .collect();
            return Err(err(format!(
                "not a TIFF, LIF or PNG file (starts with \"{shown}\")"
            )));
        };
        src.path = path.to_path_buf();
        Ok(src)
    }

    /// Bound what [`Self::read_plane`] decodes (checked before each plane is allocated).
    pub fn with_limits(mut self, limits: crate::limits::ReadLimits) -> Self {
        self.limits = limits;
        self
    }

    /// Read one plane of series `series`.
    pub fn read_plane(&mut self, series: usize, at: PlaneIndex) -> Result<Gray> {
        let err = |m: String| Error::Image {
            file: self.path.clone(),
            page: None,
            message: m,
        };
        let s = self
            .series
            .get(series)
            .ok_or_else(|| err(format!("no series {series}")))?;
        if let Some(p) = &s.problem {
            return Err(err(p.clone()));
        }
        let d = s.dims;
        if at.channel >= d.channels || at.z >= d.z || at.t >= d.t || at.tile >= d.tiles {
            return Err(err(format!(
                "plane (c {}, z {}, t {}, tile {}) outside the series' {} x {} x {} x {}",
                at.channel, at.z, at.t, at.tile, d.channels, d.z, d.t, d.tiles
            )));
        }
        let pixels = s.width.saturating_mul(s.height);
        if pixels > self.limits.max_page_pixels {
            return Err(err(format!(
                "{} x {} pixels is beyond --max-pixels {} per page",
                s.width, s.height, self.limits.max_page_pixels
            )));
        }
        let after = self.decoded_pixels.saturating_add(pixels as u64);
        if after > self.limits.max_file_pixels {
            return Err(err(format!(
                "decoding this plane would pass --max-file-pixels {} for the file ({} decoded so far)",
                self.limits.max_file_pixels, self.decoded_pixels
            )));
        }
        self.decoded_pixels = after;
        let out = match (&s.planes, &mut self.backend) {
            (Planes::Tiff(map), Backend::Tiff(t)) => {
                let k = at.channel + d.channels * (at.z + d.z * (at.t + d.t * at.tile));
                match map.get(k).copied().flatten() {
                    Some((dir, sample)) => t.decode(dir).and_then(|pages| {
                        pages
                            .get(sample)
                            .cloned()
                            .ok_or_else(|| format!("directory {dir} has no sample {sample}"))
                    }),
                    None => Err(format!(
                        "plane (c {}, z {}, t {}) is not in this file",
                        at.channel, at.z, at.t
                    )),
                }
            }
            (Planes::Lif(l), Backend::Lif(f)) => f.read_plane(l, at),
            (Planes::Png, Backend::Png(g)) => Ok(g.clone()),
            _ => Err("series and file disagree".to_string()),
        };
        out.map_err(err)
    }
}

fn read_up_to(r: &mut dyn ReadSeek, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    r.seek(std::io::SeekFrom::Start(0))?;
    Ok(n)
}

fn png_source(
    mut reader: Box<dyn ReadSeek>,
    len: u64,
    flag: Option<f64>,
    default_um: f64,
) -> std::result::Result<ImageSource, String> {
    if len > (MAX_PLANE_PIXELS as u64) * 8 {
        return Err(format!("PNG of {len} bytes refused"));
    }
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read PNG: {e}"))?;
    // IHDR's width and height (bytes 16..24), checked before anything is
    // inflated: a few kB of zeros can declare gigapixels.
    if let Some(ihdr) = bytes.get(16..24) {
        let w = u32::from_be_bytes([ihdr[0], ihdr[1], ihdr[2], ihdr[3]]) as u64;
        let h = u32::from_be_bytes([ihdr[4], ihdr[5], ihdr[6], ihdr[7]]) as u64;
        let cap = crate::limits::DEFAULT_MAX_PAGE_PIXELS as u64;
        if w * h > cap {
            return Err(format!(
                "{w} x {h} pixels is beyond the PNG budget of {cap} pixels"
            ));
        }
    }
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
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
    let gray = Gray {
        width: w,
        height: h,
        data,
    };
    Ok(ImageSource {
        path: PathBuf::new(),
        format: Format::Png,
        series: vec![Series {
            index: 0,
            name: String::new(),
            width: w,
            height: h,
            dims: Dims {
                channels: 1,
                z: 1,
                t: 1,
                tiles: 1,
            },
            view: View::Xy,
            calibration: resolve(&Evidence::default(), flag, default_um),
            channel_names: Vec::new(),
            problem: None,
            planes: Planes::Png,
        }],
        skipped_pages: 0,
        backend: Backend::Png(gray),
        limits: Default::default(),
        decoded_pixels: 0,
    })
}

/// A series under construction from TIFF directories.
struct TiffSeries {
    name: String,
    dims: Dims,
    view: View,
    evidence: Evidence,
    channel_names: Vec<String>,
    map: Vec<Option<(usize, usize)>>,
    problem: Option<String>,
}

fn tiff_source(tiff: TiffFile, path: &Path, flag: Option<f64>, default_um: f64) -> ImageSource {
    let full: Vec<usize> = (0..tiff.dirs.len())
        .filter(|&i| !tiff.dirs[i].reduced)
        .collect();
    let skipped_pages = tiff.dirs.len() - full.len();
    let head = &tiff.head;
    let description = head.description.as_deref().unwrap_or("");
    let imagej = parse_imagej_description(description);
    let mut tags = Evidence::default();
    tags.offer_tiff_tags(head.xres, head.yres, head.unit);
    if let Some(ij) = &imagej {
        offer_imagej(&mut tags, ij, head);
    }
    let mut notes = Vec::new();
    let (format, mut built) = if let Some(lsm) = head.lsm.as_deref() {
        match parse_lsm_info(lsm) {
            Ok(info) => (Format::Lsm, vec![lsm_series(&info, &full, &tiff, &tags)]),
            Err(e) => {
                notes.push(format!("{e}; read as a plain TIFF"));
                (Format::Tiff, plain_series(&full, &tiff, &tags))
            }
        }
    } else if is_ome_xml(description) {
        let file_name = path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        match ome_series(description, &file_name, &tiff, &tags) {
            Ok(s) => (Format::Ome, s),
            Err(e) => {
                notes.push(format!("{e}; read as a plain TIFF"));
                (Format::Tiff, plain_series(&full, &tiff, &tags))
            }
        }
    } else if let Some(ij) = imagej.as_ref().filter(|_| !full.is_empty()) {
        (Format::Imagej, vec![imagej_series(ij, &full, &tiff, &tags)])
    } else {
        (Format::Tiff, plain_series(&full, &tiff, &tags))
    };
    if let Some(e) = &tiff.chain_error {
        notes.push(e.clone());
    }
    // A damaged directory no plane uses (a thumbnail, an extra page) is still said.
    let used: std::collections::BTreeSet<usize> = built
        .iter()
        .flat_map(|s| s.map.iter().flatten().map(|&(d, _)| d))
        .collect();
    for (k, d) in tiff.dirs.iter().enumerate() {
        if let (Some(e), false) = (&d.error, used.contains(&k)) {
            notes.push(format!("directory {k} cannot be read: {e}"));
        }
    }
    let series = built
        .drain(..)
        .enumerate()
        .map(|(index, s)| {
            let (w, h) = s
                .map
                .iter()
                .flatten()
                .next()
                .map(|&(d, _)| (tiff.dirs[d].width, tiff.dirs[d].height))
                .unwrap_or((0, 0));
            // A plane that points at an unreadable or different-sized directory stays
            // in the map: reading it gives that directory's own error.
            let mut calibration = resolve(&s.evidence, flag, default_um);
            calibration.warnings.extend(notes.iter().cloned());
            let problem = s.problem.or_else(|| {
                s.map
                    .iter()
                    .all(|p| p.is_none())
                    .then(|| "no readable directory".to_string())
            });
            Series {
                index,
                name: s.name,
                width: w,
                height: h,
                dims: s.dims,
                view: s.view,
                calibration,
                channel_names: s.channel_names,
                problem,
                planes: Planes::Tiff(s.map),
            }
        })
        .collect();
    ImageSource {
        path: PathBuf::new(),
        format,
        series,
        skipped_pages,
        backend: Backend::Tiff(Box::new(tiff)),
        limits: Default::default(),
        decoded_pixels: 0,
    }
}

fn offer_imagej(e: &mut Evidence, ij: &ImagejInfo, head: &super::tiff_pages::TiffHead) {
    if let (Some(unit), Some(x)) = (ij.unit_um, head.xres.filter(|r| *r > 0.0)) {
        let y = head.yres.filter(|r| *r > 0.0).unwrap_or(x);
        e.offer(
            PixelSizeSource::Imagej,
            unit / x,
            unit / y,
            "the ImageJ description",
        );
    }
    e.z_um = e.z_um.or(ij.z_spacing_um);
}

fn one_channel_dims(z: usize) -> Dims {
    Dims {
        channels: 1,
        z,
        t: 1,
        tiles: 1,
    }
}

/// Directories of one size → one series (z-planes, samples as channels);
/// otherwise one series per directory.
fn plain_series(full: &[usize], tiff: &TiffFile, tags: &Evidence) -> Vec<TiffSeries> {
    let readable: Vec<usize> = full
        .iter()
        .copied()
        .filter(|&d| tiff.dirs[d].error.is_none())
        .collect();
    let first = readable.first().map(|&d| &tiff.dirs[d]);
    let uniform = first.is_some_and(|f| {
        readable.iter().all(|&d| {
            let x = &tiff.dirs[d];
            (x.width, x.height, x.samples) == (f.width, f.height, f.samples)
        })
    });
    if uniform || full.len() <= 1 {
        let c = first.map_or(1, |f| f.samples);
        let map = full
            .iter()
            .flat_map(|&d| (0..c).map(move |s| Some((d, s))))
            .collect();
        return vec![TiffSeries {
            name: String::new(),
            dims: Dims {
                channels: c,
                ..one_channel_dims(full.len().max(1))
            },
            view: View::Xy,
            evidence: tags.clone(),
            channel_names: Vec::new(),
            map,
            problem: full
                .is_empty()
                .then(|| "no full-resolution page".to_string()),
        }];
    }
    full.iter()
        .map(|&d| {
            let c = tiff.dirs[d].samples;
            TiffSeries {
                name: format!("page {d}"),
                dims: Dims {
                    channels: c,
                    ..one_channel_dims(1)
                },
                view: View::Xy,
                evidence: tags.clone(),
                channel_names: Vec::new(),
                map: (0..c).map(|s| Some((d, s))).collect(),
                problem: None,
            }
        })
        .collect()
}

/// ImageJ: directories in czt order; samples are the channels of an RGB stack.
fn imagej_series(ij: &ImagejInfo, full: &[usize], tiff: &TiffFile, tags: &Evidence) -> TiffSeries {
    let samples = tiff.dirs[full[0]].samples;
    let (mut c, z, t) = ij.czt();
    let mut problem = None;
    if samples > 1 {
        c = samples;
    } else if c * z * t > full.len() && full.len() == 1 {
        problem = Some(format!(
            "ImageJ stack of {} images in one directory (a large-stack layout this reader does not follow)",
            c * z * t
        ));
    }
    // Declared sizes are kept: planes the file lacks read as errors, never
    // as a re-shaped stack; but no more planes than there are directories for.
    let n = full.len() * samples;
    let (c, z) = (c.min(n), z.min(full.len()));
    let t = t.min(n.div_ceil(c * z).max(1));
    let per_dir = if samples > 1 { samples } else { 1 };
    let mut map = vec![None; c * z * t];
    for (k, &d) in full.iter().enumerate() {
        for s in 0..per_dir {
            let (ch, rest) = if per_dir > 1 { (s, k) } else { (k % c, k / c) };
            let (zi, ti) = (rest % z, rest / z);
            if ti < t {
                map[ch + c * (zi + z * ti)] = Some((d, s));
            }
        }
    }
    TiffSeries {
        name: String::new(),
        dims: Dims {
            channels: c,
            z,
            t,
            tiles: 1,
        },
        view: View::Xy,
        evidence: tags.clone(),
        channel_names: Vec::new(),
        map,
        problem,
    }
}

/// LSM: one full directory per (z, t), z fastest; channels are samples.
fn lsm_series(
    info: &super::lsm::LsmInfo,
    full: &[usize],
    tiff: &TiffFile,
    tags: &Evidence,
) -> TiffSeries {
    let mut evidence = Evidence {
        rejected: tags.rejected.clone(),
        ..Evidence::default()
    };
    let xz = info.scan_type == 1;
    let y_um = if xz { info.voxel_z_um } else { info.voxel_y_um };
    evidence.offer(PixelSizeSource::Lsm, info.voxel_x_um, y_um, "CZ_LSMINFO");
    for s in &tags.stated {
        evidence.stated.push(*s);
    }
    if !xz && info.size_z > 1 {
        evidence.z_um = Some(info.voxel_z_um).filter(|z| z.is_finite() && *z > 0.0);
    }
    let c = full
        .first()
        .map_or(info.channels, |&d| tiff.dirs[d].samples);
    let (z, t) = if xz {
        (1, info.size_t)
    } else {
        (info.size_z, info.size_t)
    };
    // Declared sizes are kept (planes the file lacks read as errors), but
    // no more time points than there are directories for.
    let t = t.min(full.len().div_ceil(z).max(1));
    let map = (0..z * t)
        .flat_map(|k| (0..c).map(move |s| full.get(k).map(|&d| (d, s))))
        .collect();
    TiffSeries {
        name: String::new(),
        dims: Dims {
            channels: c,
            z,
            t,
            tiles: 1,
        },
        view: if xz { View::Xz } else { View::Xy },
        evidence,
        channel_names: Vec::new(),
        map,
        problem: full
            .is_empty()
            .then(|| "no full-resolution page".to_string()),
    }
}

fn ome_series(
    xml: &str,
    file_name: &str,
    tiff: &TiffFile,
    tags: &Evidence,
) -> std::result::Result<Vec<TiffSeries>, String> {
    let images = parse_ome_xml(xml)?;
    let mut next = 0;
    let mut out = Vec::new();
    for img in images {
        let (ifds, end) = img.plane_ifds(next, file_name)?;
        next = end;
        let pc = img.plane_channels();
        let spp = img.samples;
        let c = pc * spp;
        let mut map = vec![None; c * img.size_z * img.size_t];
        for (k, ifd) in ifds.iter().enumerate() {
            let (cp, rest) = (k % pc, k / pc);
            for s in 0..spp {
                let d = ifd.filter(|&d| d < tiff.dirs.len() && !tiff.dirs[d].reduced);
                map[cp * spp + s + c * rest] = d.map(|d| (d, s));
            }
        }
        let mut evidence = Evidence {
            rejected: tags.rejected.clone(),
            ..Evidence::default()
        };
        match (&img.physical_x_um, &img.physical_y_um) {
            (Some(Ok(x)), y) => {
                let y = match y {
                    Some(Ok(y)) => *y,
                    _ => *x,
                };
                evidence.offer(PixelSizeSource::Ome, *x, y, "OME-XML PhysicalSizeX/Y");
            }
            (Some(Err(found)), _) => evidence
                .rejected
                .push(format!("OME-XML {found} is not a length")),
            (None, _) => {}
        }
        evidence.stated.extend(tags.stated.iter().copied());
        evidence.z_um = img.physical_z_um.clone().and_then(|z| z.ok()).or(tags.z_um);
        let problem = map
            .iter()
            .flatten()
            .find(|&&(d, _)| {
                let dir = &tiff.dirs[d];
                dir.error.is_none() && (dir.width, dir.height) != (img.size_x, img.size_y)
            })
            .map(|&(d, _)| {
                format!(
                    "OME-XML says {} x {} pixels, directory {d} has {} x {}",
                    img.size_x, img.size_y, tiff.dirs[d].width, tiff.dirs[d].height
                )
            });
        out.push(TiffSeries {
            name: img.name.clone(),
            dims: Dims {
                channels: c,
                z: img.size_z,
                t: img.size_t,
                tiles: 1,
            },
            view: View::Xy,
            evidence,
            channel_names: img.channel_names.clone(),
            map,
            problem,
        });
    }
    Ok(out)
}
