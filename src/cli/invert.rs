//! `rouleau invert`: interaction energies from measured amplitudes.

use super::progress::bar;
use super::values::parse_list;
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use rouleau::inverse::{
    invert_rows, read_measurements, read_table_dir, AmplitudeMeasure, CurveProvider,
    InvertSettings, ResultKind, SolveSettings, TableProvider, TheoryProvider,
};
use rouleau::model::{AgentMapping, RbcModel};
use rouleau::report::invert_outputs::{report_json, write_bell_plot, write_tables};
use std::path::PathBuf;

/// Where A(ε_ad) comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CurveSource {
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
    #[arg(long, value_enum, default_value_t = CurveSource::Tables)]
    pub curve: CurveSource,
    /// Folder of amplitude tables.
    #[arg(long, default_value = "models/tables")]
    pub tables: PathBuf,
    /// Measure compared: amplitude, amplitude-fixed or sagitta.
    #[arg(long, default_value = "amplitude-fixed")]
    pub measure: String,
    /// Reduced areas of the two cells when rows give none: `T1,T2` (default: the model's τ twice).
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
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let measure = AmplitudeMeasure::parse(&args.measure).with_context(|| {
        format!(
            "--measure `{}`: use amplitude, amplitude-fixed or sagitta",
            args.measure
        )
    })?;
    let settings = settings(&args, &model)?;
    let provider: Box<dyn CurveProvider> = match args.curve {
        CurveSource::Tables => {
            let tables = read_table_dir(&args.tables, measure, None).with_context(|| {
                format!(
                    "reading amplitude tables from {} (or use --curve theory)",
                    args.tables.display()
                )
            })?;
            Box::new(TableProvider { tables })
        }
        CurveSource::Theory => Box::new(TheoryProvider {
            kappa_j: model.cell.kappa_j,
            r0_um: model.cell.r0_um,
            eps_grid: (0..=400).map(|i| 0.1 * i as f64).collect(),
        }),
    };
    let rows = read_measurements(&args.input, measure, args.design.as_deref())?;
    let pb = bar(rows.len() as u64, "inverting", args.quiet);
    let report = invert_rows(&rows, provider.as_ref(), &settings, &|| pb.inc(1));
    pb.finish_and_clear();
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
    if args.json {
        println!("{}", report_json(&report)?);
    }
    let count = |k: ResultKind| report.rows.iter().filter(|r| r.result == k).count();
    let failed = count(ResultKind::Error);
    eprintln!(
        "{} rows: {} values, {} upper bounds, {} lower bounds, {} errors; {} groups",
        report.rows.len(),
        count(ResultKind::Value),
        count(ResultKind::UpperBound),
        count(ResultKind::LowerBound),
        failed,
        report.groups.len()
    );
    for r in report.rows.iter().filter(|r| r.result == ResultKind::Error) {
        eprintln!("  row {}: {}", r.row, r.error.as_deref().unwrap_or("error"));
    }
    if failed > 0 {
        bail!(
            "{failed} of {} rows could not be inverted",
            report.rows.len()
        );
    }
    Ok(())
}

fn settings(args: &InvertArgs, model: &RbcModel) -> anyhow::Result<InvertSettings> {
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
        None => (model.cell.tau, model.cell.tau),
    };
    for t in [tau.0, tau.1] {
        rouleau::model::check_tau("--tau", t)?;
    }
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
