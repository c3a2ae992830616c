//! One page from pixels to measured contact zones (docs/design.md, "The image
//! side", steps 2–5; paper S.I. "Contact zone contour extraction": isolate,
//! threshold, skeletonize, fit a sine):
//! background plane removed → Gaussian denoise → percentile stretch to
//! 16 bits → global threshold (Otsu, floored at the background median +
//! 3.5 robust σ, see [`super::threshold`]) → specks removed, small holes
//! filled → thin cell interiors the threshold closed re-opened along their
//! intensity valleys ([`super::valley_cut`]) →
//! thinning equal to scikit-image's `skeletonize` → skeleton graph, spurs
//! pruned by length → cells, aggregates and interfaces → each interface (pixel
//! centres in µm, junction to junction) measured by the shared
//! [`measure_contact_zone`].
//!
//! Flat criterion for images: on evidence by default
//! ([`super::flat_evidence`]: |A| within 2.5 of its own error σ_A of zero,
//! A and σ_A still reported); with `flat_on_evidence` off, an interface is
//! flat when its sagitta is below `flat_sagitta_px` pixels (a straight
//! digital line deviates by up to half a pixel from its chord, and the
//! skeleton's junction ends add about as much).
//!
//! Each cell's closed outline and reduced area τ: [`super::cell_outline`].

use super::aggregate::{find_aggregates, Cell, FoundInterface};
use super::cell_outline::{fit_outlines, CellInput, CellOutline};
use super::components::components_8;
use super::contact_end::{place_ends, FreeMembranes};
use super::enhance::plane_free_blur;
use super::flat_evidence::{amplitude_err_um, decide_flat};
use super::mask_clean::{fill_small_holes, fill_small_holes_listed, remove_small_components};
use super::skeleton::skeletonize_listed;
use super::skeleton_graph::SkeletonGraph;
use super::stretch::Stretch;
use super::threshold::{level_and_background, Histogram16, Threshold};
use super::valley_cut::{cut_valleys, Intensity};
use crate::measure::contact_zone::{
    measure_contact_zone, ContactZone, FitQuality, MeasureSettings,
};
use crate::measure::frame::Frame;
use crate::raster::{Gray, Mask};
use serde::{Deserialize, Serialize};

/// Settings of the image pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalyzeSettings {
    /// Gaussian denoise σ (pixels).
    pub blur_sigma_px: f64,
    /// Percentiles mapped to black and white by the contrast stretch.
    pub stretch_percentiles: [f64; 2],
    /// Global threshold method.
    pub threshold: Threshold,
    /// The threshold is at least the background median plus this many robust σ.
    pub noise_floor_sigmas: f64,
    /// Foreground components smaller than this are removed (µm²).
    pub min_component_um2: f64,
    /// Holes in the mask up to this size are filled (µm²).
    pub max_hole_um2: f64,
    /// Spurs shorter than this are pruned (µm).
    pub prune_um: f64,
    /// Enclosed skeleton faces smaller than this are not cells (µm²).
    pub min_cell_area_um2: f64,
    /// Aggregates whose skeleton comes this close to the edge are flagged (pixels).
    pub border_margin_px: usize,
    /// Sagitta below which an interface is flat (pixels).
    pub flat_sagitta_px: f64,
    /// Fit and classifier settings (`classify.flat_sagitta_um` is set per page).
    pub measure: MeasureSettings,
    /// Bound each interface end by the meeting point of the interface's
    /// two membranes, read off the image's ridge intensity and blur
    /// ([`super::contact_end`]). On by default: without it, the slide of
    /// the ends to the membranes leaving a junction overshoots the meeting
    /// point by about a pixel, and by 1.5–2 px where one membrane continues
    /// the interface (renderer fixtures: bulges 20/24 instead of 23/24).
    #[serde(default = "default_true")]
    pub ridge_end_bound: bool,
    /// Call an interface flat when its amplitude is within 2.5 σ_A of zero
    /// ([`super::flat_evidence`]) instead of by `flat_sagitta_px`.
    #[serde(default = "default_true")]
    pub flat_on_evidence: bool,
}

impl Default for AnalyzeSettings {
    fn default() -> Self {
        AnalyzeSettings {
            blur_sigma_px: 1.0,
            stretch_percentiles: [0.5, 99.9],
            threshold: Threshold::Otsu,
            noise_floor_sigmas: 3.5,
            min_component_um2: 1.0,
            max_hole_um2: 0.3,
            prune_um: 1.0,
            min_cell_area_um2: 2.0,
            border_margin_px: 2,
            flat_sagitta_px: 1.0,
            measure: MeasureSettings::default(),
            ridge_end_bound: true,
            flat_on_evidence: true,
        }
    }
}

fn default_true() -> bool {
    true
}

