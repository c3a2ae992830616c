//! Inverting a batch of measurements: curves per cell pair, the root find
//! per row (in parallel, order-preserving, so results do not depend on the
//! thread count), the uncertainty interval, and the per-group summary.
//!
//! Each row's interval [`eps_low_uj_m2`, `eps_high_uj_m2`] is the range of
//! ε_ad compatible with (a) the amplitude's own error interval (the fit's
//! `amplitude_min_um`/`amplitude_max_um` when the input has them, else
//! ± `amplitude_error_um`) and (b) the τ dispersity (`tau_range`: symmetric
//! pairs sampled across the range, and the unlike pair of its two ends where
//! a curve for it exists). A flat end contributes 0 (lower) and an
//! amplitude beyond the curve an open upper end (`None`). A row that gives
//! only a bound reports the loosest bound over the same range: a flat
//! contact of a stiffer (larger-τ) cell allows a larger ε_ad.

use super::curve::{AmplitudeCurve, CurveSource, TheoryCurve};
use super::groups::{summarise_groups, Contribution, GroupSummary};
use super::input::{GroupKey, Measurement};
use super::solve::{invert_amplitude, Inversion, ResultKind, SolveSettings};
use super::table::{curve_for, AmplitudeTable, PairKey};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;

/// Where amplitude curves come from.
pub trait CurveProvider: Sync {
    /// The curve A(ε_ad) of a cell pair, for the row's value.
    fn curve(&self, key: &PairKey) -> Result<Arc<dyn AmplitudeCurve + '_>>;
    /// The curve used for the uncertainty interval (amplitude error, τ
    /// dispersity): by default the same one. The simulator provider answers
    /// with its tables here, which keeps the interval at table cost.
    fn interval_curve(&self, key: &PairKey) -> Result<Arc<dyn AmplitudeCurve + '_>> {
        self.curve(key)
    }
    /// A curve to fall back on when [`CurveProvider::curve`] fails for a row
    /// (the simulator did not converge): none by default.
    fn fallback(&self, _key: &PairKey) -> Option<Arc<dyn AmplitudeCurve + '_>> {
        None
    }
    /// What the value curve is, for the rows.
    fn kind(&self) -> CurveSource;
}

/// Curves from precomputed tables (with interpolation in τ for symmetric pairs).
pub struct TableProvider {
    /// The tables.
    pub tables: Vec<AmplitudeTable>,
}

impl CurveProvider for TableProvider {
    fn kind(&self) -> CurveSource {
        CurveSource::Table
    }
    fn curve(&self, key: &PairKey) -> Result<Arc<dyn AmplitudeCurve + '_>> {
        curve_for(&self.tables, key)
            .map(|t| Arc::new(t) as Arc<dyn AmplitudeCurve>)
            .ok_or_else(|| {
                let have: Vec<String> = self
                    .tables
                    .iter()
                    .map(|t| format!("{}/{} x{}", t.key.tau1, t.key.tau2, t.key.kappa_scale))
                    .collect();
                Error::NoSolution(format!(
                    "no amplitude table for tau {}/{}, kappa x{} (tables: {})",
                    key.tau1,
                    key.tau2,
                    key.kappa_scale,
                    have.join(", ")
                ))
            })
    }
}

/// Curves from the analytical model (symmetric pairs only).
pub struct TheoryProvider {
    /// κ_B in J of a cell at kappa_scale 1.
    pub(crate) kappa_j: f64,
    /// R0 in µm (L = 2π R0/√τ).
    pub(crate) r0_um: f64,
    /// ε_ad samples in µJ/m².
    pub(crate) eps_grid: Vec<f64>,
}

impl CurveProvider for TheoryProvider {
    fn kind(&self) -> CurveSource {
        CurveSource::Theory
    }
    fn curve(&self, key: &PairKey) -> Result<Arc<dyn AmplitudeCurve + '_>> {
        if !key.is_symmetric() {
            return Err(Error::NoSolution(format!(
                "the analytical model covers symmetric doublets only (asked tau {}/{})",
                key.tau1, key.tau2
            )));
        }
        Ok(Arc::new(TheoryCurve {
            tau: key.tau1,
            kappa_j: self.kappa_j * key.kappa_scale,
            perimeter_um: crate::theory::units::perimeter_from_r0(self.r0_um, key.tau1)?,
            eps_grid: self.eps_grid.clone(),
        }))
    }
}

