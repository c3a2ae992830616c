//! The per-group table `rouleau run` prints: per agent and concentration
//! the counts, the estimate, its range, the paper's heuristic value and the
//! truth of a rendered set, one line each.

use crate::inverse::InvertReport;
use crate::model::AgentMapping;

/// One line per group: n, mean ± SE, median, range, bounds, the paper's
/// mapping, the truth if known (`truth`: ε_ad per concentration).
pub fn groups_table(report: &InvertReport, truth: &[(f64, f64)]) -> String {
    let paper = AgentMapping::dextran70();
    let f = |v: Option<f64>| v.map(|x| format!("{x:.2}")).unwrap_or_else(|| "-".into());
    let mut t = format!(
        "\n{:<10} {:>8} {:>3} {:>3} {:>3} {:>16} {:>7} {:>14} {:>8} {:>7}\n",
        "agent", "c mg/ml", "n", "ub", "lb", "eps uJ/m2 (SE)", "median", "range", "paper", "truth"
    );
    for g in &report.groups {
        let c = g.concentration_mg_ml;
        let paper_eps = match (g.agent.as_deref(), c) {
            (Some(a), Some(c)) if a == paper.agent => paper.eps_ad_uj_m2("text", c).ok(),
            _ => None,
        };
        let value = match (g.eps_ad_uj_m2, g.eps_se_uj_m2) {
            (Some(m), Some(se)) => format!("{m:.2} ({se:.2})"),
            (Some(m), None) => format!("{m:.2}"),
            (None, _) => match (g.upper_bound_mean_uj_m2, g.lower_bound_mean_uj_m2) {
                (Some(u), None) => format!("<= {u:.2}"),
                (None, Some(l)) => format!(">= {l:.2}"),
                (Some(u), Some(l)) => format!("bounds {l:.2}, {u:.2}"),
                (None, None) => "-".into(),
            },
        };
        let range = format!("{}..{}", f(g.eps_low_mean_uj_m2), f(g.eps_high_mean_uj_m2));
        let truth_eps = c.and_then(|c| truth.iter().find(|p| p.0 == c).map(|p| p.1));
        t.push_str(&format!(
            "{:<10} {:>8} {:>3} {:>3} {:>3} {:>16} {:>7} {:>14} {:>8} {:>7}\n",
            g.agent.as_deref().unwrap_or("-"),
            f(c),
            g.n,
            g.n_upper_bound,
            g.n_lower_bound,
            value,
            f(g.eps_median_uj_m2),
            range,
            f(paper_eps),
            f(truth_eps)
        ));
    }
    t
}
