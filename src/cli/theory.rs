//! `rouleau theory` (in progress).
use clap::Args;

/// Arguments of `rouleau theory`.
#[derive(Args, Debug)]
pub struct TheoryArgs {
    /// Reduced area τ.
    #[arg(long, default_value_t = 0.65)]
    pub tau: f64,
}

pub fn run(_args: TheoryArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}
