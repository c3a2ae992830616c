//! `rouleau invert`: interaction energies from measured amplitudes.
//!
//! With `--curve tables` (the default) each row is bracketed on the
//! amplitude tables and refined on the fast doublet simulator
//! (`inverse::refine`), every equilibrium cached on disk (`--cache-dir`);
//! `--no-simulate` answers from the tables alone.

use super::progress::bar;
use super::values::parse_list;
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use rouleau::inverse::doublet_simulator::FastDoubletSimulator;
use rouleau::inverse::{
    invert_rows, read_measurements, read_table_dir, AmplitudeMeasure, CurveProvider, DiskCache,
    InvertReport, InvertSettings, RefineSettings, ResultKind, SimulatorProvider, SolveSettings,
    TableProvider, TheoryProvider,
};
use rouleau::model::{AgentMapping, RbcModel};
use rouleau::report::invert_outputs::{report_json, write_bell_plot, write_tables};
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
    /// Folder of amplitude tables.
    #[arg(long, default_value = "models/tables")]
    pub tables: PathBuf,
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
    /// Bootstrap seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Run `rouleau invert`.
pub fn run(args: InvertArgs) -> anyhow::Result<()> {
    let report = execute(&args)?;
    if args.json {
        println!("{}", report_json(&report)?);
    }
    let failed = report
        .rows
        .iter()
        .filter(|r| r.result == ResultKind::Error)
        .count();
    if failed > 0 {
        bail!(
            "{failed} of {} rows could not be inverted",
            report.rows.len()
        );
    }
    Ok(())
}

/// Invert, write the files asked for, print the one-line summary; the
/// report is returned for callers (`rouleau run`) to print or check.
pub fn execute(args: &InvertArgs) -> anyhow::Result<InvertReport> {
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let measure = AmplitudeMeasure::parse(&args.measure).with_context(|| {
        format!(
            "--measure `{}`: use amplitude, amplitude-fixed or sagitta",
            args.measure
        )
    })?;
    let settings = settings(args, &model)?;
    // The tables first: a wrong --tables is reported before anything about the input.
    let tables = match args.curve {
        CurveArg::Tables => read_table_dir(&args.tables, measure, None).with_context(|| {
            format!(
                "reading amplitude tables from {} (or use --curve theory)",
                args.tables.display()
            )
        })?,
        CurveArg::Theory => vec![],
    };
    let rows = read_measurements(&args.input, measure, args.design.as_deref())?;
    let report = match args.curve {
        CurveArg::Tables => {
            if args.no_simulate {
                invert_with(
                    &rows,
                    &TableProvider { tables },
                    &settings,
                    args.quiet,
                    &|| 0,
                )
            } else {
                anyhow::ensure!(
                    args.sim_n >= 16 && args.sim_n.is_multiple_of(2),
                    "--sim-n must be even and >= 16"
                );
                anyhow::ensure!(args.sim_tol_uj_m2 > 0.0, "--sim-tol-uj-m2 must be > 0");
                let cache = DiskCache::new(cache_dir(args.cache_dir.as_deref()));
                eprintln!(
                    "simulator refinement (N = {}), cache {} (--no-simulate: tables only)",
                    args.sim_n,
                    cache.dir().display()
                );
                let simulator = FastDoubletSimulator::new(model.clone(), args.sim_n);
                let refine = RefineSettings {
                    measure,
                    ..Default::default()
                };
                let provider = SimulatorProvider::new(tables, &simulator, &cache, refine);
                let sim_settings = InvertSettings {
                    solve: SolveSettings {
                        tol_uj_m2: args.sim_tol_uj_m2,
                        ..settings.solve
                    },
                    ..settings.clone()
                };
                let report = invert_with(&rows, &provider, &sim_settings, args.quiet, &|| {
                    provider.simulations()
                });
                eprintln!(
                    "{} equilibria simulated (the rest from the cache)",
                    provider.simulations()
                );
                if let Some(e) = cache.write_error() {
                    eprintln!("warning: the cache could not be written ({e}); the next run will simulate again");
                }
                report
            }
        }
        CurveArg::Theory => {
            let provider = TheoryProvider {
                kappa_j: model.cell.kappa_j,
                r0_um: model.cell.r0_um,
                eps_grid: (0..=400).map(|i| 0.1 * i as f64).collect(),
            };
            invert_with(&rows, &provider, &settings, args.quiet, &|| 0)
        }
    };
    if let Some(out) = &args.out {
        write_tables(&report, out)?;
    }
    if let Some(dir) = &args.plot {
        let mapping = match &args.mapping {
            Some(p) => AgentMapping::load(p)?,
            None => AgentMapping::dextran70(),
        };
        write_bell_plot(&report, Some(&mapping), dir)?;
    }
    let count = |k: ResultKind| report.rows.iter().filter(|r| r.result == k).count();
    let fallbacks = report
        .rows
        .iter()
        .filter(|r| r.curve == Some(rouleau::inverse::curve::CurveSource::TableFallback))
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
    Ok(report)
}

/// Invert with a progress bar on stderr (rows done; with the simulator,
/// the message counts the equilibria run so far).
fn invert_with(
    rows: &[rouleau::inverse::Measurement],
    provider: &dyn CurveProvider,
    settings: &InvertSettings,
    quiet: bool,
    simulations: &(dyn Fn() -> usize + Sync),
) -> InvertReport {
    let pb = bar(rows.len() as u64, "inverting", quiet);
    pb.enable_steady_tick(std::time::Duration::from_millis(500));
    let report = invert_rows(rows, provider, settings, &|| {
        pb.inc(1);
        let k = simulations();
        if k > 0 {
            pb.set_message(format!("inverting ({k} equilibria simulated)"));
        }
    });
    pb.finish_and_clear();
    report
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
