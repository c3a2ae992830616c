//! `rouleau run [DIR]`: the end-to-end job — analyse a folder of confocal
//! images with its `design.csv`, invert the contact-zone amplitudes into
//! adhesion energies, and write tables and plots into one output folder:
//! `results.csv` (one row per interface), `summary.csv` and the amplitude /
//! shape-fraction plots per concentration, `overlays/`, `energies.csv`,
//! `energies_groups.csv` and `eps_vs_concentration.{png,svg}` (the bell curve
//! beside the paper's heuristic mapping). It composes `analyze` and `invert`
//! with their own arguments, so each step can be rerun alone.

use super::analyze::{self, AnalyzeArgs, FrameArg, ThresholdArg};
use super::invert::{self, CurveSource, InvertArgs};
use anyhow::Context;
use clap::Args;
use rouleau::inverse::InvertReport;
use rouleau::model::AgentMapping;
use std::path::{Path, PathBuf};

/// Arguments of `rouleau run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Folder of images with a design.csv (file, agent, concentration_mg_ml, cell_state).
    #[arg(default_value = "fixtures/dextran")]
    pub dir: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// Source of the amplitude curves: the simulator's tables (the shipped
    /// fixtures/dextran were rendered from simulated doublets) or the analytical model.
    #[arg(long, value_enum, default_value_t = CurveSource::Tables)]
    pub curve: CurveSource,
    /// Folder of amplitude tables (with --curve tables).
    #[arg(long, default_value = "models/tables")]
    pub tables: PathBuf,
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
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// Run the whole job.
pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let design = args.dir.join("design.csv");
    anyhow::ensure!(
        design.is_file(),
        "{} has no design.csv (columns file, agent, concentration_mg_ml, cell_state)",
        args.dir.display()
    );
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let results = args.out.join("results.csv");
    // A failed image is reported by analyze and skipped by invert; the job goes on.
    if let Err(e) = analyze::run(analyze_args(&args, &design, &results)) {
        eprintln!("analyze: {e:#}");
        anyhow::ensure!(results.is_file(), "analyze wrote no results");
    }
    let inv = InvertArgs {
        input: results,
        out: Some(args.out.join("energies.csv")),
        plot: Some(args.out.clone()),
        json: false,
        design: Some(design),
        curve: args.curve,
        tables: args.tables.clone(),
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
        seed: 1,
        quiet: args.quiet,
    };
    let report = invert::execute(&inv)?;
    print!(
        "{}",
        groups_table(&report, &truth_by_concentration(&args.dir))
    );
    println!("outputs in {}", args.out.display());
    Ok(())
}

fn analyze_args(args: &RunArgs, design: &Path, results: &Path) -> AnalyzeArgs {
    AnalyzeArgs {
        paths: vec![args.dir.clone()],
        out: vec![results.to_path_buf()],
        json: false,
        overlay: Some(args.out.join("overlays")),
        design: Some(design.to_path_buf()),
        summary_dir: Some(args.out.clone()),
        page: Default::default(),
        channel: Default::default(),
        series: Default::default(),
        pixel_um: None,
        frame: FrameArg::Chord,
        threshold: ThresholdArg::Otsu,
        prune_um: 1.0,
        blur_sigma_px: 1.0,
        model: args.model.clone(),
        threads: None,
        quiet: args.quiet,
    }
}

/// ε_ad per concentration from a set's `truth.csv`, when the folder has one.
fn truth_by_concentration(dir: &Path) -> Vec<(f64, f64)> {
    let Ok(mut rdr) = csv::Reader::from_path(dir.join("truth.csv")) else {
        return vec![];
    };
    let mut out: Vec<(f64, f64)> = Vec::new();
    for rec in rdr
        .deserialize::<std::collections::HashMap<String, String>>()
        .flatten()
    {
        let get = |k: &str| rec.get(k).and_then(|v| v.parse::<f64>().ok());
        if let (Some(c), Some(e)) = (get("concentration_mg_ml"), get("eps_ad_uj_m2")) {
            if !out.iter().any(|p| p.0 == c) {
                out.push((c, e));
            }
        }
    }
    out
}

/// One line per group: n, mean ± SE, median, range, bounds, the paper's mapping, the truth if known.
fn groups_table(report: &InvertReport, truth: &[(f64, f64)]) -> String {
    let paper = AgentMapping::dextran70();
    let f = |v: Option<f64>| v.map(|x| format!("{x:.2}")).unwrap_or_else(|| "-".into());
    let mut t = format!(
        "\n{:<10} {:>8} {:>3} {:>3} {:>3} {:>16} {:>7} {:>14} {:>8} {:>7}\n",
        "agent", "c mg/ml", "n", "ub", "lb", "eps uJ/m2 (SE)", "median", "range", "paper", "truth"
    );
    for g in &report.groups {
        let c = g.concentration_mg_ml;
        let paper_eps = match (g.agent.as_deref(), c) {
            (Some(a), Some(c)) if a == paper.agent => paper.eps_ad_uj_m2("text", c).ok(),
            _ => None,
        };
        let value = match (g.eps_ad_uj_m2, g.eps_se_uj_m2) {
            (Some(m), Some(se)) => format!("{m:.2} ({se:.2})"),
            (Some(m), None) => format!("{m:.2}"),
            (None, _) => match (g.upper_bound_mean_uj_m2, g.lower_bound_mean_uj_m2) {
                (Some(u), None) => format!("<= {u:.2}"),
                (None, Some(l)) => format!(">= {l:.2}"),
                (Some(u), Some(l)) => format!("bounds {l:.2}, {u:.2}"),
                (None, None) => "-".into(),
            },
        };
        let range = format!("{}..{}", f(g.eps_low_mean_uj_m2), f(g.eps_high_mean_uj_m2));
        let truth_eps = c.and_then(|c| truth.iter().find(|p| p.0 == c).map(|p| p.1));
        t.push_str(&format!(
            "{:<10} {:>8} {:>3} {:>3} {:>3} {:>16} {:>7} {:>14} {:>8} {:>7}\n",
            g.agent.as_deref().unwrap_or("-"),
            f(c),
            g.n,
            g.n_upper_bound,
            g.n_lower_bound,
            value,
            f(g.eps_median_uj_m2),
            range,
            f(paper_eps),
            f(truth_eps)
        ));
    }
    t
}
