//! Adhering-aggregate benchmarks: a doublet
//! equilibrium on the fast path at N = 128 (τ 0.65/0.65 below and above the
//! buckling threshold, from the paper's start), a 7-cell rouleau, and a
//! 34-point sweep (0–8.25 µJ/m² step 0.25), as an upward continuation
//! (sequential, warm-started) and as independent points (rayon); and the
//! Stokes path with adhesion: 20 time steps of a doublet at N = 128 from the
//! paper's start (the cost of a step; whole relaxations take 100–500
//! steps, README; e.g. `rouleau simulate --cells 2 --tau 0.50,0.65
//! --eps-uj-m2 1.16 --dynamics stokes`). Figures and how they
//! were measured: `docs/performance.md`.
//! Run: `cargo bench --bench aggregate` (one core: `RAYON_NUM_THREADS=1`;
//! the sweep's continuation is sequential by nature, so threads do not help it).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rouleau::model::RbcModel;
use rouleau::sim::aggregate::stokes::relax_aggregate_stokes;
use rouleau::sim::aggregate::{relax_aggregate, AggregateParams};
use rouleau::sim::stepper::StokesOptions;
use rouleau::sim::sweep::{run_sweep, Continuation};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = RbcModel::default();
    let mut g = c.benchmark_group("aggregate");
    g.sample_size(10);
    for eps in [1.0, 3.0, 6.0] {
        let p = AggregateParams {
            tau: vec![0.65],
            eps_ad_uj_m2: eps,
            ..AggregateParams::default()
        };
        g.bench_with_input(BenchmarkId::new("doublet_n128", eps), &eps, |b, _| {
            b.iter(|| relax_aggregate(black_box(&model), &p).unwrap())
        });
    }
    let seven = AggregateParams {
        cells: 7,
        tau: vec![0.65],
        eps_ad_uj_m2: 3.0,
        ..AggregateParams::default()
    };
    g.bench_function("rouleau7_n128_eps3", |b| {
        b.iter(|| relax_aggregate(black_box(&model), &seven).unwrap())
    });
    let eps: Vec<f64> = (0..34).map(|k| 0.25 * k as f64).collect();
    let base = AggregateParams {
        tau: vec![0.65],
        ..AggregateParams::default()
    };
    g.bench_function("sweep34_up", |b| {
        b.iter(|| run_sweep(&model, &base, black_box(&eps), Continuation::Up, &|| {}).unwrap())
    });
    g.bench_function("sweep34_independent", |b| {
        b.iter(|| {
            run_sweep(
                &model,
                &base,
                black_box(&eps),
                Continuation::Independent,
                &|| {},
            )
            .unwrap()
        })
    });
    let doublet = AggregateParams {
        tau: vec![0.65],
        eps_ad_uj_m2: 3.0,
        ..AggregateParams::default()
    };
    let twenty = StokesOptions {
        max_steps: 20,
        ..StokesOptions::default()
    };
    g.bench_function("stokes_doublet_n128_eps3_20_steps", |b| {
        b.iter(|| relax_aggregate_stokes(black_box(&model), &doublet, &twenty, None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
