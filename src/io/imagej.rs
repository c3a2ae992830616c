//! What an ImageJ (Fiji) TIFF says in its `ImageDescription`: `ImageJ=…`
//! then `key=value` lines. Hyperstacks store their images channel-fastest,
//! then slice (z), then frame (t) — ImageJ's `czt` order — one image per
//! TIFF directory. The pixel size is XResolution/YResolution read as pixels
//! per `unit` (ImageJ ignores ResolutionUnit); `spacing` is the z step in
//! that unit. Keys as written by ImageJ's `FileSaver`/`TiffEncoder`.

/// What an ImageJ description says.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct ImagejInfo {
    /// Length of the unit in µm (`unit=micron` → 1), when recognised.
    pub(crate) unit_um: Option<f64>,
    /// `spacing=` (z step) in µm, when a unit is known.
    pub(crate) z_spacing_um: Option<f64>,
    /// `images=`: images in the stack (channels × slices × frames).
    pub(crate) images: Option<usize>,
    /// `channels=`.
    pub(crate) channels: Option<usize>,
    /// `slices=` (z).
    pub(crate) slices: Option<usize>,
    /// `frames=` (t).
    pub(crate) frames: Option<usize>,
}

/// Parse an ImageJ ImageDescription. Returns `None` when the text is not one.
pub(crate) fn parse_imagej_description(text: &str) -> Option<ImagejInfo> {
    if !text.trim_start().starts_with("ImageJ") {
        return None;
    }
    let mut info = ImagejInfo::default();
    let mut spacing = None;
    let count = |v: &str| v.parse::<usize>().ok().filter(|&n| n > 0);
    for line in text.lines() {
        let Some((k, v)) = line.split_once('=') else {
            continue;
        };
        let v = v.trim();
        match k.trim() {
            "unit" => info.unit_um = super::pixel_size::unit_in_um(v),
            "spacing" => spacing = v.parse::<f64>().ok().filter(|s| s.is_finite() && *s > 0.0),
            "images" => info.images = count(v),
            "channels" => info.channels = count(v),
            "slices" => info.slices = count(v),
            "frames" => info.frames = count(v),
            _ => {}
        }
    }
    info.z_spacing_um = info.unit_um.zip(spacing).map(|(u, s)| u * s);
    Some(info)
}

impl ImagejInfo {
    /// (channels, slices, frames) of the stack; a stack that names only
    /// `images=` is a z-stack of that many slices.
    pub(crate) fn czt(&self) -> (usize, usize, usize) {
        let c = self.channels.unwrap_or(1);
        let t = self.frames.unwrap_or(1);
        let z = self.slices.unwrap_or_else(|| {
            let n = self.images.unwrap_or(c * t);
            (n / (c * t)).max(1)
        });
        (c, z, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hyperstack_description() {
        let d = "ImageJ=1.54f\nimages=12\nchannels=2\nslices=3\nframes=2\nhyperstack=true\nmode=composite\nunit=micron\nspacing=0.5\nloop=false\n";
        let i = parse_imagej_description(d).unwrap();
        assert_eq!(i.czt(), (2, 3, 2));
        assert_eq!(i.unit_um, Some(1.0));
        assert_eq!(i.z_spacing_um, Some(0.5));
        let plain = parse_imagej_description("ImageJ=1.11a\nimages=5\nslices=5\n").unwrap();
        assert_eq!(plain.czt(), (1, 5, 1));
        let images_only = parse_imagej_description("ImageJ=1.11a\nimages=6\nchannels=2\n").unwrap();
        assert_eq!(images_only.czt(), (2, 3, 1));
        assert!(parse_imagej_description("hello").is_none());
        // A unit ImageJ writes for uncalibrated images is no length.
        let px = parse_imagej_description("ImageJ=1.54f\nunit=pixel\nspacing=1\n").unwrap();
        assert_eq!((px.unit_um, px.z_spacing_um), (None, None));
    }
}
