//! Writing test TIFFs with the `tiff` encoder (independent of the renderer).
#![allow(dead_code)]

use rouleau::raster::Gray;
use std::path::{Path, PathBuf};
use tiff::encoder::{colortype, Compression, Rational, TiffEncoder};
use tiff::tags::{ResolutionUnit, Tag};

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rouleau-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// How the pixel size is stored.
pub enum Res {
    None,
    /// ImageJ description with unit=micron and XResolution = 1/pixel.
    Imagej(f64),
    /// ResolutionUnit = cm, XResolution = 1e4/pixel.
    Centimetre(f64),
}

fn set_res<W: std::io::Write + std::io::Seek, C: colortype::ColorType>(
    img: &mut tiff::encoder::ImageEncoder<'_, W, C, tiff::encoder::TiffKindStandard>,
    res: &Res,
    pages: usize,
) {
    match res {
        Res::None => {}
        Res::Imagej(px) => {
            let desc =
                format!("ImageJ=1.54f\nimages={pages}\nslices={pages}\nunit=micron\nspacing=0.5\n");
            img.encoder()
                .write_tag(Tag::ImageDescription, desc.as_str())
                .unwrap();
            img.resolution(
                ResolutionUnit::None,
                Rational {
                    n: (1e6 / px) as u32,
                    d: 1_000_000,
                },
            );
        }
        Res::Centimetre(px) => {
            img.resolution(
                ResolutionUnit::Centimeter,
                Rational {
                    n: (1e4 / px * 1000.0) as u32,
                    d: 1000,
                },
            );
        }
    }
}

/// Write 16-bit pages.
pub fn write_u16(path: &Path, pages: &[Gray], compression: Compression, res: Res) {
    let f = std::fs::File::create(path).unwrap();
    let mut enc = TiffEncoder::new(f).unwrap().with_compression(compression);
    for p in pages {
        let data: Vec<u16> = p
            .data
            .iter()
            .map(|v| v.clamp(0.0, 65535.0) as u16)
            .collect();
        let mut img = enc
            .new_image::<colortype::Gray16>(p.width as u32, p.height as u32)
            .unwrap();
        set_res(&mut img, &res, pages.len());
        img.write_data(&data).unwrap();
    }
}

/// Write one 8-bit page (values scaled by `scale`).
pub fn write_u8(path: &Path, page: &Gray, scale: f32, compression: Compression, res: Res) {
    let f = std::fs::File::create(path).unwrap();
    let mut enc = TiffEncoder::new(f).unwrap().with_compression(compression);
    let data: Vec<u8> = page
        .data
        .iter()
        .map(|v| (v * scale).clamp(0.0, 255.0) as u8)
        .collect();
    let mut img = enc
        .new_image::<colortype::Gray8>(page.width as u32, page.height as u32)
        .unwrap();
    set_res(&mut img, &res, 1);
    img.write_data(&data).unwrap();
}

/// Write one 32-bit float page.
pub fn write_f32(path: &Path, page: &Gray) {
    let f = std::fs::File::create(path).unwrap();
    let mut enc = TiffEncoder::new(f).unwrap();
    enc.write_image::<colortype::Gray32Float>(page.width as u32, page.height as u32, &page.data)
        .unwrap();
}
