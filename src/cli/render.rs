//! `rouleau render`: synthetic confocal images with truth sidecars.
//!
//! - `rouleau render --shape doublet --class sigmoid --amplitude-um 1.2 --out a.tif`
//!   (one image + `a.json`);
//! - `rouleau render --contours shape.csv --out b.tif` (simulated contours);
//! - `rouleau render --set DIR --count N --seed S` (a seeded test set with `truth.csv`);
//! - `rouleau render --mai-set DIR --count N --seed S --size 576`, `--mai-series DIR`
//!   and `--top-view --out f.tif`: top views of sedimented cells for `rouleau mai`
//!   (`render_top_view.rs`).

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rouleau::io::contours::read_contours;
use rouleau::io::tiff_write::{ResUnit, TiffCompression};
use rouleau::measure::contour_contacts::ContactSettings;
use rouleau::model::AgentMapping;
use rouleau::render::design_set::{write_design_set, DesignSetSettings, ForwardModel};
use rouleau::render::set::{
    place_distractors, write_item, write_set, Occupancy, SetItem, SetMix, SetSettings,
};
use rouleau::render::{
    AggregateSpec, Camera, CellSpec, ExactAggregate, InterfaceClass, InterfaceSpec, Optics,
    PlacedAggregate, Placement, RenderJob, StackSpec,
};
use std::path::PathBuf;

/// Parametric aggregate kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShapeKind {
    /// Two cells, one interface.
    Doublet,
    /// `--cells` cells in a stack.
    Rouleau,
}

/// Noise model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NoiseKind {
    /// Poisson photon noise and Gaussian read noise.
    Poisson,
    /// The noise-free expected image.
    None,
}

/// Unit of the TIFF resolution tags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum UnitArg {
    /// Pixels per centimetre (ResolutionUnit 3).
    Cm,
    /// Pixels per inch (ResolutionUnit 2).
    Inch,
    /// Pixels per micron, ResolutionUnit none (as ImageJ writes).
    Imagej,
}

/// What the images of a set draw.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum MixArg {
    /// Doublets of every class, rouleaux every fifth image, a lone-cell image last.
    Standard,
    /// Steep sigmoid doublets (A 1.5–1.9 µm) with faint membranes (high noise).
    SteepNoisy,
    /// Rouleaux of 3–10 cells.
    Rouleaux,
}

/// Forward model of a design set.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ForwardArg {
    /// Doublets relaxed by the simulator (fast path, N = 128), τ per cell.
    Simulator,
    /// The analytical model's sigmoid, τ per doublet.
    Theory,
}

