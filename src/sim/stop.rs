//! Why a relaxation stopped: one enum for the Newton solver, the fast
//! path's free cells and aggregates, and the Stokes relaxation, so callers
//! can tell a converged state from an exhausted budget without reading
//! text. Tables and JSON carry the reason as its sentence (`Display`).

use serde::{Serialize, Serializer};
use std::fmt;

/// The state of the Newton solver when an aggregate's last round ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoundInfo {
    /// Newton iterations over all rounds.
    pub(crate) iterations: usize,
    /// Reduced gradient at the end.
    pub(crate) reduced_gradient: f64,
    /// Largest constraint residual at the end.
    pub(crate) constraint_residual: f64,
    /// Relative energy change over the last round (after the first).
    pub(crate) energy_change: Option<f64>,
}

/// Why a relaxation stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// Newton: reduced gradient and constraints within tolerance at a minimum.
    Converged,
    /// Newton: the energy or its gradient is not finite.
    NonFinite,
    /// Newton: the constraint Jacobian lost rank.
    DegenerateConstraints,
    /// Newton: no step is accepted at the damping limit (stationary to rounding).
    DampingLimit,
    /// Newton: no descent direction.
    NoDescent,
    /// Newton: the iteration limit was reached.
    IterationLimit,
    /// A free cell's Newton solve converged to a minimum.
    NewtonMinimum,
    /// Free cells: the first cell that did not converge, and why.
    CellNotConverged {
        /// The cell.
        cell: usize,
        /// Its solver's reason.
        reason: Box<StopReason>,
    },
    /// An aggregate's Newton rounds converged.
    AggregateConverged(RoundInfo),
    /// An aggregate's energy stopped changing between rounds.
    AggregateStationary(RoundInfo),
    /// An aggregate's rounds ran out.
    RoundsExhausted(RoundInfo),
    /// No interaction (ε_ad = 0 or one cell): each cell relaxed on its own.
    NoInteraction,
    /// Cells relaxed one by one, some not converged: each one's reason.
    Cells(Vec<StopReason>),
    /// The fine level of a two-level relaxation, started from the coarse one.
    FromCoarse {
        /// The fine level's reason.
        reason: Box<StopReason>,
        /// Points per cell of the fine level.
        n: usize,
        /// Points per cell of the coarse level.
        coarse_n: usize,
        /// Iterations of the coarse level.
        coarse_iterations: usize,
    },
    /// Stokes: the step limit was reached.
    StepLimit {
        /// The limit.
        max_steps: usize,
    },
    /// Stokes: the time limit was reached.
    TimeLimit {
        /// The limit (s).
        seconds: f64,
    },
    /// Stokes: too many rejected steps.
    TooManyRejected,
    /// Stokes: the energy stopped changing over a window of steps.
    EnergyStationary {
        /// The change, relative to the bending energy.
        change: f64,
        /// Steps in the window.
        window: usize,
        /// Max |u| (units κ/(µR0²)).
        max_velocity: f64,
    },
    /// Stokes: the velocity and the energy decay rate fell below their tolerances.
    Settled {
        /// Max |u| (units κ/(µR0²)).
        max_velocity: f64,
        /// Its tolerance.
        velocity_tol: f64,
        /// Energy decay rate (units µR0³/κ).
        rate: f64,
        /// Its tolerance.
        rate_tol: f64,
    },
}

impl fmt::Display for RoundInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} iterations, reduced gradient {:.2e}, constraint residual {:.2e}",
            self.iterations, self.reduced_gradient, self.constraint_residual
        )?;
        if let Some(de) = self.energy_change {
            write!(f, ", energy change over the last round {de:.1e}")?;
        }
        Ok(())
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopReason::Converged => f.write_str("converged"),
            StopReason::NonFinite => f.write_str("non-finite energy or gradient"),
            StopReason::DegenerateConstraints => f.write_str("constraints are degenerate"),
            StopReason::DampingLimit => {
                f.write_str("no acceptable step (damping limit): stationary to rounding")
            }
            StopReason::NoDescent => f.write_str("no descent direction"),
            StopReason::IterationLimit => f.write_str("iteration limit"),
            StopReason::NewtonMinimum => f.write_str(
                "equilibrium: constrained Newton converged to a minimum (reduced gradient and constraint residual below tolerance, reduced Hessian positive definite)",
            ),
            StopReason::CellNotConverged { cell, reason } => {
                write!(f, "not converged: cell {cell}: {reason}")
            }
            StopReason::AggregateConverged(i) => {
                write!(f, "equilibrium: constrained Newton converged ({i})")
            }
            StopReason::AggregateStationary(i) => write!(f, "equilibrium: energy stationary ({i})"),
            StopReason::RoundsExhausted(i) => {
                write!(f, "not converged after {} iterations ({i})", i.iterations)
            }
            StopReason::NoInteraction => f.write_str(
                "no interaction (eps_ad = 0 or one cell): each cell relaxed on its own and stays where placed",
            ),
            StopReason::Cells(reasons) => {
                for (k, r) in reasons.iter().enumerate() {
                    if k > 0 {
                        f.write_str("; ")?;
                    }
                    write!(f, "{r}")?;
                }
                Ok(())
            }
            StopReason::FromCoarse {
                reason,
                n,
                coarse_n,
                coarse_iterations,
            } => write!(
                f,
                "{reason} at N = {n}, started from the N = {coarse_n} equilibrium ({coarse_iterations} iterations there)"
            ),
            StopReason::StepLimit { max_steps } => {
                write!(f, "not converged: step limit {max_steps} reached")
            }
            StopReason::TimeLimit { seconds } => {
                write!(f, "not converged: time limit {seconds} reached")
            }
            StopReason::TooManyRejected => f.write_str("not converged: too many rejected steps"),
            StopReason::EnergyStationary {
                change,
                window,
                max_velocity,
            } => write!(
                f,
                "equilibrium: energy stationary, changed by {change:.1e} of the bending energy over the last {window} steps (max|u| = {max_velocity:.2e}, units κ/(µR0²))"
            ),
            StopReason::Settled {
                max_velocity,
                velocity_tol,
                rate,
                rate_tol,
            } => write!(
                f,
                "equilibrium: max|u| = {max_velocity:.2e} < {velocity_tol:.0e} and energy decay rate {rate:.1e} below {rate_tol:.0e} (units κ/(µR0²), µR0³/κ)"
            ),
        }
    }
}

impl Serialize for StopReason {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}
