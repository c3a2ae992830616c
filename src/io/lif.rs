//! Leica LIF (LAS AF / LAS X project files), read by hand on `roxmltree`
//! (the LIF crates that exist bring ~80 crates; the container is simple).
//!
//! Container (as Leica's readers and the open ones — readlif, Bio-Formats'
//! LIFReader — read it): blocks, each opening with the u32 marker 0x70, a
//! u32 length and the byte 0x2A. The first block holds a u32 character
//! count and the UTF-16LE XML header; each later ("memory") block holds its
//! data size (u32 in version 1, u64 in version 2), 0x2A, a u32 count and a
//! UTF-16LE block ID, then the raw pixels. The XML's `<Element>`s with
//! `<Data><Image>` and a `<Memory MemoryBlockID=… Size=…>` of non-zero size
//! are the series; `<ImageDescription>` lists `<ChannelDescription>`
//! (`BytesInc`: the channel's byte offset in the block, `Resolution`: bits)
//! and `<DimensionDescription>` (`DimID` 1 x, 2 y, 3 z, 4 t, 10 tile; any
//! other counted as tiles; `NumberOfElements`, `Length` + `Unit`,
//! `BytesInc`: the stride). A sample of 9–16 bits is two little-endian
//! bytes. Pixel size = |Length| / (NumberOfElements − 1), as LAS X reports it.
//! A scan with x and z but no y is a side view: its picture is x by z, and
//! its pixel height is the z step.
//!
//! Bounded: the XML and every block are checked against the file's length
//! before they are read; pixels are read per plane, on demand.

use super::pixel_size::{unit_in_um, Evidence, PixelSizeSource};
use super::source::{Dims, PlaneIndex, ReadSeek, View, MAX_PLANE_PIXELS};
use crate::raster::Gray;
use std::collections::HashMap;
use std::io::SeekFrom;

/// The XML header is refused beyond this size.
const MAX_XML_BYTES: u64 = 256 << 20;
/// Memory blocks beyond this many are not indexed.
const MAX_BLOCKS: usize = 1_000_000;

/// Where one series' pixels are.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LifLayout {
    block_id: String,
    bytes_per_sample: u64,
    x_inc: u64,
    y_inc: u64,
    channel_inc: Vec<u64>,
    z_inc: u64,
    t_inc: u64,
    /// (count, stride) of each tile-like dimension, fastest first.
    tile_dims: Vec<(usize, u64)>,
    width: usize,
    height: usize,
}

/// One LIF series as found in the XML.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LifSeries {
    pub(crate) name: String,
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) dims: Dims,
    pub(crate) view: View,
    pub(crate) evidence: Evidence,
    pub(crate) channel_names: Vec<String>,
    pub(crate) layout: Result<LifLayout, String>,
}

/// An open LIF file: its reader and memory blocks (offset, size in file).
pub(crate) struct LifFile {
    reader: Box<dyn ReadSeek>,
    blocks: HashMap<String, (u64, u64, u64)>,
    scan_error: Option<String>,
}

fn read_exact_at(r: &mut dyn ReadSeek, at: u64, buf: &mut [u8]) -> std::io::Result<()> {
    r.seek(SeekFrom::Start(at))?;
    r.read_exact(buf)
}

fn utf16(b: &[u8]) -> String {
    let u: Vec<u16> = b
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    String::from_utf16_lossy(&u)
}

/// Whether `head` starts like a LIF file.
pub(crate) fn is_lif(head: &[u8]) -> bool {
    head.len() >= 9 && head[..4] == [0x70, 0, 0, 0] && head[8] == 0x2A
}

