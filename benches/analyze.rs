//! `rouleau analyze` speed: one 576×576 16-bit image end to end (TIFF
//! decode from memory, segmentation, thinning, graph, fits) on one core,
//! LZW-compressed and uncompressed (the difference is the LZW decode: the
//! noisy 16-bit field barely compresses, 470 of 664 kB, and `weezl` spends
//! ~15 ns per code on it), and a 100-image batch on the rayon pool.
//!
//! The one-core cases run inside a one-thread rayon pool entered once
//! around the timing loop: entering it for every
//! iteration also timed a worker's wake-up, ≈ 0.06 ms an image here, which
//! is not part of analysing one (a batch's workers stay busy).
//!
//! Figures and how they were measured: `docs/performance.md`.
//!
//! Run: `cargo bench --bench analyze`.

#[path = "../tests/common/draw.rs"]
mod draw;

use criterion::{criterion_group, criterion_main, Criterion};
use rayon::prelude::*;
use rouleau::analysis::{analyze_page, AnalyzeSettings};
use rouleau::io::image_read::decode_image_bytes;
use rouleau::raster::Gray;
use std::path::Path;

const PX: f64 = 0.25;

/// A 576×576 field with two doublets, a rouleau of 4 and a lone cell.
fn field(seed: u64) -> Gray {
    let mut lines = Vec::new();
    lines.extend(
        draw::doublet("sigmoid", 1.0, 8.0, 2.0, 20.0, 30.0)
            .placed(0.4, [24.0, 30.0], [0.0, 0.0])
            .lines,
    );
    lines.extend(draw::doublet("bulge", 1.2, 8.0, 2.0, 90.0, 40.0).lines);
    lines.extend(draw::rouleau(4, 2.5, 8.0, 0.5, 30.0, 100.0).lines);
    lines.extend(draw::lone_cell(8.0, 2.0, 110.0, 110.0).lines);
    let scene = draw::Scene { lines };
    // Render only near the membranes (the far field is background + noise).
    scene.render(576, 576, PX, 0.15, 40.0, seed)
}

fn tiff_bytes(g: &Gray) -> Vec<u8> {
    tiff_bytes_with(g, tiff::encoder::Compression::Lzw)
}

fn tiff_bytes_with(g: &Gray, compression: tiff::encoder::Compression) -> Vec<u8> {
    use tiff::encoder::{colortype, TiffEncoder};
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut buf)
        .unwrap()
        .with_compression(compression);
    let data: Vec<u16> = g
        .data
        .iter()
        .map(|v| v.clamp(0.0, 65535.0) as u16)
        .collect();
    enc.write_image::<colortype::Gray16>(g.width as u32, g.height as u32, &data)
        .unwrap();
    buf.into_inner()
}

fn one_image(bytes: &[u8], settings: &AnalyzeSettings) -> usize {
    let f = decode_image_bytes(bytes, Path::new("bench.tif"), Some(PX), PX).unwrap();
    let page = f.pages[0].as_ref().unwrap();
    let r = analyze_page(page, f.pixel_um, settings).unwrap();
    r.aggregates.iter().map(|a| a.interfaces.len()).sum()
}

fn bench(c: &mut Criterion) {
    let settings = AnalyzeSettings::default();
    let image = field(1);
    let bytes = tiff_bytes(&image);
    assert_eq!(
        one_image(&bytes, &settings),
        5,
        "the bench image must give 5 interfaces"
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    c.bench_function("analyze 576x576 u16, one core", |b| {
        pool.install(|| b.iter(|| one_image(&bytes, &settings)))
    });
    let raw = tiff_bytes_with(&image, tiff::encoder::Compression::Uncompressed);
    assert_eq!(one_image(&raw, &settings), 5);
    c.bench_function("analyze 576x576 u16 uncompressed, one core", |b| {
        pool.install(|| b.iter(|| one_image(&raw, &settings)))
    });
    let batch: Vec<Vec<u8>> = (0..100)
        .map(|k| {
            if k % 10 == 0 {
                tiff_bytes(&field(k))
            } else {
                bytes.clone()
            }
        })
        .collect();
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    g.bench_function("analyze 100 images, all cores", |b| {
        b.iter(|| {
            batch
                .par_iter()
                .map(|x| one_image(x, &settings))
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