/// Arguments of `rouleau render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Write a whole seeded test set into this folder (with truth.csv).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["contours", "out"])]
    pub set: Option<PathBuf>,
    /// Number of images of a set.
    #[arg(long, default_value_t = 40)]
    pub count: usize,
    /// What the images of a set draw.
    #[arg(long, value_enum, default_value = "standard")]
    pub mix: MixArg,
    /// Write a concentration series of doublets with a design.csv into this folder
    /// (ε_ad from the agent mapping, τ per cell from --tau-range, contact from --forward).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["set", "contours", "out"])]
    pub design_set: Option<PathBuf>,
    /// Forward model of a design set: the simulator's relaxed doublets or the analytical model.
    #[arg(long, value_enum, default_value_t = ForwardArg::Simulator)]
    pub forward: ForwardArg,
    /// Concentrations of a design set (mg/ml): `C1,C2,...` or `start:stop:step`.
    #[arg(long, default_value = "10,30,60,90,110")]
    pub concentrations: String,
    /// Doublets per concentration of a design set.
    #[arg(long, default_value_t = 8)]
    pub per_group: usize,
    /// τ range of a design set, `LO:HI`.
    #[arg(long, default_value = "0.60:0.65")]
    pub tau_range: String,
    /// Agent mapping of a design set (default: the paper's dextran-70 heuristic).
    #[arg(long, value_name = "TOML")]
    pub mapping: Option<PathBuf>,
    /// Variant of the mapping (`text`: 6.9 µJ/m² max; `caption`: 22.5).
    #[arg(long, default_value = "text")]
    pub variant: String,
    /// Write a seeded set of top-view fields of sedimented cells with truth (`rouleau mai`).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["set", "design_set", "contours", "out"])]
    pub mai_set: Option<PathBuf>,
    /// Write the top-view concentration series with a design.csv (MAI a bell over
    /// dextran, rising with fibrinogen), `--per-group` fields per concentration.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["set", "design_set", "mai_set", "contours", "out"])]
    pub mai_series: Option<PathBuf>,
    /// With --out: one top-view field of sedimented cells instead of a side view.
    #[arg(long)]
    pub top_view: bool,
    /// Target cells per mm² of a top view (the paper's almost covered bottom: ≈ 2.9e4).
    #[arg(long, default_value_t = 2.0e4)]
    pub density_per_mm2: f64,
    /// Target fraction of a top view's cells in clusters and rouleaux.
    #[arg(long, default_value_t = 0.5)]
    pub aggregated: f64,
    /// Render cell contours from a simulation (`cell,x_um,y_um` CSV).
    #[arg(long, value_name = "CSV")]
    pub contours: Option<PathBuf>,
    /// Contact cut-off for contours (µm; ≈ 2·d0).
    #[arg(long, default_value_t = 1.0)]
    pub cutoff_um: f64,
    /// Output image (.tif, .tiff or .png); the truth goes beside it as .json.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Parametric aggregate.
    #[arg(long, value_enum, default_value_t = ShapeKind::Doublet)]
    pub shape: ShapeKind,
    /// Cells of a rouleau (3–10 typical).
    #[arg(long, default_value_t = 5)]
    pub cells: usize,
    /// Interface class: sigmoid, male-female, parachute or flat.
    #[arg(long, default_value = "male-female")]
    pub class: String,
    /// Interface amplitude (µm).
    #[arg(long, default_value_t = 1.0)]
    pub amplitude_um: f64,
    /// Bulge direction: 1 into the upper cell, -1 into the lower.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub sign: f64,
    /// Cell diameter (µm).
    #[arg(long, default_value_t = 8.0)]
    pub diameter_um: f64,
    /// Cell thickness at the rims (µm).
    #[arg(long, default_value_t = 2.2)]
    pub thickness_um: f64,
    /// Biconcave dimple depth of the tip cells' far sides (µm).
    #[arg(long, default_value_t = 0.0)]
    pub dimple_um: f64,
    /// Rotation (degrees, counter-clockwise).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub rotation_deg: f64,
    /// Pixel size (µm).
    #[arg(long, default_value_t = 0.25)]
    pub pixel_um: f64,
    /// Image width and height (pixels).
    #[arg(long, default_value_t = 256)]
    pub size: usize,
    /// PSF standard deviation σ (µm).
    #[arg(long, default_value_t = 0.22)]
    pub psf_um: f64,
    /// Membrane line width (µm).
    #[arg(long, default_value_t = 0.1)]
    pub line_width_um: f64,
    /// Peak photons per pixel of one in-focus membrane.
    #[arg(long, default_value_t = 60.0)]
    pub photons: f64,
    /// Background photons per pixel.
    #[arg(long, default_value_t = 4.0)]
    pub background: f64,
    /// Relative background change across the width and height (gx,gy in [-1, 1]).
    #[arg(
        long,
        value_delimiter = ',',
        default_values_t = [0.0, 0.0],
        allow_hyphen_values = true
    )]
    pub gradient: Vec<f64>,
    /// Noise model.
    #[arg(long, value_enum, default_value_t = NoiseKind::Poisson)]
    pub noise: NoiseKind,
    /// Read noise (ADU).
    #[arg(long, default_value_t = 2.0)]
    pub read_noise: f64,
    /// Gain (ADU per photon); default maps a shared interface to ≈ 180 (8 bit) or 3000 (16 bit) ADU.
    #[arg(long)]
    pub gain: Option<f64>,
    /// Bits per sample: 8 or 16.
    #[arg(long, default_value_t = 8)]
    pub bits: u8,
    /// Pages of a z-stack.
    #[arg(long, default_value_t = 1)]
    pub pages: usize,
    /// z step between pages (µm).
    #[arg(long, default_value_t = 0.5)]
    pub z_step_um: f64,
    /// The in-focus page (default: the middle one).
    #[arg(long)]
    pub best_page: Option<usize>,
    /// Lone cells to add as distractors.
    #[arg(long, default_value_t = 0)]
    pub lone_cells: usize,
    /// Debris blobs to add as distractors.
    #[arg(long, default_value_t = 0)]
    pub debris: usize,
    /// TIFF compression: none, lzw or deflate.
    #[arg(long, default_value = "deflate")]
    pub compression: String,
    /// Unit of the TIFF resolution tags.
    #[arg(long, value_enum, default_value_t = UnitArg::Cm)]
    pub resolution_unit: UnitArg,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Run `rouleau render`.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    if args.mai_set.is_some() || args.mai_series.is_some() || args.top_view {
        return super::render_top_view::run(&args);
    }
    if let Some(dir) = &args.design_set {
        return run_design_set(dir, &args);
    }
    if let Some(dir) = &args.set {
        let settings = SetSettings {
            count: args.count,
            seed: args.seed,
            size_px: args.size,
            mix: match args.mix {
                MixArg::Standard => SetMix::Standard,
                MixArg::SteepNoisy => SetMix::SteepNoisy,
                MixArg::Rouleaux => SetMix::Rouleaux,
            },
            ..SetSettings::default()
        };
        let truths = write_set(dir, &settings)?;
        let interfaces: usize = truths
            .iter()
            .flat_map(|t| &t.aggregates)
            .map(|a| a.interfaces.len())
            .sum();
        eprintln!(
            "wrote {} images ({} interfaces) and truth.csv to {}",
            truths.len(),
            interfaces,
            dir.display()
        );
        return Ok(());
    }
    let Some(out) = args.out.clone() else {
        bail!("--out FILE is required (or --set DIR for a test set)");
    };
    let aggregate = if let Some(csv) = &args.contours {
        let contours = read_contours(csv)?;
        let settings = ContactSettings {
            cutoff_um: args.cutoff_um,
            ..ContactSettings::default()
        };
        if !(args.cutoff_um.is_finite() && args.cutoff_um > 0.0) {
            bail!("invalid --cutoff-um = {}: must be > 0", args.cutoff_um);
        }
        ExactAggregate::from_contours(&contours, &settings)?
    } else {
        ExactAggregate::parametric(&parametric_spec(&args)?)?
    };
    let job = single_job(&args, aggregate)?;
    let file = out
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = out.parent().unwrap_or(std::path::Path::new(""));
    let item = SetItem {
        file,
        job,
        compression: TiffCompression::parse(&args.compression)?,
        resolution_unit: res_unit(args.resolution_unit),
    };
    write_item(dir, &item).with_context(|| format!("writing {}", out.display()))?;
    let json = out.with_extension("json");
    eprintln!("wrote {} and {}", out.display(), json.display());
    Ok(())
}

