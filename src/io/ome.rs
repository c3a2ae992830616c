//! OME-XML as OME-TIFF writers (Bio-Formats' bfconvert, tifffile, Fiji's
//! Bio-Formats exporter) put it in the first directory's ImageDescription:
//! one `<Image>` per series, its `<Pixels>` with SizeX/Y/Z/C/T,
//! DimensionOrder (the order of the planes after XY, fastest first),
//! PhysicalSizeX/Y/Z with their units (µm when the unit is not written,
//! as the OME schema says), `<Channel>` (SamplesPerPixel: channels stored
//! as samples of one directory), and `<TiffData>` blocks (IFD, FirstZ/C/T,
//! PlaneCount) mapping planes to directories; without TiffData the planes
//! follow one another in DimensionOrder, series after series. Elements are
//! matched by local name, so every schema version reads the same way.
//! Parsed with `roxmltree` (no dependencies; the tree is kept only while
//! the description is read).

use super::pixel_size::unit_in_um;

/// Planes beyond this per series are refused (a guard against corrupt sizes).
const MAX_PLANES: usize = 1_000_000;

/// One OME `<Image>`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct OmeImage {
    /// `Name`, else `ID`.
    pub(crate) name: String,
    /// SizeX.
    pub(crate) size_x: usize,
    /// SizeY.
    pub(crate) size_y: usize,
    /// SizeZ.
    pub(crate) size_z: usize,
    /// SizeC (samples included).
    pub(crate) size_c: usize,
    /// SizeT.
    pub(crate) size_t: usize,
    /// The order of Z, C and T planes, fastest first (from DimensionOrder).
    pub(crate) order: [u8; 3],
    /// Samples per directory pixel (channels stored as samples).
    pub(crate) samples: usize,
    /// PhysicalSizeX (µm); `Err` holds what was found when it is no length.
    pub(crate) physical_x_um: Option<Result<f64, String>>,
    /// PhysicalSizeY (µm).
    pub(crate) physical_y_um: Option<Result<f64, String>>,
    /// PhysicalSizeZ (µm).
    pub(crate) physical_z_um: Option<Result<f64, String>>,
    /// Channel names (`Name`, else empty).
    pub(crate) channel_names: Vec<String>,
    /// TiffData blocks.
    pub(crate) tiff_data: Vec<TiffData>,
}

/// One `<TiffData>`.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct TiffData {
    /// First directory.
    pub(crate) ifd: usize,
    /// First plane's (z, c, t); c counts directory planes.
    pub(crate) first: [usize; 3],
    /// Planes it covers (`None`: all remaining, or 1 when `IFD` is given).
    pub(crate) plane_count: Option<usize>,
    /// Whether `IFD` was given.
    pub(crate) has_ifd: bool,
    /// `<UUID FileName=…>`: the planes live in that file.
    pub(crate) file_name: Option<String>,
}

/// Whether an ImageDescription is OME-XML.
pub(crate) fn is_ome_xml(text: &str) -> bool {
    let t = text.trim_start();
    (t.starts_with("<?xml") || t.starts_with("<OME")) && t.contains("<OME")
}

