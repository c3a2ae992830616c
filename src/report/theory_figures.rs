//! The paper's Fig. 5 (b–d) from the analytical model, as PNG + SVG plots
//! and the CSV behind each: (b) energy vs amplitude for several β at one τ,
//! (c) β_c vs τ over 0.4–0.8, (d) the bifurcation diagram A_eq(β) and
//! E_eq(β) for τ = 0.60 and 0.65.

use super::plot::{write_figure, Figure, Panel, Series, SeriesKind};
use crate::error::Result;
use crate::io::atomic::write_text_atomic;
use crate::theory::{a_eq, a_eq_exact, beta_c, energy, Closure, Order4};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Multiples of β_c drawn in Fig. 5(b).
const FIG5B_BETAS: [f64; 5] = [0.0, 0.5, 1.0, 1.5, 2.0];
/// Reduced areas of the bifurcation diagram, as in the paper.
const FIG5D_TAUS: [f64; 2] = [0.60, 0.65];

/// Write fig5b, fig5c and fig5d (PNG, SVG, CSV) into `dir`; returns the files written.
pub fn write_theory_figures(dir: &Path, tau: f64) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (name, (fig, csv)) in [
        ("fig5b", fig5b(tau)?),
        ("fig5c", fig5c()),
        ("fig5d", fig5d()?),
    ] {
        let stem = dir.join(name);
        written.extend(write_figure(&fig, &stem)?);
        let csv_path = stem.with_extension("csv");
        write_text_atomic(&csv_path, &csv)?;
        written.push(csv_path);
    }
    Ok(written)
}

/// ΔE(A) = E(A) − E(0) for β in multiples of β_c; order 4 solid, exact dashed.
fn fig5b(tau: f64) -> Result<(Figure, String)> {
    let bc = beta_c(tau)?;
    let amps: Vec<f64> = (-90..=90).map(|i| 0.2 * i as f64 / 90.0).collect();
    let mut series = Vec::new();
    let mut csv =
        String::from("tau,beta_over_beta_c,beta,a,delta_energy_order4,delta_energy_exact\n");
    for (k, &f) in FIG5B_BETAS.iter().enumerate() {
        let beta = f * bc;
        let o = Order4::new(beta, tau);
        let e0_exact = energy(0.0, beta, tau, Closure::ExactSine)?;
        let mut order4 = Vec::new();
        let mut exact = Vec::new();
        for &a in &amps {
            let d4 = o.energy(a) - o.e0;
            let dx = energy(a.abs(), beta, tau, Closure::ExactSine)
                .map(|e| e - e0_exact)
                .unwrap_or(f64::NAN);
            order4.push((a, d4));
            exact.push((a, dx));
            let _ = writeln!(csv, "{tau},{f},{beta},{a},{d4},{dx}");
        }
        series.push(Series::line(format!("β = {f} β_c"), order4, k));
        series.push(Series::line("", exact, k).with_kind(SeriesKind::Dashed));
    }
    let panel = Panel {
        title: format!("Energy vs amplitude, τ = {tau} (solid: order 4, dashed: exact)"),
        x_label: "amplitude A".into(),
        y_label: "E* − E*(0)".into(),
        series,
        y_range: Some((-15.0, 25.0)),
        ..Default::default()
    };
    Ok((Figure::new(vec![panel]), csv))
}

/// β_c(τ) over 0.40–0.80; undefined (no buckling) from τ = 0.75 on.
fn fig5c() -> (Figure, String) {
    let mut csv = String::from("tau,beta_c\n");
    let mut pts = Vec::new();
    for i in 0..=400 {
        let tau = 0.40 + 0.40 * i as f64 / 400.0;
        match beta_c(tau) {
            Ok(b) => {
                let _ = writeln!(csv, "{tau},{b}");
                pts.push((tau, b));
            }
            Err(_) => {
                let _ = writeln!(csv, "{tau},");
            }
        }
    }
    let panel = Panel {
        title: "Buckling threshold (diverges at τ = 0.75: no buckling above)".into(),
        x_label: "reduced area τ".into(),
        y_label: "β_c = ε_c L²/κ".into(),
        series: vec![Series::line("β_c(τ)", pts, 0)],
        x_range: Some((0.40, 0.80)),
        y_range: Some((0.0, 30_000.0)),
    };
    (Figure::new(vec![panel]), csv)
}

/// A_eq(β) and E_eq(β) for τ = 0.60, 0.65: order 4 solid, exact model dashed.
fn fig5d() -> Result<(Figure, String)> {
    let mut csv = String::from("tau,beta,a_eq,a_eq_exact,e_eq,e_flat\n");
    let (mut amp, mut en) = (Vec::new(), Vec::new());
    for (k, &tau) in FIG5D_TAUS.iter().enumerate() {
        let bmax = 4.0 * beta_c(0.65)?;
        let (mut a4, mut ax, mut e4, mut ef) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for i in 0..=200 {
            let beta = bmax * i as f64 / 200.0;
            let a = a_eq(beta, tau)?;
            let x = a_eq_exact(beta, tau, Closure::ExactSine)?;
            let o = Order4::new(beta, tau);
            let (e, flat) = (o.energy(a), o.e0);
            let _ = writeln!(csv, "{tau},{beta},{a},{x},{e},{flat}");
            a4.push((beta, a));
            ax.push((beta, x));
            e4.push((beta, e));
            ef.push((beta, flat));
        }
        amp.push(Series::line(format!("τ = {tau}"), a4, k));
        amp.push(Series::line("", ax, k).with_kind(SeriesKind::Dashed));
        en.push(Series::line(format!("τ = {tau}, E_eq"), e4, k));
        en.push(Series::line("", ef, k).with_kind(SeriesKind::Dashed));
    }
    let panels = vec![
        Panel {
            title: "Bifurcation diagram (solid: order 4, dashed: exact)".into(),
            x_label: "β = ε_ad L²/κ".into(),
            y_label: "A_eq".into(),
            series: amp,
            ..Default::default()
        },
        Panel {
            title: "Equilibrium energy (dashed: flat branch)".into(),
            x_label: "β = ε_ad L²/κ".into(),
            y_label: "E*_eq".into(),
            series: en,
            ..Default::default()
        },
    ];
    Ok((Figure::new(panels), csv))
}
