//! Hysteresis of the flat → buckled transition from an up/down sweep
//! (paper, "Simulation and theory", which
//! claims a forward bifurcation).
//!
//! The up branch starts flat-ish (the paper's start) at the lowest ε_ad and
//! is continued upwards; the down branch starts S-shaped at the highest and
//! is continued downwards. On each branch the threshold is where the
//! interface stops being `flat` (the image pipeline's criterion, shared).
//! A forward (supercritical) bifurcation shows the same threshold on both
//! branches and equal energies; a backward (subcritical) one shows the down
//! branch still buckled below the up branch's threshold (a window where a
//! flat and a buckled state coexist), and which of the two is lower there
//! says where the true (global-minimum) transition lies. Cells of different
//! τ never have a flat contact (the stiffer cell indents the softer one at
//! any ε_ad > 0): the bifurcation is imperfect and reported as such.

use super::sweep::{Branch, SweepRow};
use serde::Serialize;

/// Which branch is lower in energy at one ε_ad.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Lower {
    /// The up branch.
    Up,
    /// The down branch.
    Down,
    /// Relative energy difference below 1e-6.
    Equal,
}

/// The kind of the flat → buckled transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Bifurcation {
    /// The same threshold on both branches (supercritical).
    Forward,
    /// The down branch stays buckled below the up branch's threshold (subcritical).
    Backward,
    /// Curved at the lowest ε_ad > 0 already: no flat state to lose.
    Imperfect,
    /// The sweep does not tell.
    Undetermined,
}

impl std::fmt::Display for Bifurcation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Bifurcation::Forward => "forward",
            Bifurcation::Backward => "backward",
            Bifurcation::Imperfect => "imperfect",
            Bifurcation::Undetermined => "undetermined",
        })
    }
}

/// One ε_ad where both branches have a state.
#[derive(Debug, Clone, Serialize)]
pub struct BranchPair {
    /// ε_ad (µJ/m²).
    pub(crate) eps_ad_uj_m2: f64,
    /// Energy of the up branch (J/m).
    pub(crate) energy_up_j_m: f64,
    /// Energy of the down branch (J/m).
    pub(crate) energy_down_j_m: f64,
    /// Amplitude on the up branch (µm).
    pub(crate) amplitude_up_um: f64,
    /// Amplitude on the down branch (µm).
    pub(crate) amplitude_down_um: f64,
    /// Which branch is lower.
    pub lower: Lower,
}

/// The hysteresis verdict of a sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Hysteresis {
    /// Lowest ε_ad buckled on the up branch (µJ/m²), if any.
    pub threshold_up_uj_m2: Option<f64>,
    /// Lowest ε_ad still buckled on the down branch (µJ/m²), if any.
    pub threshold_down_uj_m2: Option<f64>,
    /// Grid step near the thresholds (µJ/m²): their resolution.
    pub resolution_uj_m2: f64,
    /// Largest |E_up − E_down| / |E| over the pairs.
    pub max_relative_energy_difference: f64,
    /// The kind of transition (imperfect: the contact is curved already at
    /// the lowest ε_ad > 0, as for cells of different τ).
    pub bifurcation: Bifurcation,
    /// Every ε_ad with both branches.
    pub pairs: Vec<BranchPair>,
}

