//! Seeded sets of top-view fields with truth, and the concentration series
//! shipped as `fixtures/mai/`.
//!
//! `rouleau render --mai-set DIR --count N --seed S`: N fields, field k
//! drawn from stream k of `ChaCha8Rng::seed_from_u64(S)` (independent of
//! N and of the thread count): target density 0.6–2.9 × 10⁴ cells/mm²
//! (above 2.2 × 10⁴ with [`FieldSpec::dense`]: only smaller, often tilted
//! cells and rouleaux on their side fit such densities),
//! target aggregated fraction 0.05–0.9, rouleau share 0–0.6, near-miss
//! share 0.1–0.4; PSF σ 0.18–0.30 µm, membrane photons log-uniform 15–120
//! over a background of 1–8 photons with a gradient, read noise, 8 or 16
//! bit; pixel 0.200–0.300 µm in 0.005 µm steps unless fixed (the field is
//! `size` pixels across); TIFF uncompressed, LZW or Deflate, resolution in
//! px/cm, px/inch or ImageJ px/µm.
//!
//! `rouleau render --mai-series DIR --seed S`: the design series at the
//! paper's 4 px/µm, 576 × 576 px (144 µm), `per_group` fields per agent
//! and concentration (by default dextran 10, 50 and 120 mg/ml and
//! fibrinogen 2 and 12 mg/ml, a minimal bell and a rise). The targets follow the paper's observations: for
//! dextran a bell, f(c) = 0.06 + 0.70 exp(−((c − 50)/28)²) (maximum near
//! 50 mg/ml, almost none at 120), more rouleaux (share 0.5); for
//! fibrinogen a monotonous rise, f(c) = 0.06 + 0.75 c/(c + 5) mg/ml, with
//! larger, more interconnected clusters (rouleau share 0.15); densities
//! fall with viscosity (slower sedimentation), 2.4 × 10⁴ (1 − 0.003 c)
//! cells/mm² for dextran and 2.4 × 10⁴ (1 − 0.015 c) for fibrinogen. The
//! MAI the truth measures differs from the target: near misses below the
//! optical resolution count as contacts, and the packing drops what finds
//! no room.
//!
//! Each field: the image, its JSON sidecar ([`TopViewTruth`]), and rows in
//! `truth.csv` (per image) and `truth_cells.csv` (per cell).

