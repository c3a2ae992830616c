//! Truncated and corrupted LIF and LSM files (and the OME/ImageJ TIFFs the
//! tests write): every cut and every seeded corruption gives a clear error
//! or a readable file, never a panic or a hang. The corpus is made here,
//! from the test writers, so it needs no stored files.

mod common;
use common::formats::{imagej_hyperstack, lif_bytes, lsm_bytes, ome_tiff, LifDim, LifImage};
use rand::{Rng, SeedableRng};
use rouleau::io::source::{ImageSource, PlaneIndex};
use rouleau::raster::Gray;
use std::path::Path;

fn plane(w: usize, h: usize, k: usize) -> Gray {
    let mut g = Gray::zeros(w, h);
    for (i, v) in g.data.iter_mut().enumerate() {
        *v = ((i * 31 + k * 7) % 4000) as f32;
    }
    g
}

fn lif() -> Vec<u8> {
    lif_bytes(&[
        LifImage {
            name: "XZ".into(),
            luts: vec!["Green", "Gray"],
            dims: vec![
                LifDim {
                    id: 1,
                    n: 24,
                    length: 2.3e-6,
                    unit: "m",
                },
                LifDim {
                    id: 3,
                    n: 8,
                    length: 2.1e-6,
                    unit: "m",
                },
            ],
            bits: 16,
            planar_channels: true,
            value: |c, i| (c * 500 + i[0] * 9 + i[1] * 40) as u16,
        },
        LifImage {
            name: "XY".into(),
            luts: vec!["Red"],
            dims: vec![
                LifDim {
                    id: 1,
                    n: 16,
                    length: 3.0e-6,
                    unit: "m",
                },
                LifDim {
                    id: 2,
                    n: 16,
                    length: 3.0e-6,
                    unit: "m",
                },
                LifDim {
                    id: 4,
                    n: 2,
                    length: 1.0,
                    unit: "s",
                },
            ],
            bits: 8,
            planar_channels: true,
            value: |_, i| (i[0] + i[1] * 3 + i[2]) as u16,
        },
    ])
}

fn lsm() -> Vec<u8> {
    let planes: Vec<Vec<Gray>> = (0..3)
        .map(|z| (0..2).map(|c| plane(20, 12, 2 * z + c)).collect())
        .collect();
    lsm_bytes(&planes, 16, [0.2, 0.2, 1.0], 0)
}

/// Open and read every plane; returns the number of errors met, counting a
/// damaged directory (said in the warnings) as one. Panics propagate.
fn exercise(bytes: Vec<u8>) -> usize {
    let Ok(mut src) = ImageSource::from_bytes(bytes, Path::new("cut"), None, 0.25) else {
        return 1;
    };
    let mut errors = 0;
    for s in src.series.clone() {
        errors += s
            .calibration
            .warnings
            .iter()
            .filter(|w| w.contains("cannot be read"))
            .count();
        let d = s.dims;
        // Bounded: corrupted sizes must not make this loop long.
        assert!(d.channels * d.planes_per_channel() <= 1 << 20, "{d:?}");
        for channel in 0..d.channels.min(8) {
            for z in 0..d.z.min(8) {
                for t in 0..d.t.min(4) {
                    let at = PlaneIndex {
                        channel,
                        z,
                        t,
                        tile: 0,
                    };
                    match src.read_plane(s.index, at) {
                        Ok(g) => assert_eq!(g.data.len(), g.width * g.height),
                        Err(e) => {
                            assert!(!e.to_string().is_empty());
                            errors += 1;
                        }
                    }
                }
            }
        }
    }
    errors
}

fn corpus(name: &str, good: Vec<u8>, seed: u64) {
    assert_eq!(exercise(good.clone()), 0, "{name}: the intact file reads");
    let n = good.len();
    // Every cut in the first 600 bytes (headers, XML, directories), then every 97th byte.
    let cuts: Vec<usize> = (0..n.min(600)).chain((600..n).step_by(97)).collect();
    let mut cut_errors = 0;
    for &cut in &cuts {
        if exercise(good[..cut].to_vec()) > 0 {
            cut_errors += 1;
        } else {
            eprintln!("{name}: cut at {cut} of {n} reads without error");
        }
    }
    // A file cut anywhere loses pixels or structure: every cut must say so
    // (an error, or a warning that a directory cannot be read).
    assert_eq!(
        cut_errors,
        cuts.len(),
        "{name}: a truncated file read without error"
    );
    // Seeded corruption: 1–8 random bytes overwritten, 3000 times.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..3000 {
        let mut b = good.clone();
        for _ in 0..rng.random_range(1..=8) {
            let i = if rng.random_bool(0.7) {
                rng.random_range(0..n.min(2048))
            } else {
                rng.random_range(0..n)
            };
            b[i] = rng.random();
        }
        exercise(b);
    }
}

#[test]
fn truncated_and_corrupted_lif_files_fail_clearly() {
    corpus("lif", lif(), 11);
    // Named errors for the common cases.
    let good = lif();
    let e =
        ImageSource::from_bytes(good[..20].to_vec(), Path::new("a.lif"), None, 0.25).unwrap_err();
    assert!(e.to_string().contains("LIF XML header declares"), "{e}");
    let mut src = ImageSource::from_bytes(
        good[..good.len() - 100].to_vec(),
        Path::new("b.lif"),
        None,
        0.25,
    )
    .unwrap();
    let e = src
        .read_plane(
            1,
            PlaneIndex {
                channel: 0,
                z: 0,
                t: 1,
                tile: 0,
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("truncated"), "{e}");
    // An XML that declares more samples than its memory block holds.
    let utf16 = |t: &str| -> Vec<u8> { t.encode_utf16().flat_map(|u| u.to_le_bytes()).collect() };
    let (from, to) = (
        utf16("NumberOfElements=\"24\""),
        utf16("NumberOfElements=\"99\""),
    );
    let mut big = good.clone();
    let i = big.windows(from.len()).position(|w| w == from).unwrap();
    big[i..i + to.len()].copy_from_slice(&to);
    let mut src = ImageSource::from_bytes(big, Path::new("c.lif"), None, 0.25).unwrap();
    let p = src.series[0].problem.clone().unwrap();
    assert!(
        p.contains("declares 1584 samples") && p.contains("holds 768 bytes"),
        "{p}"
    );
    assert!(src
        .read_plane(
            0,
            PlaneIndex {
                channel: 0,
                z: 0,
                t: 0,
                tile: 0
            }
        )
        .is_err());
}

#[test]
fn truncated_and_corrupted_lsm_files_fail_clearly() {
    corpus("lsm", lsm(), 12);
}

#[test]
fn truncated_and_corrupted_ome_and_imagej_files_fail_clearly() {
    let planes: Vec<Vec<Gray>> = (0..2)
        .map(|c| (0..2).map(|z| plane(16, 10, 2 * c + z)).collect())
        .collect();
    corpus("ome", ome_tiff(&planes, 0.2, "µm"), 13);
    corpus("imagej", imagej_hyperstack(&planes, 0.2), 14);
}
