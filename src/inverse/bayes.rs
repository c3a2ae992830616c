//! The default inversion: every interface's likelihood of ε_ad
//! (`inverse::likelihood`) and posterior, and every group's posterior, the
//! product of its cells' likelihoods under a flat prior on [0, ε_max]
//! (`inverse::posterior`). No row is thrown away: a flat contact or a
//! saturated amplitude weighs in with the ε_ad it allows, so a group's
//! estimate is not biased by which rows gave a root.
//!
//! τ per cell: the row's `tau1`/`tau2` with `tau1_err`/`tau2_err` (or
//! [`BayesSettings::tau_err_default`] when a τ comes without an error), else
//! the population prior, uniform on [`BayesSettings::tau_prior`].

use super::calibration::ImageErrorModel;
use super::forward::ForwardModel;
use super::input::{GroupKey, Measurement};
use super::likelihood::{marginalise, CellObservation, LikelihoodModel, TauPrior};
use super::posterior::{GridPosterior, PosteriorKind, PosteriorSummary};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Settings of the posterior inversion.
#[derive(Debug, Clone, PartialEq)]
pub struct BayesSettings {
    /// Population τ range (uniform prior of a cell whose τ is not measured),
    /// cut to the forward table's range.
    pub tau_prior: (f64, f64),
    /// Standard error of a τ given without one.
    pub tau_err_default: f64,
    /// Step of the ε_ad grid (µJ/m²).
    pub eps_step_uj_m2: f64,
}

impl Default for BayesSettings {
    fn default() -> Self {
        BayesSettings {
            tau_prior: (0.40, 0.65),
            tau_err_default: 0.01,
            eps_step_uj_m2: 0.025,
        }
    }
}

/// Where a cell pair's τ came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TauSource {
    /// The row's measured τ.
    Measured,
    /// The population prior.
    Prior,
}

impl TauSource {
    /// The name in tables.
    pub(crate) fn as_str(&self) -> &'static str {
        match self {
            TauSource::Measured => "measured",
            TauSource::Prior => "prior",
        }
    }
}

/// One interface's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellPosterior {
    /// 1-based input row.
    pub row: usize,
    /// Source image, if known.
    pub file: Option<String>,
    /// Group of the row.
    pub group: GroupKey,
    /// The measured value (µm).
    pub amplitude_um: Option<f64>,
    /// τ used (the measured value, or the prior's middle).
    pub tau1: Option<f64>,
    /// τ used for the second cell.
    pub tau2: Option<f64>,
    /// Where τ came from.
    pub tau_source: TauSource,
    /// The posterior's summary.
    pub summary: PosteriorSummary,
    /// Why the row has no posterior.
    pub error: Option<String>,
    /// ln L(ε) on the grid at each calibration-nuisance node
    /// (`inverse::likelihood`; empty for an error row).
    #[serde(skip)]
    pub log_likelihood: Vec<Vec<f64>>,
}

/// One group's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupPosterior {
    /// The group.
    pub group: GroupKey,
    /// Interfaces weighed.
    pub n_cells: usize,
    /// The summary.
    pub summary: PosteriorSummary,
    /// The posterior on the grid.
    pub posterior: GridPosterior,
}

/// Everything the posterior inversion produces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PosteriorReport {
    /// The ε_ad grid (µJ/m²).
    pub eps_grid_uj_m2: Vec<f64>,
    /// The τ prior used for unmeasured cells.
    pub tau_prior: (f64, f64),
    /// The forward model's error carried (µm).
    pub model_error_um: f64,
    /// One result per input row, in input order.
    pub cells: Vec<CellPosterior>,
    /// One result per group, sorted by agent and concentration.
    pub groups: Vec<GroupPosterior>,
}

const ERROR_SUMMARY: PosteriorSummary = PosteriorSummary {
    kind: PosteriorKind::Error,
    median: None,
    mean: None,
    ci68: (None, None),
    ci95: (None, None),
    central68: (f64::NAN, f64::NAN),
    central95: (f64::NAN, f64::NAN),
};