use super::draw::TopViewJob;
use super::field::{generate_field, FieldSpec};
use super::truth::{measure, CellTruth, ContactTruth};
use crate::error::{Error, Result};
use crate::io::atomic::{write_atomic, write_text_atomic};
use crate::io::csv_text::csv_text;
use crate::io::tiff_write::{write_image, Pages, ResUnit, TiffCompression, TiffMeta};
use crate::render::camera::Camera;
use crate::render::optics::{Blob, Optics};
use crate::topview::criterion::ContactCriterion;
use crate::topview::mai::{MaiSummary, MAI_COLUMNS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The guard band of the border rule used by the truth (µm; `rouleau mai`'s default).
pub const GUARD_UM: f64 = 4.0;

/// One planned field (cheap; the cells are generated when it is built).
#[derive(Debug, Clone, PartialEq)]
pub struct TopViewPlan {
    /// File name.
    pub file: String,
    /// What the field is made of.
    pub field: FieldSpec,
    /// Optics.
    pub optics: Optics,
    /// Detector.
    pub camera: Camera,
    /// Seed of the cells' generation.
    pub scene_seed: u64,
    /// Seed of the noise.
    pub noise_seed: u64,
    /// Debris blobs.
    pub debris: usize,
    /// TIFF compression.
    pub compression: TiffCompression,
    /// Unit of the resolution tags.
    pub resolution_unit: ResUnit,
    /// Design columns (agent, concentration), for a series.
    pub design: Option<(String, f64)>,
}

/// The sidecar of one top-view image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopViewTruth {
    /// Image file name.
    pub(crate) file: String,
    /// Generator and version.
    pub(crate) generator: String,
    /// Seed of the cells.
    pub(crate) scene_seed: u64,
    /// Seed of the noise.
    pub(crate) noise_seed: u64,
    /// Width (pixels).
    pub(crate) width_px: usize,
    /// Height (pixels).
    pub(crate) height_px: usize,
    /// Pixel size (µm).
    pub(crate) pixel_um: f64,
    /// Bits per sample.
    pub(crate) bits: u8,
    /// TIFF compression.
    pub(crate) compression: TiffCompression,
    /// Unit of the resolution tags.
    pub(crate) resolution_unit: ResUnit,
    /// Detector.
    pub(crate) camera: Camera,
    /// Optics.
    pub(crate) optics: Optics,
    /// What the field was generated from.
    pub(crate) field: FieldSpec,
    /// The contact criterion the truth applies.
    pub(crate) criterion: ContactCriterion,
    /// Guard band of the border rule (µm).
    pub(crate) guard_um: f64,
    /// Objects the packing dropped.
    pub(crate) dropped_objects: usize,
    /// Agent of a series field.
    pub(crate) agent: Option<String>,
    /// Concentration of a series field (mg/ml).
    pub(crate) concentration_mg_ml: Option<f64>,
    /// Per-image summary.
    pub summary: MaiSummary,
    /// Cells whose outline reaches into the image.
    pub(crate) cells: Vec<CellTruth>,
    /// Pairs among them that are one line somewhere or were placed on
    /// purpose, with their one-line lengths.
    pub(crate) contacts: Vec<ContactTruth>,
}

impl TopViewPlan {
    /// Generate the cells and debris: the job to render.
    pub fn build(&self) -> Result<TopViewJob> {
        self.optics.validate()?;
        self.camera.validate()?;
        let field_um = self.camera.field_um();
        let mut rng = ChaCha8Rng::seed_from_u64(self.scene_seed);
        let scene = generate_field(&self.field, field_um, &mut rng)?;
        let debris = (0..self.debris)
            .map(|_| Blob {
                centre_um: [
                    rng.random::<f64>() * field_um[0],
                    rng.random::<f64>() * field_um[1],
                ],
                radius_um: 0.3 + 0.5 * rng.random::<f64>(),
                photons: (1.0 + 2.0 * rng.random::<f64>()) * self.optics.membrane_photons,
            })
            .collect();
        Ok(TopViewJob {
            scene,
            debris,
            optics: self.optics,
            camera: self.camera,
            seed: self.noise_seed,
        })
    }

    /// The truth of a built job.
    pub(crate) fn truth(&self, job: &TopViewJob) -> TopViewTruth {
        let criterion = ContactCriterion::default();
        let m = measure(&job.scene, &job.optics, &job.camera, &criterion, GUARD_UM);
        let [w, h] = self.camera.field_um();
        let p = self.camera.pixel_um;
        let visible: Vec<bool> = job
            .scene
            .cells
            .iter()
            .map(|c| {
                let b = super::geometry::bbox(&c.outline_um);
                b[2] >= -0.5 * p && b[0] <= w - 0.5 * p && b[3] >= -0.5 * p && b[1] <= h - 0.5 * p
            })
            .collect();
        TopViewTruth {
            file: self.file.clone(),
            generator: format!("rouleau render {}", env!("CARGO_PKG_VERSION")),
            scene_seed: self.scene_seed,
            noise_seed: self.noise_seed,
            width_px: self.camera.width_px,
            height_px: self.camera.height_px,
            pixel_um: p,
            bits: self.camera.bits,
            compression: self.compression,
            resolution_unit: self.resolution_unit,
            camera: self.camera,
            optics: self.optics,
            field: self.field,
            criterion,
            guard_um: GUARD_UM,
            dropped_objects: job.scene.dropped_objects,
            agent: self.design.as_ref().map(|d| d.0.clone()),
            concentration_mg_ml: self.design.as_ref().map(|d| d.1),
            summary: m.summary,
            cells: m
                .cells
                .into_iter()
                .filter(|c| visible[c.record.cell - 1])
                .collect(),
            // Pairs whose membranes are one line somewhere, or that were placed on purpose.
            contacts: m
                .contacts
                .into_iter()
                .filter(|c| visible[c.record.cells[0] - 1] || visible[c.record.cells[1] - 1])
                .filter(|c| c.record.one_line_um > 0.0 || c.intent.is_some())
                .collect(),
        }
    }
}

/// Settings of `--mai-set`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaiSetSettings {
    /// Number of fields.
    pub count: usize,
    /// Seed of every draw.
    pub seed: u64,
    /// Field width and height (pixels).
    pub size_px: usize,
    /// Fixed pixel size (µm); drawn per field when `None`.
    pub pixel_um: Option<f64>,
}

