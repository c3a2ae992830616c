//! The library's error type.
//!
//! Every variant says what went wrong and where (file, page, cell, step), so
//! the binary can print one clear line with its cause chain and exit non-zero.
//! Library code never panics on bad input; it returns one of these.

use std::path::PathBuf;

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },

    /// A parameter file (TOML model, table) is malformed or has unknown keys.
    #[error("model file {path}: {message}")]
    Model {
        /// The model file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },

    /// A parameter value is outside its domain.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Name of the parameter as the user sees it (e.g. `tau`, `--kappa`).
        name: String,
        /// The offending value, as text.
        value: String,
        /// Why it is rejected.
        reason: String,
    },

    /// The analytical model has no real solution for these parameters.
    #[error("no solution: {0}")]
    NoSolution(String),

    /// An image file could not be decoded or analysed.
    #[error("{file}{}: {message}", page.map(|p| format!(" (page {p})")).unwrap_or_default())]
    Image {
        /// The image file.
        file: PathBuf,
        /// The page of a stack, when it applies.
        page: Option<usize>,
        /// What went wrong.
        message: String,
    },

    /// A simulation failed (blow-up, NaN, singular system).
    #[error("simulation failed at step {step}{}: {message}", cell.map(|c| format!(", cell {c}")).unwrap_or_default())]
    Simulation {
        /// The time step or iteration at which it failed.
        step: usize,
        /// The cell involved, when known.
        cell: Option<usize>,
        /// What went wrong.
        message: String,
    },

    /// A CSV or JSON input is malformed.
    #[error("{path}{}: {message}", row.map(|r| format!(" (row {r})")).unwrap_or_default())]
    Input {
        /// The input file.
        path: PathBuf,
        /// The 1-based data row, when it applies.
        row: Option<usize>,
        /// What is wrong.
        message: String,
    },

    /// Writing an output (CSV, JSON, image, plot) failed.
    #[error("writing {path}: {message}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },

    /// A cluster job folder or a scheduler command (sbatch, squeue) failed.
    #[error("{what}: {message}")]
    Cluster {
        /// The folder or command involved.
        what: String,
        /// What went wrong (with the scheduler's own words, when it spoke).
        message: String,
    },
}

/// The library's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An I/O error on `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// A parameter outside its domain.
    pub(crate) fn invalid(
        name: &str,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            name: name.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// A cluster folder or scheduler failure.
    pub(crate) fn cluster(what: impl std::fmt::Display, message: impl std::fmt::Display) -> Self {
        Error::Cluster {
            what: what.to_string(),
            message: message.to_string(),
        }
    }

    /// A failed output write.
    pub(crate) fn output(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        Error::Output {
            path: path.into(),
            message: message.to_string(),
        }
    }
}