/// Open a LIF: read the XML, index the memory blocks, describe the series.
pub(crate) fn open_lif(
    mut reader: Box<dyn ReadSeek>,
    len: u64,
) -> Result<(LifFile, Vec<LifSeries>), String> {
    let mut head = [0u8; 13];
    read_exact_at(reader.as_mut(), 0, &mut head)
        .map_err(|_| format!("LIF header cut short ({len} bytes)"))?;
    if !is_lif(&head) {
        return Err("not a LIF file (no 0x70 block marker)".into());
    }
    let chars = u32::from_le_bytes([head[9], head[10], head[11], head[12]]) as u64;
    let xml_end = 13 + 2 * chars;
    if 2 * chars > MAX_XML_BYTES || xml_end > len {
        return Err(format!(
            "LIF XML header declares {} bytes, the file has {len}",
            2 * chars
        ));
    }
    let mut xml = vec![0u8; 2 * chars as usize];
    read_exact_at(reader.as_mut(), 13, &mut xml).map_err(|e| format!("LIF XML header: {e}"))?;
    let xml = utf16(&xml);
    let doc = roxmltree::Document::parse(&xml).map_err(|e| format!("LIF XML header: {e}"))?;
    let version = doc
        .root_element()
        .attribute("Version")
        .and_then(|v| v.parse::<u32>().ok())
        .unwrap_or(2);
    let (blocks, scan_error) = index_blocks(reader.as_mut(), xml_end, len, version);
    let mut series = Vec::new();
    let root = doc.root_element();
    let top = if root.has_tag_name("Element") {
        Some(root)
    } else {
        root.children().find(|n| n.has_tag_name("Element"))
    };
    if let Some(top) = top {
        collect_series(top, "", true, &mut series);
    }
    if series.is_empty() {
        return Err("LIF file holds no image".into());
    }
    Ok((
        LifFile {
            reader,
            blocks,
            scan_error,
        },
        series,
    ))
}

type Blocks = HashMap<String, (u64, u64, u64)>;

fn index_blocks(
    r: &mut dyn ReadSeek,
    mut at: u64,
    len: u64,
    version: u32,
) -> (Blocks, Option<String>) {
    let mut blocks = HashMap::new();
    let size_bytes = if version == 1 { 4 } else { 8 };
    while at < len && blocks.len() < MAX_BLOCKS {
        let mut h = [0u8; 9 + 8 + 1 + 4];
        let n = 9 + size_bytes + 1 + 4;
        if read_exact_at(r, at, &mut h[..n]).is_err() {
            return (
                blocks,
                Some(format!("memory block header at byte {at} cut short")),
            );
        }
        if h[..4] != [0x70, 0, 0, 0] || h[8] != 0x2A || h[9 + size_bytes] != 0x2A {
            return (blocks, Some(format!("no memory block marker at byte {at}")));
        }
        let size = if size_bytes == 4 {
            u32::from_le_bytes([h[9], h[10], h[11], h[12]]) as u64
        } else {
            let mut s = [0u8; 8];
            s.copy_from_slice(&h[9..17]);
            u64::from_le_bytes(s)
        };
        let c = &h[n - 4..n];
        let chars = u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as u64;
        if chars > 4096 {
            return (
                blocks,
                Some(format!(
                    "memory block ID at byte {at} is {chars} characters"
                )),
            );
        }
        let mut id = vec![0u8; 2 * chars as usize];
        if read_exact_at(r, at + n as u64, &mut id).is_err() {
            return (
                blocks,
                Some(format!("memory block ID at byte {at} cut short")),
            );
        }
        let data = at + n as u64 + 2 * chars;
        let available = len.saturating_sub(data).min(size);
        blocks.insert(utf16(&id), (data, size, available));
        match data.checked_add(size) {
            Some(next) if next > at => at = next,
            _ => {
                return (
                    blocks,
                    Some(format!("memory block at byte {at} declares {size} bytes")),
                )
            }
        }
    }
    (blocks, None)
}

fn collect_series(el: roxmltree::Node<'_, '_>, path: &str, root: bool, out: &mut Vec<LifSeries>) {
    let name = el.attribute("Name").unwrap_or("");
    let here = if root {
        String::new()
    } else if path.is_empty() {
        name.to_string()
    } else {
        format!("{path}/{name}")
    };
    let image = el
        .children()
        .find(|n| n.has_tag_name("Data"))
        .and_then(|d| d.children().find(|n| n.has_tag_name("Image")));
    let memory = el.children().find(|n| n.has_tag_name("Memory"));
    if let (Some(image), Some(memory)) = (image, memory) {
        let size: u64 = memory
            .attribute("Size")
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        if size > 0 {
            let id = memory.attribute("MemoryBlockID").unwrap_or("").to_string();
            let label = if here.is_empty() {
                name.to_string()
            } else {
                here.clone()
            };
            out.push(describe(image, label, id, size));
        }
    }
    if let Some(children) = el.children().find(|n| n.has_tag_name("Children")) {
        for c in children.children().filter(|n| n.has_tag_name("Element")) {
            collect_series(c, &here, false, out);
        }
    }
}