impl Default for MaiSetSettings {
    fn default() -> Self {
        MaiSetSettings {
            count: 20,
            seed: 1,
            size_px: 576,
            pixel_um: None,
        }
    }
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Optics and camera of a field: PSF σ, photons (log-uniform), background,
/// bits and read noise drawn from `rng` in the given ranges.
fn imaging(
    rng: &mut ChaCha8Rng,
    size_px: usize,
    pixel_um: f64,
    psf_um: [f64; 2],
    photons: [f64; 2],
) -> (Optics, Camera) {
    let photons = uniform(rng, photons[0].ln(), photons[1].ln()).exp();
    let background = uniform(rng, 1.0, 8.0);
    let bits = if rng.random::<bool>() { 8 } else { 16 };
    // A shared line of two bright cells maps to ≈ 200 (8 bit) or 3500 (16 bit) ADU.
    let peak = 2.6 * photons + background;
    let camera = Camera {
        width_px: size_px,
        height_px: size_px,
        pixel_um,
        bits,
        background_photons: background,
        gradient: [uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2)],
        gain_adu_per_photon: if bits == 8 { 200.0 } else { 3500.0 } / peak,
        offset_adu: if bits == 8 { 4.0 } else { 100.0 },
        read_noise_adu: if bits == 8 {
            uniform(rng, 0.5, 2.5)
        } else {
            uniform(rng, 5.0, 30.0)
        },
        noise: true,
    };
    let optics = Optics {
        psf_sigma_um: uniform(rng, psf_um[0], psf_um[1]),
        line_width_um: 0.08,
        axial_scale_um: 0.6,
        membrane_photons: photons,
    };
    (optics, camera)
}

/// Plan the fields of `--mai-set` (cheap; no cells generated).
pub fn plan_mai_set(s: &MaiSetSettings) -> Result<Vec<TopViewPlan>> {
    if !(1..=10_000).contains(&s.count) {
        return Err(Error::invalid("--count", s.count, "must be 1..=10000"));
    }
    if !(64..=4096).contains(&s.size_px) {
        return Err(Error::invalid(
            "--size",
            s.size_px,
            "must be 64..=4096 pixels",
        ));
    }
    if let Some(p) = s.pixel_um {
        if !(p.is_finite() && (0.05..=1.0).contains(&p)) {
            return Err(Error::invalid("--pixel-um", p, "must be in [0.05, 1] µm"));
        }
    }
    Ok((0..s.count)
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
            rng.set_stream(k as u64);
            let field = FieldSpec {
                density_per_mm2: uniform(&mut rng, 0.6e4, 2.9e4),
                aggregated_fraction: uniform(&mut rng, 0.05, 0.9),
                rouleau_share: uniform(&mut rng, 0.0, 0.6),
                near_miss_fraction: uniform(&mut rng, 0.1, 0.4),
                ..FieldSpec::default()
            };
            // Only smaller, more often tilted cells and rouleaux on their
            // side fit the paper's densities.
            let field = if field.density_per_mm2 > 2.2e4 {
                field.dense()
            } else {
                field
            };
            let pixel_um = s
                .pixel_um
                .unwrap_or_else(|| (200.0 + 5.0 * rng.random_range(0..=20u32) as f64) / 1000.0);
            let (optics, camera) =
                imaging(&mut rng, s.size_px, pixel_um, [0.18, 0.30], [15.0, 120.0]);
            let (compression, resolution_unit) = crate::render::set::random_format(&mut rng);
            TopViewPlan {
                file: format!("field_{k:03}.tif"),
                field,
                optics,
                camera,
                scene_seed: rng.random(),
                noise_seed: rng.random(),
                debris: rng.random_range(0..=3usize),
                compression,
                resolution_unit,
                design: None,
            }
        })
        .collect())
}

