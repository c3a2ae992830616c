//! One rendered image or stack: objects (aggregates, lone cells, debris)
//! placed in the field, drawn by `optics`, digitised by `camera`, with the
//! truth sidecar measured on the exact geometry.
//!
//! Every membrane is drawn: each cell's whole closed outline, so a shared
//! interface (two membranes in contact) gets the photons of both, brighter
//! than a free membrane as in real confocal sections. Noise draws come from
//! one `ChaCha8Rng` seeded with the job's seed, page after page in row-major
//! order: the same job gives the same bytes.

use super::camera::{Camera, Placement};
use super::optics::{Blob, Canvas, Optics};
use super::shapes::{build_aggregate, lone_cell, AggregateSpec, CellSpec, InterfaceClass};
use super::truth::{
    exact_fit, AggregateTruth, DebrisTruth, ImageTruth, InterfaceTruth, LoneCellTruth,
};
use crate::error::{Error, Result};
use crate::io::contours::CellContour;
use crate::measure::contour_contacts::{feret_diameter_um, find_contacts, ContactSettings};
use crate::measure::reduced_area::{polygon_centroid, CellGeometry};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The generated parameters of an interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Generated {
    /// Class.
    pub class: InterfaceClass,
    /// Amplitude (µm).
    pub(crate) amplitude_um: f64,
    /// Wavelength (µm).
    pub wavelength_um: f64,
}

/// An interface of an exact aggregate (object frame, µm, y up).
#[derive(Debug, Clone, PartialEq)]
pub struct ExactInterface {
    /// Index from the tip.
    pub index: usize,
    /// The cells it joins, tip side first.
    pub cells: [usize; 2],
    /// What it was generated as (none for simulated contours).
    pub generated: Option<Generated>,
    /// Cell diameter for the wavelength rule (µm): the wider cell's drawn
    /// width along the chord (`shapes`, "Cell diameter").
    pub cell_diameter_um: f64,
    /// Interface polyline from junction to junction (µm).
    pub points_um: Vec<[f64; 2]>,
}

/// An aggregate with exact geometry in its own frame (µm, y up, centred).
#[derive(Debug, Clone, PartialEq)]
pub struct ExactAggregate {
    /// `parametric` or `contours`.
    pub(crate) source: String,
    /// The parametric specification, if any.
    pub(crate) spec: Option<AggregateSpec>,
    /// Closed outlines.
    pub cells: Vec<Vec<[f64; 2]>>,
    /// Each cell's diameter (µm).
    pub(crate) cell_diameters_um: Vec<f64>,
    /// Interfaces from the tip.
    pub interfaces: Vec<ExactInterface>,
}

impl ExactAggregate {
    /// A parametric doublet or rouleau, centred on its bounding box.
    pub fn parametric(spec: &AggregateSpec) -> Result<Self> {
        let agg = build_aggregate(spec)?;
        let b = agg.bounds_um();
        let agg = agg.transformed(0.0, [-0.5 * (b[0] + b[2]), -0.5 * (b[1] + b[3])]);
        Ok(ExactAggregate {
            source: "parametric".into(),
            spec: Some(spec.clone()),
            // Drawn widths along the (horizontal) interfaces, not the nominal
            // diameters: see `shapes`, "Cell diameter".
            cell_diameters_um: agg
                .cells
                .iter()
                .map(|c| {
                    let b = super::shapes::bounds(c.iter());
                    b[2] - b[0]
                })
                .collect(),
            interfaces: agg
                .interfaces
                .iter()
                .map(|f| ExactInterface {
                    index: f.index,
                    cells: f.cells,
                    generated: Some(Generated {
                        class: f.class,
                        amplitude_um: f.amplitude_um,
                        wavelength_um: f.wavelength_um,
                    }),
                    cell_diameter_um: f.cell_diameter_um,
                    points_um: f.points_um.clone(),
                })
                .collect(),
            cells: agg.cells,
        })
    }