struct Dim {
    id: u32,
    n: usize,
    length_um: Option<f64>,
    inc: u64,
}

fn describe(
    image: roxmltree::Node<'_, '_>,
    name: String,
    block_id: String,
    memory_size: u64,
) -> LifSeries {
    let desc = image
        .descendants()
        .find(|n| n.has_tag_name("ImageDescription"));
    let num = |n: roxmltree::Node<'_, '_>, k: &str| {
        n.attribute(k).and_then(|v| v.trim().parse::<f64>().ok())
    };
    let channels: Vec<_> = desc
        .into_iter()
        .flat_map(|d| {
            d.descendants()
                .filter(|n| n.has_tag_name("ChannelDescription"))
        })
        .collect();
    let dims: Vec<Dim> = desc
        .into_iter()
        .flat_map(|d| {
            d.descendants()
                .filter(|n| n.has_tag_name("DimensionDescription"))
        })
        .map(|d| Dim {
            id: num(d, "DimID").unwrap_or(0.0) as u32,
            n: num(d, "NumberOfElements")
                .filter(|v| *v >= 1.0)
                .unwrap_or(1.0) as usize,
            length_um: num(d, "Length")
                .zip(d.attribute("Unit").and_then(unit_in_um))
                .map(|(l, u)| l.abs() * u),
            inc: num(d, "BytesInc").filter(|v| *v >= 0.0).unwrap_or(0.0) as u64,
        })
        .collect();
    let get = |id: u32| dims.iter().find(|d| d.id == id);
    let pixel = |d: &Dim| {
        d.length_um
            .filter(|_| d.n > 1)
            .map(|l| l / (d.n - 1) as f64)
    };
    let (x, y, z, t) = (get(1), get(2), get(3), get(4));
    let view = if y.is_none() && z.is_some() {
        View::Xz
    } else {
        View::Xy
    };
    let rows = match view {
        View::Xy => y,
        View::Xz => z,
    };
    let tile_dims: Vec<(usize, u64)> = dims
        .iter()
        .filter(|d| !matches!(d.id, 1..=4) && d.n > 1)
        .map(|d| (d.n, d.inc))
        .collect();
    let mut evidence = Evidence::default();
    let px = x.and_then(pixel);
    if let Some(px) = px {
        let py = rows.and_then(pixel).unwrap_or(px);
        evidence.offer(PixelSizeSource::Lif, px, py, "the LIF XML");
    }
    if view == View::Xy {
        evidence.z_um = z.and_then(pixel);
    }
    let width = x.map_or(0, |d| d.n);
    let height = rows.map_or(1, |d| d.n);
    let dims_out = Dims {
        channels: channels.len().max(1),
        z: if view == View::Xy {
            z.map_or(1, |d| d.n)
        } else {
            1
        },
        t: t.map_or(1, |d| d.n),
        tiles: tile_dims.iter().fold(1usize, |a, d| a.saturating_mul(d.0)),
    };
    // Every counted element is at least one sample of one byte: sizes beyond
    // the memory block are corrupt, and would overflow the plane counts.
    let declared = dims.iter().try_fold(channels.len().max(1) as u64, |a, d| {
        a.checked_mul(d.n as u64)
    });
    let oversized = declared.is_none_or(|n| n > memory_size);
    let dims_out = if oversized {
        Dims {
            channels: 1,
            z: 1,
            t: 1,
            tiles: 1,
        }
    } else {
        dims_out
    };
    let layout = (|| {
        if oversized {
            return Err(format!(
                "the XML declares {} samples, memory block {block_id} holds {memory_size} bytes",
                declared.map_or("too many".to_string(), |n| n.to_string())
            ));
        }
        let x = x.ok_or("no x dimension (DimID 1)")?;
        let rows = rows.ok_or("a line scan (x and t only), not a picture")?;
        if channels.is_empty() {
            return Err("no ChannelDescription".to_string());
        }
        let mut bps = 0;
        for c in &channels {
            let bits = num(*c, "Resolution").unwrap_or(8.0);
            let b = match bits as u32 {
                1..=8 => 1,
                9..=16 => 2,
                other => return Err(format!("{other}-bit channels are not supported")),
            };
            if num(*c, "DataType").unwrap_or(0.0) != 0.0 {
                return Err("floating-point channels are not supported".into());
            }
            bps = b.max(bps);
        }
        Ok(LifLayout {
            block_id: block_id.clone(),
            bytes_per_sample: bps,
            x_inc: x.inc,
            y_inc: rows.inc,
            channel_inc: channels
                .iter()
                .map(|c| num(*c, "BytesInc").filter(|v| *v >= 0.0).unwrap_or(0.0) as u64)
                .collect(),
            z_inc: if view == View::Xy {
                z.map_or(0, |d| d.inc)
            } else {
                0
            },
            t_inc: t.map_or(0, |d| d.inc),
            tile_dims: tile_dims.clone(),
            width,
            height,
        })
    })();
    LifSeries {
        name,
        width,
        height,
        dims: dims_out,
        view,
        evidence,
        channel_names: channels
            .iter()
            .map(|c| c.attribute("LUTName").unwrap_or("").to_string())
            .collect(),
        layout,
    }
}

