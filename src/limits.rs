//! Bounds on work and on values, with their stated defaults
//! (`docs/reliability.md`): every numeric option is checked where the
//! library takes it (finite, in range, unit in the message), so the command
//! line and library callers get the same error; every input-driven
//! allocation or loop has a cap that a caller can lift (`--force`).

use crate::error::{Error, Result};

/// Default cap on the pixels of one decoded plane (`--max-pixels`).
pub const DEFAULT_MAX_PAGE_PIXELS: usize = 1 << 26;
/// Default cap on the pixels decoded from one file, over all its planes
/// (`--max-file-pixels`): a stack of pages sharing one compressed strip
/// stops here instead of decoding without end.
pub const DEFAULT_MAX_FILE_PIXELS: u64 = 1 << 29;
/// Default cap on the points per simulated cell (`--n`), lifted by `--force`.
pub const MAX_POINTS: usize = 1024;
/// Default cap on the cells of a simulation (`--cells`), lifted by `--force`.
pub const MAX_CELLS: usize = 12;

/// Bounds on what a reader decodes from one file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Pixels of one plane.
    pub max_page_pixels: usize,
    /// Pixels decoded from one file, summed over its planes.
    pub max_file_pixels: u64,
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits {
            max_page_pixels: DEFAULT_MAX_PAGE_PIXELS,
            max_file_pixels: DEFAULT_MAX_FILE_PIXELS,
        }
    }
}

impl ReadLimits {
    /// Whether the limits are usable (both > 0).
    pub fn validate(&self) -> Result<()> {
        if self.max_page_pixels == 0 {
            return Err(Error::invalid("max-pixels", 0, "must be > 0 pixels"));
        }
        if self.max_file_pixels == 0 {
            return Err(Error::invalid("max-file-pixels", 0, "must be > 0 pixels"));
        }
        Ok(())
    }
}

/// Bounds on the size of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WorkLimits {
    /// Points per cell.
    pub max_points: usize,
    /// Cells.
    pub max_cells: usize,
}

impl Default for WorkLimits {
    fn default() -> Self {
        WorkLimits {
            max_points: MAX_POINTS,
            max_cells: MAX_CELLS,
        }
    }
}

impl WorkLimits {
    /// No caps (`--force`).
    pub fn unbounded() -> Self {
        WorkLimits {
            max_points: usize::MAX,
            max_cells: usize::MAX,
        }
    }

    /// Refuse `cells` cells of `points` points beyond the caps.
    pub(crate) fn check(&self, cells: usize, points: usize) -> Result<()> {
        let caps = [
            (
                "n",
                points,
                self.max_points,
                "points per cell (the work grows with n^2 to n^3)",
            ),
            (
                "cells",
                cells,
                self.max_cells,
                "cells (the work grows with the cells squared)",
            ),
        ];
        for (name, value, cap, what) in caps {
            if value > cap {
                return Err(Error::invalid(
                    name,
                    value,
                    format!("at most {cap} {what}; pass --force to lift the cap"),
                ));
            }
        }
        Ok(())
    }
}

/// `value` finite and within `[lo, hi]` (`unit` is shown in the message, e.g. "px", "µm").
pub(crate) fn check_in(name: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            value,
            format!("must be a finite number from {lo} to {hi} {unit}"),
        ))
    }
}

/// `value` finite and within `(lo, hi]`.
pub(crate) fn check_above(name: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value > lo && value <= hi {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            value,
            format!("must be a finite number above {lo} and at most {hi} {unit}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_and_out_of_range_values_are_refused_with_their_unit() {
        for v in [f64::NAN, f64::INFINITY, -1.0, 0.0, 1e9] {
            let e = check_above("blur-sigma-px", v, 0.0, 50.0, "px").unwrap_err();
            assert!(e.to_string().contains("px"), "{e}");
        }
        assert!(check_above("blur-sigma-px", 1.0, 0.0, 50.0, "px").is_ok());
        assert!(check_in("prune-um", 0.0, 0.0, 100.0, "µm").is_ok());
        assert!(check_in("prune-um", -0.1, 0.0, 100.0, "µm").is_err());
    }

    #[test]
    fn work_beyond_the_caps_is_refused_unless_unbounded() {
        let l = WorkLimits::default();
        assert!(l.check(MAX_CELLS, MAX_POINTS).is_ok());
        assert!(l.check(MAX_CELLS + 1, 128).is_err());
        assert!(l.check(2, MAX_POINTS * 2).is_err());
        assert!(WorkLimits::unbounded().check(50, 100_000).is_ok());
    }
}