    /// Simulated contours: contacts found by `analysis::contour_contacts`,
    /// diameters by the outlines' Feret diameters; centred on the bounding box.
    pub fn from_contours(contours: &[CellContour], settings: &ContactSettings) -> Result<Self> {
        if contours.is_empty() {
            return Err(Error::invalid("contours", 0, "no cells"));
        }
        let all = super::shapes::bounds(contours.iter().flat_map(|c| c.points_um.iter()));
        let shift = [-0.5 * (all[0] + all[2]), -0.5 * (all[1] + all[3])];
        let cells: Vec<Vec<[f64; 2]>> = contours
            .iter()
            .map(|c| {
                c.points_um
                    .iter()
                    .map(|p| [p[0] + shift[0], p[1] + shift[1]])
                    .collect()
            })
            .collect();
        let refs: Vec<&[[f64; 2]]> = cells.iter().map(|c| c.as_slice()).collect();
        let diameters: Vec<f64> = cells.iter().map(|c| feret_diameter_um(c)).collect();
        let interfaces = find_contacts(&refs, settings)
            .into_iter()
            .map(|c| ExactInterface {
                index: c.index,
                cells: c.cells,
                generated: None,
                // The wider cell, as for parametric aggregates and `analyze`.
                cell_diameter_um: diameters[c.cells[0]].max(diameters[c.cells[1]]),
                points_um: c.points_um,
            })
            .collect();
        Ok(ExactAggregate {
            source: "contours".into(),
            spec: None,
            cells,
            cell_diameters_um: diameters,
            interfaces,
        })
    }
}

/// An aggregate placed in the field.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedAggregate {
    /// The exact geometry.
    pub aggregate: ExactAggregate,
    /// Its placement.
    pub placement: Placement,
}

/// A lone cell (distractor) placed in the field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoneCell {
    /// The cell.
    pub(crate) cell: CellSpec,
    /// Its placement.
    pub(crate) placement: Placement,
}

/// Pages of a z-stack.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StackSpec {
    /// Number of pages (1: a single image).
    pub pages: usize,
    /// z step between pages (µm).
    pub z_step_um: f64,
    /// The page nearest the cells' focal plane (0-based).
    pub best_page: usize,
    /// Focal plane offset from the best page (µm; |offset| < z_step/2).
    pub focus_offset_um: f64,
}

impl Default for StackSpec {
    fn default() -> Self {
        StackSpec {
            pages: 1,
            z_step_um: 0.5,
            best_page: 0,
            focus_offset_um: 0.0,
        }
    }
}

impl StackSpec {
    /// Reject impossible stacks.
    pub fn validate(&self) -> Result<()> {
        if !(1..=200).contains(&self.pages) {
            return Err(Error::invalid("--pages", self.pages, "must be 1..=200"));
        }
        if !(self.z_step_um.is_finite() && self.z_step_um > 0.0) {
            return Err(Error::invalid("--z-step-um", self.z_step_um, "must be > 0"));
        }
        if self.best_page >= self.pages {
            return Err(Error::invalid(
                "--best-page",
                self.best_page,
                "must be a page of the stack",
            ));
        }
        if !(self.focus_offset_um.abs() < 0.5 * self.z_step_um) {
            return Err(Error::invalid(
                "focus_offset_um",
                self.focus_offset_um,
                "must be less than half the z step",
            ));
        }
        Ok(())
    }

    /// Defocus of each page (µm).
    pub(crate) fn page_z_um(&self) -> Vec<f64> {
        (0..self.pages)
            .map(|k| (k as f64 - self.best_page as f64) * self.z_step_um - self.focus_offset_um)
            .collect()
    }
}

/// Everything one image (or stack) is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderJob {
    /// Aggregates.
    pub aggregates: Vec<PlacedAggregate>,
    /// Lone cells.
    pub lone_cells: Vec<LoneCell>,
    /// Debris blobs (image µm).
    pub debris: Vec<Blob>,
    /// Optics.
    pub optics: Optics,
    /// Detector.
    pub camera: Camera,
    /// Stack.
    pub stack: StackSpec,
    /// Seed of the noise.
    pub seed: u64,
    /// Compression name recorded in the truth.
    pub compression: String,
    /// Resolution-tag unit recorded in the truth (`cm`, `inch`, `imagej`).
    pub resolution_unit: String,
}

