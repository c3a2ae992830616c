//! The truth sidecar of a rendered image (JSON): every parameter, and per
//! interface the generated class, amplitude and wavelength, the shared
//! measurement (`analysis::measure_contact_zone`, default settings, chord
//! frame) on the exact noise-free geometry, the junctions in pixels and the
//! cells it joins; per aggregate each cell's exact geometry and reduced
//! area τ ([`CellGeometry`]). Pixel coordinates: x = column, y = row, pixel centres at
//! integers, origin top-left. Lone cells and debris are listed too.

use super::camera::Camera;
use super::optics::Optics;
use super::shapes::{AggregateSpec, InterfaceClass};
use crate::measure::reduced_area::CellGeometry;
use crate::measure::{measure_contact_zone, ContactZone, MeasureError, MeasureSettings};
use serde::{Deserialize, Serialize};

/// Truth of one interface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InterfaceTruth {
    /// Index along the aggregate from its tip (0 at the tip).
    pub index: usize,
    /// The two cells it joins (aggregate-local indices, tip side first).
    pub cells: [usize; 2],
    /// Generated class (absent for simulated contours).
    pub class: Option<InterfaceClass>,
    /// Generated amplitude (µm; absent for simulated contours).
    pub amplitude_um: Option<f64>,
    /// Generated wavelength (µm; absent for simulated contours).
    pub wavelength_um: Option<f64>,
    /// Cell diameter the wavelength rule uses (µm): the drawn width of the
    /// wider of the two cells along the interface's chord (`shapes`, "Cell
    /// diameter"), what `analyze` measures as `cell_diameter_um`.
    pub cell_diameter_um: f64,
    /// The two junctions [[x, y], [x, y]] in pixels, in the order of the interface polyline.
    pub junctions_px: [[f64; 2]; 2],
    /// The exact interface in pixels from the first junction to the second,
    /// about every 0.25 µm (for checking an extracted centreline).
    pub(crate) points_px: Vec<[f64; 2]>,
    /// The shared fit on the exact geometry (absent if it could not be fitted).
    pub exact: Option<ContactZone>,
    /// Why the exact fit failed, when it did.
    pub(crate) exact_error: Option<String>,
}

/// Truth of one aggregate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AggregateTruth {
    /// `parametric` or `contours`.
    pub(crate) source: String,
    /// Number of cells.
    pub cells: usize,
    /// Each cell's diameter (µm).
    pub(crate) cell_diameters_um: Vec<f64>,
    /// The parametric specification (absent for contours).
    pub(crate) spec: Option<AggregateSpec>,
    /// Rotation (degrees, counter-clockwise in the object's y-up frame).
    pub(crate) rotation_deg: f64,
    /// Where the object's origin lies (pixels).
    pub(crate) centre_px: [f64; 2],
    /// Bounding box of the outlines [xmin, ymin, xmax, ymax] (pixels).
    pub(crate) bbox_px: [f64; 4],
    /// Whether an outline comes within 2 pixels of the image border.
    pub touches_border: bool,
    /// Each cell's geometry (area, perimeter, reduced area τ, diameter,
    /// thickness) from the exact contour it was drawn from, in cell order
    /// (empty in sidecars written before it was recorded).
    #[serde(default)]
    pub cell_shapes: Vec<CellGeometry>,
    /// Each cell's area centroid (pixels), in cell order.
    #[serde(default)]
    pub cell_centres_px: Vec<[f64; 2]>,
    /// Interfaces from the tip.
    pub interfaces: Vec<InterfaceTruth>,
}

/// Truth of a lone cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoneCellTruth {
    /// Centre (pixels).
    pub centre_px: [f64; 2],
    /// Diameter (µm).
    pub(crate) diameter_um: f64,
    /// Thickness (µm).
    pub(crate) thickness_um: f64,
    /// Rotation (degrees).
    pub(crate) rotation_deg: f64,
    /// Geometry and τ of the drawn contour (absent in older sidecars).
    #[serde(default)]
    pub shape: Option<CellGeometry>,
}

/// Truth of a debris blob.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct DebrisTruth {
    /// Centre (pixels).
    pub(crate) centre_px: [f64; 2],
    /// Radius (µm).
    pub(crate) radius_um: f64,
}

/// The sidecar of one image file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageTruth {
    /// Image file name (no folder).
    pub file: String,
    /// Generator and version.
    pub(crate) generator: String,
    /// Seed of every random draw for this image.
    pub(crate) seed: u64,
    /// Width (pixels).
    pub width_px: usize,
    /// Height (pixels).
    pub height_px: usize,
    /// Pixel size (µm).
    pub(crate) pixel_um: f64,
    /// Bits per sample.
    pub bits: u8,
    /// Pages in the file.
    pub pages: usize,
    /// z step between pages (µm).
    pub(crate) z_step_um: f64,
    /// Defocus of each page (µm).
    pub page_z_um: Vec<f64>,
    /// The best-focused page (smallest |z|), 0-based.
    pub best_page: usize,
    /// TIFF compression (`none`, `lzw`, `deflate`; `png` for PNG files).
    pub(crate) compression: String,
    /// Unit of the TIFF resolution tags and the ImageJ `unit=` (`cm`, `inch`,
    /// `imagej` = px/µm with ResolutionUnit none and `unit=micron`).
    pub(crate) resolution_unit: String,
    /// Detector parameters.
    pub(crate) camera: Camera,
    /// Optical parameters.
    pub(crate) optics: Optics,
    /// Aggregates (doublets, rouleaux, simulated shapes).
    pub aggregates: Vec<AggregateTruth>,
    /// Lone cells (no interface).
    pub lone_cells: Vec<LoneCellTruth>,
    /// Debris blobs.
    pub(crate) debris: Vec<DebrisTruth>,
}

/// Measure an exact interface with the shared fit. `cells_um` are the two
/// cells' exact outlines, `cell_diameter_um` the generated diameter.
pub fn exact_fit(
    points_um: &[[f64; 2]],
    cells_um: &[&[[f64; 2]]],
    cell_diameter_um: f64,
) -> Result<ContactZone, MeasureError> {
    measure_contact_zone(
        points_um,
        cells_um,
        cell_diameter_um,
        &MeasureSettings::default(),
    )
    .map(|(zone, _)| zone)
}
