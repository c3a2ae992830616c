//! The truth of a top-view field, measured on its exact geometry with the
//! contact criterion of `rouleau mai` (`topview::criterion`).
//!
//! For two cells whose outlines come within 1.5 µm, each outline is walked
//! at 0.05 µm steps; at each point the nearest point of the other outline
//! gives the membranes' separation s, and the two are **one line** there
//! when the noise-free profile across them — each membrane a Gaussian of
//! its cell's peak and of σ the page's line σ widened by the profile's own
//! smoothing (`profile_sigma_um`, as the analysis's kernel applies it), each
//! cell's inside glowing behind its membrane — shows no dip of
//! `min_dip` ([`MembranePair::is_one_line`]). Below s = 2σ the sum of two
//! Gaussians has one crest whatever their weights (no profile needed),
//! above 4σ it has two. The pair's one-line length is the mean over the
//! two outlines of the longest run of one-line points; a **contact** when
//! it is at least `min_contact_um`. Clusters are the connected components
//! of contacts; a cell is aggregated when it has a contact.
//!
//! Border rule (as `rouleau mai`): a cell counts when its centroid lies
//! inside the field shrunk by `guard_um` on every side; cells outside that
//! frame (in the guard band, cut by the border or beyond it) still make
//! contacts. Density = counted cells / the inner frame's area.

use super::cells::{CellKind, TopCell};
use super::field::{ObjectKind, PairIntent, TopViewScene};
use super::geometry::{area, bbox, boxes_near, centroid, EdgeGrid, Outline};
use crate::render::camera::Camera;
use crate::render::optics::Optics;
use crate::topview::clusters::clusters;
use crate::topview::criterion::{blur_variance_px2, ContactCriterion, MembranePair};
use crate::topview::mai::{
    inner_frame, is_counted, summarize, CellRecord, ContactRecord, MaiSummary,
};
use serde::{Deserialize, Serialize};

/// Truth of one cell: the record `rouleau mai` writes, and what the cell is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellTruth {
    /// Number, centroid, area, border rule, contact, cluster.
    #[serde(flatten)]
    pub record: CellRecord,
    /// What the cell is.
    pub(crate) kind: CellKind,
    /// The generator's object it belongs to.
    pub(crate) object: usize,
    /// The object's kind.
    pub(crate) object_kind: ObjectKind,
}

/// Truth of a close pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct ContactTruth {
    /// The cells, one-line length and verdict.
    #[serde(flatten)]
    pub(crate) record: ContactRecord,
    /// Closest approach of the two outlines (µm).
    pub(crate) gap_um: f64,
    /// What the generator meant the pair to be, if anything.
    pub(crate) intent: Option<PairIntent>,
}

/// Everything the truth measures.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredTruth {
    /// Per cell (cell numbers are the scene's indices + 1).
    pub cells: Vec<CellTruth>,
    /// Per close pair.
    pub(crate) contacts: Vec<ContactTruth>,
    /// Summary.
    pub summary: MaiSummary,
}

/// Measure the truth of `scene` as imaged by `optics` and `camera`.
pub fn measure(
    scene: &TopViewScene,
    optics: &Optics,
    camera: &Camera,
    criterion: &ContactCriterion,
    guard_um: f64,
) -> MeasuredTruth {
    let p = camera.pixel_um;
    // The profile's own smoothing, as the analysis applies it (profiles
    // peak on pixel centres, where bilinear sampling adds no blur).
    let sample_var = blur_variance_px2(criterion.profile_sigma_um / p) * p * p;
    let line_sigma = ((optics.sigma_px(p, 0.0) * p).powi(2) + sample_var).sqrt();
    let glow_sigma = (optics.psf_sigma_um.powi(2) + sample_var).sqrt();
    let cells = &scene.cells;
    let boxes: Vec<[f64; 4]> = cells.iter().map(|c| bbox(&c.outline_um)).collect();
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_by(|&a, &b| boxes[a][0].total_cmp(&boxes[b][0]).then(a.cmp(&b)));
    let reach = 1.5;
    let mut pairs = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if boxes[j][0] > boxes[i][2] + reach {
                break;
            }
            if boxes_near(&boxes[i], &boxes[j], reach) {
                pairs.push((i.min(j), i.max(j)));
            }
        }
    }
    pairs.sort_unstable();
    let model = Model {
        optics,
        criterion,
        line_sigma,
        glow_sigma,
    };
    let grids: Vec<EdgeGrid> = cells
        .iter()
        .map(|c| EdgeGrid::new(&c.outline_um, 0.5))
        .collect();
    let walks: Vec<Vec<([f64; 2], f64)>> = cells
        .iter()
        .map(|c| resample(&c.outline_um, WALK_STEP_UM))
        .collect();
    let mut contacts: Vec<ContactTruth> = pairs
        .into_iter()
        .filter_map(|(i, j)| {
            let (len_a, gap_a) = model.one_line_run(&cells[i], &walks[i], &cells[j], &grids[j]);
            let (len_b, gap_b) = model.one_line_run(&cells[j], &walks[j], &cells[i], &grids[i]);
            let gap = gap_a.min(gap_b);
            (gap <= reach).then(|| {
                let one_line_um = 0.5 * (len_a + len_b);
                ContactTruth {
                    record: ContactRecord {
                        cells: [i + 1, j + 1],
                        one_line_um,
                        contact: one_line_um >= criterion.min_contact_um,
                        line_px: None,
                    },
                    gap_um: gap,
                    intent: None,
                }
            })
        })
        .collect();
    for d in &scene.designed {
        let key = [
            d.cells[0].min(d.cells[1]) + 1,
            d.cells[0].max(d.cells[1]) + 1,
        ];
        if let Some(c) = contacts.iter_mut().find(|c| c.record.cells == key) {
            c.intent = Some(d.intent);
        }
    }
    let touching: Vec<[usize; 2]> = contacts
        .iter()
        .filter(|c| c.record.contact)
        .map(|c| [c.record.cells[0] - 1, c.record.cells[1] - 1])
        .collect();
    let (cluster, aggregated) = clusters(cells.len(), &touching);
    let frame = inner_frame(scene.field_um, guard_um);
    let cell_truths: Vec<CellTruth> = cells
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let m = centroid(&c.outline_um);
            CellTruth {
                record: CellRecord {
                    cell: i + 1,
                    x_px: m[0] / p,
                    y_px: m[1] / p,
                    area_um2: area(&c.outline_um),
                    counted: is_counted(m, &frame),
                    aggregated: aggregated[i],
                    cluster: cluster[i],
                },
                kind: c.kind,
                object: c.particle,
                object_kind: scene.objects[c.particle],
            }
        })
        .collect();
    let records: Vec<CellRecord> = cell_truths.iter().map(|c| c.record).collect();
    let summary = summarize(&records, &frame);
    MeasuredTruth {
        cells: cell_truths,
        contacts,
        summary,
    }
}

