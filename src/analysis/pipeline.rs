//! One page from pixels to measured contact zones (DESIGN.md, "The image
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
//! Flat criterion for images: an interface is flat when its sagitta is below
//! `flat_sagitta_px` pixels (default 1): a straight digital line already
//! deviates by up to half a pixel from its chord, and the skeleton's
//! junction ends add about as much, so a bend under one pixel cannot be told
//! from a flat contact.

use super::aggregate::{find_aggregates, lines_cost, Cell, FoundInterface, Line};
use super::components::components_8;
use super::contact_end::{EndBound, FreeMembranes};
use super::contact_zone::{
    fitted_wavelength_um, measure_contact_zone, ContactZone, MeasureSettings,
};
use super::enhance::plane_free_blur_rows;
use super::frame::Frame;
use super::grid_search::first_minimum;
use super::mask_clean::{fill_small_holes, fill_small_holes_listed, remove_small_components};
use super::raster::{Gray, Mask};
use super::sine_fit::SineFitter;
use super::skeleton::skeletonize_listed;
use super::skeleton_graph::SkeletonGraph;
use super::stretch::{Stretch, SubsampleRange};
use super::threshold::{level_and_background, Histogram16, Threshold};
use super::valley_cut::{cut_valleys, Intensity};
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
    /// The measurement.
    pub zone: ContactZone,
    /// The fit frame (µm), to draw the fitted sine.
    pub frame: Frame,
    /// The interface polyline, [x, y] pixels.
    pub polyline_px: Vec<[f64; 2]>,
}

/// One aggregate (or lone cell).
#[derive(Debug, Clone, PartialEq)]
pub struct AggregateResult {
    /// Number of cells.
    pub cells: usize,
    /// Whether it comes within the border margin of the image edge.
    pub touches_border: bool,
    /// Measured interfaces, ordered from one tip.
    pub interfaces: Vec<InterfaceResult>,
    /// Interfaces found but too short to fit.
    pub unmeasured: usize,
}