/// Parse OME-XML into its images.
pub(crate) fn parse_ome_xml(text: &str) -> Result<Vec<OmeImage>, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("OME-XML: {e}"))?;
    let mut out = Vec::new();
    for image in doc.descendants().filter(|n| n.has_tag_name_local("Image")) {
        let Some(pixels) = image.children().find(|n| n.has_tag_name_local("Pixels")) else {
            continue;
        };
        let size = |k: &str| -> Result<usize, String> {
            let v = pixels.attribute(k).unwrap_or("1");
            v.trim()
                .parse::<usize>()
                .ok()
                .filter(|&n| (1..=1_000_000).contains(&n))
                .ok_or_else(|| format!("OME-XML Pixels {k}={v:?}"))
        };
        let (size_x, size_y, size_z, size_c, size_t) = (
            size("SizeX")?,
            size("SizeY")?,
            size("SizeZ")?,
            size("SizeC")?,
            size("SizeT")?,
        );
        let order_text = pixels.attribute("DimensionOrder").unwrap_or("XYZCT");
        let order = parse_order(order_text)
            .ok_or_else(|| format!("OME-XML DimensionOrder {order_text:?}"))?;
        let channels: Vec<_> = pixels
            .children()
            .filter(|n| n.has_tag_name_local("Channel"))
            .collect();
        let samples = channels
            .first()
            .and_then(|c| c.attribute("SamplesPerPixel"))
            .and_then(|s| s.parse::<usize>().ok())
            .filter(|&s| s >= 1 && size_c % s == 0)
            .unwrap_or(1);
        let physical = |k: &str| {
            pixels.attribute(k).map(|v| {
                let unit = pixels
                    .attribute(format!("{k}Unit").as_str())
                    .unwrap_or("µm");
                match (v.trim().parse::<f64>(), unit_in_um(unit)) {
                    (Ok(x), Some(u)) if x.is_finite() && x > 0.0 => Ok(x * u),
                    _ => Err(format!("{k}=\"{v}\" {k}Unit=\"{unit}\"")),
                }
            })
        };
        let tiff_data = pixels
            .children()
            .filter(|n| n.has_tag_name_local("TiffData"))
            .map(|t| {
                let num = |k: &str| t.attribute(k).and_then(|v| v.trim().parse::<usize>().ok());
                TiffData {
                    ifd: num("IFD").unwrap_or(0),
                    first: [
                        num("FirstZ").unwrap_or(0),
                        num("FirstC").unwrap_or(0),
                        num("FirstT").unwrap_or(0),
                    ],
                    plane_count: num("PlaneCount"),
                    has_ifd: t.attribute("IFD").is_some(),
                    file_name: t
                        .children()
                        .find(|n| n.has_tag_name_local("UUID"))
                        .and_then(|u| u.attribute("FileName"))
                        .map(str::to_string),
                }
            })
            .collect();
        let name = image
            .attribute("Name")
            .or(image.attribute("ID"))
            .unwrap_or("")
            .to_string();
        out.push(OmeImage {
            name,
            size_x,
            size_y,
            size_z,
            size_c,
            size_t,
            order,
            samples,
            physical_x_um: physical("PhysicalSizeX"),
            physical_y_um: physical("PhysicalSizeY"),
            physical_z_um: physical("PhysicalSizeZ"),
            channel_names: channels
                .iter()
                .map(|c| c.attribute("Name").unwrap_or("").to_string())
                .collect(),
            tiff_data,
        });
    }
    if out.is_empty() {
        return Err("OME-XML has no <Image> with <Pixels>".into());
    }
    Ok(out)
}

trait LocalName {
    fn has_tag_name_local(&self, name: &str) -> bool;
}

impl LocalName for roxmltree::Node<'_, '_> {
    fn has_tag_name_local(&self, name: &str) -> bool {
        self.is_element() && self.tag_name().name() == name
    }
}

/// `XYZCT` → the axes after XY, as bytes `Z`, `C`, `T`, fastest first.
fn parse_order(s: &str) -> Option<[u8; 3]> {
    let b = s.trim().as_bytes();
    if b.len() != 5 || &b[..2] != b"XY" {
        return None;
    }
    let o = [b[2], b[3], b[4]];
    let mut sorted = o;
    sorted.sort_unstable();
    (sorted == *b"CTZ").then_some(o)
}

impl OmeImage {
    /// Directory planes per channel group (SizeC / SamplesPerPixel).
    pub(crate) fn plane_channels(&self) -> usize {
        self.size_c / self.samples
    }

    /// Number of directory planes.
    pub(crate) fn plane_count(&self) -> usize {
        self.size_z * self.plane_channels() * self.size_t
    }

    /// (z, c, t) of directory plane `k` in DimensionOrder.
    fn zct_of(&self, k: usize) -> [usize; 3] {
        let mut rest = k;
        let mut zct = [0; 3];
        for axis in self.order {
            let (slot, n) = match axis {
                b'Z' => (0, self.size_z),
                b'C' => (1, self.plane_channels()),
                _ => (2, self.size_t),
            };
            zct[slot] = rest % n;
            rest /= n;
        }
        zct
    }

    fn index_of(&self, zct: [usize; 3]) -> usize {
        let mut k = 0;
        for &axis in self.order.iter().rev() {
            let (v, n) = match axis {
                b'Z' => (zct[0], self.size_z),
                b'C' => (zct[1], self.plane_channels()),
                _ => (zct[2], self.size_t),
            };
            k = k * n + v;
        }
        k
    }

