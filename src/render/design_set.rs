//! A seeded concentration series of doublet images with a design CSV — the
//! input of the end-to-end job (`rouleau run`): for each concentration, ε_ad
//! from an agent mapping (the paper's dextran-70 heuristic by default), a τ
//! drawn per doublet from a range (cell-to-cell dispersity), and the contact
//! zone the forward model predicts for that (ε_ad, τ), rendered as a
//! confocal section with noise.
//!
//! Two forward models ([`ForwardModel`]):
//! - `simulator` (default): the doublet is relaxed by the simulator's fast
//!   path (`sim::aggregate`, N = 128, the paper's start) at that ε_ad with τ
//!   drawn per *cell* (so pairs are mostly asymmetric, as in a sample), and
//!   its final contours are rendered as they are; the truth amplitude is the
//!   simulated interface's, measured by the shared contact-zone fit;
//! - `theory`: the analytical buckling model, a symmetric doublet whose
//!   contact is one sine period (a sigmoid) of physical amplitude A_eq·L1·L,
//!   flat below ε_c(τ).
//!
//! `truth.csv` records which model made each image (`forward_model`).

use super::camera::{Camera, Placement};
use super::compose::{ExactAggregate, PlacedAggregate, RenderJob, StackSpec};
use super::optics::Optics;
use super::set::write_item;
use super::set::SetItem;
use super::shapes::{AggregateSpec, CellSpec, InterfaceClass, InterfaceSpec};
use crate::error::{Error, Result};
use crate::inverse::{AmplitudeCurve, TheoryCurve};
use crate::io::atomic::write_text_atomic;
use crate::io::tiff_write::{ResUnit, TiffCompression};
use crate::measure::contour_contacts::ContactSettings;
use crate::model::{AgentMapping, RbcModel};
use crate::sim::aggregate::{relax_aggregate, AggregateParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;

/// Settings of a concentration series.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSetSettings {
    /// Concentrations (mg/ml).
    pub concentrations_mg_ml: Vec<f64>,
    /// Doublets per concentration.
    pub per_group: usize,
    /// Range τ is drawn from: per cell (simulator) or per doublet (theory,
    /// whose model is symmetric).
    pub tau_range: (f64, f64),
    /// The forward model.
    pub forward: ForwardModel,
    /// The agent mapping and the variant used.
    pub mapping: AgentMapping,
    /// Variant name of the mapping.
    pub variant: String,
    /// Cell parameters (κ_B, R0).
    pub model: RbcModel,
    /// Seed of every draw.
    pub seed: u64,
    /// Image side (pixels).
    pub size_px: usize,
}

impl Default for DesignSetSettings {
    fn default() -> Self {
        DesignSetSettings {
            concentrations_mg_ml: vec![10.0, 30.0, 60.0, 90.0, 110.0],
            per_group: 8,
            tau_range: (0.60, 0.65),
            mapping: AgentMapping::dextran70(),
            variant: "text".into(),
            model: RbcModel::default(),
            seed: 7,
            size_px: 128,
            forward: ForwardModel::Simulator,
        }
    }
}

/// What makes the contact zone of a planned doublet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForwardModel {
    /// The simulator's relaxed doublet (fast path, N = 128).
    Simulator,
    /// The analytical model's sigmoid of amplitude A_eq·L1·L.
    Theory,
}

impl ForwardModel {
    /// Name written to `truth.csv`.
    pub(crate) fn name(&self) -> &'static str {
        match self {
            ForwardModel::Simulator => "simulator",
            ForwardModel::Theory => "analytical model",
        }
    }
}

/// One planned doublet.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignItem {
    /// File name.
    pub(crate) file: String,
    /// Concentration (mg/ml).
    pub(crate) concentration_mg_ml: f64,
    /// ε_ad from the mapping (µJ/m²).
    pub(crate) eps_ad_uj_m2: f64,
    /// τ of the first cell.
    pub(crate) tau: f64,
    /// τ of the second cell.
    pub(crate) tau2: f64,
    /// The forward model's amplitude (µm; 0 = flat).
    pub(crate) amplitude_um: f64,
    /// The image to render.
    pub(crate) item: SetItem,
}

