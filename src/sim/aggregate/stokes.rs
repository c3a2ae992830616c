//! Adhering aggregates by Stokes dynamics: the paper's own method
//! ("Modelling and numerical methods": boundary-integral Stokes flow,
//! inextensible membranes, Helfrich bending, Lennard-Jones adhesion),
//! run by [`crate::sim::stepper`] with the adhesion force of
//! [`crate::sim::adhesion`] as its extra force, from the same initial
//! states as the fast path ([`super::initial_state`]).
//!
//! Stability in the stiff LJ well (semi-implicit adhesion). A fully
//! explicit LJ force needs Δt below the well's relaxation time,
//! ~µ/(k·L) with k ~ ε_ad/(σ/12)² the well's stiffness per area and L the
//! contact length: ~10⁻⁶ s against a bending relaxation of ~10 s, i.e.
//! millions of steps. So each step linearises the adhesion force,
//! f(X^n + δ) ≈ f^n − K δ, and takes −K δ implicitly for all cells at once
//! ([`crate::sim::stepper::ExplicitForce::stiffness`], solved by Woodbury
//! in `stepper::coupling`). K is the position Hessian of E_adh divided by
//! the point spacing, built from *convexified* pair blocks (each sub-point
//! pair's 2×2 block with negative eigenvalues set to zero,
//! [`crate::sim::adhesion::LjAdhesion::psd_pairs`]): positive
//! semi-definite, so the implicit part cannot destabilise, and translation
//! invariant, so membranes moving together (the buckling mode) feel no
//! artificial stiffness. What K leaves out (the attractive tail's negative
//! curvature) stays explicit, as does the frozen geometry of each step; the
//! cells' mutual flow is solved with the step (`stepper::coupled`, GMRES):
//! near a contact a force on one membrane moves the other almost as much,
//! and the fixed-point sweeps first used for it diverged under the stiff
//! adhesion (the τ ≤ 0.60 pairs never converged with them).
//!
//! At a fixed point X^{n+1} = X^n the implicit part vanishes, so the
//! equilibrium is the one of the full force whatever K is. The stepper
//! also rejects (and halves) any step whose solve raises the total energy
//! by more than its shape tolerance: a gradient flow cannot, so such a step
//! is the explicit remainder going unstable.
//!
//! Measured (N 128, paper start unless said; fast path in brackets):
//! at 1.16 µJ/m², τ 0.50/0.65 male-female A 1.32 µm, E 0.17% above
//! (1.38 µm); 0.60/0.65 parachute 0.31 µm, 0.19% above (0.29 µm);
//! 0.65/0.65 flat (flat); the parachute case (τ 0.55/0.40, κ_B/4, 0.025
//! µJ/m²) parachute 1.07 µm, 0.4% above (1.02 µm). τ 0.60/0.60 stays flat (E −9.2836e-12 J/m) where
//! the fast path buckles (sigmoid 0.79 µm, −9.3188e-12); started from the
//! fast path's state the Stokes run keeps the sigmoid (−9.3015e-12 J/m,
//! 0.19% above the fast one), started S-shaped (0.4 µm) it goes flat: both
//! are stable for the Stokes dynamics here, the buckled one lower. τ
//! 0.65/0.65 at 3 µJ/m² from the paper start stops flat at t = 8.6 s (E
//! 0.56% above the fast sigmoid) while the unstable mode is still small;
//! `--start buckled` gives the sigmoid, A 0.84 µm (0.84), 0.15% above. So
//! near and above the threshold run both starts and compare energies, as
//! the sweeps' hysteresis branches do.

use super::{initial_state, targets, AggregateCell, AggregateParams, AggregateResult};
use crate::error::{Error, Result};
use crate::model::RbcModel;
use crate::sim::adhesion::{adhesion_energy, LjAdhesion, SwitchedLj};
use crate::sim::contact::measure_interfaces;
use crate::sim::equilibrium::PositionTerm;
use crate::sim::geometry::Curve;
use crate::sim::lennard_jones::LjParams;
use crate::sim::stepper::{
    onto_targets, relax_stokes_with_force, solver_length_unit, ExplicitForce, ForceDensity,
    Progress, Stiffness, StokesOptions, StokesRun,
};
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// The LJ adhesion as the stepper's extra force, in its units.
pub(crate) struct LjStokesForce {
    term: LjAdhesion,
}

impl LjStokesForce {
    /// For cells whose points sit `spacing[i]` apart (solver units).
    pub(crate) fn new(lj: SwitchedLj, upsample: usize, spacing: &[f64]) -> Self {
        let mut term = LjAdhesion::new(lj, upsample, spacing);
        term.psd_pairs = true;
        LjStokesForce { term }
    }

    fn points(curves: &[Curve]) -> Vec<Vec<[f64; 2]>> {
        curves
            .iter()
            .map(|c| c.x.iter().zip(&c.y).map(|(x, y)| [*x, *y]).collect())
            .collect()
    }
}

