//! TIFF tags written as intended, read back with the `tiff` crate's decoder
//! (independent of our writer): dimensions, bit depth, pages, pixels,
//! resolution rationals and unit, ImageJ description.

use rouleau::io::tiff_write::{encode_png, encode_tiff, Pages, ResUnit, TiffCompression, TiffMeta};
use std::io::Cursor;
use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;
use tiff::ColorType;

fn pages(n: usize, w: usize, h: usize, max: u16) -> Vec<Vec<u16>> {
    (0..n)
        .map(|k| {
            (0..w * h)
                .map(|i| ((i * 7 + k * 13) % (max as usize + 1)) as u16)
                .collect()
        })
        .collect()
}

#[test]
fn sixteen_bit_stack_round_trips_with_tags() {
    for compression in [
        TiffCompression::None,
        TiffCompression::Lzw,
        TiffCompression::Deflate,
    ] {
        let data = pages(3, 17, 11, 65535);
        let meta = TiffMeta {
            pixel_um: 0.205,
            z_step_um: Some(0.4),
            unit: ResUnit::Centimeter,
            compression,
        };
        let bytes = encode_tiff(
            Pages {
                data: &data,
                width: 17,
                height: 11,
                bits: 16,
            },
            &meta,
        )
        .unwrap();
        let mut d = Decoder::new(Cursor::new(bytes)).unwrap();
        let mut k = 0;
        loop {
            assert_eq!(d.dimensions().unwrap(), (17, 11));
            assert_eq!(d.colortype().unwrap(), ColorType::Gray(16));
            match d.read_image().unwrap() {
                DecodingResult::U16(v) => assert_eq!(v, data[k]),
                _ => panic!("not 16-bit"),
            }
            let x = d.get_tag(Tag::XResolution).unwrap().into_u32_vec().unwrap();
            let y = d.get_tag(Tag::YResolution).unwrap().into_u32_vec().unwrap();
            // 10⁴ / 0.205 px per cm = 2 000 000 / 41.
            assert_eq!(x, vec![2_000_000, 41]);
            assert_eq!(y, x);
            let pixel_um = 1.0e4 * x[1] as f64 / x[0] as f64;
            assert!((pixel_um - 0.205).abs() < 1e-12);
            assert_eq!(d.get_tag_u32(Tag::ResolutionUnit).unwrap(), 3);
            if k == 0 {
                let desc = d.get_tag_ascii_string(Tag::ImageDescription).unwrap();
                assert!(desc.starts_with("ImageJ="), "{desc}");
                for line in ["images=3", "slices=3", "unit=cm", "spacing=0.00004"] {
                    assert!(
                        desc.lines().any(|l| l == line),
                        "{line} missing in {desc:?}"
                    );
                }
            }
            k += 1;
            if !d.more_images() {
                break;
            }
            d.next_image().unwrap();
        }
        assert_eq!(k, 3);
    }
}

#[test]
fn eight_bit_single_page_in_inches() {
    let data = pages(1, 9, 5, 255);
    let meta = TiffMeta {
        pixel_um: 0.25,
        z_step_um: None,
        unit: ResUnit::Inch,
        compression: TiffCompression::Deflate,
    };
    let bytes = encode_tiff(
        Pages {
            data: &data,
            width: 9,
            height: 5,
            bits: 8,
        },
        &meta,
    )
    .unwrap();
    let mut d = Decoder::new(Cursor::new(bytes)).unwrap();
    assert_eq!(d.colortype().unwrap(), ColorType::Gray(8));
    match d.read_image().unwrap() {
        DecodingResult::U8(v) => {
            assert_eq!(v.iter().map(|&b| b as u16).collect::<Vec<_>>(), data[0])
        }
        _ => panic!("not 8-bit"),
    }
    // 25 400 / 0.25 px per inch.
    let x = d.get_tag(Tag::XResolution).unwrap().into_u32_vec().unwrap();
    assert_eq!(x, vec![101_600, 1]);
    assert_eq!(d.get_tag_u32(Tag::ResolutionUnit).unwrap(), 2);
    assert!(!d.more_images());
}

#[test]
fn png_round_trips() {
    let data = pages(1, 6, 4, 4000);
    let bytes = encode_png(&data[0], 6, 4, 16).unwrap();
    let img = image::load_from_memory(&bytes).unwrap().into_luma16();
    assert_eq!(img.into_raw(), data[0]);
}

/// Pixel size and z step as a plain TIFF reader (ResolutionUnit) and as an
/// ImageJ-style reader (the description's `unit=` names XResolution's unit)
/// would read them.
fn read_sizes(bytes: Vec<u8>) -> (Option<f64>, Option<f64>, Option<f64>) {
    let mut d = Decoder::new(Cursor::new(bytes)).unwrap();
    let x = d.get_tag(Tag::XResolution).unwrap().into_u32_vec().unwrap();
    let px_per_unit = x[0] as f64 / x[1] as f64;
    let plain = match d.get_tag_u32(Tag::ResolutionUnit).unwrap() {
        2 => Some(25_400.0 / px_per_unit),
        3 => Some(1.0e4 / px_per_unit),
        _ => None,
    };
    let desc = d.get_tag_ascii_string(Tag::ImageDescription).unwrap();
    let field = |k: &str| {
        desc.lines()
            .find_map(|l| l.strip_prefix(k).map(|v| v.to_string()))
    };
    let unit_um = match field("unit=").as_deref() {
        Some("micron") => Some(1.0),
        Some("cm") => Some(1.0e4),
        Some("inch") => Some(25_400.0),
        _ => None,
    };
    let imagej = unit_um.map(|u| u / px_per_unit);
    let spacing = unit_um.zip(field("spacing=").and_then(|v| v.parse::<f64>().ok()));
    (plain, imagej, spacing.map(|(u, s)| u * s))
}

#[test]
fn pixel_size_round_trips_for_plain_and_imagej_readers() {
    let data = pages(2, 4, 4, 255);
    for (unit, plain_known) in [
        (ResUnit::Centimeter, true),
        (ResUnit::Inch, true),
        (ResUnit::ImageJ, false),
    ] {
        for pixel_um in [0.2, 0.205, 0.25, 0.3] {
            let meta = TiffMeta {
                pixel_um,
                z_step_um: Some(0.45),
                unit,
                compression: TiffCompression::None,
            };
            let bytes = encode_tiff(
                Pages {
                    data: &data,
                    width: 4,
                    height: 4,
                    bits: 8,
                },
                &meta,
            )
            .unwrap();
            let (plain, imagej, dz) = read_sizes(bytes);
            let imagej = imagej.expect("ImageJ unit");
            assert!((imagej - pixel_um).abs() < 1e-12, "{unit:?}: {imagej}");
            assert!((dz.unwrap() - 0.45).abs() < 1e-12, "{unit:?}: dz {dz:?}");
            assert_eq!(plain.is_some(), plain_known);
            if let Some(p) = plain {
                assert!((p - pixel_um).abs() < 1e-12, "{unit:?}: {p}");
            }
        }
    }
}