/// Settings of a batch inversion.
#[derive(Debug, Clone, PartialEq)]
pub struct InvertSettings {
    /// Reduced areas used when a row gives none.
    pub tau: (f64, f64),
    /// Symmetric τ range for the dispersity interval, if any.
    pub tau_range: Option<(f64, f64)>,
    /// κ scale used when a row gives none.
    pub kappa_scale: f64,
    /// Root-find settings.
    pub solve: SolveSettings,
    /// Symmetric amplitude error (µm) when the row has no interval.
    pub amplitude_error_um: f64,
    /// Seed of the bootstrap.
    pub seed: u64,
}

impl Default for InvertSettings {
    fn default() -> Self {
        InvertSettings {
            tau: (0.65, 0.65),
            tau_range: None,
            kappa_scale: 1.0,
            solve: SolveSettings::default(),
            amplitude_error_um: 0.0,
            seed: 1,
        }
    }
}

/// The result of one row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RowResult {
    /// 1-based input row.
    pub row: usize,
    /// Source image, if known.
    pub(crate) file: Option<String>,
    /// The measured amplitude (µm).
    pub amplitude_um: Option<f64>,
    /// value / upper_bound / lower_bound / error.
    pub result: ResultKind,
    /// ε_ad or the bound (µJ/m²).
    pub eps_ad_uj_m2: Option<f64>,
    /// Low end of the interval (µJ/m²).
    pub eps_low_uj_m2: Option<f64>,
    /// High end of the interval (µJ/m²); `None` when open.
    pub eps_high_uj_m2: Option<f64>,
    /// All roots (µJ/m²).
    pub roots: Vec<f64>,
    /// Why the row failed.
    pub error: Option<String>,
    /// The curve the value came from: `table`, `theory`, `simulator`, or
    /// `table_fallback` (the simulator failed and the table answered).
    pub curve: Option<CurveSource>,
    /// Why a row fell back to the table, or other caveats.
    pub warning: Option<String>,
    /// The pair inverted against.
    pub(crate) tau1: Option<f64>,
    /// The pair inverted against.
    pub(crate) tau2: Option<f64>,
    /// Group of the row.
    #[serde(skip)]
    pub(crate) group: GroupKey,
}

/// Everything a batch inversion produces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InvertReport {
    /// One result per input row, in input order.
    pub rows: Vec<RowResult>,
    /// One summary per group.
    pub groups: Vec<GroupSummary>,
}

/// Invert every row; `on_row` is called once per finished row (progress).
pub fn invert_rows(
    rows: &[Measurement],
    provider: &dyn CurveProvider,
    settings: &InvertSettings,
    on_row: &(dyn Fn() + Sync),
) -> InvertReport {
    let results: Vec<RowResult> = rows
        .par_iter()
        .map(|m| {
            let r = invert_row(m, provider, settings);
            on_row();
            r
        })
        .collect();
    let contributions: Vec<(GroupKey, Contribution)> = results
        .iter()
        .map(|r| {
            let c = match (r.result, r.eps_ad_uj_m2) {
                (ResultKind::Value, Some(v)) => {
                    Contribution::Value(v, r.eps_low_uj_m2.unwrap_or(v), r.eps_high_uj_m2)
                }
                (ResultKind::UpperBound, Some(v)) => Contribution::Upper(v),
                (ResultKind::LowerBound, Some(v)) => Contribution::Lower(v),
                _ => Contribution::Error,
            };
            (r.group.clone(), c)
        })
        .collect();
    InvertReport {
        groups: summarise_groups(&contributions, settings.seed),
        rows: results,
    }
}