/// One measured interface.
#[derive(Debug, Clone, PartialEq)]
pub struct InterfaceResult {
    /// Position in its aggregate, 0 at a tip.
    pub index: usize,
    /// The two junctions, [x, y] pixels.
    pub junctions_px: [[f64; 2]; 2],
    /// The two cells it joins (indices into [`AggregateResult::outlines`]'s cells).
    pub cells: [usize; 2],
    /// The measurement.
    pub zone: ContactZone,
    /// 1σ error of `zone.amplitude_um` ([`super::flat_evidence`], µm).
    pub amplitude_err_um: f64,
    /// The fit frame (µm), to draw the fitted sine.
    pub(crate) frame: Frame,
    /// The interface polyline, [x, y] pixels.
    pub(crate) polyline_px: Vec<[f64; 2]>,
}

/// One aggregate (or lone cell).
#[derive(Debug, Clone, PartialEq)]
pub struct AggregateResult {
    /// Number of cells.
    pub cells: usize,
    /// Each cell's outline and geometry, in cell order (a cell whose
    /// outline could not be fitted is left out).
    pub outlines: Vec<CellOutline>,
    /// Whether it comes within the border margin of the image edge.
    pub(crate) touches_border: bool,
    /// Measured interfaces, ordered from one tip.
    pub interfaces: Vec<InterfaceResult>,
    /// Interfaces found but too short to fit.
    pub(crate) unmeasured: usize,
}

impl AggregateResult {
    /// The outline of cell `index`, if it was fitted.
    pub fn outline(&self, index: usize) -> Option<&CellOutline> {
        self.outlines.iter().find(|o| o.index == index)
    }

    /// The status of one of its interfaces in the results table: `ok`, with
    /// `; poor fit` or `; short fit` from the fit quality and `; touches
    /// border` when the aggregate reaches the image edge.
    pub(crate) fn interface_status(&self, i: &InterfaceResult) -> String {
        let mut s = String::from("ok");
        match i.zone.quality {
            FitQuality::Good => {}
            FitQuality::Poor => s.push_str("; poor fit"),
            FitQuality::Short => s.push_str("; short fit"),
        }
        if self.touches_border {
            s.push_str("; touches border");
        }
        s
    }
}

/// Everything found on one page.
#[derive(Debug, Clone, PartialEq)]
pub struct PageAnalysis {
    /// Aggregates with at least one cell.
    pub aggregates: Vec<AggregateResult>,
    /// The pruned skeleton.
    pub(crate) skeleton: Mask,
    /// The threshold level on the stretched 16-bit scale.
    pub(crate) level: u16,
}

/// Why a page could not be analysed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PageError {
    /// Too small to hold a cell.
    #[error("image too small ({0}x{1} pixels)")]
    TooSmall(usize, usize),
    /// No contrast at all.
    #[error("blank image (no contrast)")]
    Blank,
    /// The pixel size is not a positive number.
    #[error("pixel size must be > 0 µm")]
    BadPixelSize,
}