/// A rendered image with its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// Pages of ADU values, row-major.
    pub pages: Vec<Vec<u16>>,
    /// The sidecar.
    pub truth: ImageTruth,
}

impl RenderJob {
    /// Every membrane outline in pixels.
    pub fn outlines_px(&self) -> Vec<Vec<[f64; 2]>> {
        let p = self.camera.pixel_um;
        let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
        for a in &self.aggregates {
            for c in &a.aggregate.cells {
                out.push(c.iter().map(|&q| a.placement.to_px(q, p)).collect());
            }
        }
        for l in &self.lone_cells {
            out.push(
                lone_cell(l.cell)
                    .iter()
                    .map(|&q| l.placement.to_px(q, p))
                    .collect(),
            );
        }
        out
    }

    /// The expected signal photons of the page at defocus `z_um` (no background).
    ///
    /// (The work grows with the outlines' length in pixels, so outlines are
    /// checked against the field first: [`check_outlines_near_field`].)
    pub fn expected_signal(&self, outlines_px: &[Vec<[f64; 2]>], z_um: f64) -> Canvas {
        let cam = &self.camera;
        let mut canvas = Canvas::new(cam.width_px, cam.height_px);
        let sigma = self.optics.sigma_px(cam.pixel_um, z_um);
        let density = self.optics.line_density_px(cam.pixel_um, z_um);
        for o in outlines_px {
            canvas.draw_closed(o, sigma, density);
        }
        let loss = self.optics.line_density_px(cam.pixel_um, z_um)
            / self.optics.line_density_px(cam.pixel_um, 0.0);
        for b in &self.debris {
            let c = [b.centre_um[0] / cam.pixel_um, b.centre_um[1] / cam.pixel_um];
            canvas.draw_blob(c, b.radius_um / cam.pixel_um, sigma, b.photons * loss);
        }
        canvas
    }

    /// Render every page and measure the truth; `file` is the name recorded in it.
    pub fn render(&self, file: &str) -> Result<Rendered> {
        self.optics.validate()?;
        self.camera.validate()?;
        self.stack.validate()?;
        let placements = self.aggregates.iter().map(|a| &a.placement);
        for placement in placements.chain(self.lone_cells.iter().map(|l| &l.placement)) {
            placement.validate()?;
        }
        let outlines = self.outlines_px();
        check_outlines_near_field(&outlines, self.camera.width_px, self.camera.height_px)?;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let page_z = self.stack.page_z_um();
        let pages = page_z
            .iter()
            .map(|&z| {
                let signal = self.expected_signal(&outlines, z);
                self.camera.digitize(&signal.data, &mut rng)
            })
            .collect();
        Ok(Rendered {
            pages,
            truth: self.truth(file, page_z),
        })
    }

    fn truth(&self, file: &str, page_z_um: Vec<f64>) -> ImageTruth {
        let cam = &self.camera;
        let p = cam.pixel_um;
        let aggregates = self
            .aggregates
            .iter()
            .map(|a| aggregate_truth(a, cam))
            .collect();
        let lone_cells = self
            .lone_cells
            .iter()
            .map(|l| LoneCellTruth {
                centre_px: l.placement.to_px([0.0, 0.0], p),
                diameter_um: l.cell.diameter_um,
                thickness_um: l.cell.thickness_um,
                rotation_deg: l.placement.rotation_deg,
                shape: CellGeometry::of_polygon(&lone_cell(l.cell)),
            })
            .collect();
        let debris = self
            .debris
            .iter()
            .map(|b| DebrisTruth {
                centre_px: [b.centre_um[0] / p, b.centre_um[1] / p],
                radius_um: b.radius_um,
            })
            .collect();
        ImageTruth {
            file: file.to_string(),
            generator: format!("rouleau render {}", env!("CARGO_PKG_VERSION")),
            seed: self.seed,
            width_px: cam.width_px,
            height_px: cam.height_px,
            pixel_um: p,
            bits: cam.bits,
            pages: self.stack.pages,
            z_step_um: self.stack.z_step_um,
            page_z_um,
            best_page: self.stack.best_page,
            compression: self.compression.clone(),
            resolution_unit: self.resolution_unit.clone(),
            camera: *cam,
            optics: self.optics,
            aggregates,
            lone_cells,
            debris,
        }
    }
}

