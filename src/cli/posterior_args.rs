//! The options of the posterior inversion shared by `rouleau invert` and
//! `rouleau run` (`rouleau::workflow::posterior`), and its printed table.

use super::shipped::shipped;
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use rouleau::inverse::bayes::{BayesSettings, PosteriorReport};
use rouleau::inverse::posterior::interval_text;
use rouleau::inverse::AmplitudeMeasure;
use rouleau::model::{AgentMapping, RbcModel};
use rouleau::workflow::posterior::PosteriorJob;
use std::path::PathBuf;

/// How amplitudes become energies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Per-cell likelihoods over (ε_ad, τ1, τ2) and group posteriors (docs/inverse.md).
    Posterior,
    /// The per-row roots on the amplitude curves, group means and medians.
    Roots,
}

/// Options of the posterior inversion.
#[derive(Args, Debug, Clone)]
pub struct PosteriorArgs {
    /// Inversion method.
    #[arg(long, value_enum, default_value_t = MethodArg::Posterior)]
    pub method: MethodArg,
    /// Forward table A(ε_ad, τ1, τ2) (default: the shipped models/tables/posterior/forward_doublets.csv).
    #[arg(long, value_name = "CSV")]
    pub forward_table: Option<PathBuf>,
    /// Image-error calibration (default: the shipped models/tables/posterior/image_error.csv).
    #[arg(long, value_name = "CSV")]
    pub calibration: Option<PathBuf>,
    /// Uniform τ prior of cells without a measured τ, `LO:HI` (default: the model's τ range).
    #[arg(long, value_name = "LO:HI")]
    pub tau_prior: Option<String>,
    /// τ per file joined onto the rows: columns file, tau1 (or tau), tau2, optional tau1_err, tau2_err.
    #[arg(long, value_name = "CSV")]
    pub tau_table: Option<PathBuf>,
    /// Draw every variant of the mapping (the 22.5 µJ/m² caption value too).
    #[arg(long)]
    pub all_variants: bool,
}

/// The posterior job of these options.
pub fn posterior_job(
    args: &PosteriorArgs,
    model: &RbcModel,
    measure: AmplitudeMeasure,
    table: Option<PathBuf>,
    plot_dir: Option<PathBuf>,
    mapping: Option<AgentMapping>,
) -> anyhow::Result<PosteriorJob> {
    let tau_prior = match &args.tau_prior {
        Some(r) => {
            let (lo, hi) = r.split_once(':').context("--tau-prior takes LO:HI")?;
            let (lo, hi): (f64, f64) = (lo.trim().parse()?, hi.trim().parse()?);
            rouleau::model::check_tau("--tau-prior", lo)?;
            rouleau::model::check_tau("--tau-prior", hi)?;
            if lo > hi {
                bail!("--tau-prior {r}: LO must be <= HI");
            }
            (lo, hi)
        }
        None => model.tau_range(),
    };
    let forward_table = match &args.forward_table {
        Some(p) => p.clone(),
        None => shipped(
            "models/tables/posterior/forward_doublets.csv",
            "--forward-table CSV",
        )?,
    };
    let calibration = match &args.calibration {
        Some(p) => Some(p.clone()),
        None => Some(shipped(
            "models/tables/posterior/image_error.csv",
            "--calibration CSV",
        )?),
    };
    Ok(PosteriorJob {
        forward_table,
        calibration,
        measure,
        settings: BayesSettings {
            tau_prior,
            ..Default::default()
        },
        tau_table: args.tau_table.clone(),
        table,
        plot_dir,
        mapping,
        all_variants: args.all_variants,
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.2}"))
}

/// The groups' table on stdout, with the truth per concentration where known.
pub fn print_posterior(r: &PosteriorReport, truth: &[(f64, f64)]) {
    let measured = r
        .cells
        .iter()
        .filter(|c| c.tau_source == rouleau::inverse::bayes::TauSource::Measured)
        .count();
    eprintln!(
        "{} interfaces ({} with measured tau, the rest on the prior tau {}:{}), {} groups; model error {:.3} um",
        r.cells.len(),
        measured,
        r.tau_prior.0,
        r.tau_prior.1,
        r.groups.len(),
        r.model_error_um
    );
    println!(
        "{:<10} {:>8} {:>3} {:<13} {:>6} {:>6} {:>13} {:>13} {:>6}",
        "agent", "c mg/ml", "n", "kind", "median", "mean", "68%", "95%", "truth"
    );
    for g in &r.groups {
        let s = &g.summary;
        let c = g.group.concentration_mg_ml;
        let t = c.and_then(|c| truth.iter().find(|t| t.0 == c).map(|t| t.1));
        println!(
            "{:<10} {:>8} {:>3} {:<13} {:>6} {:>6} {:>13} {:>13} {:>6}",
            g.group.agent.as_deref().unwrap_or("-"),
            c.map_or("-".into(), |c| format!("{c}")),
            g.n_cells,
            s.kind.as_str(),
            opt(s.median),
            opt(s.mean),
            interval_text(s.ci68.0, s.ci68.1),
            interval_text(s.ci95.0, s.ci95.1),
            opt(t)
        );
    }
}
