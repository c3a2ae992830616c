//! The top-view part of `rouleau render`: `--mai-set`, `--mai-series` and
//! `--top-view --out FILE` (library: `rouleau::render::top_view`).

use super::render::{camera_from_args, RenderArgs, UnitArg};
use anyhow::{bail, Context};
use rouleau::io::tiff_write::{ResUnit, TiffCompression};
use rouleau::render::top_view::field::FieldSpec;
use rouleau::render::top_view::set::{
    plan_mai_series, plan_mai_set, write_plan, write_plans, MaiSeriesSettings, MaiSetSettings,
    TopViewPlan,
};
use rouleau::render::Optics;

/// Run the top-view renders.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let plans = if let Some(dir) = &args.mai_set {
        let plans = plan_mai_set(&MaiSetSettings {
            count: args.count,
            seed: args.seed,
            size_px: args.size,
            pixel_um: None,
        })?;
        (dir.clone(), plans)
    } else if let Some(dir) = &args.mai_series {
        let plans = plan_mai_series(&MaiSeriesSettings {
            per_group: args.per_group,
            seed: args.seed,
            size_px: args.size,
            ..MaiSeriesSettings::default()
        })?;
        (dir.clone(), plans)
    } else {
        return single(args);
    };
    let (dir, plans) = plans;
    let truths = write_plans(&dir, &plans)?;
    let cells: usize = truths.iter().map(|t| t.summary.n_cells).sum();
    eprintln!(
        "wrote {} top-view fields ({} counted cells), truth.csv and truth_cells.csv to {}",
        truths.len(),
        cells,
        dir.display()
    );
    Ok(())
}

/// One field from the command line's optics and camera.
fn single(args: &RenderArgs) -> anyhow::Result<()> {
    let Some(out) = args.out.clone() else {
        bail!("--top-view needs --out FILE (or use --mai-set DIR / --mai-series DIR)");
    };
    // A shared line of two bright cells maps to ≈ 200 (8 bit) or 3500 (16 bit) ADU.
    let camera = camera_from_args(args, 2.6 * args.photons + args.background, [200.0, 3500.0])?;
    let optics = Optics {
        psf_sigma_um: args.psf_um,
        line_width_um: args.line_width_um,
        membrane_photons: args.photons,
        ..Optics::default()
    };
    let plan = TopViewPlan {
        file: out
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .context("--out needs a file name")?,
        field: FieldSpec {
            density_per_mm2: args.density_per_mm2,
            aggregated_fraction: args.aggregated,
            ..FieldSpec::default()
        },
        optics,
        camera,
        scene_seed: args.seed,
        noise_seed: args.seed.wrapping_add(1),
        debris: args.debris,
        compression: TiffCompression::parse(&args.compression)?,
        resolution_unit: match args.resolution_unit {
            UnitArg::Cm => ResUnit::Centimeter,
            UnitArg::Inch => ResUnit::Inch,
            UnitArg::Imagej => ResUnit::ImageJ,
        },
        design: None,
    };
    let dir = out.parent().unwrap_or(std::path::Path::new(""));
    let t = write_plan(dir, &plan).with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "wrote {} and {} (truth: {} counted cells, MAI {:.3})",
        out.display(),
        out.with_extension("json").display(),
        t.summary.n_cells,
        t.summary.mai
    );
    Ok(())
}