fn invert_row(m: &Measurement, provider: &dyn CurveProvider, s: &InvertSettings) -> RowResult {
    let (t1, t2) = m.tau.unwrap_or(s.tau);
    let key = PairKey::new(t1, t2, m.kappa_scale.unwrap_or(s.kappa_scale));
    let mut out = RowResult {
        row: m.row,
        file: m.file.clone(),
        amplitude_um: m.amplitude_um,
        result: ResultKind::Error,
        eps_ad_uj_m2: None,
        eps_low_uj_m2: None,
        eps_high_uj_m2: None,
        roots: vec![],
        error: m.error.clone(),
        curve: None,
        warning: None,
        tau1: Some(key.tau1),
        tau2: Some(key.tau2),
        group: m.group.clone(),
    };
    let Some(a) = m.amplitude_um.filter(|_| m.error.is_none()) else {
        return out;
    };
    out.curve = Some(provider.kind());
    let mut main = provider
        .curve(&key)
        .and_then(|c| invert_amplitude(c.as_ref(), a, m.flat, &s.solve));
    if let Err(e) = &main {
        // The simulator's failure is reported, and the table answers (flagged).
        if let Some(table) = provider.fallback(&key) {
            out.warning = Some(format!("simulator failed, table value: {e}"));
            out.curve = Some(CurveSource::TableFallback);
            main = invert_amplitude(table.as_ref(), a, m.flat, &s.solve);
        }
    }
    match main.and_then(|main| with_interval(m, a, &key, main, provider, s)) {
        Ok((main, lo, hi)) => {
            out.result = main.kind;
            // A bound is stated for the whole τ range and amplitude error: the loosest one.
            out.eps_ad_uj_m2 = match main.kind {
                ResultKind::UpperBound => Some(hi.unwrap_or(main.eps_uj_m2).max(main.eps_uj_m2)),
                ResultKind::LowerBound => Some(lo.min(main.eps_uj_m2)),
                _ => Some(main.eps_uj_m2),
            };
            out.roots = main.roots;
            out.eps_low_uj_m2 = Some(lo);
            out.eps_high_uj_m2 = hi;
        }
        Err(e) => {
            out.error = Some(e.to_string());
            out.curve = None;
        }
    }
    out
}

