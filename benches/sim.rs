//! Simulator benchmarks: one Stokes time step, a full Stokes relaxation and
//! the fast path, for one free cell at τ = 0.65 and N = 64, 128, 256.
//! Run: `cargo bench --bench sim` (one core: `RAYON_NUM_THREADS=1`).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rouleau::sim::equilibrium::{relax_free_cell_to, FastOptions};
use rouleau::sim::shapes;
use rouleau::sim::stepper::{relax_stokes, CellSystem, StokesOptions};
use std::f64::consts::PI;
use std::hint::black_box;

const R0: f64 = 3e-6;

fn bench(c: &mut Criterion) {
    let tau: f64 = 0.65;
    let mut g = c.benchmark_group("sim");
    g.sample_size(10);
    for n in [64usize, 128, 256] {
        let init = shapes::ellipse(tau, R0, n).unwrap();
        let nd = init.scaled(1.0 / R0);
        let zero = (vec![0.0; n], vec![0.0; n]);
        g.bench_with_input(BenchmarkId::new("stokes_step", n), &n, |b, _| {
            b.iter(|| {
                let sys = CellSystem::assemble(black_box(&nd), 1.0, 0.01);
                black_box(sys.solve(&zero, 0, 0).unwrap())
            })
        });
        g.bench_with_input(BenchmarkId::new("stokes_relaxation", n), &n, |b, _| {
            b.iter(|| {
                relax_stokes(
                    std::slice::from_ref(black_box(&init)),
                    &[4e-19],
                    1e-3,
                    &StokesOptions::default(),
                    None,
                )
                .unwrap()
            })
        });
        let (l, a) = (2.0 * PI * R0 / tau.sqrt(), PI * R0 * R0);
        g.bench_with_input(BenchmarkId::new("fast_path", n), &n, |b, _| {
            b.iter(|| {
                relax_free_cell_to(black_box(&init), l, a, 0, &FastOptions::default()).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