struct Model<'a> {
    optics: &'a Optics,
    criterion: &'a ContactCriterion,
    line_sigma: f64,
    glow_sigma: f64,
}

const WALK_STEP_UM: f64 = 0.05;

impl Model<'_> {
    /// Longest run (µm) of points of `a`'s outline (walked as `walk`)
    /// where it is one line with `b`, and the closest approach of the two.
    /// The walk is checked in blocks of [`BLOCK`] points: when a block's
    /// first point is farther than 4σ + the block's length from `b`, no
    /// point of the block comes within 4σ (the distance changes no faster
    /// than the arclength).
    fn one_line_run(
        &self,
        a: &TopCell,
        walk: &[([f64; 2], f64)],
        b: &TopCell,
        grid_b: &EdgeGrid,
    ) -> (f64, f64) {
        let bb = grid_b.bbox();
        let far = 4.0 * self.line_sigma;
        let skip = far + BLOCK as f64 * WALK_STEP_UM;
        let peak = |c: &TopCell| self.optics.membrane_photons * c.brightness;
        let mut flags = vec![(false, 0.0); walk.len()];
        let mut gap = f64::INFINITY;
        for (k, block) in walk.chunks(BLOCK).enumerate() {
            for (i, f) in block.iter().enumerate() {
                flags[k * BLOCK + i].1 = f.1;
            }
            let x0 = block[0].0;
            if x0[0] < bb[0] - skip
                || x0[0] > bb[2] + skip
                || x0[1] < bb[1] - skip
                || x0[1] > bb[3] + skip
            {
                continue;
            }
            match grid_b.nearest(x0, skip) {
                None => continue,
                Some((d, _)) if d > skip => {
                    gap = gap.min(d);
                    continue;
                }
                _ => {}
            }
            for (i, &(x, _)) in block.iter().enumerate() {
                let Some((s, q)) = grid_b.nearest(x, skip) else {
                    continue;
                };
                gap = gap.min(s);
                let one = if s <= 2.0 * self.line_sigma {
                    true
                } else if s >= far {
                    false
                } else {
                    let glow = |c: &TopCell, at: [f64; 2]| {
                        // Just inside the membrane, towards the cell's centre.
                        let d = [c.centre_um[0] - at[0], c.centre_um[1] - at[1]];
                        let l = d[0].hypot(d[1]).max(1e-9);
                        let inside = [at[0] + 0.3 * d[0] / l, at[1] + 0.3 * d[1] / l];
                        c.glow_at(inside) * peak(c)
                    };
                    MembranePair {
                        separation_um: s,
                        peaks: [peak(a), peak(b)],
                        glows: [glow(a, x), glow(b, q)],
                        line_sigma_um: self.line_sigma,
                        glow_sigma_um: self.glow_sigma,
                    }
                    .is_one_line(self.criterion)
                };
                flags[k * BLOCK + i].0 = one;
            }
        }
        (longest_cyclic_run(&flags), gap)
    }
}

/// Points per block of the walk's coarse check.
const BLOCK: usize = 8;

/// Points along the closed outline at arclength steps of at most `step`,
/// each with the length it stands for.
fn resample(o: &Outline, step: f64) -> Vec<([f64; 2], f64)> {
    let mut out = Vec::new();
    crate::render::optics::resample_closed(o, step, |p, ds| out.push((p, ds)));
    out
}

/// Longest total length of a run of `true` in a cyclic sequence of (flag, length).
fn longest_cyclic_run(f: &[(bool, f64)]) -> f64 {
    let n = f.len();
    if n == 0 {
        return 0.0;
    }
    if f.iter().all(|v| v.0) {
        return f.iter().map(|v| v.1).sum();
    }
    let start = f.iter().position(|v| !v.0).unwrap_or(0);
    let (mut best, mut run) = (0.0f64, 0.0);
    for k in 1..=n {
        let (on, ds) = f[(start + k) % n];
        if on {
            run += ds;
            best = best.max(run);
        } else {
            run = 0.0;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclic_runs() {
        let f = |v: &[bool]| longest_cyclic_run(&v.iter().map(|&b| (b, 1.0)).collect::<Vec<_>>());
        assert_eq!(f(&[true, false, true, true]), 3.0);
        assert_eq!(f(&[false, true, true, false, true]), 2.0);
        assert_eq!(f(&[false; 4]), 0.0);
        assert_eq!(f(&[true; 4]), 4.0);
    }
}
