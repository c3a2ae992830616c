//! Interaction energy from measured amplitudes (docs/design.md, "Interaction
//! energy from amplitudes"; paper, "Simulation and theory").
//!
//! For each measured contact-zone amplitude, the adhesion energy ε_ad at
//! which the model doublet of the cells' τ pair and κ_B shows that amplitude:
//! a bracketed 1-D root find (Brent, `argmin`) on an amplitude curve A(ε_ad)
//! — a precomputed table from `rouleau sweep` (`models/tables/`), or the
//! analytical model, or by default the simulator itself bracketed by the
//! tables (`inverse::refine`) — with honest bounds where the amplitude cannot
//! pin ε_ad down, an interval from the amplitude error and the τ dispersity,
//! and per-group means and medians (the paper's Fig. 3 turned into an energy
//! scale).

pub mod bayes;
pub(crate) mod cache;
pub mod calibration;
pub mod curve;
pub mod doublet_simulator;
pub mod forward;
pub(crate) mod groups;
pub(crate) mod input;
pub mod likelihood;
pub mod posterior;
pub(crate) mod refine;
pub(crate) mod run;
pub(crate) mod simulated;
pub(crate) mod solve;
pub(crate) mod table;

pub use cache::DiskCache;
pub use curve::{AmplitudeCurve, TheoryCurve};
pub(crate) use groups::GroupSummary;
pub use input::{read_measurements, GroupKey, Measurement};
pub use refine::{RefineSettings, SimulatorProvider};
pub use run::{
    invert_rows, CurveProvider, InvertReport, InvertSettings, RowResult, TableProvider,
    TheoryProvider,
};
pub use simulated::{DoubletSimulator, SimPoint, SimulatedCurve};
pub use solve::{invert_amplitude, Inversion, ResultKind, SolveSettings};
pub use table::{read_table_dir, read_tables, AmplitudeMeasure, AmplitudeTable, PairKey};
