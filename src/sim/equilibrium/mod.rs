//! The fast equilibrium path: equilibria are the minima of E_B + E_adh at
//! fixed area and perimeter of every cell (docs/design.md, "Numerics"), so instead of integrating the Stokes
//! relaxation to its end they are found directly by constrained Newton
//! ([`sqp`]) on equilateral polygons ([`polygon`]).
//!
//! Accuracy: the polygon energy is second order in the side length, e(N) =
//! e* + C/N² + …; [`FastCell::reduced_energy_extrapolated`] removes the
//! leading term by Richardson extrapolation with a solve at N/2
//! (4e(N) − e(N/2))/3 (fourth order), and [`FastCell::reduced_energy_spectral`]
//! evaluates E_B spectrally on the trigonometric interpolant of the vertices.
//!
//! Free cells do not interact, so each is minimised on its own (in parallel
//! with rayon; results do not depend on the thread count).

mod block;
mod dense;
mod envelope;
pub(crate) mod polygon;
mod pullback;
pub(crate) mod sqp;

use super::geometry::Curve;
use crate::error::{Error, Result};
pub(crate) use polygon::{angles_from_points, Assembly, Gauge, PolygonCell, PositionTerm};
pub(crate) use sqp::{minimise, SqpOptions, SqpResult};
use std::f64::consts::PI;

/// The result of relaxing one free cell on the fast path.
#[derive(Debug, Clone)]
pub struct FastCell {
    /// Final vertices (SI, counter-clockwise, centroid where the initial one was).
    pub(crate) curve: Curve,
    /// Perimeter L (m), exact by construction.
    pub(crate) perimeter: f64,
    /// Area (m²), equal to the target to the constraint tolerance.
    pub(crate) area: f64,
    /// Discrete (polygon) reduced bending energy e = E_B L/κ_B.
    pub(crate) reduced_energy_polygon: f64,
    /// Richardson-extrapolated e, when computed (see the module header).
    pub(crate) reduced_energy_extrapolated: Option<f64>,
    /// Newton iterations.
    pub(crate) iterations: usize,
    /// Converged to a minimum within the tolerances.
    pub(crate) converged: bool,
    /// Why the solver stopped.
    pub(crate) stop_reason: crate::sim::stop::StopReason,
}

impl FastCell {
    /// The best estimate of e: extrapolated when available, else the polygon's.
    pub(crate) fn reduced_energy(&self) -> f64 {
        self.reduced_energy_extrapolated
            .unwrap_or(self.reduced_energy_polygon)
    }
}

/// Options of the fast path.
#[derive(Debug, Clone, Copy)]
pub struct FastOptions {
    /// Newton tolerances and limits.
    pub(crate) sqp: SqpOptions,
    /// Also solve at N/2 and Richardson-extrapolate e.
    pub(crate) extrapolate: bool,
}

impl Default for FastOptions {
    fn default() -> Self {
        FastOptions {
            sqp: SqpOptions::default(),
            extrapolate: true,
        }
    }
}

/// Relax one free cell, with explicit targets: perimeter `perimeter` (m) and
/// area `area` (m²); `initial` only seeds the shape.
pub fn relax_free_cell_to(
    initial: &Curve,
    perimeter: f64,
    area: f64,
    cell: usize,
    opts: &FastOptions,
) -> Result<FastCell> {
    let n = initial.len();
    if !(perimeter.is_finite() && area > 0.0 && 4.0 * PI * area < perimeter * perimeter) {
        return Err(Error::Simulation {
            step: 0,
            cell: Some(cell),
            message: format!(
                "no shape has perimeter {perimeter:e} m and area {area:e} m² (need 0 < 4πS < L²)"
            ),
        });
    }
    let fine = solve_polygon(initial, n, perimeter, area, cell, opts)?;
    let mut out = fine;
    if opts.extrapolate && n >= 32 && (n / 2).is_multiple_of(2) {
        let coarse = solve_polygon(&out.curve, n / 2, perimeter, area, cell, opts)?;
        out.reduced_energy_extrapolated =
            Some((4.0 * out.reduced_energy_polygon - coarse.reduced_energy_polygon) / 3.0);
        out.converged &= coarse.converged;
    }
    Ok(out)
}

/// A cell of a coupled minimisation ([`relax_cells`]).
#[derive(Debug, Clone)]
pub(crate) struct CellTarget {
    /// Starting shape (m), placed where it should start.
    pub(crate) initial: Curve,
    /// Target perimeter (m).
    pub(crate) perimeter: f64,
    /// Target area (m²).
    pub(crate) area: f64,
    /// Bending rigidity (J).
    pub(crate) kappa: f64,
}

/// The result of [`relax_cells`].
#[derive(Debug, Clone)]
pub(crate) struct CoupledResult {
    /// Final vertices of each cell (m).
    pub(crate) curves: Vec<Curve>,
    /// Discrete bending energy of each cell (J/m).
    pub(crate) bending_energy: Vec<f64>,
    /// Total energy, bending + terms (J/m).
    pub(crate) total_energy: f64,
    /// Solver outcome (iterations, convergence, reason).
    pub(crate) solver: SqpResult,
}