/// Plan the series (cheap; no rendering).
pub(crate) fn plan_design_set(s: &DesignSetSettings) -> Result<Vec<DesignItem>> {
    if s.per_group == 0 || s.concentrations_mg_ml.is_empty() {
        return Err(Error::invalid(
            "per_group",
            s.per_group,
            "need at least one doublet and one concentration",
        ));
    }
    crate::model::check_tau("tau range", s.tau_range.0)?;
    crate::model::check_tau("tau range", s.tau_range.1)?;
    let mut plan = Vec::new();
    for (g, &c) in s.concentrations_mg_ml.iter().enumerate() {
        let eps = s.mapping.eps_ad_uj_m2(&s.variant, c)?;
        for j in 0..s.per_group {
            plan.push((g * s.per_group + j, j, c, eps));
        }
    }
    // Each doublet has its own random stream: the result does not depend on
    // the order (or thread) it is planned in.
    plan.par_iter()
        .map(|&(k, j, c, eps)| {
            let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
            rng.set_stream(k as u64);
            let mut tau = || s.tau_range.0 + (s.tau_range.1 - s.tau_range.0) * rng.random::<f64>();
            let (t1, t2) = match s.forward {
                ForwardModel::Theory => {
                    let t = tau();
                    (t, t)
                }
                ForwardModel::Simulator => (tau(), tau()),
            };
            let (aggregate, amplitude_um) = forward_doublet(s, t1, t2, eps, &mut rng)?;
            let file = format!("dex_{:03}mg_{j:02}.tif", c.round() as i64);
            let item = plan_image(&file, aggregate, s.size_px, k as u64, &mut rng)?;
            Ok(DesignItem {
                file,
                concentration_mg_ml: c,
                eps_ad_uj_m2: eps,
                tau: t1,
                tau2: t2,
                amplitude_um,
                item,
            })
        })
        .collect()
}

/// The doublet the forward model predicts, and its contact amplitude (µm).
fn forward_doublet(
    s: &DesignSetSettings,
    tau1: f64,
    tau2: f64,
    eps: f64,
    rng: &mut ChaCha8Rng,
) -> Result<(ExactAggregate, f64)> {
    match s.forward {
        ForwardModel::Theory => {
            let curve = TheoryCurve {
                tau: tau1,
                kappa_j: s.model.cell.kappa_j,
                perimeter_um: crate::theory::units::perimeter_from_r0(s.model.cell.r0_um, tau1)?,
                eps_grid: vec![],
            };
            let amplitude_um = curve.amplitude(eps)?;
            let cell = |rng: &mut ChaCha8Rng| CellSpec {
                diameter_um: uniform(rng, 7.4, 8.4),
                thickness_um: uniform(rng, 2.0, 2.4),
                dimple_um: 0.0,
            };
            let spec = AggregateSpec {
                cells: vec![cell(rng), cell(rng)],
                interfaces: vec![InterfaceSpec {
                    class: if amplitude_um > 0.0 {
                        InterfaceClass::Sigmoid
                    } else {
                        InterfaceClass::Flat
                    },
                    amplitude_um,
                    sign: if rng.random::<bool>() { 1.0 } else { -1.0 },
                }],
            };
            Ok((ExactAggregate::parametric(&spec)?, amplitude_um))
        }
        ForwardModel::Simulator => {
            let p = AggregateParams {
                tau: vec![tau1, tau2],
                eps_ad_uj_m2: eps,
                ..AggregateParams::default()
            };
            let r = relax_aggregate(&s.model, &p)?;
            if !r.converged {
                return Err(Error::Simulation {
                    step: r.iterations,
                    cell: None,
                    message: format!(
                        "doublet tau {tau1:.4}/{tau2:.4} at eps_ad {eps} uJ/m2: {}",
                        r.stop_reason
                    ),
                });
            }
            let amplitude_um = r.interfaces.first().map_or(0.0, |f| f.zone.amplitude_um);
            let contours = crate::sim::simulate::contours(&r.curves);
            let agg = ExactAggregate::from_contours(&contours, &ContactSettings::default())?;
            Ok((agg, amplitude_um))
        }
    }
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// One doublet, centred and rotated at random, at the paper's 4 px/µm.
fn plan_image(
    file: &str,
    aggregate: ExactAggregate,
    size_px: usize,
    seed: u64,
    rng: &mut ChaCha8Rng,
) -> Result<SetItem> {
    let pixel_um = 0.25;
    let photons = uniform(rng, 30.0, 80.0);
    let background = uniform(rng, 2.0, 6.0);
    let camera = Camera {
        width_px: size_px,
        height_px: size_px,
        pixel_um,
        bits: 16,
        background_photons: background,
        gradient: [uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2)],
        gain_adu_per_photon: 3000.0 / (2.0 * photons + background),
        offset_adu: 100.0,
        read_noise_adu: uniform(rng, 5.0, 20.0),
        noise: true,
    };
    let optics = Optics {
        psf_sigma_um: uniform(rng, 0.18, 0.25),
        line_width_um: 0.08,
        axial_scale_um: 0.6,
        membrane_photons: photons,
    };
    let field = camera.field_um();
    let placement = Placement {
        rotation_deg: uniform(rng, 0.0, 360.0),
        centre_um: [
            0.5 * field[0] + uniform(rng, -1.0, 1.0),
            0.5 * field[1] + uniform(rng, -1.0, 1.0),
        ],
    };
    let job = RenderJob {
        aggregates: vec![PlacedAggregate {
            aggregate,
            placement,
        }],
        lone_cells: vec![],
        debris: vec![],
        optics,
        camera,
        stack: StackSpec::default(),
        seed,
        compression: "deflate".into(),
        resolution_unit: "cm".into(),
    };
    Ok(SetItem {
        file: file.to_string(),
        job,
        compression: TiffCompression::Deflate,
        resolution_unit: ResUnit::Centimeter,
    })
}

