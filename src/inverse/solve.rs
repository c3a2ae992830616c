//! Inverting one measured amplitude: ε_ad with A_sim(ε_ad) = A_measured.
//!
//! Method (docs/design.md, "Interaction energy from amplitudes"): the curve's
//! samples bracket every crossing of the measured amplitude; each bracket is
//! refined with Brent's root finder (`argmin::BrentRoot`) on the curve itself.
//! The honest edge cases:
//! - a measured amplitude at or below the resolution `flat_um` (or flagged
//!   flat) only says the contact is flat: ε_ad ≤ ε_c, where ε_c is where the
//!   curve first rises above `flat_um` — an **upper bound**;
//! - an amplitude above every sampled amplitude gives ε_ad ≥ the ε_ad of the
//!   largest one — a **lower bound**;
//! - a non-monotone stretch crossed several times gives **all roots**; the
//!   reported value is the smallest (the first reached as adhesion grows).

use super::curve::AmplitudeCurve;
use crate::error::Result;
use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::BrentRoot;
use serde::Serialize;

/// What an inversion found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ResultKind {
    /// ε_ad is a number (one or more roots).
    Value,
    /// Only ε_ad ≤ the reported value is known (flat contact).
    UpperBound,
    /// Only ε_ad ≥ the reported value is known (amplitude beyond the curve).
    LowerBound,
    /// The row could not be inverted.
    Error,
}

impl ResultKind {
    /// Table name.
    pub(crate) fn as_str(&self) -> &'static str {
        match self {
            ResultKind::Value => "value",
            ResultKind::UpperBound => "upper_bound",
            ResultKind::LowerBound => "lower_bound",
            ResultKind::Error => "error",
        }
    }
}

/// One inversion against one curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inversion {
    /// Which case.
    pub(crate) kind: ResultKind,
    /// ε_ad (value or bound) in µJ/m².
    pub(crate) eps_uj_m2: f64,
    /// Every root, ascending (one for a monotone curve; empty for bounds).
    pub(crate) roots: Vec<f64>,
}

/// Settings of one inversion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveSettings {
    /// Amplitudes at or below this (µm) count as flat.
    pub flat_um: f64,
    /// Absolute tolerance of the roots (µJ/m²).
    pub tol_uj_m2: f64,
}

impl Default for SolveSettings {
    fn default() -> Self {
        SolveSettings {
            flat_um: 0.1,
            tol_uj_m2: 1e-6,
        }
    }
}

/// Where the curve first rises above `flat_um`: the ε_c of an upper bound.
pub(crate) fn flat_threshold(
    curve: &dyn AmplitudeCurve,
    samples: &[(f64, f64)],
    s: &SolveSettings,
) -> Result<Option<f64>> {
    let Some(i) = samples.iter().position(|p| p.1 > s.flat_um) else {
        return Ok(None);
    };
    if i == 0 {
        return Ok(Some(samples[0].0));
    }
    refine_bracket(curve, samples, i - 1, s.flat_um, s.tol_uj_m2).map(Some)
}