/// Minimise the bending energy of several cells plus interaction `terms`
/// together: each cell is an equilateral polygon with its own N, perimeter,
/// area and κ; cell 0's vertex mean is fixed (translation gauge) and the
/// mean side angle over all cells is fixed (rotation gauge); the other cells
/// translate freely, so `terms` must bind them (an adhesion does; without
/// any term their translations are free directions and the solver reports
/// no convergence). Internally lengths are in units of `length_scale` (m)
/// and energies in units of `kappa_scale` (J); `terms` work in those units
/// on [`Assembly::positions`]. This is the entry point for adhesion.
pub(crate) fn relax_cells(
    cells: &[CellTarget],
    terms: Vec<Box<dyn PositionTerm>>,
    length_scale: f64,
    kappa_scale: f64,
    opts: &SqpOptions,
) -> Result<CoupledResult> {
    let mut specs = Vec::new();
    let mut x0 = Vec::new();
    for (i, c) in cells.iter().enumerate() {
        let n = c.initial.len();
        let s = c.initial.resample(4 * n).equal_arclength(n);
        let x: Vec<f64> = s.x.iter().map(|v| v / length_scale).collect();
        let y: Vec<f64> = s.y.iter().map(|v| v / length_scale).collect();
        specs.push(PolygonCell {
            n,
            side: c.perimeter / length_scale / n as f64,
            area_target: c.area / (length_scale * length_scale),
            kappa: c.kappa / kappa_scale,
            fixed_centre: if i == 0 {
                Some([
                    x.iter().sum::<f64>() / n as f64,
                    y.iter().sum::<f64>() / n as f64,
                ])
            } else {
                None
            },
        });
        x0.extend(angles_from_points(&x, &y));
        x0.push(x[0]);
        x0.push(y[0]);
    }
    let mut asm = Assembly::new(specs, Gauge::Global);
    asm.gauge_from(&x0);
    asm.terms = terms;
    let r = minimise(&asm, &x0, opts);
    if !r.value.is_finite() || r.x.iter().any(|v| !v.is_finite()) {
        return Err(Error::Simulation {
            step: r.iterations,
            cell: None,
            message: format!("coupled fast path failed: {}", r.stop_reason),
        });
    }
    let pos = asm.positions(&r.x);
    let curves = pos
        .iter()
        .map(|p| {
            Curve::new(
                p.iter().map(|q| q[0] * length_scale).collect(),
                p.iter().map(|q| q[1] * length_scale).collect(),
            )
        })
        .collect();
    let e_unit = kappa_scale / length_scale;
    Ok(CoupledResult {
        curves,
        bending_energy: (0..cells.len())
            .map(|i| asm.bending_energy(&r.x, i) * e_unit)
            .collect(),
        total_energy: r.value * e_unit,
        solver: r,
    })
}

/// Minimise on an equilateral n-gon of perimeter `perimeter` and area `area`,
/// started from `start` (resampled to n points by equal arclength).
fn solve_polygon(
    start: &Curve,
    n: usize,
    perimeter: f64,
    area: f64,
    cell: usize,
    opts: &FastOptions,
) -> Result<FastCell> {
    let s = if start.len() == n {
        start.clone()
    } else if start.len() == 2 * n {
        // Every other vertex of an equilateral polygon: still equispaced.
        Curve::new(
            start.x.iter().step_by(2).copied().collect(),
            start.y.iter().step_by(2).copied().collect(),
        )
    } else {
        start.resample(4 * n.max(start.len())).equal_arclength(n)
    };
    let centroid = s.centroid();
    // Nondimensional: lengths in units of L, energies in units of κ_B.
    let x: Vec<f64> = s.x.iter().map(|v| (v - centroid[0]) / perimeter).collect();
    let y: Vec<f64> = s.y.iter().map(|v| (v - centroid[1]) / perimeter).collect();
    let th = angles_from_points(&x, &y);
    let cellspec = PolygonCell {
        n,
        side: 1.0 / n as f64,
        area_target: area / (perimeter * perimeter),
        kappa: 1.0,
        fixed_centre: Some([
            x.iter().sum::<f64>() / n as f64,
            y.iter().sum::<f64>() / n as f64,
        ]),
    };
    let mut asm = Assembly::new(vec![cellspec], Gauge::PerCell);
    let mut x0 = th;
    x0.push(x[0]);
    x0.push(y[0]);
    asm.gauge_from(&x0);
    let r = minimise(&asm, &x0, &opts.sqp);
    if !r.value.is_finite() || r.x.iter().any(|v| !v.is_finite()) {
        return Err(Error::Simulation {
            step: r.iterations,
            cell: Some(cell),
            message: format!("fast path failed: {}", r.stop_reason),
        });
    }
    let pos = asm.positions(&r.x);
    let mut curve = Curve::new(
        pos[0].iter().map(|p| p[0] * perimeter).collect(),
        pos[0].iter().map(|p| p[1] * perimeter).collect(),
    );
    let c = curve.centroid();
    curve = curve.translated(centroid[0] - c[0], centroid[1] - c[1]);
    let e_poly = asm.bending_energy(&r.x, 0);
    Ok(FastCell {
        perimeter,
        area: asm.area(&r.x, 0) * perimeter * perimeter,
        curve,
        reduced_energy_polygon: e_poly,
        reduced_energy_extrapolated: None,
        iterations: r.iterations,
        converged: r.converged,
        stop_reason: r.stop_reason,
    })
}

#[cfg(test)]
pub(crate) mod tests;