/// The posterior inversion of `rows`; `on_row` after every row.
pub fn invert_posterior(
    rows: &[Measurement],
    forward: &ForwardModel,
    errors: &ImageErrorModel,
    s: &BayesSettings,
    on_row: &(dyn Fn() + Sync),
) -> Result<PosteriorReport> {
    let (tlo, thi) = forward.tau_range();
    let prior = (s.tau_prior.0.max(tlo), s.tau_prior.1.min(thi));
    if !(prior.0 <= prior.1) {
        return Err(Error::invalid(
            "tau prior",
            format!("{}:{}", s.tau_prior.0, s.tau_prior.1),
            format!("does not overlap the forward table's tau range {tlo}:{thi}"),
        ));
    }
    if !(s.eps_step_uj_m2 > 0.0) {
        return Err(Error::invalid("eps step", s.eps_step_uj_m2, "must be > 0"));
    }
    let (elo, ehi) = forward.eps_range();
    let n = ((ehi - elo) / s.eps_step_uj_m2).round().max(1.0) as usize;
    let grid: Vec<f64> = (0..=n)
        .map(|i| elo + (ehi - elo) * i as f64 / n as f64)
        .collect();
    let model = LikelihoodModel {
        forward,
        errors,
        eps_grid: grid.clone(),
    };
    let cells: Vec<CellPosterior> = rows
        .par_iter()
        .map(|m| {
            let c = cell(m, &model, prior, s);
            on_row();
            c
        })
        .collect();
    let mut keys: Vec<GroupKey> = cells.iter().map(|c| c.group.clone()).collect();
    keys.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    keys.dedup();
    let groups = keys
        .into_iter()
        .filter_map(|g| {
            let members: Vec<&CellPosterior> = cells
                .iter()
                .filter(|c| c.group == g && c.error.is_none())
                .collect();
            if members.is_empty() {
                return None;
            }
            // The product over cells at each nuisance node, then the nuisance
            // marginalised: the calibration's error is common to the cells.
            let mut sum = vec![vec![0.0; grid.len()]; members[0].log_likelihood.len()];
            for c in &members {
                for (s, l) in sum.iter_mut().zip(&c.log_likelihood) {
                    for (s, l) in s.iter_mut().zip(l) {
                        *s += l;
                    }
                }
            }
            let posterior = GridPosterior::from_log(&grid, &marginalise(&sum));
            Some(GroupPosterior {
                group: g,
                n_cells: members.len(),
                summary: posterior.summary(),
                posterior,
            })
        })
        .collect();
    Ok(PosteriorReport {
        eps_grid_uj_m2: grid,
        tau_prior: prior,
        model_error_um: forward.model_error_um(),
        cells,
        groups,
    })
}

fn cell(
    m: &Measurement,
    model: &LikelihoodModel<'_>,
    prior: (f64, f64),
    s: &BayesSettings,
) -> CellPosterior {
    // The image side's calibrated τ bias, removed from τ the image side
    // measured (τ given by a table is not).
    let tau_bias_removed = m.tau.is_some() && m.tau_from_image;
    let (tau1, tau2, source) = match m.tau {
        Some((a, b)) => {
            let (ea, eb) = m.tau_err.unwrap_or((s.tau_err_default, s.tau_err_default));
            let bias = match m.amplitude_um {
                Some(x) if tau_bias_removed => model.errors.tau_bias_at(x),
                _ => 0.0,
            };
            (
                TauPrior::Measured {
                    tau: a - bias,
                    err: ea,
                },
                TauPrior::Measured {
                    tau: b - bias,
                    err: eb,
                },
                TauSource::Measured,
            )
        }
        None => {
            let u = TauPrior::Uniform {
                lo: prior.0,
                hi: prior.1,
            };
            (u, u, TauSource::Prior)
        }
    };
    let mut out = CellPosterior {
        row: m.row,
        file: m.file.clone(),
        group: m.group.clone(),
        amplitude_um: m.amplitude_um,
        tau1: Some(tau1.center()),
        tau2: Some(tau2.center()),
        tau_source: source,
        summary: ERROR_SUMMARY,
        error: m.error.clone(),
        log_likelihood: vec![],
    };
    let Some(a) = m.amplitude_um.filter(|_| m.error.is_none()) else {
        out.error.get_or_insert_with(|| "no amplitude".into());
        return out;
    };
    let ll = model.log_likelihoods(&CellObservation {
        amplitude_um: a,
        fit_err_um: 0.0,
        tau1,
        tau2,
        tau_bias_removed,
    });
    out.summary = GridPosterior::from_log(&model.eps_grid, &marginalise(&ll)).summary();
    out.log_likelihood = ll;
    out
}