fn aggregate_truth(a: &PlacedAggregate, cam: &Camera) -> AggregateTruth {
    let p = cam.pixel_um;
    let agg = &a.aggregate;
    let px: Vec<[f64; 2]> = agg
        .cells
        .iter()
        .flatten()
        .map(|&q| a.placement.to_px(q, p))
        .collect();
    let bbox_px = super::shapes::bounds(px.iter());
    let touches_border = bbox_px[0] < 2.0
        || bbox_px[1] < 2.0
        || bbox_px[2] > cam.width_px as f64 - 3.0
        || bbox_px[3] > cam.height_px as f64 - 3.0;
    let interfaces = agg
        .interfaces
        .iter()
        .map(|f| {
            let cells: [&[[f64; 2]]; 2] = [&agg.cells[f.cells[0]], &agg.cells[f.cells[1]]];
            let fit = exact_fit(&f.points_um, &cells, f.cell_diameter_um);
            let first = f.points_um[0];
            let last = *f.points_um.last().unwrap_or(&first);
            InterfaceTruth {
                index: f.index,
                cells: f.cells,
                class: f.generated.map(|g| g.class),
                amplitude_um: f.generated.map(|g| g.amplitude_um),
                wavelength_um: f.generated.map(|g| g.wavelength_um),
                cell_diameter_um: f.cell_diameter_um,
                junctions_px: [a.placement.to_px(first, p), a.placement.to_px(last, p)],
                points_px: thin_out(&f.points_um, 0.25)
                    .into_iter()
                    .map(|q| a.placement.to_px(q, p))
                    .collect(),
                exact: fit.as_ref().ok().copied(),
                exact_error: fit.err().map(|e| e.to_string()),
            }
        })
        .collect();
    AggregateTruth {
        source: agg.source.clone(),
        cells: agg.cells.len(),
        cell_diameters_um: agg.cell_diameters_um.clone(),
        spec: agg.spec.clone(),
        rotation_deg: a.placement.rotation_deg,
        centre_px: a.placement.to_px([0.0, 0.0], p),
        bbox_px,
        touches_border,
        cell_shapes: agg
            .cells
            .iter()
            .filter_map(|c| CellGeometry::of_polygon(c))
            .collect(),
        cell_centres_px: agg
            .cells
            .iter()
            .map(|c| a.placement.to_px(polygon_centroid(c), p))
            .collect(),
        interfaces,
    }
}

/// Points of an open polyline at least `step_um` apart (first and last kept).
fn thin_out(points: &[[f64; 2]], step_um: f64) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::new();
    for (i, &p) in points.iter().enumerate() {
        let far = out
            .last()
            .is_none_or(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= step_um);
        if far || i + 1 == points.len() {
            out.push(p);
        }
    }
    out
}

/// Outlines far beyond the field (a contour in the wrong unit, ×1e6) would
/// be drawn point by point for hours: refuse any point not finite or more
/// than ten fields away from the image.
fn check_outlines_near_field(
    outlines: &[Vec<[f64; 2]>],
    width: usize,
    height: usize,
) -> Result<()> {
    let reach = 10.0 * width.max(height) as f64;
    for p in outlines.iter().flatten() {
        if !(p[0].is_finite() && p[1].is_finite() && p[0].abs() <= reach && p[1].abs() <= reach) {
            return Err(Error::invalid(
                "outline",
                format!("({:.3e}, {:.3e}) px", p[0], p[1]),
                format!("a cell outline lies far outside the {width} x {height} px image (check the contour units: µm)"),
            ));
        }
    }
    Ok(())
}
