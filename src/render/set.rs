//! A whole seeded test set (`rouleau render --set DIR --count N --seed S`):
//! images with their JSON sidecars and a `truth.csv` index, one row per
//! interface plus one per lone cell and per debris blob.
//!
//! What is drawn (the cases the image pipeline must meet): doublets cycling
//! through sigmoid, male-female, parachute and flat, amplitudes 0.2–2.5 µm
//! (sigmoid) and 0.3–2.5 µm (bulges: below ≈0.15 µm a bulge's sagitta falls
//! under the classifier's flat resolution); every fifth image a rouleau of
//! 3–7 cells (interfaces sigmoid / male-female / flat, 0.3–1.8 µm); the last
//! image (for N ≥ 8) lone cells and debris only; arbitrary rotation; lone
//! cells and debris as distractors in about half the images; 8 or 16 bit;
//! pixel sizes 0.200–0.300 µm in 0.005 µm steps (exact TIFF rationals); PSF
//! σ 0.15–0.30 µm; membrane photons log-uniform 10–120 (faint to clean) over
//! a background of 1–10 photons with a gradient, plus read noise; every
//! 16th image (from the 7th) a 5-page z-stack, its best page cycling 1,
//! 2, 3. Tip cells of bulge doublets get no biconcave dimple: the shared
//! classifier reads a dimple on the convex cell's far side as bending.
//!
//! Determinism: image k draws from `ChaCha8Rng::seed_from_u64(seed)` on
//! stream k, so the set is the same whatever the thread count, and image k
//! does not change when N does.

use super::camera::{Camera, Placement};
use super::compose::{ExactAggregate, LoneCell, PlacedAggregate, RenderJob, StackSpec};
use super::optics::{Blob, Optics};
use super::shapes::{AggregateSpec, CellSpec, InterfaceClass, InterfaceSpec};
use super::truth::ImageTruth;
use crate::error::{Error, Result};
use crate::io::atomic::{write_atomic, write_text_atomic};
use crate::io::tiff_write::{write_image, Pages, ResUnit, TiffCompression, TiffMeta};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;

/// Settings of a set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetSettings {
    /// Number of images.
    pub count: usize,
    /// Seed of every draw.
    pub seed: u64,
    /// Image width and height (pixels).
    pub size_px: usize,
    /// Pages of the z-stacks (fewer than 3: no stacks).
    pub stack_pages: usize,
    /// What the images draw.
    pub mix: SetMix,
}

/// What a set's images draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SetMix {
    /// Doublets of every class, rouleaux every fifth image, a lone-cell image last.
    #[default]
    Standard,
    /// Steep sigmoid doublets only (A 1.5–1.9 µm, up to ≈ 0.28 λ), faint
    /// membranes (10–25 photons: high noise).
    SteepNoisy,
    /// Rouleaux of 3–10 cells only.
    Rouleaux,
}

impl Default for SetSettings {
    fn default() -> Self {
        SetSettings {
            count: 40,
            seed: 1,
            size_px: 256,
            stack_pages: 5,
            mix: SetMix::Standard,
        }
    }
}

/// One planned image.
#[derive(Debug, Clone, PartialEq)]
pub struct SetItem {
    /// File name (`img_000.tif`).
    pub file: String,
    /// The job.
    pub job: RenderJob,
    /// TIFF compression.
    pub compression: TiffCompression,
    /// Unit of the resolution tags.
    pub resolution_unit: ResUnit,
}