/// Set `tau`/`tau_err` of rows from a CSV joined on the file name: columns
/// `file` and `tau1` (or `tau`) and `tau2`, optionally `tau1_err`, `tau2_err`
/// (e.g. a rendered set's `truth.csv`, or τ measured by another tool).
/// Rows whose file is not in the table keep what they had.
pub fn join_tau(rows: &mut [Measurement], path: &Path) -> Result<usize> {
    let bad = |row: Option<usize>, m: String| Error::Input {
        path: path.to_path_buf(),
        row,
        message: m,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| bad(None, e.to_string()))?;
    let headers = rdr.headers().map_err(|e| bad(None, e.to_string()))?.clone();
    let col = |n: &str| headers.iter().position(|h| h == n);
    let file = col("file").ok_or_else(|| bad(None, "needs a `file` column".into()))?;
    let t1 = col("tau1")
        .or(col("tau"))
        .ok_or_else(|| bad(None, "needs a `tau1` (or `tau`) column".into()))?;
    let t2 = col("tau2").unwrap_or(t1);
    let (e1, e2) = (col("tau1_err"), col("tau2_err"));
    let mut table = std::collections::BTreeMap::new();
    for (k, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| bad(Some(k + 1), e.to_string()))?;
        let num = |i: Option<usize>| -> Result<Option<f64>> {
            match i.and_then(|i| rec.get(i)).filter(|s| !s.is_empty()) {
                None => Ok(None),
                Some(s) => s
                    .parse::<f64>()
                    .map(Some)
                    .map_err(|_| bad(Some(k + 1), format!("`{s}` is not a number"))),
            }
        };
        let (Some(a), Some(b)) = (num(Some(t1))?, num(Some(t2))?) else {
            continue;
        };
        let err = match (num(e1)?, num(e2)?) {
            (Some(x), Some(y)) => Some((x, y)),
            _ => None,
        };
        let name = Path::new(rec.get(file).unwrap_or(""))
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        table.insert(name, ((a, b), err));
    }
    let mut joined = 0;
    for r in rows {
        let name = r
            .file
            .as_deref()
            .and_then(|f| Path::new(f).file_name())
            .map(|n| n.to_string_lossy().into_owned());
        if let Some((tau, err)) = name.and_then(|n| table.get(&n)) {
            r.tau = Some(*tau);
            r.tau_err = *err;
            r.tau_from_image = false;
            joined += 1;
        }
    }
    Ok(joined)
}

