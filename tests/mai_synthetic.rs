//! `rouleau mai` against rendered truth: the acceptance figures of the
//! microscopic aggregation index on fields the analysis was not tuned on.
//!
//! Twelve 576 × 576 fields spanning target densities 0.8–2.8 × 10⁴
//! cells/mm² and target aggregated fractions 0.05–0.9, each with its own
//! optics and detector drawn from seeds the development never used (PSF σ
//! 0.18–0.30 µm, 15–120 photons per membrane, pixel 0.200–0.300 µm, 8 or
//! 16 bit). Per image: |MAI − truth| (median ≤ 0.03, 90th percentile ≤
//! 0.06 over the fields); per cell: the truth's counted cells matched to
//! the analysis's cells (an analysed cell matches the truth cell its
//! centroid falls in; a truth cell with no or two matches is wrong), the
//! aggregated/single verdict right for ≥ 95 %; the counted cells within 3 %
//! in every field. Print the figures with
//! `cargo test --release --test mai_synthetic -- --nocapture`.

use rayon::prelude::*;
use rouleau::raster::Gray;
use rouleau::render::top_view::geometry::scan_fill;
use rouleau::render::top_view::set::{plan_mai_set, MaiSetSettings, TopViewPlan, GUARD_UM};
use rouleau::render::top_view::truth::measure;
use rouleau::topview::criterion::ContactCriterion;
use rouleau::topview::field::analyze_field;
use rouleau::topview::settings::MaiSettings;

struct Score {
    file: String,
    density: f64,
    truth_mai: f64,
    mai: f64,
    truth_cells: usize,
    cells: usize,
    right: usize,
}

fn plans() -> Vec<TopViewPlan> {
    let mut plans = plan_mai_set(&MaiSetSettings {
        count: 12,
        seed: 20_251_219,
        size_px: 576,
        pixel_um: None,
    })
    .unwrap();
    // A grid over density and aggregated fraction; the optics stay as drawn.
    for (k, p) in plans.iter_mut().enumerate() {
        let density = [0.8e4, 1.6e4, 2.8e4][k / 4];
        p.field.density_per_mm2 = density;
        p.field.aggregated_fraction = [0.05, 0.35, 0.65, 0.9][k % 4];
        if density > 2.2e4 {
            p.field = p.field.dense();
        }
    }
    plans
}

fn score(plan: &TopViewPlan, s: &MaiSettings) -> Score {
    let job = plan.build().unwrap();
    let page = job.render().unwrap();
    let cam = &job.camera;
    let (w, h, p) = (cam.width_px, cam.height_px, cam.pixel_um);
    let truth = measure(
        &job.scene,
        &job.optics,
        cam,
        &ContactCriterion::default(),
        GUARD_UM,
    );
    let g = Gray {
        width: w,
        height: h,
        data: page.iter().map(|&v| v as f32).collect(),
    };
    let (a, _) = analyze_field(&g, p, s).unwrap();
    // Which truth cell each pixel centre lies in.
    let mut owner = vec![0usize; w * h];
    for (k, c) in job.scene.cells.iter().enumerate() {
        let px: Vec<[f64; 2]> = c.outline_um.iter().map(|q| [q[0] / p, q[1] / p]).collect();
        for (row, c0, c1) in scan_fill(&px, w, h) {
            for col in c0..=c1 {
                owner[row * w + col] = k + 1;
            }
        }
    }
    let mut hits: Vec<Vec<bool>> = vec![Vec::new(); job.scene.cells.len() + 1];
    for c in &a.cells {
        let (x, y) = (c.x_px.round() as usize, c.y_px.round() as usize);
        hits[owner[y.min(h - 1) * w + x.min(w - 1)]].push(c.aggregated);
    }
    let right = truth
        .cells
        .iter()
        .filter(|c| c.record.counted)
        .filter(|c| hits[c.record.cell] == [c.record.aggregated])
        .count();
    Score {
        file: plan.file.clone(),
        density: truth.summary.density_per_mm2,
        truth_mai: truth.summary.mai,
        mai: a.summary.mai,
        truth_cells: truth.summary.n_cells,
        cells: a.summary.n_cells,
        right,
    }
}

#[test]
fn mai_matches_rendered_truth_across_densities_and_fractions() {
    let s = MaiSettings::default();
    let scores: Vec<Score> = plans().par_iter().map(|p| score(p, &s)).collect();
    let mut errors: Vec<f64> = scores.iter().map(|x| (x.mai - x.truth_mai).abs()).collect();
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    let median = 0.5 * (errors[(n - 1) / 2] + errors[n / 2]);
    // The 90th percentile by the nearest rank.
    let p90 = errors[((0.9 * n as f64).ceil() as usize).clamp(1, n) - 1];
    let (truth_cells, right): (usize, usize) = scores
        .iter()
        .fold((0, 0), |(t, r), x| (t + x.truth_cells, r + x.right));
    let per_cell = right as f64 / truth_cells as f64;
    for x in &scores {
        println!(
            "{}: {:.0} cells/mm², MAI truth {:.3} measured {:.3}, cells {} / {}, per cell {:.3}",
            x.file,
            x.density,
            x.truth_mai,
            x.mai,
            x.cells,
            x.truth_cells,
            x.right as f64 / x.truth_cells as f64
        );
    }
    println!(
        "|MAI − truth|: median {median:.4}, 90th percentile {p90:.4}; per cell right {per_cell:.4} \
         ({right} of {truth_cells})"
    );
    // The fields span what the set promises.
    let truths: Vec<f64> = scores.iter().map(|x| x.truth_mai).collect();
    assert!(truths.iter().any(|&m| m < 0.2) && truths.iter().any(|&m| m > 0.8));
    assert!(
        scores.iter().any(|x| x.density > 2.5e4),
        "no field near the paper's density"
    );
    assert!(median <= 0.03, "median |MAI − truth| {median}");
    assert!(p90 <= 0.06, "90th percentile |MAI − truth| {p90}");
    assert!(per_cell >= 0.95, "per-cell right {per_cell}");
    for x in &scores {
        let rel = (x.cells as f64 / x.truth_cells as f64 - 1.0).abs();
        assert!(
            rel <= 0.03,
            "{}: {} cells for {}",
            x.file,
            x.cells,
            x.truth_cells
        );
    }
}
