//! The hostile corpus, generated (nothing binary is checked in): truncated
//! and corrupted images, decompression bombs of each kind (many pages on
//! one strip, a huge strip that inflates from a few bytes, a PNG that
//! declares gigapixels, dimensions beyond the file), special files (FIFO,
//! dangling symlink, empty file), malformed CSVs and contours.

use std::io::Write;
use std::path::{Path, PathBuf};

/// A classic little-endian TIFF whose `pages` directories all point at
/// one strip of `w` x `h` 16-bit pixels compressed with `compression`
/// (1 none, 8 Deflate, 50000 Zstd); `strip` is the stored strip.
pub fn tiff_sharing_one_strip(
    w: u32,
    h: u32,
    pages: usize,
    compression: u16,
    strip: &[u8],
) -> Vec<u8> {
    let mut out = b"II*\0\0\0\0\0".to_vec();
    let strip_off = out.len() as u32;
    out.extend_from_slice(strip);
    if out.len() % 2 == 1 {
        out.push(0);
    }
    let entries: [(u16, u16, u32); 9] = [
        (256, 4, w),
        (257, 4, h),
        (258, 3, 16),
        (259, 3, compression as u32),
        (262, 3, 1),
        (273, 4, strip_off),
        (277, 3, 1),
        (278, 4, h),
        (279, 4, strip.len() as u32),
    ];
    let ifd_len = 2 + 12 * entries.len() + 4;
    let first = out.len();
    out[4..8].copy_from_slice(&(first as u32).to_le_bytes());
    for i in 0..pages {
        let next = if i + 1 < pages {
            (first + (i + 1) * ifd_len) as u32
        } else {
            0
        };
        out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
        for (tag, typ, val) in entries {
            out.extend_from_slice(&tag.to_le_bytes());
            out.extend_from_slice(&typ.to_le_bytes());
            out.extend_from_slice(&1u32.to_le_bytes());
            if typ == 3 {
                out.extend_from_slice(&(val as u16).to_le_bytes());
                out.extend_from_slice(&[0, 0]);
            } else {
                out.extend_from_slice(&val.to_le_bytes());
            }
        }
        out.extend_from_slice(&next.to_le_bytes());
    }
    out
}

fn deflate(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

/// A PNG header declaring `w` x `h` 8-bit gray pixels, with a tiny IDAT.
fn png_declaring(w: u32, h: u32) -> Vec<u8> {
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        c.extend_from_slice(kind);
        c.extend_from_slice(data);
        let mut crc = flate2::Crc::new();
        crc.update(kind);
        crc.update(data);
        c.extend_from_slice(&crc.sum().to_be_bytes());
        c
    };
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    out.extend(chunk(b"IHDR", &ihdr));
    out.extend(chunk(b"IDAT", &deflate(&vec![0u8; 1 << 16])));
    out.extend(chunk(b"IEND", &[]));
    out
}

/// Write the corpus into `dir` (created); returns the good image's path.
pub fn write_corpus(dir: &Path, good_tif: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let good = std::fs::read(good_tif).unwrap();
    let w = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();
    w("good.tif", &good);
    // Truncations and corruptions of a good file.
    for cut in [0usize, 7, 64, good.len() / 3, good.len() - 1] {
        w(&format!("trunc_{cut}.tif"), &good[..cut]);
    }
    let mut flipped = good.clone();
    for b in flipped.iter_mut().skip(8).step_by(97) {
        *b ^= 0xA5;
    }
    w("flipped.tif", &flipped);
    w(
        "random.tif",
        &(0..5000u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect::<Vec<_>>(),
    );
    w(
        "lif_garbage.lif",
        b"\x70\0\0\0garbage that is not a LIF header at all",
    );
    // Bombs: 300 pages on one Deflate strip of 4096^2 u16 (tens of kB).
    let zeros = vec![0u8; 4096 * 4096 * 2];
    w(
        "bomb_pages_deflate.tif",
        &tiff_sharing_one_strip(4096, 4096, 300, 8, &deflate(&zeros)),
    );
    // One 30000 x 30000 Zstd strip of a few kB.
    let big = zstd::encode_all(&vec![0u8; 1 << 20][..], 19).unwrap();
    w(
        "bomb_zstd.tif",
        &tiff_sharing_one_strip(30000, 30000, 1, 50000, &big),
    );
    // Uncompressed dimensions far beyond the file.
    w(
        "bomb_dims.tif",
        &tiff_sharing_one_strip(100_000, 100_000, 1, 1, &[0u8; 64]),
    );
    w("bomb.png", &png_declaring(60_000, 60_000));
    // Special files among images.
    let special = dir.join("special");
    std::fs::create_dir_all(&special).unwrap();
    std::fs::write(special.join("good.tif"), &good).unwrap();
    let fifo = special.join("fifo.tif");
    let _ = std::fs::remove_file(&fifo);
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let _ = std::os::unix::fs::symlink(special.join("nowhere.tif"), special.join("dangling.tif"));
    w("empty.tif", b"");
    // Malformed inputs of invert and of the contour readers.
    w(
        "invert_bad.csv",
        b"amplitude_um,tau1,tau2,concentration_mg_ml,amplitude_min_um,amplitude_max_um\n\
          0.5,NaN,0.6,,,\n0.5,0.6,,,,\n0.5,,,forty,,\n0.5,,,,0.9,0.2\n",
    );
    w(
        "invert_ragged.csv",
        b"amplitude_um,group\n0.5\n\"unterminated,1\n",
    );
    w(
        "figure8.csv",
        b"cell,x_um,y_um\n0,0,0\n0,2,2\n0,2,-2\n0,0,0.0001\n0,-2,2\n0,-2,-2\n",
    );
    let mut huge = String::from("cell,x_um,y_um\n");
    for k in 0..64 {
        let a = k as f64 / 64.0 * std::f64::consts::TAU;
        huge += &format!("0,{},{}\n", 4e12 * a.cos(), 2e12 * a.sin());
    }
    w("contour_1e12.csv", huge.as_bytes());
    w(
        "contour_nan.csv",
        b"cell,x_um,y_um\n0,0,0\n0,NaN,1\n0,1,1\n",
    );
    // A run folder whose design names a file it does not hold.
    let run = dir.join("run_dir");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("good.tif"), &good).unwrap();
    std::fs::write(
        run.join("design.csv"),
        "file,agent,concentration_mg_ml,cell_state\ngood.tif,dextran,40,discocyte\nmissing.tif,dextran,40,discocyte\n",
    )
    .unwrap();
    // Output targets: a symlink to a FIFO (a special file of the corpus's
    // own, so that a build that replaces its target harms nothing else).
    let out_fifo = dir.join("out.fifo");
    assert!(std::process::Command::new("mkfifo")
        .arg(&out_fifo)
        .status()
        .unwrap()
        .success());
    let _ = std::os::unix::fs::symlink(&out_fifo, dir.join("out_to_fifo.csv"));
    dir.join("good.tif")
}