/// Plan every image of the set (cheap; no rendering).
pub fn plan_set(s: &SetSettings) -> Result<Vec<SetItem>> {
    if !(1..=10_000).contains(&s.count) {
        return Err(Error::invalid("--count", s.count, "must be 1..=10000"));
    }
    if !(128..=2048).contains(&s.size_px) {
        return Err(Error::invalid(
            "--size",
            s.size_px,
            "must be 128..=2048 pixels",
        ));
    }
    if s.stack_pages > 50 {
        return Err(Error::invalid(
            "stack_pages",
            s.stack_pages,
            "must be at most 50",
        ));
    }
    let mut doublets = 0usize;
    (0..s.count)
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
            rng.set_stream(k as u64);
            let kind = if s.mix == SetMix::SteepNoisy {
                Kind::Doublet(InterfaceClass::Sigmoid)
            } else if s.mix == SetMix::Rouleaux {
                Kind::Rouleau
            } else if s.count >= 8 && k == s.count - 1 {
                Kind::LoneOnly
            } else if k % 5 == 4 {
                Kind::Rouleau
            } else {
                doublets += 1;
                Kind::Doublet(InterfaceClass::ALL[(doublets - 1) % 4])
            };
            plan_item(k, kind, s, &mut rng)
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    Doublet(InterfaceClass),
    Rouleau,
    LoneOnly,
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

fn random_cell(rng: &mut ChaCha8Rng, dimple: bool) -> CellSpec {
    CellSpec {
        diameter_um: uniform(rng, 7.2, 8.8),
        thickness_um: uniform(rng, 1.9, 2.5),
        dimple_um: if dimple { uniform(rng, 0.0, 0.3) } else { 0.0 },
    }
}

fn random_sign(rng: &mut ChaCha8Rng) -> f64 {
    if rng.random::<bool>() {
        1.0
    } else {
        -1.0
    }
}

fn doublet_spec(class: InterfaceClass, mix: SetMix, rng: &mut ChaCha8Rng) -> AggregateSpec {
    let dimple = matches!(class, InterfaceClass::Sigmoid | InterfaceClass::Flat);
    let cells = vec![random_cell(rng, dimple), random_cell(rng, dimple)];
    let amplitude_um = match class {
        InterfaceClass::Flat => 0.0,
        InterfaceClass::Sigmoid if mix == SetMix::SteepNoisy => uniform(rng, 1.5, 1.9),
        InterfaceClass::Sigmoid => uniform(rng, 0.2, 2.5),
        _ => uniform(rng, 0.3, 2.5),
    };
    AggregateSpec {
        cells,
        interfaces: vec![InterfaceSpec {
            class,
            amplitude_um,
            sign: random_sign(rng),
        }],
    }
}

fn rouleau_spec(mix: SetMix, rng: &mut ChaCha8Rng) -> AggregateSpec {
    let most = if mix == SetMix::Rouleaux { 10 } else { 7 };
    let n = rng.random_range(3..=most);
    let cells = (0..n).map(|_| random_cell(rng, false)).collect();
    let interfaces = (0..n - 1)
        .map(|_| {
            let class = [
                InterfaceClass::Sigmoid,
                InterfaceClass::MaleFemale,
                InterfaceClass::Flat,
            ][rng.random_range(0..3usize)];
            InterfaceSpec {
                class,
                amplitude_um: if class == InterfaceClass::Flat {
                    0.0
                } else {
                    uniform(rng, 0.3, 1.8)
                },
                sign: random_sign(rng),
            }
        })
        .collect();
    AggregateSpec { cells, interfaces }
}

/// Circles (centre, radius) already occupied in the field (µm).
#[derive(Debug, Clone)]
pub struct Occupancy {
    /// Field of view (µm).
    pub field: [f64; 2],
    /// Occupied circles (centre µm, radius µm).
    pub taken: Vec<([f64; 2], f64)>,
}

impl Occupancy {
    /// A random centre for an object of radius `r`, `gap` clear of the others
    /// and `margin` inside the field; `None` after 200 tries.
    pub(crate) fn place(
        &mut self,
        rng: &mut ChaCha8Rng,
        r: f64,
        gap: f64,
        margin: f64,
    ) -> Option<[f64; 2]> {
        for _ in 0..200 {
            let c = [
                uniform(rng, r + margin, self.field[0] - r - margin),
                uniform(rng, r + margin, self.field[1] - r - margin),
            ];
            let free = self
                .taken
                .iter()
                .all(|(q, rq)| (c[0] - q[0]).hypot(c[1] - q[1]) > r + rq + gap);
            if free && self.field[0] > 2.0 * (r + margin) && self.field[1] > 2.0 * (r + margin) {
                self.taken.push((c, r));
                return Some(c);
            }
        }
        None
    }
}

fn plan_item(k: usize, kind: Kind, s: &SetSettings, rng: &mut ChaCha8Rng) -> Result<SetItem> {
    let pixel_um = (200.0 + 5.0 * rng.random_range(0..=20u32) as f64) / 1000.0;
    let bits = if rng.random::<bool>() { 8 } else { 16 };
    let brightest = if s.mix == SetMix::SteepNoisy {
        25.0
    } else {
        120.0
    };
    let photons = (uniform(rng, 10f64.ln(), f64::ln(brightest))).exp();
    let background = uniform(rng, 1.0, 10.0);
    let peak = 2.0 * photons + background;
    let camera = Camera {
        width_px: s.size_px,
        height_px: s.size_px,
        pixel_um,
        bits,
        background_photons: background,
        gradient: [uniform(rng, -0.3, 0.3), uniform(rng, -0.3, 0.3)],
        gain_adu_per_photon: if bits == 8 { 180.0 } else { 3000.0 } / peak,
        offset_adu: if bits == 8 { 4.0 } else { 100.0 },
        read_noise_adu: if bits == 8 {
            uniform(rng, 0.5, 3.0)
        } else {
            uniform(rng, 5.0, 40.0)
        },
        noise: true,
    };
    let optics = Optics {
        psf_sigma_um: uniform(rng, 0.15, 0.30),
        line_width_um: 0.08,
        axial_scale_um: 0.6,
        membrane_photons: photons,
    };
    let stack = if k % 16 == 6 && s.stack_pages >= 3 {
        let z_step_um = uniform(rng, 0.3, 0.6);
        StackSpec {
            pages: s.stack_pages,
            z_step_um,
            // Cycled rather than drawn, so a set's stacks never share one best page.
            best_page: 1 + (k / 16) % (s.stack_pages - 2),
            focus_offset_um: uniform(rng, -0.4, 0.4) * z_step_um,
        }
    } else {
        StackSpec::default()
    };
    let mut occ = Occupancy {
        field: camera.field_um(),
        taken: Vec::new(),
    };
    let mut aggregates = Vec::new();
    let spec = match kind {
        Kind::Doublet(class) => Some(doublet_spec(class, s.mix, rng)),
        Kind::Rouleau => Some(rouleau_spec(s.mix, rng)),
        Kind::LoneOnly => None,
    };
    if let Some(spec) = spec {
        let aggregate = ExactAggregate::parametric(&spec)?;
        let r = aggregate
            .cells
            .iter()
            .flatten()
            .map(|p| p[0].hypot(p[1]))
            .fold(0.0, f64::max);
        let centre_um = occ.place(rng, r, 2.0, 1.0).ok_or_else(|| {
            Error::invalid("--size", s.size_px, "field too small for the aggregate")
        })?;
        aggregates.push(PlacedAggregate {
            aggregate,
            placement: Placement {
                rotation_deg: uniform(rng, 0.0, 360.0),
                centre_um,
            },
        });
    }
    let n_lone = match kind {
        Kind::LoneOnly => rng.random_range(1..=3usize),
        _ if rng.random::<f64>() < 0.5 => rng.random_range(1..=2usize),
        _ => 0,
    };
    let n_debris = if rng.random::<f64>() < 0.5 || matches!(kind, Kind::LoneOnly) {
        rng.random_range(1..=4usize)
    } else {
        0
    };
    let (lone_cells, debris) = place_distractors(&mut occ, rng, n_lone, n_debris, photons);
    let (compression, resolution_unit) = random_format(rng);
    let job = RenderJob {
        aggregates,
        lone_cells,
        debris,
        optics,
        camera,
        stack,
        seed: rng.random::<u64>(),
        compression: compression.as_str().into(),
        resolution_unit: resolution_unit.as_str().into(),
    };
    Ok(SetItem {
        file: format!("img_{k:03}.tif"),
        job,
        compression,
        resolution_unit,
    })
}

/// A file format drawn for a set's image: TIFF uncompressed (1 in 10), LZW
/// (3 in 10) or Deflate; resolution in px/cm (5 in 10), ImageJ px/µm (3 in
/// 10) or px/inch.
pub(crate) fn random_format(rng: &mut ChaCha8Rng) -> (TiffCompression, ResUnit) {
    let compression = match rng.random_range(0..10u32) {
        0 => TiffCompression::None,
        1..=3 => TiffCompression::Lzw,
        _ => TiffCompression::Deflate,
    };
    let resolution_unit = match rng.random_range(0..10u32) {
        0..=4 => ResUnit::Centimeter,
        5..=7 => ResUnit::ImageJ,
        _ => ResUnit::Inch,
    };
    (compression, resolution_unit)
}

/// Place up to `n_lone` lone cells (2.5 µm clear of everything) and
/// `n_debris` debris blobs (radius 0.3–0.9 µm, 1–3× the membrane photons)
/// where there is room; objects that find no room are left out.
pub fn place_distractors(
    occ: &mut Occupancy,
    rng: &mut ChaCha8Rng,
    n_lone: usize,
    n_debris: usize,
    membrane_photons: f64,
) -> (Vec<LoneCell>, Vec<Blob>) {
    let mut lone_cells = Vec::new();
    for _ in 0..n_lone {
        let cell = random_cell(rng, true);
        let rotation_deg = uniform(rng, 0.0, 360.0);
        if let Some(centre_um) = occ.place(rng, 0.5 * cell.diameter_um, 2.5, 1.0) {
            lone_cells.push(LoneCell {
                cell,
                placement: Placement {
                    rotation_deg,
                    centre_um,
                },
            });
        }
    }
    let mut debris = Vec::new();
    for _ in 0..n_debris {
        let radius_um = uniform(rng, 0.3, 0.9);
        let photons = uniform(rng, 1.0, 3.0) * membrane_photons;
        if let Some(centre_um) = occ.place(rng, radius_um, 2.0, 1.0) {
            debris.push(Blob {
                centre_um,
                radius_um,
                photons,
            });
        }
    }
    (lone_cells, debris)
}

/// Render and write the set into `dir` (images, sidecars, `truth.csv`).
/// Returns the truths in file order.
pub fn write_set(dir: &Path, s: &SetSettings) -> Result<Vec<ImageTruth>> {
    let items = plan_set(s)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let truths: Vec<Result<ImageTruth>> =
        items.par_iter().map(|item| write_item(dir, item)).collect();
    let truths: Vec<ImageTruth> = truths.into_iter().collect::<Result<_>>()?;
    write_text_atomic(&dir.join("truth.csv"), &truth_csv(&truths)?)?;
    Ok(truths)
}

/// Render one item and write its image and sidecar.
pub fn write_item(dir: &Path, item: &SetItem) -> Result<ImageTruth> {
    let r = item.job.render(&item.file)?;
    let cam = &item.job.camera;
    let meta = TiffMeta {
        pixel_um: cam.pixel_um,
        z_step_um: (item.job.stack.pages > 1).then_some(item.job.stack.z_step_um),
        unit: item.resolution_unit,
        compression: item.compression,
    };
    let path = dir.join(&item.file);
    write_image(
        &path,
        Pages {
            data: &r.pages,
            width: cam.width_px as u32,
            height: cam.height_px as u32,
            bits: cam.bits,
        },
        &meta,
    )?;
    write_truth(&path.with_extension("json"), &r.truth)?;
    Ok(r.truth)
}

/// Write a sidecar (pretty JSON, whole or not at all).
pub(crate) fn write_truth(path: &Path, truth: &ImageTruth) -> Result<()> {
    let text = serde_json::to_string_pretty(truth).map_err(|e| Error::output(path, e))?;
    write_atomic(path, format!("{text}\n").as_bytes())
}

const CSV_HEADER: [&str; 33] = [
    "file",
    "kind",
    "aggregate",
    "cells",
    "interface",
    "cell_a",
    "cell_b",
    "class",
    "amplitude_um",
    "wavelength_um",
    "cell_diameter_um",
    "exact_amplitude_um",
    "exact_amplitude_fixed_um",
    "exact_amplitude_min_um",
    "exact_amplitude_max_um",
    "exact_sagitta_um",
    "exact_shape",
    "exact_flat",
    "x0_px",
    "y0_px",
    "x1_px",
    "y1_px",
    "pixel_um",
    "bits",
    "pages",
    "best_page",
    "rotation_deg",
    "psf_sigma_um",
    "membrane_photons",
    "background_photons",
    "touches_border",
    "tau1",
    "tau2",
];

/// The `truth.csv` index: one row per interface (`kind` = interface), per
/// lone cell (`lone_cell`, centre in x0/y0) and per debris blob (`debris`).
pub(crate) fn truth_csv(truths: &[ImageTruth]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::output("truth.csv", e);
    w.write_record(CSV_HEADER).map_err(err)?;
    let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    for t in truths {
        let common = |rot: f64| {
            vec![
                t.pixel_um.to_string(),
                t.bits.to_string(),
                t.pages.to_string(),
                t.best_page.to_string(),
                rot.to_string(),
                t.optics.psf_sigma_um.to_string(),
                t.optics.membrane_photons.to_string(),
                t.camera.background_photons.to_string(),
            ]
        };
        for (ai, a) in t.aggregates.iter().enumerate() {
            for f in &a.interfaces {
                let e = f.exact.as_ref();
                let mut row = vec![
                    t.file.clone(),
                    "interface".into(),
                    ai.to_string(),
                    a.cells.to_string(),
                    f.index.to_string(),
                    f.cells[0].to_string(),
                    f.cells[1].to_string(),
                    f.class.map(|c| c.as_str().to_string()).unwrap_or_default(),
                    opt(f.amplitude_um),
                    opt(f.wavelength_um),
                    f.cell_diameter_um.to_string(),
                    opt(e.map(|e| e.amplitude_um)),
                    opt(e.map(|e| e.amplitude_fixed_um)),
                    opt(e.map(|e| e.amplitude_min_um)),
                    opt(e.map(|e| e.amplitude_max_um)),
                    opt(e.map(|e| e.sagitta_um)),
                    e.map(|e| e.shape.as_str().to_string()).unwrap_or_default(),
                    e.map(|e| e.flat.to_string()).unwrap_or_default(),
                    f.junctions_px[0][0].to_string(),
                    f.junctions_px[0][1].to_string(),
                    f.junctions_px[1][0].to_string(),
                    f.junctions_px[1][1].to_string(),
                ];
                row.extend(common(a.rotation_deg));
                row.push(a.touches_border.to_string());
                // Each joined cell's τ, from the contour it was drawn from.
                for c in f.cells {
                    row.push(opt(a.cell_shapes.get(c).map(|g| g.tau)));
                }
                w.write_record(&row).map_err(err)?;
            }
        }
        let points = t
            .lone_cells
            .iter()
            .map(|l| ("lone_cell", l.centre_px, l.diameter_um, l.rotation_deg))
            .chain(
                t.debris
                    .iter()
                    .map(|d| ("debris", d.centre_px, 2.0 * d.radius_um, 0.0)),
            );
        for (kind, c, size, rot) in points {
            let mut row = vec![t.file.clone(), kind.to_string()];
            row.extend(std::iter::repeat_n(String::new(), 8));
            row.push(size.to_string());
            row.extend(std::iter::repeat_n(String::new(), 7));
            row.extend([
                c[0].to_string(),
                c[1].to_string(),
                String::new(),
                String::new(),
            ]);
            row.extend(common(rot));
            row.extend(std::iter::repeat_n(String::new(), 3));
            w.write_record(&row).map_err(err)?;
        }
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::output("truth.csv", e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| Error::output("truth.csv", e))
}
