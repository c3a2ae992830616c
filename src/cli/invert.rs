//! `rouleau invert`: interaction energies from measured amplitudes.
//!
//! With `--curve tables` (the default) each row is bracketed on the
//! amplitude tables and refined on the fast doublet simulator
//! (`inverse::refine`), every equilibrium cached on disk (`--cache-dir`);
//! `--no-simulate` answers from the tables alone. That is `--method roots`;
//! the default, `--method posterior`, weighs every row's likelihood over
//! (ε_ad, τ1, τ2) on the forward table and reports group posteriors
//! (`rouleau::inverse::bayes`, docs/inverse.md).

use super::posterior_args::{posterior_job, print_posterior, MethodArg, PosteriorArgs};
use super::progress::Bars;
use super::shipped::shipped;
use super::values::parse_list;
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use rouleau::inverse::curve::CurveSource;
use rouleau::inverse::{
    read_measurements, AmplitudeMeasure, InvertSettings, ResultKind, SolveSettings,
};
use rouleau::model::{AgentMapping, RbcModel};
use rouleau::report::invert_outputs::report_json;
use rouleau::workflow::invert::{
    invert, read_curve_tables, Curves, InvertJob, InvertOutcome, Refine,
};
use rouleau::workflow::posterior::{read_models, run_posterior, PosteriorJob};
use std::path::PathBuf;

/// Where A(ε_ad) comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CurveArg {
    /// Simulated amplitude tables (`--tables`, default `models/tables`).
    Tables,
    /// The analytical buckling model (symmetric doublets only).
    Theory,
}

/// Arguments of `rouleau invert`.
#[derive(Args, Debug)]
pub struct InvertArgs {
    /// `rouleau analyze` output (CSV or JSON) or a CSV with an `amplitude_um` column.
    pub input: PathBuf,
    /// Write the per-row table here (and `<stem>_groups.csv` beside it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the ε_ad-vs-concentration plot into this folder.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print the JSON document on stdout.
    #[arg(long)]
    pub json: bool,
    /// Design CSV (file, agent, concentration_mg_ml, ...) joined on `file`.
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Source of the amplitude curves.
    #[arg(long, value_enum, default_value_t = CurveArg::Tables)]
    pub curve: CurveArg,
    /// Folder of amplitude tables [default: the shipped models/tables]
    #[arg(long)]
    pub tables: Option<PathBuf>,
    /// With --curve tables: answer from the tables alone, no simulator refinement.
    #[arg(long)]
    pub no_simulate: bool,
    /// Cache of simulated equilibria (default: $XDG_CACHE_HOME/rouleau, else
    /// $HOME/.cache/rouleau, else ./.rouleau-cache).
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// Points per cell of the refining simulator (the shipped tables use 128).
    #[arg(long, default_value_t = 128)]
    pub sim_n: usize,
    /// Root tolerance (µJ/m²) of the refinement on the simulator: each Brent
    /// step is one equilibrium.
    #[arg(long, default_value_t = 1e-3)]
    pub sim_tol_uj_m2: f64,
    /// Measure compared: amplitude, amplitude-fixed or sagitta.
    #[arg(long, default_value = "amplitude-fixed")]
    pub measure: String,
    /// Reduced areas of the two cells when rows give none: `T1,T2` (default: the middle of
    /// --tau-range, else the model's τ twice).
    #[arg(long)]
    pub tau: Option<String>,
    /// Symmetric τ range for the dispersity interval, `LO:HI`.
    #[arg(long)]
    pub tau_range: Option<String>,
    /// κ_B scale of both cells when rows give none.
    #[arg(long, default_value_t = 1.0)]
    pub kappa_scale: f64,
    /// Amplitudes at or below this (µm) count as flat: upper bounds only.
    #[arg(long, default_value_t = 0.1)]
    pub flat_um: f64,
    /// Symmetric amplitude error (µm) for rows without amplitude_min/max.
    #[arg(long, default_value_t = 0.0)]
    pub amplitude_error_um: f64,
    /// Parameter file (κ_B, R0, τ).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Agent mapping drawn for comparison (default: the paper's dextran-70 heuristic).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Draw every variant of the mapping (the paper's 6.9 and 22.5 µJ/m²
    /// maxima); default: its default variant, axes scaled to the data.
    #[arg(long)]
    pub all_mapping_variants: bool,
    /// Bootstrap seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// The posterior inversion's options (the default method).
    #[command(flatten)]
    pub posterior: PosteriorArgs,
}

