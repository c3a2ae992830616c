//! The report's main table: per agent and concentration the estimate of
//! ε_ad, its interval and what kind of statement it is (a value, or only a
//! lower or upper bound), and the counts behind it.
//!
//! Today's estimate is the inversion's group mean with the 95% bootstrap
//! interval of the mean ([`crate::inverse::groups`]); a group without
//! values states the mean of its bounds. [`group_estimate`] is the one place
//! that reads a group's statistics. The posterior inversion (the default)
//! has its own table, [`posterior_groups_table_html`]: kind, median, mean
//! and the 68% / 95% credible intervals, an open end shown as such.

use super::escape;
use crate::inverse::bayes::GroupPosterior;
use crate::inverse::posterior::interval_text;
use crate::inverse::GroupSummary;

/// What a group's estimate says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum EstimateKind {
    /// ε_ad has a value within the interval.
    Value,
    /// Only ε_ad ≥ the estimate is known.
    LowerBound,
    /// Only ε_ad ≤ the estimate is known (flat contacts).
    UpperBound,
    /// Nothing could be inverted.
    None,
}

impl EstimateKind {
    /// Name in the table (the inversion tables' words).
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            EstimateKind::Value => "value",
            EstimateKind::LowerBound => "lower_bound",
            EstimateKind::UpperBound => "upper_bound",
            EstimateKind::None => "none",
        }
    }
}

/// A group's estimate as the table shows it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct GroupEstimate {
    /// The kind of statement.
    pub(crate) kind: EstimateKind,
    /// The estimate or the bound (µJ/m²).
    pub(crate) eps_uj_m2: Option<f64>,
    /// Its interval (µJ/m²), when it has one.
    pub(crate) interval_uj_m2: Option<(f64, f64)>,
    /// What the interval is.
    pub(crate) interval_name: &'static str,
}

/// The estimate of one group of the inversion.
pub(crate) fn group_estimate(g: &GroupSummary) -> GroupEstimate {
    let interval = g.eps_ci_low_uj_m2.zip(g.eps_ci_high_uj_m2);
    let (kind, eps) = match (
        g.eps_ad_uj_m2,
        g.lower_bound_mean_uj_m2,
        g.upper_bound_mean_uj_m2,
    ) {
        (Some(m), _, _) => (EstimateKind::Value, Some(m)),
        (None, Some(l), _) => (EstimateKind::LowerBound, Some(l)),
        (None, None, Some(u)) => (EstimateKind::UpperBound, Some(u)),
        (None, None, None) => (EstimateKind::None, None),
    };
    GroupEstimate {
        kind,
        eps_uj_m2: eps,
        interval_uj_m2: interval.filter(|_| kind == EstimateKind::Value),
        interval_name: "95% bootstrap interval of the mean",
    }
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.filter(|x| x.is_finite())
        .map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "–".into())
}

/// A `<td>` with a sort key.
pub(crate) fn td_num(v: Option<f64>, digits: usize) -> String {
    let key = v
        .filter(|x| x.is_finite())
        .map_or(String::new(), |x| x.to_string());
    format!("<td class=\"n\" data-v=\"{key}\">{}</td>", num(v, digits))
}

/// The truth at concentration `c` of a rendered set, when known.
fn truth_at(truth: &[(f64, f64)], c: Option<f64>) -> Option<f64> {
    c.and_then(|c| truth.iter().find(|p| p.0 == c).map(|p| p.1))
}

/// The per-group table of an inversion, with the truth of a rendered set
/// (ε_ad per concentration) when known.
pub(crate) fn groups_table_html(groups: &[GroupSummary], truth: &[(f64, f64)]) -> String {
    let mut h = String::from(
        "<table id=\"groups\" class=\"sortable\"><thead><tr>\
         <th>agent</th><th data-type=\"n\">c (mg/ml)</th>\
         <th data-type=\"n\">ε<sub>ad</sub> (µJ/m²)</th><th>interval</th><th>kind</th>\
         <th data-type=\"n\">median</th><th data-type=\"n\">cells used</th>\
         <th data-type=\"n\">flat (≤)</th><th data-type=\"n\">bounds (≥)</th>\
         <th data-type=\"n\">failed</th>",
    );
    let with_truth = !truth.is_empty();
    if with_truth {
        h.push_str("<th data-type=\"n\">truth</th>");
    }
    h.push_str("</tr></thead><tbody>\n");
    for g in groups {
        let e = group_estimate(g);
        let interval = e
            .interval_uj_m2
            .map(|(lo, hi)| format!("{lo:.2} – {hi:.2}"))
            .unwrap_or_else(|| "–".into());
        let c = g.concentration_mg_ml;
        h.push_str(&format!(
            "<tr class=\"kind-{kind}\"><td>{agent}</td>{c}{eps}<td title=\"{iname}\">{interval}</td>\
             <td>{kind}</td>{median}<td class=\"n\">{n}</td><td class=\"n\">{ub}</td>\
             <td class=\"n\">{lb}</td><td class=\"n\">{err}</td>",
            kind = e.kind.as_str(),
            agent = escape(g.agent.as_deref().unwrap_or("–")),
            c = td_num(c, 1),
            eps = td_num(e.eps_uj_m2, 2),
            iname = e.interval_name,
            median = td_num(g.eps_median_uj_m2, 2),
            n = g.n,
            ub = g.n_upper_bound,
            lb = g.n_lower_bound,
            err = g.n_error,
        ));
        if with_truth {
            h.push_str(&td_num(truth_at(truth, c), 2));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
    h
}

/// The per-group table of the posterior inversion, with the truth of a
/// rendered set when known.
pub(crate) fn posterior_groups_table_html(
    groups: &[GroupPosterior],
    truth: &[(f64, f64)],
) -> String {
    let mut h = String::from(
        "<table id=\"groups\" class=\"sortable\"><thead><tr>\
         <th>agent</th><th data-type=\"n\">c (mg/ml)</th><th>kind</th>\
         <th data-type=\"n\">median (µJ/m²)</th><th data-type=\"n\">mean (µJ/m²)</th>\
         <th>68% interval</th><th>95% interval</th><th data-type=\"n\">cells</th>",
    );
    let with_truth = !truth.is_empty();
    if with_truth {
        h.push_str("<th data-type=\"n\">truth</th>");
    }
    h.push_str("</tr></thead><tbody>\n");
    for g in groups {
        let s = &g.summary;
        let c = g.group.concentration_mg_ml;
        let kind = s.kind.as_str();
        h.push_str(&format!(
            "<tr class=\"kind-{kind}\"><td>{agent}</td>{c}<td>{kind}</td>{median}{mean}\
             <td>{ci68}</td><td>{ci95}</td><td class=\"n\">{n}</td>",
            agent = escape(
                g.group
                    .agent
                    .as_deref()
                    .or(g.group.label.as_deref())
                    .unwrap_or("–")
            ),
            c = td_num(c, 1),
            median = td_num(s.median, 2),
            mean = td_num(s.mean, 2),
            ci68 = interval_text(s.ci68.0, s.ci68.1),
            ci95 = interval_text(s.ci95.0, s.ci95.1),
            n = g.n_cells,
        ));
        if with_truth {
            h.push_str(&td_num(truth_at(truth, c), 2));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
    h
}