fn parametric_spec(args: &RenderArgs) -> anyhow::Result<AggregateSpec> {
    let n = match args.shape {
        ShapeKind::Doublet => 2,
        ShapeKind::Rouleau => args.cells,
    };
    if args.shape == ShapeKind::Rouleau && !(3..=20).contains(&n) {
        bail!("invalid --cells = {n}: a rouleau has 3 to 20 cells");
    }
    let class = InterfaceClass::parse(&args.class)?;
    let cell = CellSpec {
        diameter_um: args.diameter_um,
        thickness_um: args.thickness_um,
        dimple_um: args.dimple_um,
    };
    Ok(AggregateSpec {
        cells: vec![cell; n],
        interfaces: vec![
            InterfaceSpec {
                class,
                amplitude_um: args.amplitude_um,
                sign: args.sign,
            };
            n - 1
        ],
    })
}

fn single_job(args: &RenderArgs, aggregate: ExactAggregate) -> anyhow::Result<RenderJob> {
    let optics = Optics {
        psf_sigma_um: args.psf_um,
        line_width_um: args.line_width_um,
        membrane_photons: args.photons,
        ..Optics::default()
    };
    // The photons set the default gain: check them first, so a bad
    // --photons is not reported as a bad --gain.
    optics.validate()?;
    let camera = camera_from_args(args, 2.0 * args.photons + args.background, [180.0, 3000.0])?;
    let stack = StackSpec {
        pages: args.pages,
        z_step_um: args.z_step_um,
        best_page: args.best_page.unwrap_or(args.pages / 2),
        focus_offset_um: 0.0,
    };
    stack.validate()?;
    let field = camera.field_um();
    let centre_um = [0.5 * field[0], 0.5 * field[1]];
    let radius = aggregate
        .cells
        .iter()
        .flatten()
        .map(|p| p[0].hypot(p[1]))
        .fold(0.0, f64::max);
    let mut occ = Occupancy {
        field,
        taken: vec![(centre_um, radius)],
    };
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let (lone_cells, debris) = place_distractors(
        &mut occ,
        &mut rng,
        args.lone_cells,
        args.debris,
        args.photons,
    );
    Ok(RenderJob {
        aggregates: vec![PlacedAggregate {
            aggregate,
            placement: Placement {
                rotation_deg: args.rotation_deg,
                centre_um,
            },
        }],
        lone_cells,
        debris,
        optics,
        camera,
        stack,
        seed: args.seed,
        compression: if is_png(args.out.as_deref()) {
            "png".into()
        } else {
            TiffCompression::parse(&args.compression)?.as_str().into()
        },
        resolution_unit: res_unit(args.resolution_unit).as_str().into(),
    })
}