/// The main inversion with its interval over amplitude error and τ
/// dispersity, computed on the provider's interval curves (and widened to
/// contain the main roots, which may come from a finer curve).
fn with_interval(
    m: &Measurement,
    a: f64,
    key: &PairKey,
    main: Inversion,
    provider: &dyn CurveProvider,
    s: &InvertSettings,
) -> Result<(Inversion, f64, Option<f64>)> {
    let a_lo = m
        .amplitude_low_um
        .unwrap_or(a - s.amplitude_error_um)
        .clamp(0.0, a);
    let a_hi = m
        .amplitude_high_um
        .unwrap_or(a + s.amplitude_error_um)
        .max(a);
    let mut curves = vec![provider.interval_curve(key)?];
    if let Some((lo, hi)) = s.tau_range {
        for i in 0..5 {
            let tau = lo + (hi - lo) * i as f64 / 4.0;
            curves.push(provider.interval_curve(&PairKey::new(tau, tau, key.kappa_scale))?);
        }
        // Cells of a pair differ in τ too: the extreme unlike pair, where
        // the provider has it (a table; the analytical model is symmetric).
        if hi > lo {
            if let Ok(c) = provider.interval_curve(&PairKey::new(lo, hi, key.kappa_scale)) {
                curves.push(c);
            }
        }
    }
    let (mut low, mut high) = (f64::INFINITY, Some(f64::NEG_INFINITY));
    for c in &curves {
        for (amp, flat) in [(a_lo, m.flat), (a, m.flat), (a_hi, false)] {
            let inv = invert_amplitude(c.as_ref(), amp, flat, &s.solve)?;
            let (l, h) = match inv.kind {
                ResultKind::Value => (
                    inv.roots[0],
                    Some(*inv.roots.last().unwrap_or(&inv.eps_uj_m2)),
                ),
                ResultKind::UpperBound => (0.0, Some(inv.eps_uj_m2)),
                ResultKind::LowerBound => (inv.eps_uj_m2, None),
                ResultKind::Error => continue,
            };
            low = low.min(l);
            high = match (high, h) {
                (Some(x), Some(y)) => Some(x.max(y)),
                _ => None,
            };
        }
    }
    if main.kind == ResultKind::Value {
        low = low.min(main.roots[0]);
        high = high.map(|h| h.max(*main.roots.last().unwrap_or(&main.eps_uj_m2)));
    }
    Ok((main, low, high))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn theory() -> TheoryProvider {
        TheoryProvider {
            kappa_j: 4e-19,
            r0_um: 3.0,
            eps_grid: (0..=120).map(|i| 0.25 * i as f64).collect(),
        }
    }

    fn row(row: usize, a: f64, conc: f64) -> Measurement {
        let group = GroupKey {
            agent: Some("dextran".into()),
            concentration_mg_ml: Some(conc),
            label: None,
        };
        Measurement::amplitude_only(row, a, group)
    }

    #[test]
    fn batch_round_trip_with_dispersity_interval() {
        let p = theory();
        let s = InvertSettings {
            tau_range: Some((0.63, 0.67)),
            solve: SolveSettings {
                flat_um: 0.01,
                ..Default::default()
            },
            ..Default::default()
        };
        let curve = p.curve(&PairKey::new(0.65, 0.65, 1.0)).unwrap();
        let truth = [4.5, 6.0, 7.5];
        let rows: Vec<Measurement> = truth
            .iter()
            .enumerate()
            .map(|(i, &e)| row(i + 1, curve.amplitude(e).unwrap(), 60.0))
            .collect();
        let rep = invert_rows(&rows, &p, &s, &|| {});
        for (r, &e) in rep.rows.iter().zip(&truth) {
            assert_eq!(r.result, ResultKind::Value);
            assert!((r.eps_ad_uj_m2.unwrap() - e).abs() < 1e-3);
            // τ dispersity widens the interval around the value.
            // An open upper end (None): the stiffer cells of the range never reach this amplitude.
            let (lo, hi) = (
                r.eps_low_uj_m2.unwrap(),
                r.eps_high_uj_m2.unwrap_or(f64::INFINITY),
            );
            assert!(lo < e - 0.05 && hi > e + 0.05, "{lo} {e} {hi}");
        }
        assert!(rep.rows[0].eps_high_uj_m2.is_some() && rep.rows[2].eps_high_uj_m2.is_none());
        assert_eq!(rep.groups.len(), 1);
        assert!((rep.groups[0].eps_ad_uj_m2.unwrap() - 6.0).abs() < 1e-3);
    }

    #[test]
    fn thread_count_does_not_change_results() {
        let p = theory();
        let s = InvertSettings::default();
        let rows: Vec<Measurement> = (0..40)
            .map(|i| row(i + 1, 0.02 * i as f64, (i % 4) as f64 * 20.0))
            .collect();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| invert_rows(&rows, &p, &s, &|| {}));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| invert_rows(&rows, &p, &s, &|| {}));
        assert_eq!(one, two);
    }

    #[test]
    fn bad_rows_stay_errors_and_others_go_on() {
        let p = theory();
        let mut bad = row(2, 0.5, 60.0);
        bad.error = Some("`amplitude_um` = `x` is not a number".into());
        bad.amplitude_um = None;
        let asym = Measurement {
            tau: Some((0.6, 0.65)),
            ..row(3, 0.5, 60.0)
        };
        let rep = invert_rows(
            &[row(1, 0.5, 60.0), bad, asym],
            &p,
            &InvertSettings::default(),
            &|| {},
        );
        assert_eq!(rep.rows[0].result, ResultKind::Value);
        assert_eq!(rep.rows[1].result, ResultKind::Error);
        assert!(rep.rows[1]
            .error
            .as_deref()
            .unwrap()
            .contains("not a number"));
        assert!(rep.rows[2].error.as_deref().unwrap().contains("symmetric"));
    }
}
