//! The paper's analytical buckling model of a symmetric doublet
//! (Flormann et al. 2017, "Simulation and theory" and Supplementary
//! "Analytical model"; docs/design.md, "The analytical buckling model").
//!
//! One cell is two semicircular caps of radius R, a straight part L1 and a
//! sinusoidal contact zone y = A·L1·sin(2πx/L1), −L1/2 < x < L1/2. Lengths
//! are in units of the perimeter L, energies in κ/L (E* = E L/κ), and the
//! adhesion energy is β = ε_ad L²/κ. The energy is
//! E = −β L1 ℓ(A) + 2π/R + b(A)/L1 under the perimeter and area constraints
//! 1 = 2πR + L1 (1 + ℓ(A)) and τ/4π = πR² + 2RL1, where ℓ(A) is the contact
//! length per L1 and b(A)/L1 the contact zone's bending energy ∮C².
//!
//! Two closures of ℓ and b are offered ([`Closure`]): the paper's order-4
//! polynomials, and the exact sine integrals. In both, R and L1 follow from
//! the constraints exactly (a quadratic), and the energy's order-4 Taylor
//! expansion E0 + E2 A² + E4 A⁴ ([`Order4`]) is the same — it was derived
//! here with sympy (`notes`: the script is in the module tests' comments) and
//! is checked in the tests against finite differences of the exact-constraint
//! energy, because the expansion printed in the paper has typesetting errors.
//! The threshold β_c (E2 = 0) and the order-4 minimum A_eq = √(−E2/2E4)
//! reproduce the paper's eqs. (betac) and (Aeq).
//!
//! Conventions to keep in mind when comparing with the simulator: the model's
//! bending energy is κ∮C² (E_b1 = 2πκ/R), the simulation's is κ_B/2∮c², a
//! factor 2 in ε_c; and the model's physical amplitude is A·L1·L, while the
//! paper quotes A·L.

mod bifurcation;
mod constraints;
mod energy;
mod summary;
pub mod units;

pub(crate) use bifurcation::{a_eq, a_eq_exact, beta_c, Criticality};
pub(crate) use constraints::{solve_shape, Closure};
pub(crate) use energy::{energy, Order4};
pub use summary::{TheoryInputs, TheoryPoint, TheorySummary};