/// Analyse interface 0 of an up/down sweep's rows.
pub fn analyse(rows: &[SweepRow]) -> Hysteresis {
    let branch = |b: Branch| -> Vec<&SweepRow> {
        let mut v: Vec<&SweepRow> = rows
            .iter()
            // ε_ad = 0: no interaction, no contact to classify.
            .filter(|r| r.branch == b && r.interface == 0 && r.eps_ad_uj_m2 > 0.0)
            .collect();
        v.sort_by(|a, b| a.eps_ad_uj_m2.total_cmp(&b.eps_ad_uj_m2));
        v
    };
    let (up, down) = (branch(Branch::Up), branch(Branch::Down));
    // The down branch is followed from above: its threshold is the lowest ε
    // of the buckled run that reaches down from its top.
    let down_threshold = down
        .iter()
        .rev()
        .take_while(|r| !r.zone.flat)
        .last()
        .map(|r| r.eps_ad_uj_m2);
    let up_threshold = up.iter().find(|r| !r.zone.flat).map(|r| r.eps_ad_uj_m2);
    let steps: Vec<f64> = up
        .windows(2)
        .map(|w| w[1].eps_ad_uj_m2 - w[0].eps_ad_uj_m2)
        .collect();
    let resolution = steps.iter().copied().fold(0.0, f64::max);
    let pairs: Vec<BranchPair> = up
        .iter()
        .filter_map(|u| {
            let d = down
                .iter()
                .find(|d| (d.eps_ad_uj_m2 - u.eps_ad_uj_m2).abs() < 1e-9)?;
            let rel = (u.energy_j_m - d.energy_j_m) / u.energy_j_m.abs().max(1e-300);
            let lower = if rel.abs() < 1e-6 {
                Lower::Equal
            } else if u.energy_j_m < d.energy_j_m {
                Lower::Up
            } else {
                Lower::Down
            };
            Some(BranchPair {
                eps_ad_uj_m2: u.eps_ad_uj_m2,
                energy_up_j_m: u.energy_j_m,
                energy_down_j_m: d.energy_j_m,
                amplitude_up_um: u.zone.amplitude_um,
                amplitude_down_um: d.zone.amplitude_um,
                lower,
            })
        })
        .collect();
    let curved_from_start = up.first().is_some_and(|r| !r.zone.flat);
    let bifurcation = match (up_threshold, down_threshold) {
        _ if curved_from_start => Bifurcation::Imperfect,
        (Some(u), Some(d)) if d < u - 0.5 * resolution => Bifurcation::Backward,
        (Some(u), Some(d)) if (u - d).abs() <= 0.5 * resolution => Bifurcation::Forward,
        _ => Bifurcation::Undetermined,
    };
    let max_rel = pairs
        .iter()
        .map(|p| ((p.energy_up_j_m - p.energy_down_j_m) / p.energy_up_j_m.abs().max(1e-300)).abs())
        .fold(0.0, f64::max);
    Hysteresis {
        max_relative_energy_difference: max_rel,
        threshold_up_uj_m2: up_threshold,
        threshold_down_uj_m2: down_threshold,
        resolution_uj_m2: resolution,
        bifurcation,
        pairs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::ContactZone;

    fn row(branch: Branch, eps: f64, flat: bool, e: f64) -> SweepRow {
        let mut zone = ContactZone::from_amplitude(if flat { 0.0 } else { 0.8 });
        zone.flat = flat;
        SweepRow {
            tau1: 0.65,
            tau2: 0.65,
            kappa_scale: 1.0,
            eps_ad_uj_m2: eps,
            branch,
            interface: 0,
            energy_j_m: e,
            adhesion_energy_j_m: 0.0,
            zone,
            gap_um: 0.0,
            converged: true,
            n: 128,
        }
    }

    #[test]
    fn coinciding_thresholds_are_forward_and_a_window_is_backward() {
        let eps = [1.0, 1.5, 2.0, 2.5];
        let mut rows = Vec::new();
        for &e in &eps {
            rows.push(row(Branch::Up, e, e < 2.0, -e));
            rows.push(row(Branch::Down, e, e < 2.0, -e));
        }
        let h = analyse(&rows);
        assert_eq!(h.bifurcation, Bifurcation::Forward);
        assert_eq!(h.threshold_up_uj_m2, Some(2.0));
        assert_eq!(h.threshold_down_uj_m2, Some(2.0));
        assert!(h.pairs.iter().all(|p| p.lower == Lower::Equal));
        // Down branch stays buckled (and lower) down to 1.0: a window.
        let mut rows = Vec::new();
        for &e in &eps {
            rows.push(row(Branch::Up, e, e < 2.0, -e));
            rows.push(row(
                Branch::Down,
                e,
                false,
                -e - if e < 2.0 { 0.1 } else { 0.0 },
            ));
        }
        let h = analyse(&rows);
        assert_eq!(h.bifurcation, Bifurcation::Backward);
        assert_eq!(h.threshold_down_uj_m2, Some(1.0));
        assert_eq!(h.pairs[0].lower, Lower::Down);
    }
}