/// Analyse one page with pixel size `pixel_um`.
pub fn analyze_page(
    page: &Gray,
    pixel_um: f64,
    settings: &AnalyzeSettings,
) -> Result<PageAnalysis, PageError> {
    if !(pixel_um.is_finite() && pixel_um > 0.0) {
        return Err(PageError::BadPixelSize);
    }
    if page.width < 8 || page.height < 8 {
        return Err(PageError::TooSmall(page.width, page.height));
    }
    let img = plane_free_blur(page, settings.blur_sigma_px);
    let [lo, hi] = settings.stretch_percentiles;
    let stretch = Stretch::of(&img, lo, hi).ok_or(PageError::Blank)?;
    let mut counts = Histogram16::new();
    let stretched = stretch.apply_counting(&img.data, &mut counts);
    let (method, k) = (settings.threshold, settings.noise_floor_sigmas);
    // The u32 table as counted: no 512 kB widened copy to write and read.
    let (level, background) = match counts.table() {
        Some(table) => level_and_background(method, table, k),
        None => level_and_background(method, &counts.counts(), k),
    }
    .ok_or(PageError::Blank)?;
    let mut mask = Mask {
        width: page.width,
        height: page.height,
        data: stretched.iter().map(|&v| (v > level) as u8).collect(),
    };
    let px2 = pixel_um * pixel_um;
    let comps = remove_small_components(
        &mut mask,
        (settings.min_component_um2 / px2).ceil() as usize,
    );
    let intensity = Intensity {
        width: page.width,
        height: page.height,
        data: &stretched,
    };
    // After the fill: a closed interior often holds noise holes, and a cut
    // joining two of them would only be filled again; the filled pixels
    // join the component lists (by the fill itself when the components
    // outsize the holes, by a new labelling otherwise).
    let mut comps = comps;
    let max_hole = (settings.max_hole_um2 / px2) as usize;
    if !fill_small_holes_listed(&mut mask, &mut comps, max_hole) {
        fill_small_holes(&mut mask, &comps, max_hole);
        comps = components_8(&mask);
    }
    cut_valleys(&mut mask, &mut comps, &intensity, background as f32);
    // The component lists hold the foreground exactly (the cut pixels left them).
    let mut skeleton = skeletonize_listed(mask, comps.concat());
    let mut graph = SkeletonGraph::build(&skeleton);
    for i in graph.prune_spurs(settings.prune_um / pixel_um, 3) {
        skeleton.data[i] = 0;
    }
    let found = find_aggregates(
        &skeleton,
        &graph,
        Some(&img),
        (settings.min_cell_area_um2 / px2).ceil() as usize,
        settings.border_margin_px,
    );
    // The background median on the denoised image's own scale.
    let background_img = stretch.lo as f64 + background / stretch.k as f64;
    let bound = settings.ridge_end_bound.then_some((&img, background_img));
    let mut measure = settings.measure;
    measure.classify.flat_sagitta_um = if settings.flat_on_evidence {
        0.0
    } else {
        settings.flat_sagitta_px * pixel_um
    };
    let aggregates = found
        .into_iter()
        .map(|agg| {
            let mut interfaces = Vec::new();
            let mut unmeasured = 0;
            // One per aggregate: its inner cells serve two interfaces.
            let free = bound.map(|(image, background)| {
                let outlines = agg.cells.iter().map(|c| c.outline.as_slice());
                (image, FreeMembranes::new(image, outlines, background))
            });
            for f in &agg.interfaces {
                let bound = free.as_ref().map(|(image, free)| (*image, free));
                match measure_interface(f, &agg.cells, bound, pixel_um, &measure) {
                    Some((mut zone, frame, polyline_px)) => {
                        let amplitude_err_um = amplitude_err_um(&zone, pixel_um);
                        if settings.flat_on_evidence {
                            decide_flat(&mut zone, amplitude_err_um);
                        }
                        interfaces.push(InterfaceResult {
                            index: interfaces.len(),
                            junctions_px: [polyline_px[0], polyline_px[polyline_px.len() - 1]],
                            cells: f.cells,
                            zone,
                            amplitude_err_um,
                            frame,
                            polyline_px,
                        })
                    }
                    None => unmeasured += 1,
                }
            }
            let inputs: Vec<CellInput> = (0..agg.cells.len())
                .map(|i| CellInput {
                    index: i,
                    chain: &agg.cells[i].chain,
                    contacts_px: agg
                        .interfaces
                        .iter()
                        .filter(|f| f.cells.contains(&i))
                        .map(|f| f.polyline_px.as_slice())
                        .collect(),
                })
                .collect();
            let outlines = fit_outlines(&inputs, &img, pixel_um, settings.border_margin_px);
            AggregateResult {
                cells: agg.cells.len(),
                outlines,
                touches_border: agg.touches_border,
                interfaces,
                unmeasured,
            }
        })
        .collect();
    Ok(PageAnalysis {
        aggregates,
        skeleton,
        level,
    })
}

/// Cell diameter seen by an interface: the extent of each cell's outline
/// along the interface's chord, the larger of the two cells (pixels). The
/// larger, not the mean: a cell pressed against a smaller partner wraps its
/// rim around the partner's and shows less than its own diameter. This is
/// the definition the renderer's truth uses too (`render::shapes`, "Cell
/// diameter"): the drawn width of the wider cell along the chord.
pub(crate) fn cell_diameter_px(interface: &[[f64; 2]], cells: [&Cell; 2]) -> Option<f64> {
    let (a, b) = (interface.first()?, interface.last()?);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    if !(len > 0.0) {
        return None;
    }
    let (ux, uy) = (dx / len, dy / len);
    let extent = |c: &Cell| {
        let proj = c.outline.iter().map(|p| p[0] * ux + p[1] * uy);
        let (lo, hi) = proj.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
        hi - lo
    };
    let d = extent(cells[0]).max(extent(cells[1]));
    (d > 0.0).then_some(d)
}

/// Measure one interface: its ends placed by [`place_ends`] (junctions,
/// meeting-point bounds, slides along the fitted sine), then the shared
/// measurement on those points.
fn measure_interface(
    f: &FoundInterface,
    cells: &[Cell],
    bound_on: Option<(&Gray, &FreeMembranes)>,
    pixel_um: f64,
    settings: &MeasureSettings,
) -> Option<(ContactZone, Frame, Vec<[f64; 2]>)> {
    let pair = [&cells[f.cells[0]], &cells[f.cells[1]]];
    let diameter_um = cell_diameter_px(&f.polyline_px, pair)? * pixel_um;
    let to_um = |p: &[f64; 2]| [p[0] * pixel_um, p[1] * pixel_um];
    let outlines: Vec<Vec<[f64; 2]>> = pair
        .iter()
        .map(|c| c.outline.iter().map(to_um).collect())
        .collect();
    let refs: Vec<&[[f64; 2]]> = outlines.iter().map(|o| o.as_slice()).collect();
    let points = place_ends(f, &refs, bound_on, pixel_um, diameter_um, settings)?;
    let (zone, frame) = measure_contact_zone(&points, &refs, diameter_um, settings).ok()?;
    let polyline_px = points
        .iter()
        .map(|p| [p[0] / pixel_um, p[1] / pixel_um])
        .collect();
    Some((zone, frame, polyline_px))
}
