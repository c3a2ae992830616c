//! `rouleau calibrate`: the image side's error model
//! (`rouleau::inverse::calibration`) from rendered design sets (each with
//! `design.csv` and `truth.csv`; `rouleau render --design-set`), analysed
//! with `rouleau analyze`'s default pipeline and compared with the forward
//! table.

use super::analyze::{self, AnalyzeArgs};
use super::progress::Bars;
use super::shipped::shipped;
use anyhow::Context;
use clap::Args;
use rouleau::inverse::AmplitudeMeasure;
use rouleau::model::RbcModel;
use rouleau::workflow::posterior::{calibrate, CalibrationJob};
use std::path::PathBuf;

/// Arguments of `rouleau calibrate`.
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Rendered design sets (folders with design.csv and truth.csv).
    #[arg(required = true)]
    pub sets: Vec<PathBuf>,
    /// Forward table (default: the shipped models/tables/posterior/forward_doublets.csv).
    #[arg(long, value_name = "CSV")]
    pub forward_table: Option<PathBuf>,
    /// The measure compared (`amplitude`, `amplitude-fixed`, `sagitta`).
    #[arg(long, default_value = "amplitude-fixed")]
    pub measure: String,
    /// Doublets per amplitude bin.
    #[arg(long, default_value_t = 25)]
    pub per_bin: usize,
    /// The calibration CSV.
    #[arg(long, default_value = "image_error.csv")]
    pub out: PathBuf,
    /// Also write every doublet's forward and measured value here.
    #[arg(long, value_name = "CSV")]
    pub pairs_out: Option<PathBuf>,
    /// Model file (default: the paper's cell).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// Run `rouleau calibrate`.
pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let measure = AmplitudeMeasure::parse(&args.measure)
        .with_context(|| format!("--measure `{}`", args.measure))?;
    let a = AnalyzeArgs::defaults(args.sets.clone(), args.model.clone(), args.quiet);
    let job = CalibrationJob {
        sets: args.sets.clone(),
        forward_table: match &args.forward_table {
            Some(p) => p.clone(),
            None => shipped(
                "models/tables/posterior/forward_doublets.csv",
                "--forward-table CSV",
            )?,
        },
        measure,
        batch: analyze::batch_settings(&a, &model)?,
        per_bin: args.per_bin,
        out: args.out.clone(),
        pairs_out: args.pairs_out.clone(),
    };
    let m = calibrate(&job, &Bars::new(args.quiet))?;
    println!("amplitude_um  n  bias_um  spread_um  outliers");
    for b in &m.bins {
        println!(
            "{:.3}–{:.3}  {}  {:+.4}  {:.4}  {:.3}",
            b.amplitude_low_um,
            b.amplitude_high_um,
            b.n,
            b.bias_um,
            b.spread_um,
            b.outlier_fraction
        );
    }
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
