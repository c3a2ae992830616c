//! One top-view page → cells, contacts, clusters and MAI: [`prepare`],
//! [`segment`], [`boundaries`] under the contact criterion, [`clusters`],
//! and the border rule and summary of [`super::mai`].
//!
//! [`prepare`]: super::prepare::prepare
//! [`segment`]: super::segment::segment
//! [`boundaries`]: super::contacts::boundaries
//! [`clusters`]: super::clusters::clusters

use super::clusters::clusters;
use super::contacts::boundaries;
use super::mai::{inner_frame, is_counted, summarize, CellRecord, ContactRecord, MaiSummary};
use super::prepare::prepare;
use super::segment::{segment, Segmentation};
use super::settings::MaiSettings;
use crate::error::{Error, Result};
use crate::raster::Gray;
use serde::{Deserialize, Serialize};

/// What one page shows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldAnalysis {
    /// Per-image numbers.
    pub summary: MaiSummary,
    /// Every segmented cell (counted or not).
    pub cells: Vec<CellRecord>,
    /// Every pair of neighbouring cells.
    pub(crate) contacts: Vec<ContactRecord>,
}

/// Smallest page side the analysis takes (pixels).
const MIN_SIDE_PX: usize = 32;

/// Analyse one page of pixel size `pixel_um`; also returns the segmentation (for overlays).
pub fn analyze_field(
    page: &Gray,
    pixel_um: f64,
    s: &MaiSettings,
) -> Result<(FieldAnalysis, Segmentation)> {
    s.validate()?;
    if !(pixel_um.is_finite() && pixel_um > 0.0) {
        return Err(Error::invalid("pixel size", pixel_um, "must be > 0 µm"));
    }
    if page.width < MIN_SIDE_PX || page.height < MIN_SIDE_PX {
        return Err(Error::invalid(
            "page size",
            format!("{}x{}", page.width, page.height),
            format!("a top view needs at least {MIN_SIDE_PX}x{MIN_SIDE_PX} pixels"),
        ));
    }
    if let Some(i) = page.data.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(
            "pixel value",
            format!("({}, {})", i % page.width, i / page.width),
            "is not a finite number",
        ));
    }
    let prepared = prepare(page, pixel_um, s);
    let seg = segment(&prepared, s);
    let n = seg.n_cells;
    let (mut sx, mut sy, mut count) = (vec![0.0f64; n], vec![0.0f64; n], vec![0usize; n]);
    for (i, &l) in seg.labels.iter().enumerate() {
        if l != 0 {
            let k = l as usize - 1;
            sx[k] += (i % seg.width) as f64;
            sy[k] += (i / seg.width) as f64;
            count[k] += 1;
        }
    }
    let bounds = boundaries(&seg, &prepared, &s.criterion);
    let contacts: Vec<ContactRecord> = bounds
        .iter()
        .map(|b| ContactRecord {
            cells: [b.cells[0] as usize, b.cells[1] as usize],
            one_line_um: b.one_line_um,
            contact: b.one_line_um >= s.criterion.min_contact_um - 1e-9,
            line_px: b.line_px,
        })
        .collect();
    let pairs: Vec<[usize; 2]> = contacts
        .iter()
        .filter(|c| c.contact)
        .map(|c| [c.cells[0] - 1, c.cells[1] - 1])
        .collect();
    let (cluster, aggregated) = clusters(n, &pairs);
    let field_um = [page.width as f64 * pixel_um, page.height as f64 * pixel_um];
    let frame = inner_frame(field_um, s.guard_um);
    let cells: Vec<CellRecord> = (0..n)
        .map(|k| {
            let m = count[k].max(1) as f64;
            let (x, y) = (sx[k] / m, sy[k] / m);
            CellRecord {
                cell: k + 1,
                x_px: x,
                y_px: y,
                area_um2: count[k] as f64 * pixel_um * pixel_um,
                counted: is_counted([x * pixel_um, y * pixel_um], &frame),
                aggregated: aggregated[k],
                cluster: cluster[k],
            }
        })
        .collect();
    let summary = summarize(&cells, &frame);
    Ok((
        FieldAnalysis {
            summary,
            cells,
            contacts,
        },
        seg,
    ))
}