/// Render the series into `dir`: images, JSON sidecars, `design.csv`
/// (file, agent, concentration_mg_ml, cell_state) and `truth.csv` (file,
/// concentration_mg_ml, eps_ad_uj_m2, tau, amplitude_um, forward_model).
pub fn write_design_set(dir: &Path, s: &DesignSetSettings) -> Result<Vec<DesignItem>> {
    let items = plan_design_set(s)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    items
        .par_iter()
        .map(|d| write_item(dir, &d.item).map(|_| ()))
        .collect::<Result<Vec<()>>>()?;
    let mut design = String::from("file,agent,concentration_mg_ml,cell_state\n");
    let mut truth =
        String::from("file,concentration_mg_ml,eps_ad_uj_m2,tau,amplitude_um,forward_model,tau2\n");
    for d in &items {
        design.push_str(&format!(
            "{},{},{},discocyte\n",
            d.file, s.mapping.agent, d.concentration_mg_ml
        ));
        truth.push_str(&format!(
            "{},{},{:.6},{:.6},{:.6},{} ({} variant of {}),{:.6}\n",
            d.file,
            d.concentration_mg_ml,
            d.eps_ad_uj_m2,
            d.tau,
            d.amplitude_um,
            s.forward.name(),
            s.variant,
            s.mapping.agent,
            d.tau2
        ));
    }
    write_text_atomic(&dir.join("design.csv"), &design)?;
    write_text_atomic(&dir.join("truth.csv"), &truth)?;
    Ok(items)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_follows_the_mapping_and_is_seeded() {
        let s = DesignSetSettings {
            per_group: 3,
            forward: ForwardModel::Theory,
            ..Default::default()
        };
        let a = plan_design_set(&s).unwrap();
        assert_eq!(a.len(), 15);
        assert_eq!(a, plan_design_set(&s).unwrap());
        for d in &a {
            assert!(
                (d.eps_ad_uj_m2
                    - s.mapping
                        .eps_ad_uj_m2("text", d.concentration_mg_ml)
                        .unwrap())
                .abs()
                    < 1e-12
            );
            assert!(d.tau >= 0.60 && d.tau <= 0.65);
        }
        // 10 mg/ml: ε = 1.15 µJ/m² < ε_c for every τ in range: flat. 60 mg/ml: 6.9, buckled.
        assert!(a
            .iter()
            .filter(|d| d.concentration_mg_ml == 10.0)
            .all(|d| d.amplitude_um == 0.0));
        assert!(a
            .iter()
            .filter(|d| d.concentration_mg_ml == 60.0)
            .all(|d| d.amplitude_um > 0.3));
    }
}