/// Everything found on one page.
#[derive(Debug, Clone, PartialEq)]
pub struct PageAnalysis {
    /// Aggregates with at least one cell.
    pub aggregates: Vec<AggregateResult>,
    /// The pruned skeleton.
    pub skeleton: Mask,
    /// The threshold level on the stretched 16-bit scale.
    pub level: u16,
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
    // The stretch's subsample range (rows 0, 2, 4, …) taken as the blur
    // writes each row, not in a pass of its own over the page.
    let mut range = SubsampleRange::new();
    let img = plane_free_blur_rows(page, settings.blur_sigma_px, |y, row| {
        if y.is_multiple_of(2) {
            range.add_row(row);
        }
    });
    let [lo, hi] = settings.stretch_percentiles;
    let stretch = Stretch::of_ranged(&img, &range, lo, hi).ok_or(PageError::Blank)?;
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
    measure.classify.flat_sagitta_um = settings.flat_sagitta_px * pixel_um;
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
                    Some((zone, frame, polyline_px)) => interfaces.push(InterfaceResult {
                        index: interfaces.len(),
                        junctions_px: [polyline_px[0], polyline_px[polyline_px.len() - 1]],
                        zone,
                        frame,
                        polyline_px,
                    }),
                    None => unmeasured += 1,
                }
            }
            AggregateResult {
                cells: agg.cells.len(),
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
pub fn cell_diameter_px(interface: &[[f64; 2]], cells: [&Cell; 2]) -> Option<f64> {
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

/// Rounds of sliding the interface's ends along the fitted sine to the
/// membranes leaving its junctions.
const END_ROUNDS: usize = 8;
/// Farthest an end may slide from its refined junction (pixels).
const END_SLIDE_PX: f64 = 3.0;
/// Steps of a slide's search over its interval (candidates: one more).
const SLIDE_STEPS: usize = 120;
/// Every how many candidates the slide's coarse pass takes (see
/// [`first_minimum`]: the lines' cost is smooth on this scale, 0.2 px).
const SLIDE_COARSE_STRIDE: usize = 4;

/// Measure one interface. Its ends start at the refined junctions; then,
/// a few times, each end slides along the fitted sine to the point closest
/// to the other membranes leaving that junction (the sine uses every
/// interface point, so it extrapolates the last pixels into the junction,
/// where the thinning is distorted, better than any local fit), and the fit
/// is redone. With `bound_on` (the denoised page and its cells' free membranes),
/// no end goes beyond the meeting point of the interface's two membranes
/// ([`EndBound`]): points beyond it are dropped, and a slide that ends
/// beyond it is clamped to it. Where one membrane continues the interface
/// tangentially, nothing else stops the slide along it.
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
    let mut points: Vec<[f64; 2]> = f.polyline_px.iter().map(to_um).collect();
    let outlines: Vec<Vec<[f64; 2]>> = pair
        .iter()
        .map(|c| c.outline.iter().map(to_um).collect())
        .collect();
    let refs: Vec<&[[f64; 2]]> = outlines.iter().map(|o| o.as_slice()).collect();
    let lines_px: &[Vec<Line>; 2] = &f.end_lines_px;
    let to_px = |p: &[f64; 2]| [p[0] / pixel_um, p[1] / pixel_um];
    let bounds = match bound_on {
        Some((image, free)) => end_bounds(image, f, free),
        None => [None, None],
    };
    clip_to_bounds(&mut points, &bounds, pixel_um);
    if points.len() < 4 {
        let (zone, frame) = measure_contact_zone(&points, &refs, diameter_um, settings).ok()?;
        return Some((zone, frame, points.iter().map(to_px).collect()));
    }
    // The slides use the first fit's wavelength (one linear solve per round);
    // the final measurement redoes the full fit.
    let wavelength = fitted_wavelength_um(&points, &refs, diameter_um, settings).ok()?;
    let start = [points[0], points[points.len() - 1]];
    // The candidates' abscissae and curve heights, reused across rounds.
    let mut xs: Vec<f64> = Vec::with_capacity(SLIDE_STEPS + 1);
    let mut ys_buf = [0.0f64; SLIDE_STEPS + 1];
    for _ in 0..END_ROUNDS {
        let Some(frame) = Frame::of(&points, settings.frame) else {
            break;
        };
        let Some(fitter) = SineFitter::new(&frame.localize(&points)) else {
            break;
        };
        let fit = fitter.fit_fixed(wavelength);
        let n = points.len();
        let mut moved: f64 = 0.0;
        for (k, lines) in lines_px.iter().enumerate() {
            if lines.len() < 2 {
                continue;
            }
            let (end, inner) = if k == 0 { (0, 1) } else { (n - 1, n - 2) };
            let x_end = frame.to_local(points[end])[0];
            let x_inner = frame.to_local(points[inner])[0];
            let reach = END_SLIDE_PX * pixel_um;
            // Stay on the end's side of its inner neighbour.
            let (lo, hi) = if x_end <= x_inner {
                (
                    x_end - reach,
                    x_end.max(x_inner - 0.1 * pixel_um).min(x_end + reach),
                )
            } else {
                (
                    x_end.min(x_inner + 0.1 * pixel_um).max(x_end - reach),
                    x_end + reach,
                )
            };
            let lo = lo.min(hi);
            // Never farther than the slide reach from where the end started.
            let s0 = start[k];
            // A candidate's distance from s0 is at least its distance along
            // the frame's axis: those too far along it are dropped before
            // the sine is evaluated (the margin covers rounding).
            let x_s0 = frame.to_local(s0)[0];
            xs.clear();
            xs.extend(
                (0..=SLIDE_STEPS)
                    .map(|i| lo + (hi - lo) * i as f64 / SLIDE_STEPS as f64)
                    .filter(|x| (x - x_s0).abs() <= reach * (1.0 + 1e-9)),
            );
            let ys = &mut ys_buf[..xs.len()];
            fit.eval_each(&xs, ys);
            let at = |j: usize| frame.to_global([xs[j], ys[j]]);
            let cost = |j: usize| {
                let p = at(j);
                within(p[0] - s0[0], p[1] - s0[1], reach).then(|| lines_cost(to_px(&p), lines))
            };
            let best = xs
                .len()
                .checked_sub(1)
                .and_then(|last| first_minimum(last, SLIDE_COARSE_STRIDE, cost))
                .map_or(points[end], |(j, _)| at(j));
            // Clamped, not constrained: the slide's minimum, wherever it
            // is, and the meeting point if that lies beyond it. A minimum
            // searched only short of the meeting point lands, when the
            // lines' cost is not unimodal (a membrane continuing the
            // interface), a pixel or two inside it.
            let best = match bounds[k] {
                Some(b) if b.beyond(to_px(&best)) => {
                    let q = b.point();
                    [q[0] * pixel_um, q[1] * pixel_um]
                }
                _ => best,
            };
            moved = moved.max((best[0] - points[end][0]).hypot(best[1] - points[end][1]));
            points[end] = best;
        }
        if moved < 0.01 * pixel_um {
            break;
        }
    }
    let (zone, frame) = measure_contact_zone(&points, &refs, diameter_um, settings).ok()?;
    Some((zone, frame, points.iter().map(to_px).collect()))
}

/// `dx.hypot(dy) <= reach`, with the square root and hypot's scaling
/// skipped unless the squared distance is within 1e-9 of the squared reach
/// (the squares' rounding is ~1e-16, so outside that band they decide as
/// hypot does; non-finite values fall through to hypot).
fn within(dx: f64, dy: f64, reach: f64) -> bool {
    let (d2, r2) = (dx * dx + dy * dy, reach * reach);
    if d2 < r2 * (1.0 - 1e-9) {
        true
    } else if d2 > r2 * (1.0 + 1e-9) {
        false
    } else {
        dx.hypot(dy) <= reach
    }
}

/// The bounds of the interface's two ends ([`EndBound`]), when the image
/// tells the interface's double membrane from the free ones.
fn end_bounds(image: &Gray, f: &FoundInterface, free: &FreeMembranes) -> [Option<EndBound>; 2] {
    let Some(levels) = free.levels(&f.polyline_px, &f.cells) else {
        return [None, None];
    };
    let mut rev = f.polyline_px.clone();
    rev.reverse();
    [
        EndBound::of(image, &f.polyline_px, &levels, &f.end_lines_px[0]),
        EndBound::of(image, &rev, &levels, &f.end_lines_px[1]),
    ]
}

/// Ends beyond their bound are moved onto it, and the points beyond it
/// dropped (points µm, bounds pixels); kept as they are when too few would remain.
fn clip_to_bounds(points: &mut Vec<[f64; 2]>, bounds: &[Option<EndBound>; 2], pixel_um: f64) {
    let to_px = |p: &[f64; 2]| [p[0] / pixel_um, p[1] / pixel_um];
    for (k, b) in bounds.iter().enumerate() {
        let Some(b) = b else { continue };
        if !b.beyond(to_px(&points[if k == 0 { 0 } else { points.len() - 1 }])) {
            continue;
        }
        let mut q: Vec<[f64; 2]> = points.clone();
        if k == 1 {
            q.reverse();
        }
        let inside: Vec<[f64; 2]> = q
            .iter()
            .copied()
            .skip_while(|p| b.beyond(to_px(p)))
            .collect();
        let bp = b.point();
        let mut new = vec![[bp[0] * pixel_um, bp[1] * pixel_um]];
        new.extend(inside);
        if new.len() >= 4 {
            if k == 1 {
                new.reverse();
            }
            *points = new;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_decides_as_hypot_does() {
        // Seeded offsets, many of them on the circle's edge to the last bits.
        let mut state = 0x4d59_5df4_d0f3_3173u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..100_000 {
            let reach = 0.1 + 2.0 * next();
            let angle = 6.3 * next();
            let r = reach * (1.0 + (next() - 0.5) * [1.0, 1e-8, 1e-15][(next() * 3.0) as usize]);
            let (dx, dy) = (r * angle.cos(), r * angle.sin());
            assert_eq!(
                within(dx, dy, reach),
                dx.hypot(dy) <= reach,
                "{dx} {dy} {reach}"
            );
        }
        for (dx, dy) in [(f64::NAN, 0.0), (f64::INFINITY, 1.0), (0.0, 0.0)] {
            assert_eq!(within(dx, dy, 1.0), dx.hypot(dy) <= 1.0);
        }
    }
}
