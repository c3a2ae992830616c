//! Where one analysed page came from: the one record every result row
//! carries (CSV columns and JSON keys via `#[serde(flatten)]`), so the
//! table and the JSON say the same thing in the same words.

use super::pixel_size::PixelSizeSource;
use serde::Serialize;

/// How the channel was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ChannelChoice {
    /// The file has one channel.
    Only,
    /// `--channel N`.
    Flag,
    /// `--channel auto`: the most membrane-like channel.
    Auto,
}

/// The provenance of one page.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PageOrigin {
    /// Series index in the file (0-based).
    pub(crate) series: usize,
    /// Series name in the file (empty when it has none).
    pub series_name: String,
    /// Channel (0-based).
    pub channel: usize,
    /// How the channel was chosen.
    pub channel_choice: ChannelChoice,
    /// Plane of the channel (0-based, z fastest, then t, then tile); `None`
    /// when the file or series could not be read.
    pub page: Option<usize>,
    /// z-plane.
    pub z: usize,
    /// Time point.
    pub t: usize,
    /// Tile.
    pub(crate) tile: usize,
    /// Channels in the series.
    pub n_channels: usize,
    /// Planes of one channel in the series (z × t × tiles).
    pub n_pages: usize,
    /// Pixel size used (µm).
    pub pixel_um: f64,
    /// Where it came from.
    pub pixel_size_source: PixelSizeSource,
    /// What the reader doubts or changed (calibration, resampling), joined by "; " in CSV.
    pub warnings: Vec<String>,
}

impl PageOrigin {
    /// The origin of a file that could not be read at all.
    pub(crate) fn unread(pixel_um: f64, pixel_size_source: PixelSizeSource) -> Self {
        PageOrigin {
            series: 0,
            series_name: String::new(),
            channel: 0,
            channel_choice: ChannelChoice::Only,
            page: None,
            z: 0,
            t: 0,
            tile: 0,
            n_channels: 0,
            n_pages: 0,
            pixel_um,
            pixel_size_source,
            warnings: Vec::new(),
        }
    }

    /// A short label for file names: `p3`, or `s1_c0_p3` when the series
    /// has a name or several channels.
    pub(crate) fn label(&self) -> String {
        let page = self
            .page
            .map(|p| format!("p{p}"))
            .unwrap_or_else(|| "file".into());
        if !self.series_name.is_empty() || self.series > 0 || self.n_channels > 1 {
            format!("s{}_c{}_{page}", self.series, self.channel)
        } else {
            page
        }
    }
}