    /// The directory of every plane, indexed `c + C·(z + Z·t)` over the
    /// directory channels, given the first directory of this image when
    /// it has no TiffData (`next_ifd`) and this file's name. Planes that
    /// live in other files are `None`. Returns the map and the directory
    /// after this image's last.
    pub(crate) fn plane_ifds(
        &self,
        next_ifd: usize,
        this_file: &str,
    ) -> Result<(Vec<Option<usize>>, usize), String> {
        let n = self.plane_count();
        if n > MAX_PLANES {
            return Err(format!("OME-XML declares {n} planes"));
        }
        let pc = self.plane_channels();
        let slot = |zct: [usize; 3]| zct[1] + pc * (zct[0] + self.size_z * zct[2]);
        let mut map = vec![None; n];
        if self.tiff_data.is_empty() {
            for (k, ifd) in (next_ifd..next_ifd + n).enumerate() {
                map[slot(self.zct_of(k))] = Some(ifd);
            }
            return Ok((map, next_ifd + n));
        }
        let mut end = next_ifd;
        for td in &self.tiff_data {
            let other_file = td
                .file_name
                .as_deref()
                .is_some_and(|f| !same_file_name(f, this_file));
            let [z, c, t] = td.first;
            if z >= self.size_z || c >= pc || t >= self.size_t {
                return Err(format!(
                    "OME-XML TiffData starts at z {z}, c {c}, t {t}, outside the image"
                ));
            }
            let start = self.index_of([z, c, t]);
            let count = td
                .plane_count
                .unwrap_or(if td.has_ifd { 1 } else { n - start })
                .min(n - start);
            for j in 0..count {
                let k = start + j;
                map[slot(self.zct_of(k))] = (!other_file).then_some(td.ifd + j);
            }
            if !other_file {
                end = end.max(td.ifd + count);
            }
        }
        Ok((map, end))
    }
}

fn same_file_name(a: &str, b: &str) -> bool {
    let base = |s: &str| s.rsplit(['/', '\\']).next().unwrap_or(s).to_string();
    base(a) == base(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<OME xmlns="http://www.openmicroscopy.org/Schemas/OME/2016-06">
 <Image ID="Image:0" Name="cells">
  <Pixels ID="Pixels:0" DimensionOrder="XYCZT" Type="uint16" SizeX="64" SizeY="32"
    SizeZ="3" SizeC="2" SizeT="1" PhysicalSizeX="250" PhysicalSizeXUnit="nm"
    PhysicalSizeY="0.25" PhysicalSizeZ="1.5">
   <Channel ID="Channel:0:0" Name="membrane" SamplesPerPixel="1"/>
   <Channel ID="Channel:0:1" Name="DIC" SamplesPerPixel="1"/>
   <TiffData/>
  </Pixels>
 </Image>
 <Image ID="Image:1">
  <Pixels DimensionOrder="XYZCT" SizeX="8" SizeY="8" SizeZ="2" SizeC="1" SizeT="1"
    PhysicalSizeX="1" PhysicalSizeXUnit="pixel">
   <TiffData IFD="6" PlaneCount="2"/>
  </Pixels>
 </Image>
</OME>"#;

    #[test]
    fn images_units_and_plane_map() {
        let imgs = parse_ome_xml(XML).unwrap();
        assert_eq!(imgs.len(), 2);
        let a = &imgs[0];
        assert_eq!((a.size_x, a.size_y, a.size_z, a.size_c), (64, 32, 3, 2));
        assert!((a.physical_x_um.clone().unwrap().unwrap() - 0.25).abs() < 1e-12);
        assert!((a.physical_y_um.clone().unwrap().unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(a.channel_names, vec!["membrane", "DIC"]);
        // XYCZT: c fastest, so directory k = c + 2 z.
        let (map, end) = a.plane_ifds(0, "x.ome.tif").unwrap();
        assert_eq!(map, (0..6).map(Some).collect::<Vec<_>>());
        assert_eq!(end, 6);
        let b = &imgs[1];
        assert_eq!(b.name, "Image:1");
        assert!(b.physical_x_um.clone().unwrap().is_err());
        assert_eq!(
            b.plane_ifds(end, "x.ome.tif").unwrap().0,
            vec![Some(6), Some(7)]
        );
        assert!(is_ome_xml(XML) && !is_ome_xml("ImageJ=1.54f"));
    }

    #[test]
    fn z_fastest_order_and_bad_xml() {
        let xml = XML.replace("XYCZT", "XYZCT");
        let a = &parse_ome_xml(&xml).unwrap()[0];
        // XYZCT: z fastest, directory k = z + 3 c; slot = c + 2 z.
        let (map, _) = a.plane_ifds(0, "x").unwrap();
        assert_eq!(
            map,
            vec![Some(0), Some(3), Some(1), Some(4), Some(2), Some(5)]
        );
        assert!(parse_ome_xml("<OME><Image").is_err());
        assert!(parse_ome_xml(&XML.replace("SizeZ=\"3\"", "SizeZ=\"-3\"")).is_err());
    }
}
