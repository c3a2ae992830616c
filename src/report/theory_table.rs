//! The short human table printed by `rouleau theory`.

use crate::theory::{Criticality, TheorySummary};
use std::fmt::Write as _;

/// Format a summary as an aligned text table.
pub fn theory_table(s: &TheorySummary, perimeter_note: &str) -> String {
    let mut t = String::new();
    let crit = match s.criticality {
        Criticality::Supercritical => "supercritical (forward): E4(beta_c) > 0",
        Criticality::Subcritical => {
            "subcritical (backward): E4(beta_c) < 0, no small stable buckled state at order 4"
        }
    };
    let _ = writeln!(
        t,
        "Analytical buckling model (Flormann et al. 2017, Supplementary 'Analytical model')"
    );
    let _ = writeln!(t, "  tau                  {:.4}", s.tau);
    let _ = writeln!(
        t,
        "  perimeter L          {:.3} um  ({perimeter_note})",
        s.perimeter_um
    );
    let _ = writeln!(
        t,
        "  kappa                {:.3e} J  (model energy kappa * integral C^2)",
        s.kappa_j
    );
    let _ = writeln!(t, "  beta_c               {:.1}", s.beta_c);
    let _ = writeln!(t, "  eps_c                {:.3} uJ/m^2  ({:.3} with kappa/2, the simulator's kappa_B/2 convention)", s.eps_c_uj_m2, s.eps_c_kappa_half_uj_m2);
    let _ = writeln!(t, "  bifurcation          {crit}");
    let _ = writeln!(
        t,
        "  A_sat (beta -> inf)  {:.4}  = {:.3} um as A*L1*L (model's own amplitude), {:.3} um as A*L (paper's)",
        s.a_sat, s.a_sat_um, s.a_sat_paper_um
    );
    match s.e_eq_linearity {
        Some(d) => {
            let _ = writeln!(
                t,
                "  E_eq vs beta         linear to {:.2}% of its range over [0, 4 beta_c]",
                100.0 * d
            );
        }
        None => {
            let _ = writeln!(
                t,
                "  E_eq vs beta         undefined above beta_c at order 4 (no minimum)"
            );
        }
    }
    if !s.points.is_empty() {
        let _ = writeln!(t);
        let _ = writeln!(
            t,
            "  {:>10} {:>10} {:>8} {:>8} {:>12} {:>13} {:>10}",
            "beta", "eps uJ/m2", "A_eq", "A_exact", "A*L1*L um", "A*L um", "E_eq"
        );
        for p in &s.points {
            let f = |v: Option<f64>, prec: usize| {
                v.map(|x| format!("{x:.prec$}"))
                    .unwrap_or_else(|| "-".into())
            };
            let _ = writeln!(
                t,
                "  {:>10.1} {:>10.3} {:>8} {:>8} {:>12} {:>13} {:>10}",
                p.beta,
                p.eps_uj_m2,
                f(p.a_eq, 4),
                f(p.a_eq_exact, 4),
                f(p.amplitude_um, 3),
                f(p.amplitude_paper_um, 3),
                f(p.energy, 1)
            );
            if let Some(n) = &p.note {
                let _ = writeln!(t, "      note: {n}");
            }
        }
    }
    t
}