/// Invert `measured` (µm) against `curve`; `flat` marks a measurement already judged flat.
pub fn invert_amplitude(
    curve: &dyn AmplitudeCurve,
    measured: f64,
    flat: bool,
    s: &SolveSettings,
) -> Result<Inversion> {
    let samples = curve.samples();
    if samples.len() < 2 {
        return Err(crate::error::Error::NoSolution(format!(
            "{} has fewer than two samples",
            curve.describe()
        )));
    }
    if flat || measured <= s.flat_um {
        let eps_c = flat_threshold(curve, &samples, s)?.unwrap_or(samples[samples.len() - 1].0);
        return Ok(Inversion {
            kind: ResultKind::UpperBound,
            eps_uj_m2: eps_c,
            roots: vec![],
        });
    }
    let (i_max, &(eps_at_max, a_max)) = samples
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .expect("two samples");
    if measured > a_max {
        let _ = i_max;
        return Ok(Inversion {
            kind: ResultKind::LowerBound,
            eps_uj_m2: eps_at_max,
            roots: vec![],
        });
    }
    let mut roots = Vec::new();
    for (i, w) in samples.windows(2).enumerate() {
        let (f0, f1) = (w[0].1 - measured, w[1].1 - measured);
        if f0 == 0.0 {
            roots.push(w[0].0);
        } else if f0 * f1 < 0.0 {
            roots.push(refine_bracket(curve, &samples, i, measured, s.tol_uj_m2)?);
        }
    }
    roots.sort_by(f64::total_cmp);
    if let Some(last) = samples.last().filter(|p| p.1 == measured) {
        roots.push(last.0);
    }
    roots.dedup_by(|a, b| (*a - *b).abs() <= 2.0 * s.tol_uj_m2);
    let Some(&first) = roots.first() else {
        // Not flat, yet below every sample: the curve had already risen
        // past it at the smallest sampled ε_ad, so ε_ad lies below that.
        return Ok(Inversion {
            kind: ResultKind::UpperBound,
            eps_uj_m2: samples[0].0,
            roots,
        });
    };
    Ok(Inversion {
        kind: ResultKind::Value,
        eps_uj_m2: first,
        roots,
    })
}

/// The root of curve(ε) = target in the samples' bracket [i, i + 1].
///
/// The samples may come from a table while the curve is the simulator: its
/// own values at the bracket ends are checked first, and an end on the wrong
/// side of the target moves outward along the samples' ε grid (at most
/// [`MAX_WIDEN`] steps per end) until the curve itself brackets the root.
/// For tables and the analytical model the values agree and nothing moves.
fn refine_bracket(
    curve: &dyn AmplitudeCurve,
    samples: &[(f64, f64)],
    i: usize,
    target: f64,
    tol: f64,
) -> Result<f64> {
    let rising = samples[i + 1].1 > samples[i].1;
    let below = |a: f64| if rising { a < target } else { a > target };
    let (mut lo, mut hi) = (i, i + 1);
    let mut f_lo = curve.amplitude(samples[lo].0)?;
    while !below(f_lo) && f_lo != target && lo > 0 && i - lo < MAX_WIDEN {
        lo -= 1;
        f_lo = curve.amplitude(samples[lo].0)?;
    }
    let mut f_hi = curve.amplitude(samples[hi].0)?;
    while below(f_hi) && hi + 1 < samples.len() && hi - (i + 1) < MAX_WIDEN {
        hi += 1;
        f_hi = curve.amplitude(samples[hi].0)?;
    }
    if f_lo == target {
        return Ok(samples[lo].0);
    }
    if f_hi == target {
        return Ok(samples[hi].0);
    }
    if !below(f_lo) || below(f_hi) {
        return Err(crate::error::Error::NoSolution(format!(
            "{} does not cross A = {target:.4} um between eps_ad = {} and {} uJ/m2 \
             (A = {f_lo:.4} and {f_hi:.4} um there; the samples bracketed it in [{}, {}])",
            curve.describe(),
            samples[lo].0,
            samples[hi].0,
            samples[i].0,
            samples[i + 1].0
        )));
    }
    refine_root(curve, samples[lo].0, samples[hi].0, target, tol)
}

/// Grid steps a bracket end may move outward in [`refine_bracket`].
const MAX_WIDEN: usize = 2;

/// Brent's method for curve(ε) = target on [lo, hi] (a sign change is required).
fn refine_root(curve: &dyn AmplitudeCurve, lo: f64, hi: f64, target: f64, tol: f64) -> Result<f64> {
    let problem = Crossing { curve, target };
    let res = Executor::new(problem, BrentRoot::new(lo, hi, tol))
        .configure(|st| st.max_iters(100))
        .run()
        .map_err(|e| crate::error::Error::NoSolution(format!("root in [{lo}, {hi}]: {e}")))?;
    Ok(res.state.best_param.unwrap_or(0.5 * (lo + hi)))
}