/// Settings of `--mai-series`.
#[derive(Debug, Clone, PartialEq)]
pub struct MaiSeriesSettings {
    /// Dextran concentrations (mg/ml).
    pub dextran_mg_ml: Vec<f64>,
    /// Fibrinogen concentrations (mg/ml).
    pub fibrinogen_mg_ml: Vec<f64>,
    /// Fields per agent and concentration.
    pub per_group: usize,
    /// Seed of every draw.
    pub seed: u64,
    /// Field width and height (pixels, at 0.25 µm).
    pub size_px: usize,
}

impl Default for MaiSeriesSettings {
    fn default() -> Self {
        MaiSeriesSettings {
            dextran_mg_ml: vec![10.0, 50.0, 120.0],
            fibrinogen_mg_ml: vec![2.0, 12.0],
            per_group: 2,
            seed: 21,
            size_px: 576,
        }
    }
}

/// The series' target aggregated fraction for an agent at `c` mg/ml.
pub(crate) fn series_target_fraction(agent: &str, c: f64) -> f64 {
    if agent == "fibrinogen" {
        0.06 + 0.75 * c / (c + 5.0)
    } else {
        0.06 + 0.70 * (-((c - 50.0) / 28.0).powi(2)).exp()
    }
}

/// Plan the series (cheap; no cells generated).
pub fn plan_mai_series(s: &MaiSeriesSettings) -> Result<Vec<TopViewPlan>> {
    if s.per_group == 0 || (s.dextran_mg_ml.is_empty() && s.fibrinogen_mg_ml.is_empty()) {
        return Err(Error::invalid(
            "--per-group",
            s.per_group,
            "need at least one field and one concentration",
        ));
    }
    let mut groups = Vec::new();
    for &c in &s.dextran_mg_ml {
        groups.push(("dextran", "dex", c, 0.5, (1.0 - 0.003 * c).max(0.3)));
    }
    for &c in &s.fibrinogen_mg_ml {
        groups.push(("fibrinogen", "fib", c, 0.15, (1.0 - 0.015 * c).max(0.3)));
    }
    let mut plans = Vec::new();
    for (agent, short, c, rouleau_share, density_factor) in groups {
        if !(c.is_finite() && c >= 0.0) {
            return Err(Error::invalid("concentration", c, "must be ≥ 0 mg/ml"));
        }
        for j in 0..s.per_group {
            let k = plans.len();
            let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
            rng.set_stream(k as u64);
            let field = FieldSpec {
                density_per_mm2: 2.4e4 * density_factor,
                aggregated_fraction: series_target_fraction(agent, c),
                rouleau_share,
                max_cluster: if agent == "fibrinogen" { 12 } else { 8 },
                ..FieldSpec::default()
            };
            let (optics, camera) = imaging(&mut rng, s.size_px, 0.25, [0.20, 0.24], [40.0, 80.0]);
            let camera = Camera { bits: 8, ..camera };
            let gain = 200.0 / (2.6 * optics.membrane_photons + camera.background_photons);
            let camera = Camera {
                gain_adu_per_photon: gain,
                offset_adu: 4.0,
                read_noise_adu: uniform(&mut rng, 0.5, 2.0),
                ..camera
            };
            plans.push(TopViewPlan {
                file: format!("{short}_{:03}mg_{j}.tif", c.round() as i64),
                field,
                optics,
                camera,
                scene_seed: rng.random(),
                noise_seed: rng.random(),
                debris: rng.random_range(0..=2usize),
                compression: TiffCompression::Deflate,
                resolution_unit: ResUnit::Centimeter,
                design: Some((agent.to_string(), c)),
            });
        }
    }
    Ok(plans)
}

/// Build, render and write one field and its sidecar into `dir`.
pub fn write_plan(dir: &Path, plan: &TopViewPlan) -> Result<TopViewTruth> {
    let job = plan.build()?;
    let page = job.render()?;
    let cam = &plan.camera;
    let path = dir.join(&plan.file);
    write_image(
        &path,
        Pages {
            data: std::slice::from_ref(&page),
            width: cam.width_px as u32,
            height: cam.height_px as u32,
            bits: cam.bits,
        },
        &TiffMeta {
            pixel_um: cam.pixel_um,
            z_step_um: None,
            unit: plan.resolution_unit,
            compression: plan.compression,
        },
    )?;
    let truth = plan.truth(&job);
    let json_path = path.with_extension("json");
    // One line: a dense field's sidecar holds hundreds of cells and pairs.
    let text = serde_json::to_string(&truth).map_err(|e| Error::output(&json_path, e))?;
    write_atomic(&json_path, format!("{text}\n").as_bytes())?;
    Ok(truth)
}

