//! Reading TIFF/PNG (bit depths, compressions, pixel-size tags, stacks) and
//! bad input: every bad file is a clear row error, never a panic.

mod common;
use common::draw::{doublet, Scene};
use common::tiff_fixture::{temp_dir, write_f32, write_u16, write_u8, Res};
use rouleau::analysis::batch::{analyze_file, BatchSettings, PageReport, PageSelect};
use rouleau::io::image_read::read_image_file;
use rouleau::io::page_origin::PageOrigin;
use rouleau::io::pixel_size::PixelSizeSource;
use rouleau::raster::Gray;
use std::path::Path;
use tiff::encoder::{Compression, DeflateLevel};

fn settings(page: PageSelect) -> BatchSettings {
    BatchSettings {
        page,
        default_pixel_um: 0.25,
        ..BatchSettings::default()
    }
}

fn none(_: &Path, _: &PageOrigin, _: &Gray, _: &rouleau::analysis::PageAnalysis) {}

fn scene() -> Scene {
    doublet("bulge", 1.0, 8.0, 2.0, 6.0, 10.0)
}

fn interfaces(r: &PageReport) -> usize {
    r.outcome
        .as_ref()
        .unwrap()
        .iter()
        .map(|a| a.interfaces.len())
        .sum()
}

#[test]
fn bit_depths_compressions_and_pixel_size_sources() {
    let dir = temp_dir("formats");
    let px = 0.2;
    let img = scene().render(90, 90, px, 0.15, 30.0, 1);
    let a = dir.join("a16_lzw_imagej.tif");
    write_u16(
        &a,
        std::slice::from_ref(&img),
        Compression::Lzw,
        Res::Imagej(px),
    );
    let b = dir.join("b8_deflate_cm.tif");
    write_u8(
        &b,
        &img,
        255.0 / 3300.0,
        Compression::Deflate(DeflateLevel::Balanced),
        Res::Centimetre(px),
    );
    let c = dir.join("c32f.tif");
    write_f32(&c, &img);
    let d = dir.join("d16_packbits.tif");
    write_u16(
        &d,
        std::slice::from_ref(&img),
        Compression::Packbits,
        Res::None,
    );
    let fa = read_image_file(&a, None, 0.25).unwrap();
    assert_eq!(fa.pixel_size_source, PixelSizeSource::Imagej);
    assert!((fa.pixel_um - px).abs() < 1e-6, "{}", fa.pixel_um);
    assert_eq!(fa.z_spacing_um, Some(0.5));
    let fb = read_image_file(&b, None, 0.25).unwrap();
    assert_eq!(fb.pixel_size_source, PixelSizeSource::Tiff);
    assert!((fb.pixel_um - px).abs() < 1e-6, "{}", fb.pixel_um);
    let fc = read_image_file(&c, None, 0.25).unwrap();
    assert_eq!(fc.pixel_size_source, PixelSizeSource::Default);
    assert_eq!(fc.pages[0].as_ref().unwrap().data, img.data);
    let fd = read_image_file(&d, Some(0.2), 0.25).unwrap();
    assert_eq!(fd.pixel_size_source, PixelSizeSource::Flag);
    // Every format is analysed to the same single interface.
    for (f, flag) in [(&a, None), (&b, None), (&c, Some(px)), (&d, Some(px))] {
        let mut s = settings(PageSelect::Best);
        s.pixel_um_flag = flag;
        let r = analyze_file(f, &s, &none);
        assert_eq!(r.len(), 1);
        assert_eq!(interfaces(&r[0]), 1, "{}: {:?}", f.display(), r[0].outcome);
    }
}

#[test]
fn best_page_is_the_sharpest_and_all_and_n_select_pages() {
    let dir = temp_dir("stack");
    let sharp = scene().render(90, 90, 0.25, 0.15, 20.0, 2);
    let mut soft = scene().render(90, 90, 0.25, 0.5, 20.0, 3);
    for v in soft.data.iter_mut() {
        *v = 200.0 + (*v - 200.0) * 0.4;
    }
    let path = dir.join("stack.tif");
    write_u16(
        &path,
        &[soft.clone(), soft.clone(), sharp, soft],
        Compression::Lzw,
        Res::Imagej(0.25),
    );
    let best = analyze_file(&path, &settings(PageSelect::Best), &none);
    assert_eq!(best.len(), 1);
    assert_eq!(best[0].origin.page, Some(2));
    assert_eq!(best[0].origin.n_pages, 4);
    let all = analyze_file(&path, &settings(PageSelect::All), &none);
    assert_eq!(
        all.iter().map(|r| r.origin.page).collect::<Vec<_>>(),
        vec![Some(0), Some(1), Some(2), Some(3)]
    );
    let one = analyze_file(&path, &settings(PageSelect::Index(1)), &none);
    assert_eq!(one.len(), 1);
    assert_eq!(one[0].origin.page, Some(1));
    let out = analyze_file(&path, &settings(PageSelect::Index(9)), &none);
    assert!(out[0].outcome.as_ref().unwrap_err().contains("4 page"));
}

