//! `rouleau theory`: the analytical buckling model for one τ.

use super::values::parse_list;
use anyhow::{bail, Context};
use clap::Args;
use rouleau::model::RbcModel;
use rouleau::report::{theory_figures::write_theory_figures, theory_table::theory_table};
use rouleau::theory::{units::perimeter_from_r0, TheoryInputs, TheorySummary};
use std::path::PathBuf;

/// Arguments of `rouleau theory`.
#[derive(Args, Debug)]
pub struct TheoryArgs {
    /// Parameter file (default: the built-in models/rbc.toml values).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Reduced area τ (default: the model's cell.tau).
    #[arg(long, allow_hyphen_values = true)]
    pub tau: Option<f64>,
    /// Bending rigidity κ in J (default: the model's cell.kappa_j).
    #[arg(long, allow_hyphen_values = true)]
    pub kappa: Option<f64>,
    /// Cell perimeter L in µm (default: 2π R0/√τ from the model's R0).
    #[arg(long, conflicts_with = "r0_um", allow_hyphen_values = true)]
    pub perimeter_um: Option<f64>,
    /// Effective radius R0 in µm, to derive L = 2π R0/√τ.
    #[arg(long, allow_hyphen_values = true)]
    pub r0_um: Option<f64>,
    /// Rescaled adhesion strengths β = ε_ad L²/κ: `B1,B2,...` or `start:stop:step`.
    #[arg(long, conflicts_with = "eps_uj_m2", allow_hyphen_values = true)]
    pub beta: Option<String>,
    /// Adhesion energies ε_ad in µJ/m²: `E1,E2,...` or `start:stop:step`.
    #[arg(long, allow_hyphen_values = true)]
    pub eps_uj_m2: Option<String>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write Fig. 5 (b–d) as PNG, SVG and CSV into this folder.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

/// Run `rouleau theory`.
pub fn run(args: TheoryArgs) -> anyhow::Result<()> {
    let model = RbcModel::load_or_default(args.model.as_deref())?;
    let tau = args.tau.unwrap_or(model.cell.tau);
    let kappa_j = args.kappa.unwrap_or(model.cell.kappa_j);
    let (perimeter_um, note) = match (args.perimeter_um, args.r0_um) {
        (Some(l), _) => (l, "from --perimeter-um".to_string()),
        (None, r0) => {
            let r0 = r0.unwrap_or(model.cell.r0_um);
            (
                perimeter_from_r0(r0, tau)?,
                format!("2 pi R0 / sqrt(tau), R0 = {r0} um"),
            )
        }
    };
    let mut inputs = TheoryInputs {
        tau,
        kappa_j,
        perimeter_um,
        betas: Vec::new(),
    };
    inputs.validate()?;
    inputs.betas = match (&args.beta, &args.eps_uj_m2) {
        (Some(b), _) => parse_list(b)
            .map_err(anyhow::Error::msg)
            .context("--beta")?,
        (None, Some(e)) => parse_list(e)
            .map_err(anyhow::Error::msg)
            .context("--eps-uj-m2")?
            .into_iter()
            .map(|e| inputs.beta_of_eps(e))
            .collect(),
        (None, None) => Vec::new(),
    };
    if let Some(bad) = inputs.betas.iter().find(|b| **b < 0.0) {
        bail!("adhesion strengths must be >= 0 (got beta = {bad})");
    }
    let summary = TheorySummary::compute(&inputs)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print!("{}", theory_table(&summary, &note));
    }
    if let Some(dir) = &args.plot {
        let files = write_theory_figures(dir, tau)
            .with_context(|| format!("writing plots into {}", dir.display()))?;
        if !args.json {
            println!("\nwrote {} files into {}", files.len(), dir.display());
        }
    }
    Ok(())
}
