//! Inversion benchmarks: 100 amplitudes inverted (a) from the shipped
//! amplitude tables alone (`models/tables`, τ = 0.625 interpolated between
//! the 0.60 and 0.65 tables, τ-range interval 0.60–0.65) — the target
//! is under 0.1 s — and (b) with the simulator refinement warm from the disk
//! cache: the cache is filled in the setup by a deterministic stand-in
//! simulator (a smooth saturating A(ε) with a threshold; the real
//! `FastDoubletSimulator` takes seconds per doublet today and mostly ends
//! unconverged above threshold, so it cannot fill a cache in a bench setup).
//! (b) measures what a second run costs: cache reads, Brent, the interval.
//! Run: `cargo bench --bench invert`.

use criterion::{criterion_group, criterion_main, Criterion};
use rouleau::error::Result;
use rouleau::inverse::{
    invert_rows, read_table_dir, AmplitudeMeasure, DiskCache, DoubletSimulator, GroupKey,
    InvertSettings, Measurement, PairKey, RefineSettings, SimPoint, SimulatorProvider,
    SolveSettings, TableProvider,
};
use rouleau::io::contours::CellContour;
use std::hint::black_box;
use std::path::Path;

/// A stand-in with the shape of the tables' curves: threshold at 1.5 µJ/m²,
/// saturating near 1.15 µm; carries a 2×128-point contour like a real doublet.
struct StandIn;

impl DoubletSimulator for StandIn {
    fn version(&self) -> String {
        "bench-stand-in-1".into()
    }
    fn equilibrium(&self, _: &PairKey, eps: f64, _: Option<&[CellContour]>) -> Result<SimPoint> {
        let a = if eps <= 1.5 {
            0.0
        } else {
            1.15 * (1.0 - (-(eps - 1.5) / 1.2).exp())
        };
        let contour = |cell| CellContour {
            cell,
            points_um: (0..128).map(|i| [i as f64, eps]).collect(),
        };
        Ok(SimPoint::amplitude_only(
            eps,
            a,
            -eps,
            vec![contour(0), contour(1)],
        ))
    }
}

fn rows() -> Vec<Measurement> {
    (0..100)
        .map(|i| {
            let group = GroupKey {
                agent: Some("dextran".into()),
                concentration_mg_ml: Some(10.0 * (i % 5) as f64),
                label: None,
            };
            // 0.15 .. 1.1 µm: above the flat resolution, below saturation.
            Measurement::amplitude_only(i + 1, 0.15 + 0.0096 * i as f64, group)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let tables = read_table_dir(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/models/tables")),
        AmplitudeMeasure::AmplitudeFixed,
        None,
    )
    .expect("models/tables");
    let settings = InvertSettings {
        tau: (0.625, 0.625),
        tau_range: Some((0.60, 0.65)),
        ..Default::default()
    };
    let rows = rows();
    let mut g = c.benchmark_group("invert");
    g.sample_size(20);
    let table_provider = TableProvider {
        tables: tables.clone(),
    };
    g.bench_function("tables_100", |b| {
        b.iter(|| {
            black_box(invert_rows(
                black_box(&rows),
                &table_provider,
                &settings,
                &|| {},
            ))
        })
    });

    let dir = std::env::temp_dir().join(format!("rouleau-bench-cache-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let sim_settings = InvertSettings {
        solve: SolveSettings {
            tol_uj_m2: 1e-3,
            ..settings.solve
        },
        ..settings.clone()
    };
    {
        // Setup: one run fills the disk cache.
        let cache = DiskCache::new(&dir);
        let p = SimulatorProvider::new(tables.clone(), &StandIn, &cache, RefineSettings::default());
        let rep = invert_rows(&rows, &p, &sim_settings, &|| {});
        let refined = rep
            .rows
            .iter()
            .filter(|r| r.curve == Some(rouleau::inverse::curve::CurveSource::Simulator))
            .count();
        eprintln!(
            "cache filled: {} equilibria; {refined} of {} rows refined on the simulator",
            p.simulations(),
            rep.rows.len()
        );
    }
    g.bench_function("simulator_warm_cache_100", |b| {
        b.iter(|| {
            // A fresh provider and cache handle per run: every point is read from disk.
            let cache = DiskCache::new(&dir);
            let p =
                SimulatorProvider::new(tables.clone(), &StandIn, &cache, RefineSettings::default());
            let rep = invert_rows(black_box(&rows), &p, &sim_settings, &|| {});
            assert_eq!(p.simulations(), 0, "warm cache");
            black_box(rep)
        })
    });
    g.finish();
    std::fs::remove_dir_all(&dir).ok();
}

criterion_group!(benches, bench);
criterion_main!(benches);