struct Crossing<'a> {
    curve: &'a dyn AmplitudeCurve,
    target: f64,
}

impl CostFunction for Crossing<'_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, eps: &f64) -> std::result::Result<f64, argmin::core::Error> {
        self.curve
            .amplitude(*eps)
            .map(|a| a - self.target)
            .map_err(|e| argmin::core::Error::msg(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::curve::TheoryCurve;
    use crate::inverse::table::{AmplitudeMeasure, AmplitudeTable, PairKey};
    use std::path::PathBuf;

    fn table(points: Vec<(f64, f64)>) -> AmplitudeTable {
        AmplitudeTable {
            key: PairKey::new(0.65, 0.65, 1.0),
            measure: AmplitudeMeasure::AmplitudeFixed,
            points,
            source: PathBuf::new(),
        }
    }

    #[test]
    fn round_trip_on_the_analytical_curve() {
        // A(ε) from the model at known ε above threshold, inverted back.
        let curve = TheoryCurve {
            tau: 0.65,
            kappa_j: 4e-19,
            perimeter_um: 24.0,
            eps_grid: (0..=40).map(|i| 0.25 * i as f64).collect(),
        };
        let s = SolveSettings {
            flat_um: 0.01,
            ..Default::default()
        };
        for &eps in &[3.5, 4.2, 5.0, 6.9, 8.0] {
            let a = curve.amplitude(eps).unwrap();
            let inv = invert_amplitude(&curve, a, false, &s).unwrap();
            assert_eq!(inv.kind, ResultKind::Value);
            assert!(
                (inv.eps_uj_m2 - eps).abs() < 1e-4 * eps,
                "{eps}: {}",
                inv.eps_uj_m2
            );
        }
        // ε_c of the model at L = 24 µm is 3.31 µJ/m²: a flat contact gives ε ≤ ε_c (+ the rise to 0.01 µm).
        let flat = invert_amplitude(&curve, 0.0, true, &s).unwrap();
        assert_eq!(flat.kind, ResultKind::UpperBound);
        assert!(
            flat.eps_uj_m2 > 3.31 && flat.eps_uj_m2 < 3.32,
            "{}",
            flat.eps_uj_m2
        );
    }

    #[test]
    fn bounds_and_multiple_roots() {
        let t = table(vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (2.0, 1.0),
            (3.0, 0.6),
            (4.0, 1.2),
        ]);
        let s = SolveSettings::default();
        let below = invert_amplitude(&t, 0.05, false, &s).unwrap();
        assert_eq!(below.kind, ResultKind::UpperBound);
        assert!((below.eps_uj_m2 - 1.1).abs() < 1e-6);
        let above = invert_amplitude(&t, 1.5, false, &s).unwrap();
        assert_eq!((above.kind, above.eps_uj_m2), (ResultKind::LowerBound, 4.0));
        let many = invert_amplitude(&t, 0.8, false, &s).unwrap();
        assert_eq!(many.kind, ResultKind::Value);
        let expected = [1.8, 2.5, 3.0 + 0.2 / 0.6];
        assert_eq!(many.roots.len(), 3);
        for (r, e) in many.roots.iter().zip(expected) {
            assert!((r - e).abs() < 1e-6, "{:?}", many.roots);
        }
        assert_eq!(many.eps_uj_m2, many.roots[0]);
    }

    #[test]
    fn an_amplitude_below_every_sample_is_an_upper_bound_at_the_first() {
        // The curve is already above the (non-flat) measurement at its first ε.
        let t = table(vec![(2.0, 0.5), (3.0, 0.8), (4.0, 1.0)]);
        let r = invert_amplitude(&t, 0.3, false, &SolveSettings::default()).unwrap();
        assert_eq!((r.kind, r.eps_uj_m2), (ResultKind::UpperBound, 2.0));
        assert!(r.roots.is_empty());
    }
}