/// Run `rouleau invert`.
pub fn run(args: InvertArgs) -> anyhow::Result<()> {
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    if args.posterior.method == MethodArg::Posterior {
        return run_posterior_method(&args, &model);
    }
    let job = job(&args, &model)?;
    // The tables first: a wrong --tables is reported before anything about the input.
    let tables = read_curve_tables(&job.curves, job.measure)
        .context("reading the amplitude tables (or use --curve theory)")?;
    let rows = read_measurements(&args.input, job.measure, args.design.as_deref())?;
    let outcome = invert(&job, &model, tables, &rows, &Bars::new(args.quiet))?;
    print_summary(&outcome);
    if args.json {
        println!("{}", report_json(&outcome.report)?);
    }
    let failed = outcome
        .report
        .rows
        .iter()
        .filter(|r| r.result == ResultKind::Error)
        .count();
    if failed > 0 {
        bail!(
            "{failed} of {} rows could not be inverted",
            outcome.report.rows.len()
        );
    }
    Ok(())
}

/// `rouleau invert --method posterior` (the default).
fn run_posterior_method(args: &InvertArgs, model: &RbcModel) -> anyhow::Result<()> {
    let job = posterior(args, model)?;
    let models = read_models(&job).context("reading the forward table and calibration")?;
    let rows = read_measurements(&args.input, job.measure, args.design.as_deref())?;
    let report = run_posterior(&job, &models, &rows, &Bars::new(args.quiet))?;
    print_posterior(&report, &[]);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    let failed = report.cells.iter().filter(|c| c.error.is_some()).count();
    if failed > 0 {
        bail!(
            "{failed} of {} rows could not be inverted",
            report.cells.len()
        );
    }
    Ok(())
}

/// The posterior job the arguments describe (outputs included).
pub fn posterior(args: &InvertArgs, model: &RbcModel) -> anyhow::Result<PosteriorJob> {
    let measure = measure(args)?;
    let mapping = match &args.mapping {
        Some(p) => Some(AgentMapping::load(p)?),
        None => None,
    };
    posterior_job(
        &args.posterior,
        model,
        measure,
        args.out.clone(),
        args.plot.clone(),
        mapping,
    )
}

fn measure(args: &InvertArgs) -> anyhow::Result<AmplitudeMeasure> {
    AmplitudeMeasure::parse(&args.measure).with_context(|| {
        format!(
            "--measure `{}`: use amplitude, amplitude-fixed or sagitta",
            args.measure
        )
    })
}

/// The inversion the arguments describe (outputs included).
pub fn job(args: &InvertArgs, model: &RbcModel) -> anyhow::Result<InvertJob> {
    let measure = measure(args)?;
    let curves = match args.curve {
        CurveArg::Tables => Curves::Tables {
            dir: match &args.tables {
                Some(t) => t.clone(),
                None => shipped("models/tables", "--tables DIR")?,
            },
            refine: (!args.no_simulate).then(|| Refine {
                n: args.sim_n,
                tol_uj_m2: args.sim_tol_uj_m2,
                cache_dir: cache_dir(args.cache_dir.as_deref()),
            }),
        },
        CurveArg::Theory => Curves::Theory,
    };
    Ok(InvertJob {
        measure,
        curves,
        settings: settings(args, model)?,
        table: args.out.clone(),
        plot_dir: args.plot.clone(),
        mapping: match &args.mapping {
            Some(p) => Some(AgentMapping::load(p)?),
            None => None,
        },
        all_mapping_variants: args.all_mapping_variants,
    })
}