impl ExplicitForce for LjStokesForce {
    fn evaluate(&self, curves: &[Curve]) -> (Vec<ForceDensity>, f64) {
        let pos = Self::points(curves);
        let mut g: Vec<Vec<[f64; 2]>> = pos.iter().map(|c| vec![[0.0; 2]; c.len()]).collect();
        let e = self.term.evaluate(&pos, Some(&mut g), None);
        let f = g
            .iter()
            .zip(&self.term.sides)
            .map(|(gc, h)| {
                (
                    gc.iter().map(|v| -v[0] / h).collect(),
                    gc.iter().map(|v| -v[1] / h).collect(),
                )
            })
            .collect();
        (f, e)
    }

    fn energy(&self, curves: &[Curve]) -> f64 {
        self.term.evaluate(&Self::points(curves), None, None)
    }

    fn stiffness(&self, curves: &[Curve]) -> Option<Stiffness> {
        let pos = Self::points(curves);
        let dim: usize = pos.iter().map(|p| 2 * p.len()).sum();
        let mut h = DMatrix::zeros(dim, dim);
        self.term.evaluate(&pos, None, Some(&mut h));
        Some(touched_block(&h, &pos, &self.term.sides))
    }
}

/// K = H/h on the coordinates whose rows of the position Hessian `h` are
/// not zero (`pos` gives the cells' sizes, `spacing` their point spacings).
pub(crate) fn touched_block(h: &DMatrix<f64>, pos: &[Vec<[f64; 2]>], spacing: &[f64]) -> Stiffness {
    let mut coords = Vec::new();
    let mut index = Vec::new();
    let mut o = 0;
    for (cell, p) in pos.iter().enumerate() {
        for k in 0..p.len() {
            for axis in 0..2 {
                let r = o + 2 * k + axis;
                if h.row(r).iter().any(|v| *v != 0.0) {
                    coords.push((cell, k, axis));
                    index.push((r, spacing[cell]));
                }
            }
        }
        o += 2 * p.len();
    }
    let m = index.len();
    let matrix = DMatrix::from_fn(m, m, |i, j| h[(index[i].0, index[j].0)] / index[i].1);
    Stiffness { coords, matrix }
}

/// The outcome of [`relax_aggregate_stokes`]: the aggregate (as on the fast
/// path; `iterations` counts time steps) and the run's dynamics.
pub struct StokesAggregate {
    /// Shapes, energies, interfaces.
    pub result: AggregateResult,
    /// Steps, time, drifts, energy history.
    pub run: StokesRun,
}

/// Relax an aggregate by Stokes dynamics with LJ adhesion (see the module
/// header), from the state [`super::relax_aggregate`] would start from.
pub fn relax_aggregate_stokes(
    model: &RbcModel,
    p: &AggregateParams,
    opts: &StokesOptions,
    progress: Option<&(dyn Fn(&Progress) + Sync)>,
) -> Result<StokesAggregate> {
    model.validate()?;
    p.limits.check(p.cells, p.n)?;
    if !(p.eps_ad_uj_m2.is_finite() && p.eps_ad_uj_m2 >= 0.0) {
        return Err(Error::invalid("eps-uj-m2", p.eps_ad_uj_m2, "must be >= 0"));
    }
    let tg = targets(model, p)?;
    let init = initial_state(model, p)?;
    // Start on the targets exactly: the polygon's interpolant misses them
    // by its resolution.
    let lengths: Vec<(f64, f64)> = tg.iter().map(|t| (t.0, t.1)).collect();
    let start = onto_targets(&init, &lengths)?;
    let lj_si = LjParams::from_eps_ad(
        p.eps_ad_uj_m2 * 1e-6,
        model.adhesion.d0_nm * 1e-9,
        model.adhesion.d0_reading,
    )?;
    let ell = solver_length_unit(&start);
    let kappa: Vec<f64> = tg.iter().map(|t| t.2).collect();
    let lj = SwitchedLj::new(&lj_si, &p.quadrature, ell, kappa[0] / ell);
    let spacing: Vec<f64> = start
        .iter()
        .map(|c| c.perimeter() / ell / c.len() as f64)
        .collect();
    let force = LjStokesForce::new(lj, p.quadrature.upsample, &spacing);
    let extra: Option<&dyn ExplicitForce> = (p.eps_ad_uj_m2 > 0.0).then_some(&force as _);
    let run = relax_stokes_with_force(
        &start,
        &kappa,
        model.fluid.outer_viscosity_pa_s,
        opts,
        progress,
        extra,
    )?;
    let result = summarise(&run, &kappa, &lj_si, p);
    Ok(StokesAggregate { result, run })
}

