//! Test writers for microscope files, written from the formats' published
//! layouts and independent of the readers: a byte-level little-endian TIFF
//! writer (any tags, planar or interleaved samples, sub-IFDs), and on it
//! Zeiss LSM (CZ_LSMINFO + thumbnails), OME-TIFF (OME-XML, no resolution
//! tags, as tifffile writes it) and ImageJ hyperstacks; and a Leica LIF
//! writer (XML header + memory blocks).
#![allow(dead_code)]

use rouleau::raster::Gray;

/// A TIFF tag value.
#[derive(Clone)]
pub enum Val {
    Byte(Vec<u8>),
    Ascii(String),
    Short(Vec<u16>),
    Long(Vec<u32>),
    Rational(Vec<(u32, u32)>),
}

impl Val {
    fn parts(&self) -> (u16, u32, Vec<u8>) {
        match self {
            Val::Byte(b) => (1, b.len() as u32, b.clone()),
            Val::Ascii(s) => {
                let mut b = s.as_bytes().to_vec();
                b.push(0);
                (2, b.len() as u32, b)
            }
            Val::Short(v) => (
                3,
                v.len() as u32,
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            Val::Long(v) => (
                4,
                v.len() as u32,
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            Val::Rational(v) => (
                5,
                v.len() as u32,
                v.iter()
                    .flat_map(|(n, d)| n.to_le_bytes().into_iter().chain(d.to_le_bytes()))
                    .collect(),
            ),
        }
    }
}

/// One directory: samples as planes (`planar`) or interleaved, 8 or 16 bits.
#[derive(Clone)]
pub struct RawPage {
    pub width: u32,
    pub height: u32,
    pub bits: u16,
    /// One entry per sample, each `width × height` values.
    pub samples: Vec<Vec<u16>>,
    pub planar: bool,
    pub photometric: u16,
    /// Compression tag and a function from the raw strip to the stored bytes.
    pub compression: u16,
    pub tags: Vec<(u16, Val)>,
    /// Directories reachable only through SubIFDs (tag 330).
    pub sub: Vec<RawPage>,
}

impl RawPage {
    pub fn gray(width: u32, height: u32, bits: u16, samples: Vec<Vec<u16>>) -> Self {
        RawPage {
            width,
            height,
            bits,
            samples,
            planar: true,
            photometric: 1,
            compression: 1,
            tags: Vec::new(),
            sub: Vec::new(),
        }
    }

    pub fn tag(mut self, tag: u16, v: Val) -> Self {
        self.tags.push((tag, v));
        self
    }
}

fn sample_bytes(v: &[u16], bits: u16) -> Vec<u8> {
    if bits == 8 {
        v.iter().map(|&x| x as u8).collect()
    } else {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }
}

fn strips(p: &RawPage) -> Vec<Vec<u8>> {
    let raw: Vec<Vec<u8>> = if p.planar || p.samples.len() == 1 {
        p.samples.iter().map(|s| sample_bytes(s, p.bits)).collect()
    } else {
        let n = p.samples[0].len();
        let inter: Vec<u16> = (0..n)
            .flat_map(|i| p.samples.iter().map(move |s| s[i]))
            .collect();
        vec![sample_bytes(&inter, p.bits)]
    };
    raw.into_iter()
        .map(|s| match p.compression {
            50000 => zstd::encode_all(&s[..], 3).unwrap(),
            _ => s,
        })
        .collect()
}

/// Append one directory (and its data) to `out`; returns its offset and
/// the offset of its next-IFD pointer.
fn put_page(out: &mut Vec<u8>, p: &RawPage) -> (u32, usize) {
    let subs: Vec<u32> = p.sub.iter().map(|s| put_page(out, s).0).collect();
    let mut offsets = Vec::new();
    let mut counts = Vec::new();
    for s in strips(p) {
        offsets.push(out.len() as u32);
        counts.push(s.len() as u32);
        out.extend(s);
        if out.len() % 2 == 1 {
            out.push(0);
        }
    }
    let spp = p.samples.len() as u16;
    let mut tags: Vec<(u16, Val)> = vec![
        (256, Val::Long(vec![p.width])),
        (257, Val::Long(vec![p.height])),
        (258, Val::Short(vec![p.bits; spp as usize])),
        (259, Val::Short(vec![p.compression])),
        (262, Val::Short(vec![p.photometric])),
        (273, Val::Long(offsets)),
        (277, Val::Short(vec![spp])),
        (278, Val::Long(vec![p.height])),
        (279, Val::Long(counts)),
        (284, Val::Short(vec![if p.planar { 2 } else { 1 }])),
    ];
    if !subs.is_empty() {
        tags.push((330, Val::Long(subs)));
    }
    for (t, v) in &p.tags {
        tags.retain(|(k, _)| k != t);
        tags.push((*t, v.clone()));
    }
    tags.sort_by_key(|(t, _)| *t);
    // Out-of-line values first, then the directory.
    let mut entries = Vec::new();
    for (t, v) in &tags {
        let (ty, count, bytes) = v.parts();
        let field = if bytes.len() <= 4 {
            let mut f = bytes.clone();
            f.resize(4, 0);
            f
        } else {
            let at = out.len() as u32;
            out.extend(&bytes);
            if out.len() % 2 == 1 {
                out.push(0);
            }
            at.to_le_bytes().to_vec()
        };
        entries.push((*t, ty, count, field));
    }
    let ifd = out.len() as u32;
    out.extend((entries.len() as u16).to_le_bytes());
    for (t, ty, count, field) in entries {
        out.extend(t.to_le_bytes());
        out.extend(ty.to_le_bytes());
        out.extend(count.to_le_bytes());
        out.extend(field);
    }
    let next = out.len();
    out.extend(0u32.to_le_bytes());
    (ifd, next)
}

/// A little-endian classic TIFF of `pages` (the main chain, in order).
pub fn tiff_bytes(pages: &[RawPage]) -> Vec<u8> {
    let mut out = b"II*\0\0\0\0\0".to_vec();
    let mut link = 4;
    for p in pages {
        let (ifd, next) = put_page(&mut out, p);
        out[link..link + 4].copy_from_slice(&ifd.to_le_bytes());
        link = next;
    }
    out
}

/// Values of a page as u16 (clamped).
pub fn as_u16(g: &Gray) -> Vec<u16> {
    g.data
        .iter()
        .map(|v| v.clamp(0.0, 65535.0) as u16)
        .collect()
}

/// Resolution tags: pixel `px_um` as px/µm with ResolutionUnit none (ImageJ's way).
pub fn imagej_res(px_um: f64) -> Vec<(u16, Val)> {
    let r = (1e6 / px_um).round() as u32;
    vec![
        (282, Val::Rational(vec![(r, 1_000_000)])),
        (283, Val::Rational(vec![(r, 1_000_000)])),
        (296, Val::Short(vec![1])),
    ]
}

/// An ImageJ hyperstack: `planes[c][z]`, written czt (channel fastest), 16-bit.
pub fn imagej_hyperstack(planes: &[Vec<Gray>], px_um: f64) -> Vec<u8> {
    let (c, z) = (planes.len(), planes[0].len());
    let desc = format!(
        "ImageJ=1.54f\nimages={}\nchannels={c}\nslices={z}\nhyperstack=true\nmode=composite\nunit=micron\nspacing=0.5\nloop=false\n",
        c * z
    );
    let mut pages = Vec::new();
    for zi in 0..z {
        for ch in planes {
            let g = &ch[zi];
            let mut p = RawPage::gray(g.width as u32, g.height as u32, 16, vec![as_u16(g)]);
            p.tags = imagej_res(px_um);
            if pages.is_empty() {
                p.tags.push((270, Val::Ascii(desc.clone())));
            }
            pages.push(p);
        }
    }
    tiff_bytes(&pages)
}

/// OME-XML for one image, planes XYCZT, with PhysicalSizeX/Y in `unit`.
pub fn ome_xml(w: usize, h: usize, c: usize, z: usize, size: f64, unit: &str) -> String {
    let channels: String = (0..c)
        .map(|k| format!("<Channel ID=\"Channel:0:{k}\" SamplesPerPixel=\"1\"/>"))
        .collect();
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" \
         Creator=\"tifffile.py\"><Image ID=\"Image:0\" Name=\"doublet\"><Pixels ID=\"Pixels:0\" DimensionOrder=\"XYCZT\" \
         Type=\"uint16\" SizeX=\"{w}\" SizeY=\"{h}\" SizeC=\"{c}\" SizeZ=\"{z}\" SizeT=\"1\" PhysicalSizeX=\"{size}\" \
         PhysicalSizeXUnit=\"{unit}\" PhysicalSizeY=\"{size}\" PhysicalSizeYUnit=\"{unit}\">{channels}\
         <TiffData IFD=\"0\" PlaneCount=\"{}\"/></Pixels></Image></OME>",
        c * z
    )
}

/// An OME-TIFF (no resolution tags): `planes[c][z]`, XYCZT order, 16-bit.
pub fn ome_tiff(planes: &[Vec<Gray>], size: f64, unit: &str) -> Vec<u8> {
    let (c, z) = (planes.len(), planes[0].len());
    let g0 = &planes[0][0];
    let xml = ome_xml(g0.width, g0.height, c, z, size, unit);
    let mut pages = Vec::new();
    for zi in 0..z {
        for ch in planes {
            let g = &ch[zi];
            let mut p = RawPage::gray(g.width as u32, g.height as u32, 16, vec![as_u16(g)]);
            if pages.is_empty() {
                p.tags.push((270, Val::Ascii(xml.clone())));
            }
            pages.push(p);
        }
    }
    tiff_bytes(&pages)
}

/// CZ_LSMINFO head (100 bytes; voxel sizes in µm, written in metres).
pub fn lsm_info(dims: [u32; 5], voxel_um: [f64; 3], scan_type: u16) -> Vec<u8> {
    let mut b = vec![0u8; 100];
    b[..4].copy_from_slice(&0x0040_494Cu32.to_le_bytes());
    b[4..8].copy_from_slice(&100u32.to_le_bytes());
    for (k, d) in dims.iter().enumerate() {
        b[8 + 4 * k..12 + 4 * k].copy_from_slice(&d.to_le_bytes());
    }
    for (k, v) in voxel_um.iter().enumerate() {
        b[40 + 8 * k..48 + 8 * k].copy_from_slice(&(v * 1e-6).to_le_bytes());
    }
    b[88..90].copy_from_slice(&scan_type.to_le_bytes());
    b
}

/// A Zeiss LSM: `planes[z][c]` as planar samples, each directory followed
/// by a 1/4-size thumbnail (NewSubfileType 1), CZ_LSMINFO on the first.
pub fn lsm_bytes(planes: &[Vec<Gray>], bits: u16, voxel_um: [f64; 3], scan_type: u16) -> Vec<u8> {
    let (z, c) = (planes.len() as u32, planes[0].len() as u32);
    let (w, h) = (planes[0][0].width as u32, planes[0][0].height as u32);
    let mut pages = Vec::new();
    for (k, chans) in planes.iter().enumerate() {
        let mut p = RawPage::gray(w, h, bits, chans.iter().map(as_u16).collect());
        p.tags.push((254, Val::Long(vec![0])));
        if k == 0 {
            let info = lsm_info([w, h, z, c, 1], voxel_um, scan_type);
            p.tags.push((34412, Val::Byte(info)));
        }
        pages.push(p);
        let (tw, th) = ((w / 4).max(1), (h / 4).max(1));
        let thumb: Vec<Vec<u16>> = (0..c).map(|_| vec![7u16; (tw * th) as usize]).collect();
        pages.push(RawPage::gray(tw, th, 8, thumb).tag(254, Val::Long(vec![1])));
    }
    tiff_bytes(&pages)
}

/// One LIF dimension: DimID, count, Length (m, or s for time), unit.
pub struct LifDim {
    pub id: u32,
    pub n: usize,
    pub length: f64,
    pub unit: &'static str,
}

/// One LIF image: channels (LUT names), dims fastest first (x, then y or z,
/// then z/t/tiles), bits 8 or 16, and the value at (c, [i0, i1, ...]).
pub struct LifImage {
    pub name: String,
    pub luts: Vec<&'static str>,
    pub dims: Vec<LifDim>,
    pub bits: u32,
    /// Channels planar (each channel a block after the other within a plane group)?
    /// false: interleaved per pixel.
    pub planar_channels: bool,
    pub value: fn(usize, &[usize]) -> u16,
}

fn utf16(s: &str) -> Vec<u8> {
    s.encode_utf16().flat_map(|u| u.to_le_bytes()).collect()
}

/// A LIF file of `images`.
pub fn lif_bytes(images: &[LifImage]) -> Vec<u8> {
    let mut xml = String::from(
        "<LMSDataContainerHeader Version=\"2\"><Element Name=\"test.lif\" UniqueID=\"0\"><Data><Experiment/></Data>\
         <Memory Size=\"0\" MemoryBlockID=\"MemBlock_0\"/><Children>",
    );
    let mut blocks: Vec<(String, Vec<u8>)> = vec![("MemBlock_0".into(), Vec::new())];
    for (k, img) in images.iter().enumerate() {
        let bps = if img.bits > 8 { 2 } else { 1 };
        let c = img.luts.len();
        let plane: usize = img.dims.iter().take(2).map(|d| d.n).product();
        let (x_inc, ch_inc) = if img.planar_channels {
            (bps, plane * bps)
        } else {
            (bps * c, bps)
        };
        let mut incs = vec![x_inc];
        let mut stride = x_inc * img.dims[0].n;
        for d in &img.dims[1..] {
            incs.push(stride);
            stride *= d.n;
            if incs.len() == 2 {
                // After the picture's two axes, all channels of a plane.
                stride = plane * bps * c;
            }
        }
        let total = img.dims.iter().map(|d| d.n).product::<usize>() * c * bps;
        let mut data = vec![0u8; total];
        let count: usize = img.dims.iter().map(|d| d.n).product();
        for flat in 0..count {
            let mut rest = flat;
            let idx: Vec<usize> = img
                .dims
                .iter()
                .map(|d| {
                    let i = rest % d.n;
                    rest /= d.n;
                    i
                })
                .collect();
            for ch in 0..c {
                let v = (img.value)(ch, &idx);
                let at = ch * ch_inc + idx.iter().zip(&incs).map(|(i, s)| i * s).sum::<usize>();
                if bps == 2 {
                    data[at..at + 2].copy_from_slice(&v.to_le_bytes());
                } else {
                    data[at] = v as u8;
                }
            }
        }
        let chans: String = img
            .luts
            .iter()
            .enumerate()
            .map(|(ch, lut)| {
                format!(
                    "<ChannelDescription DataType=\"0\" ChannelTag=\"0\" Resolution=\"{}\" LUTName=\"{lut}\" BytesInc=\"{}\" BitInc=\"0\"/>",
                    img.bits,
                    ch * ch_inc
                )
            })
            .collect();
        let dims: String = img
            .dims
            .iter()
            .zip(&incs)
            .map(|(d, inc)| {
                format!(
                    "<DimensionDescription DimID=\"{}\" NumberOfElements=\"{}\" Origin=\"0\" Length=\"{:e}\" Unit=\"{}\" BitInc=\"0\" BytesInc=\"{inc}\"/>",
                    d.id, d.n, d.length, d.unit
                )
            })
            .collect();
        let id = format!("MemBlock_{}", k + 1);
        xml.push_str(&format!(
            "<Element Name=\"{}\" UniqueID=\"{k}\"><Data><Image><ImageDescription><Channels>{chans}</Channels>\
             <Dimensions>{dims}</Dimensions></ImageDescription></Image></Data><Memory Size=\"{total}\" MemoryBlockID=\"{id}\"/>\
             <Children/></Element>",
            img.name
        ));
        blocks.push((id, data));
    }
    xml.push_str("</Children></Element></LMSDataContainerHeader>");
    let x = utf16(&xml);
    let mut out = Vec::new();
    out.extend(0x70u32.to_le_bytes());
    out.extend((1 + 4 + x.len() as u32).to_le_bytes());
    out.push(0x2A);
    out.extend((x.len() as u32 / 2).to_le_bytes());
    out.extend(&x);
    for (id, data) in blocks {
        let idb = utf16(&id);
        out.extend(0x70u32.to_le_bytes());
        out.extend((1 + 8 + 1 + 4 + idb.len() as u32).to_le_bytes());
        out.push(0x2A);
        out.extend((data.len() as u64).to_le_bytes());
        out.push(0x2A);
        out.extend((idb.len() as u32 / 2).to_le_bytes());
        out.extend(&idb);
        out.extend(&data);
    }
    out
}