#[cfg(test)]
mod tests {
    //! Simulation-based calibration (Talts et al. 2018): cohorts drawn from
    //! the priors and the forward and image-error models, inverted with the
    //! same models; the central 68% and 95% credible intervals must cover
    //! the drawn ε_ad at their nominal rates.
    use super::*;
    use crate::inverse::table::AmplitudeMeasure;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The committed forward table and image-error model.
    fn committed_models() -> (ForwardModel, ImageErrorModel) {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/tables/posterior");
        let forward = ForwardModel::load(
            &root.join("forward_doublets.csv"),
            AmplitudeMeasure::AmplitudeFixed,
        )
        .unwrap();
        let errors = ImageErrorModel::load(&root.join("image_error.csv")).unwrap();
        (forward, errors)
    }

    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        let (u, v): (f64, f64) = (rng.random(), rng.random());
        (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    #[test]
    fn credible_intervals_cover_at_their_nominal_rates() {
        let (forward, errors) = committed_models();
        let s = BayesSettings {
            tau_prior: (0.55, 0.70),
            eps_step_uj_m2: 0.05,
            ..Default::default()
        };
        let (cohorts, cells) = (240, 4);
        let mut rng = ChaCha8Rng::seed_from_u64(2017);
        let mut rows = Vec::new();
        let mut truth = Vec::new();
        for k in 0..cohorts {
            let eps = 10.0 * rng.random::<f64>();
            truth.push(eps);
            // The calibration's bias is itself an estimate: this cohort's
            // images depart from it by one draw of its error, shared by all.
            let z = normal(&mut rng);
            for _ in 0..cells {
                let mut tau = || 0.55 + 0.15 * rng.random::<f64>();
                let (t1, t2) = (tau(), tau());
                let a = forward.amplitude(eps, t1, t2);
                let (bias, spread, _) = errors.at(a);
                let group = GroupKey {
                    agent: Some("sbc".into()),
                    concentration_mg_ml: Some(k as f64),
                    label: None,
                };
                let m = a + bias + z * errors.bias_se_at(a) + spread * normal(&mut rng);
                rows.push(Measurement::amplitude_only(rows.len() + 1, m, group));
            }
        }
        let r = invert_posterior(&rows, &forward, &errors, &s, &|| {}).unwrap();
        assert_eq!(r.groups.len(), cohorts);
        let (mut in68, mut in95) = (0, 0);
        for g in &r.groups {
            let eps = truth[g.group.concentration_mg_ml.unwrap() as usize];
            let (a, b) = g.summary.central68;
            in68 += (a <= eps && eps <= b) as usize;
            let (a, b) = g.summary.central95;
            in95 += (a <= eps && eps <= b) as usize;
        }
        let (c68, c95) = (
            100.0 * in68 as f64 / cohorts as f64,
            100.0 * in95 as f64 / cohorts as f64,
        );
        eprintln!("SBC: {cohorts} cohorts, 68% intervals cover {c68:.1}%, 95% cover {c95:.1}%");
        assert!((c68 - 68.0).abs() <= 5.0, "68% intervals cover {c68:.1}%");
        assert!((c95 - 95.0).abs() <= 5.0, "95% intervals cover {c95:.1}%");
    }

    /// The calibration's bias error is shared by a group's cells, so a large
    /// group's interval stops shrinking at the width that error allows: 64
    /// cells with the same measured amplitude (the steep part of A(ε),
    /// 1.1 µJ/m² at τ 0.6 / 0.6), measured τ, inverted with the committed
    /// calibration and with the same calibration made exact (its bins' n so
    /// large that their standard errors vanish). For the amplitude alone
    /// the width would grow by √(1 + 64/20) ≈ 2; the cells' own τ errors,
    /// not shared, dilute it (1.67 measured).
    #[test]
    fn a_large_group_keeps_the_calibration_error() {
        let (forward, errors) = committed_models();
        let mut exact = errors.clone();
        for b in exact.bins.iter_mut() {
            b.n = 1 << 40;
        }
        let s = BayesSettings::default();
        let a = forward.amplitude(1.1, 0.6, 0.6);
        let rows: Vec<Measurement> = (0..64)
            .map(|k| {
                let group = GroupKey {
                    agent: Some("g".into()),
                    concentration_mg_ml: Some(1.0),
                    label: None,
                };
                let mut m = Measurement::amplitude_only(k + 1, a, group);
                m.tau = Some((0.6, 0.6));
                m.tau_err = Some((0.01, 0.01));
                m.tau_from_image = true;
                m
            })
            .collect();
        let width = |e: &ImageErrorModel| {
            let r = invert_posterior(&rows, &forward, e, &s, &|| {}).unwrap();
            let (lo, hi) = r.groups[0].summary.central95;
            hi - lo
        };
        let (with, without) = (width(&errors), width(&exact));
        eprintln!(
            "64 cells: 95% width {with:.3} with the calibration's error, {without:.3} without"
        );
        assert!(with > 1.3 * without, "{with} vs {without}");
        // One posterior, not spikes at the nuisance nodes: a single local
        // maximum above 1% of the peak.
        let r = invert_posterior(&rows, &forward, &errors, &s, &|| {}).unwrap();
        let d = &r.groups[0].posterior.density;
        let peak = d.iter().copied().fold(0.0, f64::max);
        let maxima = (1..d.len() - 1)
            .filter(|&i| d[i] > 0.01 * peak && d[i] >= d[i - 1] && d[i] > d[i + 1])
            .count();
        assert_eq!(maxima, 1, "{d:?}");
        // One cell alone: the shared error is a small part of its own.
        let one = |e: &ImageErrorModel| {
            let r = invert_posterior(&rows[..1], &forward, e, &s, &|| {}).unwrap();
            let (lo, hi) = r.groups[0].summary.central95;
            hi - lo
        };
        let (w1, w0) = (one(&errors), one(&exact));
        assert!(w1 < 1.2 * w0, "{w1} vs {w0}");
    }
}
