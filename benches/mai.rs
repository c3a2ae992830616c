//! `rouleau mai` speed: one top-view field analysed end to end on one core
//! (preparation, membranes, pieces and their cuts, watershed, contact
//! profiles, clusters), a 576 × 576 field (the paper's 144 µm at
//! 4 px/µm) and a 1024 × 1024 one, both rendered once with the same
//! seeded plan (2 × 10⁴ cells/mm² targeted, half of them aggregated).
//! Targets: < 0.2 s and < 1 s. Figures go in `docs/mai.md`.
//!
//! Run: `cargo bench --bench mai`.

use criterion::{criterion_group, criterion_main, Criterion};
use rouleau::raster::Gray;
use rouleau::render::top_view::set::{plan_mai_set, MaiSetSettings};
use rouleau::topview::field::analyze_field;
use rouleau::topview::settings::MaiSettings;

fn field(size_px: usize) -> Gray {
    let mut plan = plan_mai_set(&MaiSetSettings {
        count: 1,
        seed: 5,
        size_px,
        pixel_um: Some(0.25),
    })
    .unwrap()
    .remove(0);
    plan.field.density_per_mm2 = 2.0e4;
    plan.field.aggregated_fraction = 0.5;
    let page = plan.build().unwrap().render().unwrap();
    Gray {
        width: size_px,
        height: size_px,
        data: page.iter().map(|&v| v as f32).collect(),
    }
}

fn bench(c: &mut Criterion) {
    let s = MaiSettings::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut g = c.benchmark_group("mai");
    g.sample_size(20);
    for size in [576, 1024] {
        let page = field(size);
        let n = analyze_field(&page, 0.25, &s).unwrap().0.summary.n_cells;
        assert!(n > 100, "the bench field must hold cells ({n})");
        g.bench_function(format!("mai {size}x{size}, one core"), |b| {
            pool.install(|| b.iter(|| analyze_field(&page, 0.25, &s).unwrap().0.summary.mai))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
