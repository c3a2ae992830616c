//! `rouleau run [DIR]`: the end-to-end job — analyse a folder of confocal
//! images with its `design.csv`, invert the contact-zone amplitudes into
//! adhesion energies, and write tables and plots into one output folder:
//! `results.csv` (one row per interface), `summary.csv` and the amplitude /
//! shape-fraction plots per concentration, `overlays/`, `energies.csv`,
//! `energies_groups.csv`, `eps_vs_concentration.{png,svg}` (the bell curve
//! beside the paper's heuristic mapping), `rois/` (Fiji ROI sets) and
//! `report.html` (everything on one page): `rouleau::workflow::run`, with
//! the settings `analyze` and `invert` take by default.

use super::analyze::{self, AnalyzeArgs};
use super::invert::{self, CurveArg, InvertArgs};
use super::posterior_args::{print_posterior, MethodArg, PosteriorArgs};
use super::progress::Bars;
use super::shipped::shipped;
use clap::Args;
use rouleau::model::RbcModel;
use rouleau::report::groups_table::groups_table;
use rouleau::workflow::{self, run::RunJob};
use std::path::{Path, PathBuf};

/// Arguments of `rouleau run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Folder of images with a design.csv (file, agent, concentration_mg_ml,
    /// cell_state) [default: the shipped fixtures/dextran]
    pub dir: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// Source of the amplitude curves: the simulator's tables (the shipped
    /// fixtures/dextran were rendered from simulated doublets) or the analytical model.
    #[arg(long, value_enum, default_value_t = CurveArg::Tables)]
    pub curve: CurveArg,
    /// Folder of amplitude tables (with --curve tables) [default: the shipped models/tables]
    #[arg(long)]
    pub tables: Option<PathBuf>,
    /// With --curve tables: refine every value with the simulator (Brent on
    /// fresh equilibria, cached; ~5–10 s per new amplitude). Off by default
    /// so the main job stays a sub-second table lookup.
    #[arg(long)]
    pub simulate: bool,
    /// Cache of simulated equilibria (see `rouleau invert --help`).
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// τ range of the cells (dispersity interval; inversion at its middle).
    #[arg(long, default_value = "0.60:0.65")]
    pub tau_range: String,
    /// Parameter file.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Draw every variant of the paper's mapping on the ε plot (the
    /// caption's 22.5 µJ/m² maximum too); default: the text's only.
    #[arg(long)]
    pub all_mapping_variants: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// The posterior inversion's options (the default method).
    #[command(flatten)]
    pub posterior: PosteriorArgs,
}

/// Run the whole job.
pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let dir = match &args.dir {
        Some(d) => d.clone(),
        None => shipped("fixtures/dextran", "a folder of images with a design.csv")?,
    };
    let tables = match &args.tables {
        Some(t) => t.clone(),
        None => shipped("models/tables", "--tables DIR")?,
    };
    let inv = InvertArgs {
        input: PathBuf::new(),
        out: None,
        plot: None,
        json: false,
        design: None,
        curve: args.curve,
        tables: Some(tables),
        no_simulate: !args.simulate,
        cache_dir: args.cache_dir.clone(),
        sim_n: 128,
        sim_tol_uj_m2: 1e-3,
        measure: "amplitude-fixed".into(),
        tau: None,
        tau_range: Some(args.tau_range.clone()),
        kappa_scale: 1.0,
        flat_um: 0.1,
        amplitude_error_um: 0.0,
        model: args.model.clone(),
        mapping: None,
        all_mapping_variants: args.all_mapping_variants,
        seed: 1,
        quiet: args.quiet,
        posterior: args.posterior.clone(),
    };
    let job = RunJob {
        dir: dir.clone(),
        out: args.out.clone(),
        batch: analyze::batch_settings(&analyze_args(&args, &dir), &model)?,
        invert: invert::job(&inv, &model)?,
        posterior: match args.posterior.method {
            MethodArg::Posterior => Some(invert::posterior(&inv, &model)?),
            MethodArg::Roots => None,
        },
    };
    let outcome = workflow::run::run(&job, &model, &Bars::new(args.quiet))?;
    // A failed image is reported and left out of the inversion; the job
    // goes on, and the exit code says that something was left out.
    if let Err(e) = analyze::report(&outcome.analysis, args.quiet) {
        eprintln!("analyze: {e:#}");
    }
    for f in &outcome.missing_design_files {
        eprintln!("design.csv names {f}, which is not in {}", dir.display());
    }
    if let Some(inv) = &outcome.inversion {
        invert::print_summary(inv);
        print!("{}", groups_table(&inv.report, &outcome.truth));
    }
    if let Some(p) = &outcome.posterior {
        print_posterior(p, &outcome.truth);
    }
    println!(
        "outputs in {} (open report.html in a browser)",
        args.out.display()
    );
    anyhow::ensure!(
        !outcome.incomplete(),
        "{} image(s) failed, {} design row(s) name missing files; the other outputs are in {}",
        outcome.analysis.summary.failed_files,
        outcome.missing_design_files.len(),
        args.out.display()
    );
    Ok(())
}

fn analyze_args(args: &RunArgs, dir: &Path) -> AnalyzeArgs {
    AnalyzeArgs::defaults(vec![dir.to_path_buf()], args.model.clone(), args.quiet)
}