/// The summary lines of an inversion on stderr.
pub fn print_summary(outcome: &InvertOutcome) {
    let report = &outcome.report;
    if let Some(dir) = &outcome.cache_dir {
        eprintln!(
            "{} equilibria simulated (the rest from the cache {})",
            outcome.simulations,
            dir.display()
        );
    }
    if let Some(e) = &outcome.cache_write_error {
        eprintln!(
            "warning: the cache could not be written ({e}); the next run will simulate again"
        );
    }
    let count = |k: ResultKind| report.rows.iter().filter(|r| r.result == k).count();
    let fallbacks = report
        .rows
        .iter()
        .filter(|r| r.curve == Some(CurveSource::TableFallback))
        .count();
    eprintln!(
        "{} rows: {} values, {} upper bounds, {} lower bounds, {} errors; {} groups{}",
        report.rows.len(),
        count(ResultKind::Value),
        count(ResultKind::UpperBound),
        count(ResultKind::LowerBound),
        count(ResultKind::Error),
        report.groups.len(),
        if fallbacks > 0 {
            format!("; {fallbacks} rows fell back to the table (simulator failed, see `warning`)")
        } else {
            String::new()
        }
    );
    for r in report.rows.iter().filter(|r| r.result == ResultKind::Error) {
        eprintln!("  row {}: {}", r.row, r.error.as_deref().unwrap_or("error"));
    }
}

/// The cache folder: `--cache-dir`, else `$XDG_CACHE_HOME/rouleau`, else
/// `$HOME/.cache/rouleau`, else `./.rouleau-cache`.
fn cache_dir(arg: Option<&std::path::Path>) -> PathBuf {
    if let Some(d) = arg {
        return d.to_path_buf();
    }
    let env = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    env("XDG_CACHE_HOME")
        .map(|d| d.join("rouleau"))
        .or_else(|| env("HOME").map(|h| h.join(".cache").join("rouleau")))
        .unwrap_or_else(|| PathBuf::from(".rouleau-cache"))
}

fn settings(args: &InvertArgs, model: &RbcModel) -> anyhow::Result<InvertSettings> {
    let tau_range = match &args.tau_range {
        Some(r) => {
            let (lo, hi) = r.split_once(':').context("--tau-range takes LO:HI")?;
            let (lo, hi): (f64, f64) = (lo.trim().parse()?, hi.trim().parse()?);
            rouleau::model::check_tau("--tau-range", lo)?;
            rouleau::model::check_tau("--tau-range", hi)?;
            if lo > hi {
                bail!("--tau-range {r}: LO must be <= HI");
            }
            Some((lo, hi))
        }
        None => None,
    };
    let tau = match &args.tau {
        Some(t) => match parse_list(t)
            .map_err(anyhow::Error::msg)
            .context("--tau")?
            .as_slice()
        {
            [a] => (*a, *a),
            [a, b] => (*a, *b),
            _ => bail!("--tau takes one or two reduced areas"),
        },
        // With a dispersity range and no pair, invert at the range's middle.
        None => match tau_range {
            Some((lo, hi)) => (0.5 * (lo + hi), 0.5 * (lo + hi)),
            None => (model.cell.tau, model.cell.tau),
        },
    };
    for t in [tau.0, tau.1] {
        rouleau::model::check_tau("--tau", t)?;
    }
    rouleau::model::positive("--kappa-scale", args.kappa_scale)?;
    if !(args.flat_um >= 0.0 && args.amplitude_error_um >= 0.0) {
        bail!("--flat-um and --amplitude-error-um must be >= 0");
    }
    Ok(InvertSettings {
        tau,
        tau_range,
        kappa_scale: args.kappa_scale,
        solve: SolveSettings {
            flat_um: args.flat_um,
            ..Default::default()
        },
        amplitude_error_um: args.amplitude_error_um,
        seed: args.seed,
    })
}
