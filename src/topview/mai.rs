//! The microscopic aggregation index of one field, and the records the
//! analysis and the rendered truth share (paper, "Microscopic aggregation
//! index": MAI = aggregated cells / all cells at the bottom of the well).
//!
//! **Border rule.** A cell counts when its centroid lies inside the field
//! shrunk by `guard_um` on every side (the inner frame). Cells outside the
//! inner frame — in the guard band, cut by the border — are still
//! segmented and still make contacts, so a counted cell touching one is
//! aggregated; with a guard of half a cell, a counted cell's neighbours are
//! in view. Every cell has one centroid, so counting by it is unbiased, and
//! the density is the counted cells over the inner frame's area.
//! Coordinates: x = column, y = row, pixel centres at integers; a pixel's
//! position in µm is its index × the pixel size.

use serde::{Deserialize, Serialize};

/// One cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellRecord {
    /// Cell number in its field (1-based).
    pub cell: usize,
    /// Centroid column (pixels).
    pub x_px: f64,
    /// Centroid row (pixels).
    pub y_px: f64,
    /// Area inside the membrane's centre line (µm²).
    pub(crate) area_um2: f64,
    /// Whether it counts (border rule).
    pub counted: bool,
    /// Whether it has a contact.
    pub aggregated: bool,
    /// Its cluster (1-based; a single cell is a cluster of one).
    pub(crate) cluster: usize,
}

/// Two neighbouring cells and the criterion's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct ContactRecord {
    /// The two cell numbers, smaller first.
    pub(crate) cells: [usize; 2],
    /// Longest stretch along which their membranes are one line (µm).
    pub(crate) one_line_um: f64,
    /// Whether that makes a contact (≥ `min_contact_um`).
    pub(crate) contact: bool,
    /// Ends of the longest one-line stretch (pixels), when measured on a page.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) line_px: Option<[[f64; 2]; 2]>,
}

/// The per-image columns of `mai.csv` (and of a rendered set's `truth.csv`).
pub(crate) const MAI_COLUMNS: [&str; 6] = [
    "file",
    "n_cells",
    "n_aggregated_cells",
    "mai",
    "n_clusters",
    "density_per_mm2",
];

/// The per-image numbers (the columns of `mai.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MaiSummary {
    /// Counted cells.
    pub n_cells: usize,
    /// Counted cells with a contact.
    pub(crate) n_aggregated_cells: usize,
    /// MAI = n_aggregated_cells / n_cells (0 without cells).
    pub mai: f64,
    /// Clusters of at least two cells holding a counted cell.
    pub n_clusters: usize,
    /// Counted cells per mm² of the inner frame.
    pub density_per_mm2: f64,
}

/// The inner frame [x0, y0, x1, y1] (µm) of a field of `field_um`.
pub(crate) fn inner_frame(field_um: [f64; 2], guard_um: f64) -> [f64; 4] {
    [
        guard_um,
        guard_um,
        field_um[0] - guard_um,
        field_um[1] - guard_um,
    ]
}

/// Whether a centroid (µm) lies in the inner frame.
pub(crate) fn is_counted(centroid_um: [f64; 2], frame: &[f64; 4]) -> bool {
    centroid_um[0] >= frame[0]
        && centroid_um[0] < frame[2]
        && centroid_um[1] >= frame[1]
        && centroid_um[1] < frame[3]
}

/// The summary of a field's cells.
pub(crate) fn summarize(cells: &[CellRecord], frame: &[f64; 4]) -> MaiSummary {
    let counted: Vec<&CellRecord> = cells.iter().filter(|c| c.counted).collect();
    let n_cells = counted.len();
    let n_aggregated_cells = counted.iter().filter(|c| c.aggregated).count();
    let mut clusters: Vec<usize> = counted
        .iter()
        .filter(|c| c.aggregated)
        .map(|c| c.cluster)
        .collect();
    clusters.sort_unstable();
    clusters.dedup();
    let area_mm2 = (frame[2] - frame[0]).max(0.0) * (frame[3] - frame[1]).max(0.0) * 1e-6;
    MaiSummary {
        n_cells,
        n_aggregated_cells,
        mai: if n_cells > 0 {
            n_aggregated_cells as f64 / n_cells as f64
        } else {
            0.0
        },
        n_clusters: clusters.len(),
        density_per_mm2: if area_mm2 > 0.0 {
            n_cells as f64 / area_mm2
        } else {
            0.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_counts_inner_cells_and_their_clusters() {
        let frame = inner_frame([100.0, 100.0], 5.0);
        let cell = |cell, x: f64, aggregated, cluster| CellRecord {
            cell,
            x_px: x,
            y_px: 200.0,
            area_um2: 40.0,
            counted: is_counted([x * 0.25, 50.0], &frame),
            aggregated,
            cluster,
        };
        // Cell 1 in the guard band (x = 1 µm) touches counted cell 2; 3 and 4 a pair; 5 alone.
        let cells = [
            cell(1, 4.0, true, 1),
            cell(2, 40.0, true, 1),
            cell(3, 120.0, true, 2),
            cell(4, 160.0, true, 2),
            cell(5, 300.0, false, 3),
        ];
        let s = summarize(&cells, &frame);
        assert_eq!((s.n_cells, s.n_aggregated_cells, s.n_clusters), (4, 3, 2));
        assert!((s.mai - 0.75).abs() < 1e-12);
        assert!((s.density_per_mm2 - 4.0 / (90.0 * 90.0 * 1e-6)).abs() < 1e-6);
    }
}
