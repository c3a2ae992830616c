//! Rendering speed: 100 images of 576×576 (doublets and rouleaux, 16-bit,
//! Poisson + read noise, distractors) on one core — the target
//! is under 10 s. Encoding is left out (see `encode_tiff_576` for it).

use criterion::{criterion_group, criterion_main, Criterion};
use rouleau::io::tiff_write::{encode_tiff, Pages, ResUnit, TiffCompression, TiffMeta};
use rouleau::render::set::{plan_set, SetItem, SetSettings};

fn items() -> Vec<SetItem> {
    plan_set(&SetSettings {
        count: 100,
        seed: 7,
        size_px: 576,
        stack_pages: 1,
        ..SetSettings::default()
    })
    .expect("plan")
}

fn bench(c: &mut Criterion) {
    let items = items();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    g.bench_function("100_images_576x576_one_core", |b| {
        b.iter(|| {
            pool.install(|| {
                for it in &items {
                    std::hint::black_box(it.job.render(&it.file).expect("render"));
                }
            })
        })
    });
    let r = items[0].job.render("x.tif").expect("render");
    g.bench_function("encode_tiff_576_deflate", |b| {
        b.iter(|| {
            encode_tiff(
                Pages {
                    data: &r.pages,
                    width: 576,
                    height: 576,
                    bits: items[0].job.camera.bits,
                },
                &TiffMeta {
                    pixel_um: 0.25,
                    z_step_um: None,
                    unit: ResUnit::Centimeter,
                    compression: TiffCompression::Deflate,
                },
            )
            .expect("encode")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