/// Write every planned field into `dir` (in parallel), then `truth.csv`,
/// `truth_cells.csv` and, for a series, `design.csv`. Returns the truths in plan order.
pub fn write_plans(dir: &Path, plans: &[TopViewPlan]) -> Result<Vec<TopViewTruth>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let truths = plans
        .par_iter()
        .map(|p| write_plan(dir, p))
        .collect::<Vec<Result<TopViewTruth>>>()
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    write_text_atomic(&dir.join("truth.csv"), &truth_csv(&truths)?)?;
    write_text_atomic(&dir.join("truth_cells.csv"), &truth_cells_csv(&truths)?)?;
    if plans.iter().any(|p| p.design.is_some()) {
        let mut design = String::from("file,agent,concentration_mg_ml,cell_state\n");
        for p in plans {
            if let Some((agent, c)) = &p.design {
                design.push_str(&format!("{},{agent},{c},discocyte\n", p.file));
            }
        }
        write_text_atomic(&dir.join("design.csv"), &design)?;
    }
    Ok(truths)
}

/// `truth.csv`: one row per image, the columns of `mai.csv` then what made it.
pub(crate) fn truth_csv(truths: &[TopViewTruth]) -> Result<String> {
    let more = [
        "agent",
        "concentration_mg_ml",
        "target_density_per_mm2",
        "target_aggregated_fraction",
        "rouleau_share",
        "near_miss_fraction",
        "dropped_objects",
        "pixel_um",
        "bits",
        "psf_sigma_um",
        "membrane_photons",
        "background_photons",
    ];
    let mut rows = vec![MAI_COLUMNS
        .iter()
        .chain(more.iter())
        .map(|s| s.to_string())
        .collect::<Vec<_>>()];
    for t in truths {
        let s = &t.summary;
        rows.push(vec![
            t.file.clone(),
            s.n_cells.to_string(),
            s.n_aggregated_cells.to_string(),
            format!("{:.6}", s.mai),
            s.n_clusters.to_string(),
            format!("{:.1}", s.density_per_mm2),
            t.agent.clone().unwrap_or_default(),
            t.concentration_mg_ml
                .map(|c| c.to_string())
                .unwrap_or_default(),
            format!("{:.1}", t.field.density_per_mm2),
            format!("{:.4}", t.field.aggregated_fraction),
            format!("{:.4}", t.field.rouleau_share),
            format!("{:.4}", t.field.near_miss_fraction),
            t.dropped_objects.to_string(),
            t.pixel_um.to_string(),
            t.bits.to_string(),
            format!("{:.4}", t.optics.psf_sigma_um),
            format!("{:.3}", t.optics.membrane_photons),
            format!("{:.3}", t.camera.background_photons),
        ]);
    }
    csv_text("truth.csv", &rows)
}

/// `truth_cells.csv`: one row per cell reaching into an image.
pub(crate) fn truth_cells_csv(truths: &[TopViewTruth]) -> Result<String> {
    let head = [
        "file",
        "cell",
        "kind",
        "object",
        "object_kind",
        "x_px",
        "y_px",
        "area_um2",
        "counted",
        "aggregated",
        "cluster",
    ];
    let mut rows = vec![head.iter().map(|s| s.to_string()).collect::<Vec<_>>()];
    for t in truths {
        for c in &t.cells {
            let r = &c.record;
            rows.push(vec![
                t.file.clone(),
                r.cell.to_string(),
                c.kind.as_str().to_string(),
                c.object.to_string(),
                serde_json::to_value(c.object_kind)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                format!("{:.3}", r.x_px),
                format!("{:.3}", r.y_px),
                format!("{:.3}", r.area_um2),
                r.counted.to_string(),
                r.aggregated.to_string(),
                r.cluster.to_string(),
            ]);
        }
    }
    csv_text("truth_cells.csv", &rows)
}
