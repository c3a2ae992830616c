//! Command-line parsing (clap) and dispatch. Each subcommand has its own file
//! that turns its arguments into library parameter structs and calls the library.

use clap::{Parser, Subcommand};

mod analyze;
mod calibrate;
mod forward_table;
mod invert;
mod mai;
mod posterior_args;
mod progress;
mod render;
mod render_top_view;
mod run;
mod shipped;
mod simulate;
mod slurm_args;
mod sweep;
mod sweep_slurm;
mod theory;
mod values;

/// rouleau: RBC doublets and rouleaux — contact zones, buckling, interaction energies.
#[derive(Parser, Debug)]
#[command(name = "rouleau", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Confocal images and stacks → contact zones, sine amplitudes, shape classes.
    Analyze(Box<analyze::AnalyzeArgs>),
    /// The end-to-end job: analyse a folder with its design.csv, invert, tables and plots.
    Run(run::RunArgs),
    /// The paper's analytical buckling model: threshold, equilibrium amplitude, Fig. 5 plots.
    Theory(theory::TheoryArgs),
    /// Relax free cells or adhering aggregates to equilibrium (fast minimisation or Stokes dynamics).
    Simulate(simulate::SimulateArgs),
    /// Adhering aggregates over a range of ε_ad (amplitude tables, hysteresis).
    Sweep(sweep::SweepArgs),
    /// The forward model over asymmetric doublets A(ε_ad, τ1, τ2): a table of simulated pairs.
    ForwardTable(forward_table::ForwardTableArgs),
    /// The image-error model from rendered design sets (bias and spread of the measure).
    Calibrate(calibrate::CalibrateArgs),
    /// Interaction energies ε_ad from measured contact-zone amplitudes.
    Invert(invert::InvertArgs),
    /// Synthetic confocal images of doublets, rouleaux or simulated contours, with truth.
    Render(Box<render::RenderArgs>),
    /// Top views of sedimented cells → microscopic aggregation index per image and group.
    Mai(mai::MaiArgs),
}

/// Parse the command line and run the chosen subcommand.
pub fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Analyze(args) => analyze::run(*args),
        Command::Theory(args) => theory::run(args),
        Command::Run(args) => run::run(args),
        Command::Invert(args) => invert::run(args),
        Command::Render(args) => render::run(*args),
        Command::Simulate(args) => simulate::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::ForwardTable(args) => forward_table::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Mai(args) => mai::run(args),
    }
}