/// The detector the command line describes; without `--gain`, `peak_photons`
/// map to `full_adu` ADU (8 bit, 16 bit).
pub(super) fn camera_from_args(
    args: &RenderArgs,
    peak_photons: f64,
    full_adu: [f64; 2],
) -> anyhow::Result<Camera> {
    if args.gradient.len() != 2 {
        bail!(
            "invalid --gradient: give two numbers gx,gy (got {})",
            args.gradient.len()
        );
    }
    let camera = Camera {
        width_px: args.size,
        height_px: args.size,
        pixel_um: args.pixel_um,
        bits: args.bits,
        background_photons: args.background,
        gradient: [args.gradient[0], args.gradient[1]],
        gain_adu_per_photon: args.gain.unwrap_or(
            if args.bits == 16 {
                full_adu[1]
            } else {
                full_adu[0]
            } / peak_photons,
        ),
        offset_adu: if args.bits == 16 { 100.0 } else { 4.0 },
        read_noise_adu: args.read_noise,
        noise: args.noise == NoiseKind::Poisson,
    };
    camera.validate()?;
    Ok(camera)
}

fn is_png(out: Option<&std::path::Path>) -> bool {
    out.and_then(|p| p.extension())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

fn res_unit(u: UnitArg) -> ResUnit {
    match u {
        UnitArg::Cm => ResUnit::Centimeter,
        UnitArg::Inch => ResUnit::Inch,
        UnitArg::Imagej => ResUnit::ImageJ,
    }
}

fn run_design_set(dir: &std::path::Path, args: &RenderArgs) -> anyhow::Result<()> {
    let concentrations = super::values::parse_list(&args.concentrations)
        .map_err(anyhow::Error::msg)
        .context("--concentrations")?;
    let (lo, hi) = args
        .tau_range
        .split_once(':')
        .context("--tau-range takes LO:HI")?;
    let settings = DesignSetSettings {
        concentrations_mg_ml: concentrations,
        per_group: args.per_group,
        tau_range: (lo.trim().parse()?, hi.trim().parse()?),
        mapping: match &args.mapping {
            Some(p) => AgentMapping::load(p)?,
            None => AgentMapping::dextran70(),
        },
        variant: args.variant.clone(),
        seed: args.seed,
        forward: match args.forward {
            ForwardArg::Simulator => ForwardModel::Simulator,
            ForwardArg::Theory => ForwardModel::Theory,
        },
        ..DesignSetSettings::default()
    };
    let items = write_design_set(dir, &settings)?;
    eprintln!(
        "wrote {} doublet images and design.csv to {}",
        items.len(),
        dir.display()
    );
    Ok(())
}