impl LifFile {
    /// Read one plane of a series.
    pub(crate) fn read_plane(&mut self, l: &LifLayout, at: PlaneIndex) -> Result<Gray, String> {
        let &(data, size, available) = self.blocks.get(&l.block_id).ok_or_else(|| {
            let why = self.scan_error.as_deref().unwrap_or("not in the file");
            format!("memory block {} missing ({why})", l.block_id)
        })?;
        let (w, h) = (l.width, l.height);
        if w == 0 || h == 0 || w.saturating_mul(h) > MAX_PLANE_PIXELS {
            return Err(format!("plane of {w} x {h} pixels refused"));
        }
        // Strides come from the XML: saturate, so a corrupt one fails the size check.
        let mul = |i: usize, inc: u64| (i as u64).saturating_mul(inc);
        let mut base = l
            .channel_inc
            .get(at.channel)
            .copied()
            .unwrap_or(0)
            .saturating_add(mul(at.z, l.z_inc))
            .saturating_add(mul(at.t, l.t_inc));
        let mut rest = at.tile;
        for &(n, inc) in &l.tile_dims {
            base = base.saturating_add(mul(rest % n, inc));
            rest /= n;
        }
        let span = mul(w - 1, l.x_inc)
            .saturating_add(mul(h - 1, l.y_inc))
            .saturating_add(l.bytes_per_sample);
        let end = base.saturating_add(span);
        if span > (MAX_PLANE_PIXELS as u64) * 16 {
            return Err(format!(
                "plane strides of memory block {} span {span} bytes",
                l.block_id
            ));
        }
        if end > size {
            return Err(format!(
                "plane (c {}, z {}, t {}, tile {}) ends at byte {end} of memory block {}, which holds {size}",
                at.channel, at.z, at.t, at.tile, l.block_id
            ));
        }
        if end > available {
            return Err(format!(
                "memory block {} is truncated: {available} of {size} bytes in the file",
                l.block_id
            ));
        }
        let mut buf = vec![0u8; span as usize];
        read_exact_at(self.reader.as_mut(), data + base, &mut buf)
            .map_err(|e| format!("reading memory block {}: {e}", l.block_id))?;
        let mut out = Vec::with_capacity(w * h);
        for y in 0..h as u64 {
            for x in 0..w as u64 {
                let i = (y * l.y_inc + x * l.x_inc) as usize;
                out.push(if l.bytes_per_sample == 2 {
                    f32::from(u16::from_le_bytes([buf[i], buf[i + 1]]))
                } else {
                    f32::from(buf[i])
                });
            }
        }
        Ok(Gray {
            width: w,
            height: h,
            data: out,
        })
    }
}
