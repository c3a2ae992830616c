//! `rouleau invert` as a library call: measured amplitudes → ε_ad per row
//! and per group on the chosen amplitude curves (simulated tables, refined
//! on the simulator or not, or the analytical model; [`crate::inverse`]),
//! written as the energies tables and the ε-vs-concentration plot.

use crate::error::{Error, Result};
use crate::inverse::doublet_simulator::FastDoubletSimulator;
use crate::inverse::{
    invert_rows, read_table_dir, AmplitudeMeasure, CurveProvider, DiskCache, InvertReport,
    InvertSettings, Measurement, RefineSettings, SimulatorProvider, SolveSettings, TableProvider,
    TheoryProvider,
};
use crate::model::{AgentMapping, RbcModel};
use crate::progress::Progress;
use crate::report::invert_outputs::{write_bell_plot, write_tables};
use std::path::PathBuf;

/// Refinement of table values on the fast doublet simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct Refine {
    /// Points per cell (the shipped tables use 128); even, ≥ 16.
    pub n: usize,
    /// Root tolerance (µJ/m²): each Brent step is one equilibrium.
    pub tol_uj_m2: f64,
    /// Cache of simulated equilibria.
    pub cache_dir: PathBuf,
}

/// Where the amplitude curves A(ε_ad) come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Curves {
    /// Simulated amplitude tables in a folder, optionally refined on the simulator.
    Tables {
        /// The folder of sweep CSVs.
        dir: PathBuf,
        /// Refinement on the simulator; `None`: the tables alone.
        refine: Option<Refine>,
    },
    /// The analytical buckling model (symmetric doublets).
    Theory,
}

/// An inversion and the outputs to write.
#[derive(Debug, Clone)]
pub struct InvertJob {
    /// The measure compared.
    pub measure: AmplitudeMeasure,
    /// The curves.
    pub curves: Curves,
    /// τ, κ, solver and interval settings.
    pub settings: InvertSettings,
    /// Per-row table (and `<stem>_groups.csv` beside it).
    pub table: Option<PathBuf>,
    /// Folder of the ε-vs-concentration plot.
    pub plot_dir: Option<PathBuf>,
    /// The mapping drawn beside the data (default: the paper's dextran-70 heuristic).
    pub mapping: Option<AgentMapping>,
    /// Draw every variant of the mapping (the paper's text and caption
    /// maxima), the axes taking in their curves; default: the mapping's
    /// default variant, axes scaled to the data.
    pub all_mapping_variants: bool,
}

/// What an inversion gave.
#[derive(Debug, Clone)]
pub struct InvertOutcome {
    /// Rows and groups.
    pub report: InvertReport,
    /// Equilibria simulated (0 without refinement).
    pub simulations: usize,
    /// Where the cache is, with refinement.
    pub cache_dir: Option<PathBuf>,
    /// The first error storing a simulated point: the run went on, the next one simulates again.
    pub cache_write_error: Option<String>,
}

/// The amplitude tables of `curves`, read first so a wrong folder is
/// reported before anything about the input.
pub fn read_curve_tables(
    curves: &Curves,
    measure: AmplitudeMeasure,
) -> Result<Vec<crate::inverse::AmplitudeTable>> {
    match curves {
        Curves::Tables { dir, .. } => read_table_dir(dir, measure, None),
        Curves::Theory => Ok(vec![]),
    }
}

/// Invert `rows` with `job`'s curves and write its outputs. `tables` are
/// [`read_curve_tables`]'s.
pub fn invert(
    job: &InvertJob,
    model: &RbcModel,
    tables: Vec<crate::inverse::AmplitudeTable>,
    rows: &[Measurement],
    progress: &dyn Progress,
) -> Result<InvertOutcome> {
    let plain = |report| InvertOutcome {
        report,
        simulations: 0,
        cache_dir: None,
        cache_write_error: None,
    };
    let outcome = match &job.curves {
        Curves::Tables { refine: None, .. } => plain(with_progress(
            rows,
            &TableProvider { tables },
            &job.settings,
            progress,
            &|| 0,
        )),
        Curves::Tables {
            refine: Some(r), ..
        } => {
            if !(r.n >= 16 && r.n.is_multiple_of(2)) {
                return Err(Error::invalid("--sim-n", r.n, "must be even and >= 16"));
            }
            if !(r.tol_uj_m2 > 0.0) {
                return Err(Error::invalid(
                    "--sim-tol-uj-m2",
                    r.tol_uj_m2,
                    "must be > 0",
                ));
            }
            let cache = DiskCache::new(&r.cache_dir);
            let simulator = FastDoubletSimulator::new(model.clone(), r.n);
            let refine = RefineSettings {
                measure: job.measure,
                ..Default::default()
            };
            let provider = SimulatorProvider::new(tables, &simulator, &cache, refine);
            let settings = InvertSettings {
                solve: SolveSettings {
                    tol_uj_m2: r.tol_uj_m2,
                    ..job.settings.solve
                },
                ..job.settings.clone()
            };
            let report = with_progress(rows, &provider, &settings, progress, &|| {
                provider.simulations()
            });
            InvertOutcome {
                report,
                simulations: provider.simulations(),
                cache_dir: Some(cache.dir().to_path_buf()),
                cache_write_error: cache.write_error(),
            }
        }
        Curves::Theory => {
            let provider = TheoryProvider {
                kappa_j: model.cell.kappa_j,
                r0_um: model.cell.r0_um,
                eps_grid: (0..=400).map(|i| 0.1 * i as f64).collect(),
            };
            plain(with_progress(
                rows,
                &provider,
                &job.settings,
                progress,
                &|| 0,
            ))
        }
    };
    if let Some(table) = &job.table {
        write_tables(&outcome.report, table)?;
    }
    if let Some(dir) = &job.plot_dir {
        let mapping = job.mapping.clone().unwrap_or_else(AgentMapping::dextran70);
        write_bell_plot(
            &outcome.report,
            Some(&mapping),
            job.all_mapping_variants,
            dir,
        )?;
    }
    Ok(outcome)
}

/// Invert with progress: rows done; with the simulator, a note counting
/// the equilibria run so far.
fn with_progress(
    rows: &[Measurement],
    provider: &dyn CurveProvider,
    settings: &InvertSettings,
    progress: &dyn Progress,
    simulations: &(dyn Fn() -> usize + Sync),
) -> InvertReport {
    progress.start("inverting", rows.len() as u64);
    let report = invert_rows(rows, provider, settings, &|| {
        progress.step();
        let k = simulations();
        if k > 0 {
            progress.note(format!("inverting ({k} equilibria simulated)"));
        }
    });
    progress.finish();
    report
}