fn summarise(
    run: &StokesRun,
    kappa: &[f64],
    lj: &LjParams,
    p: &AggregateParams,
) -> AggregateResult {
    let curves = &run.curves;
    let bending: Vec<f64> = curves
        .iter()
        .zip(kappa)
        .map(|(c, k)| c.bending_energy(*k))
        .collect();
    let cells = curves
        .iter()
        .zip(kappa)
        .zip(&bending)
        .map(|((c, k), &eb)| {
            let g = c.centroid();
            AggregateCell {
                tau: 4.0 * PI * c.area() / (c.perimeter() * c.perimeter()),
                kappa_j: *k,
                perimeter_um: c.perimeter() * 1e6,
                area_um2: c.area() * 1e12,
                bending_energy_j_m: eb,
                centroid_um: [g[0] * 1e6, g[1] * 1e6],
            }
        })
        .collect();
    let adhesion = if p.eps_ad_uj_m2 > 0.0 {
        adhesion_energy(curves, lj, &p.quadrature)
    } else {
        0.0
    };
    let eb: f64 = bending.iter().sum();
    AggregateResult {
        eps_ad_uj_m2: p.eps_ad_uj_m2,
        n: p.n,
        cells,
        bending_energy_j_m: eb,
        adhesion_energy_j_m: adhesion,
        energy_j_m: eb + adhesion,
        area_drift: run.area_drift,
        perimeter_drift: run.perimeter_drift,
        iterations: run.steps,
        converged: run.converged,
        stop_reason: run.stop_reason.clone(),
        interfaces: measure_interfaces(curves, p.eps_ad_uj_m2, &p.contact, &p.measure),
        curves: curves.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::D0Reading;
    use crate::sim::adhesion::{psd_part, AdhesionQuadrature};
    use nalgebra::DVector;

    /// Two flat-faced cells (µm units, energies in κ/µm) `gap` µm apart.
    fn doublet(gap: f64) -> (LjStokesForce, Vec<Curve>) {
        let p = LjParams::from_eps_ad(3e-6, 489e-9, D0Reading::default()).unwrap();
        let lj = SwitchedLj::new(&p, &AdhesionQuadrature::default(), 1e-6, 4e-19 / 1e-6);
        let a = crate::sim::shapes::ellipse(0.65, 3e-6, 64)
            .unwrap()
            .scaled(1e6);
        let (lo, hi) = (
            a.y.iter().cloned().fold(f64::INFINITY, f64::min),
            a.y.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        );
        let b = a.translated(0.0, hi - lo + gap);
        let h = a.perimeter() / 64.0;
        (LjStokesForce::new(lj, 4, &[h, h]), vec![a, b])
    }

    fn stiffness_times(k: &Stiffness, d: impl Fn(usize, usize, usize) -> f64) -> Vec<f64> {
        let v =
            DVector::from_iterator(k.coords.len(), k.coords.iter().map(|&(c, p, a)| d(c, p, a)));
        (&k.matrix * v).iter().copied().collect()
    }

    /// Moving both cells together changes no force, so K (with convexified
    /// pair blocks) must give zero for a common translation.
    #[test]
    fn stiffness_is_translation_invariant() {
        let (force, curves) = doublet(0.55);
        let k = force.stiffness(&curves).unwrap();
        assert!(k.coords.len() > 20, "the cells must interact");
        let kd = stiffness_times(&k, |_, _, a| if a == 1 { 1.0 } else { 0.0 });
        let worst = kd.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(
            worst < 1e-9 * k.matrix.amax(),
            "{worst} vs {}",
            k.matrix.amax()
        );
    }

    /// K is the force's linearisation, up to the convexified attractive
    /// tail: central differences of f under a displacement of one cell.
    #[test]
    fn stiffness_is_the_force_linearisation_in_the_well() {
        let (force, curves) = doublet(0.45);
        let k = force.stiffness(&curves).unwrap();
        let shift = |s: f64| vec![curves[0].translated(0.0, s), curves[1].clone()];
        let d = 1e-6;
        let (fp, fm) = (force.evaluate(&shift(d)).0, force.evaluate(&shift(-d)).0);
        let kd = stiffness_times(&k, |c, _, a| if c == 0 && a == 1 { 1.0 } else { 0.0 });
        let (mut worst, mut scale) = (0.0_f64, 0.0_f64);
        for (&(c, p, a), kv) in k.coords.iter().zip(&kd) {
            let f = |fd: &Vec<ForceDensity>| if a == 0 { fd[c].0[p] } else { fd[c].1[p] };
            let fd = (f(&fp) - f(&fm)) / (2.0 * d);
            worst = worst.max((fd + kv).abs());
            scale = scale.max(kv.abs());
        }
        assert!(scale > 0.0);
        assert!(worst < 0.05 * scale, "{worst} vs {scale}");
    }

    #[test]
    fn psd_part_keeps_psd_blocks_and_drops_negative_eigenvalues() {
        let a = [2.0, 0.5, 1.0];
        assert_eq!(psd_part(a), a);
        assert_eq!(psd_part([-1.0, 0.0, -2.0]), [0.0; 3]);
        assert_eq!(psd_part([2.0, 0.0, -1.0]), [2.0, 0.0, 0.0]);
        // diag(3, −1) rotated by 30°: the PSD part is 3 u uᵀ.
        let (c, s) = ((PI / 6.0).cos(), (PI / 6.0).sin());
        let m = [3.0 * c * c - s * s, 4.0 * c * s, 3.0 * s * s - c * c];
        let r = psd_part(m);
        let want = [3.0 * c * c, 3.0 * c * s, 3.0 * s * s];
        for q in 0..3 {
            assert!((r[q] - want[q]).abs() < 1e-12, "{r:?} vs {want:?}");
        }
    }
}
