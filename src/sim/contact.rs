//! Contact zones of simulated aggregates, measured exactly like imaged ones
//! (docs/design.md, "Measuring a contact zone"; paper, Methods "Imaging of the
//! interfacial shape").
//!
//! Interfaces come from [`crate::measure::contour_contacts::find_contacts`]:
//! the part of one membrane within the cut-off of its neighbour (default
//! 1.0 µm ≈ 2·d0: the adhering zone plus the start of the rims), midline of
//! the two membranes, ordered from one tip of the aggregate. Each is
//! measured by [`crate::measure::contact_zone::measure_contact_zone`], the
//! same sine fit and classifier as the image pipeline; the cell diameter
//! is the mean of the two cells' extents along the interface chord.

use super::geometry::Curve;
use crate::measure::contact_zone::{measure_contact_zone, ContactZone, MeasureSettings};
use crate::measure::contour_contacts::{find_contacts, ContactSettings};
use serde::{Deserialize, Serialize};

/// One measured interface of a simulated aggregate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InterfaceSummary {
    /// Position along the aggregate, 0 at a tip.
    pub index: usize,
    /// The two cells, the one nearer the start tip first.
    pub cells: [usize; 2],
    /// The measurement, as on images.
    #[serde(flatten)]
    pub zone: ContactZone,
    /// Mean membrane–membrane distance along the interface (µm).
    pub gap_um: f64,
}

/// Points of a curve (m) in µm.
pub(crate) fn points_um(c: &Curve) -> Vec<[f64; 2]> {
    c.x.iter()
        .zip(&c.y)
        .map(|(x, y)| [x * 1e6, y * 1e6])
        .collect()
}

/// Extent of `cell` along the unit direction `u` (µm).
fn extent_along(cell: &[[f64; 2]], u: [f64; 2]) -> f64 {
    let (lo, hi) = cell
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let s = p[0] * u[0] + p[1] * u[1];
            (lo.min(s), hi.max(s))
        });
    hi - lo
}

/// Find, order and measure the interfaces of `curves` (m). Interfaces that
/// cannot be measured (too short) are left out. Cells that do not adhere
/// (`eps_ad_uj_m2` = 0) have no contact zone however close they are: two
/// free cells left 0.6–0.8 µm apart are within the cut-off but share no
/// adhering membrane.
pub(crate) fn measure_interfaces(
    curves: &[Curve],
    eps_ad_uj_m2: f64,
    contact: &ContactSettings,
    measure: &MeasureSettings,
) -> Vec<InterfaceSummary> {
    if !(eps_ad_uj_m2 > 0.0) {
        return Vec::new();
    }
    let cells: Vec<Vec<[f64; 2]>> = curves.iter().map(points_um).collect();
    let refs: Vec<&[[f64; 2]]> = cells.iter().map(|c| c.as_slice()).collect();
    find_contacts(&refs, contact)
        .into_iter()
        .filter_map(|c| {
            let [j0, j1] = c.junctions_um;
            let len = (j1[0] - j0[0]).hypot(j1[1] - j0[1]);
            if len <= 0.0 {
                return None;
            }
            let u = [(j1[0] - j0[0]) / len, (j1[1] - j0[1]) / len];
            let diameter =
                0.5 * (extent_along(&cells[c.cells[0]], u) + extent_along(&cells[c.cells[1]], u));
            let pair = [refs[c.cells[0]], refs[c.cells[1]]];
            let (z, _) = measure_contact_zone(&c.points_um, &pair, diameter, measure).ok()?;
            Some(InterfaceSummary {
                index: c.index,
                cells: c.cells,
                zone: z,
                gap_um: c.gap_mean_um,
            })
        })
        .collect()
}