fn error_of(path: &Path) -> String {
    let r = analyze_file(path, &settings(PageSelect::Best), &none);
    assert_eq!(r.len(), 1, "{r:?}");
    r[0].outcome.clone().expect_err("expected an error row")
}

#[test]
fn bad_inputs_are_clear_row_errors() {
    let dir = temp_dir("bad");
    let img = scene().render(90, 90, 0.25, 0.15, 20.0, 4);
    let good = dir.join("good.tif");
    write_u16(
        &good,
        std::slice::from_ref(&img),
        Compression::Lzw,
        Res::None,
    );
    let bytes = std::fs::read(&good).unwrap();
    let truncated = dir.join("truncated.tif");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    assert!(!error_of(&truncated).is_empty());
    let text = dir.join("notes.tif");
    std::fs::write(&text, "sample 3, dextran 40 mg/ml\n").unwrap();
    assert!(
        error_of(&text).contains("not a TIFF, LIF or PNG"),
        "{}",
        error_of(&text)
    );
    let empty = dir.join("empty.tif");
    std::fs::write(&empty, b"").unwrap();
    assert!(error_of(&empty).contains("empty file"));
    let blank = dir.join("blank.tif");
    write_u16(
        &blank,
        &[Gray {
            width: 64,
            height: 64,
            data: vec![500.0; 64 * 64],
        }],
        Compression::Uncompressed,
        Res::None,
    );
    assert!(error_of(&blank).contains("blank"), "{}", error_of(&blank));
    let tiny = dir.join("one_pixel.png");
    image::GrayImage::from_raw(1, 1, vec![7])
        .unwrap()
        .save(&tiny)
        .unwrap();
    assert!(error_of(&tiny).contains("too small"), "{}", error_of(&tiny));
    let zero = dir.join("zero_size.tif");
    // A TIFF whose only directory says 0 x 0 pixels.
    let mut z = bytes.clone();
    patch_dimensions(&mut z, 0, 0);
    std::fs::write(&zero, &z).unwrap();
    assert!(!error_of(&zero).is_empty());
}

/// Overwrite ImageWidth/ImageLength (SHORT or LONG) of the first IFD of a little-endian TIFF.
fn patch_dimensions(b: &mut [u8], w: u32, h: u32) {
    let ifd = u32::from_le_bytes([b[4], b[5], b[6], b[7]]) as usize;
    let n = u16::from_le_bytes([b[ifd], b[ifd + 1]]) as usize;
    for k in 0..n {
        let e = ifd + 2 + 12 * k;
        let tag = u16::from_le_bytes([b[e], b[e + 1]]);
        let v = match tag {
            256 => w,
            257 => h,
            _ => continue,
        };
        b[e + 8..e + 12].copy_from_slice(&v.to_le_bytes());
    }
}

#[test]
fn a_stack_with_one_corrupt_page_reports_that_page_and_keeps_the_others() {
    let dir = temp_dir("corrupt");
    let pages: Vec<Gray> = (0..3)
        .map(|k| scene().render(90, 90, 0.25, 0.15, 20.0, 10 + k))
        .collect();
    let path = dir.join("stack.tif");
    write_u16(&path, &pages, Compression::Lzw, Res::None);
    // Point page 1's strips past the end of the file (its directory stays readable).
    let mut bytes = std::fs::read(&path).unwrap();
    let u16_at = |b: &[u8], i: usize| u16::from_le_bytes([b[i], b[i + 1]]) as usize;
    let u32_at =
        |b: &[u8], i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize;
    let ifd0 = u32_at(&bytes, 4);
    let ifd1 = u32_at(&bytes, ifd0 + 2 + 12 * u16_at(&bytes, ifd0));
    let n = u16_at(&bytes, ifd1);
    let mut patched = false;
    for k in 0..n {
        let e = ifd1 + 2 + 12 * k;
        if u16_at(&bytes, e) != 273 {
            continue;
        }
        let (ty, count) = (u16_at(&bytes, e + 2), u32_at(&bytes, e + 4));
        assert_eq!(ty, 4, "LONG strip offsets expected");
        let far = 0x7FFF_FFF0u32.to_le_bytes();
        if count == 1 {
            bytes[e + 8..e + 12].copy_from_slice(&far);
        } else {
            let at = u32_at(&bytes, e + 8);
            for j in 0..count {
                bytes[at + 4 * j..at + 4 * j + 4].copy_from_slice(&far);
            }
        }
        patched = true;
    }
    assert!(patched);
    std::fs::write(&path, &bytes).unwrap();
    let all = analyze_file(&path, &settings(PageSelect::All), &none);
    assert_eq!(all.len(), 3, "{all:?}");
    assert!(all[1].outcome.is_err(), "{:?}", all[1]);
    assert_eq!(all[1].origin.page, Some(1));
    assert!(all[0].outcome.is_ok() && all[2].outcome.is_ok());
    let best = analyze_file(&path, &settings(PageSelect::Best), &none);
    assert_eq!(best.iter().filter(|r| r.outcome.is_err()).count(), 1);
    assert_eq!(best.iter().filter(|r| r.outcome.is_ok()).count(), 1);
}
