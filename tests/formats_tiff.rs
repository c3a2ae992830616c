//! The TIFF family read back from the byte-level test writer: Zeiss LSM,
//! OME-TIFF (µm and nm), ImageJ hyperstacks, palette, 2-sample and planar
//! channels, Zstd, codecs refused by name, sub-IFD and reduced-resolution
//! pages skipped, and what is not a calibration.

mod common;
use common::formats::{
    imagej_hyperstack, imagej_res, lsm_bytes, ome_tiff, tiff_bytes, RawPage, Val,
};
use rouleau::io::pixel_size::PixelSizeSource;
use rouleau::io::source::{Format, ImageSource, PlaneIndex, View};
use rouleau::raster::Gray;
use std::path::Path;

fn open(bytes: Vec<u8>, name: &str) -> ImageSource {
    ImageSource::from_bytes(bytes, Path::new(name), None, 0.25).unwrap()
}

fn at(channel: usize, z: usize) -> PlaneIndex {
    PlaneIndex {
        channel,
        z,
        t: 0,
        tile: 0,
    }
}

/// A plane whose every value says where it is: 1000 c + 100 z + x + 7 y.
fn coded(w: usize, h: usize, c: usize, z: usize) -> Gray {
    let mut g = Gray::zeros(w, h);
    for y in 0..h {
        for x in 0..w {
            g.data[y * w + x] = (1000 * c + 100 * z + x + 7 * y) as f32;
        }
    }
    g
}

fn check_planes(src: &mut ImageSource, series: usize, c: usize, z: usize, w: usize, h: usize) {
    for ci in 0..c {
        for zi in 0..z {
            let g = src.read_plane(series, at(ci, zi)).unwrap();
            assert_eq!(g.data, coded(w, h, ci, zi).data, "c{ci} z{zi}");
        }
    }
}

#[test]
fn lsm_reads_channels_calibration_and_skips_thumbnails() {
    let planes: Vec<Vec<Gray>> = (0..3)
        .map(|z| (0..2).map(|c| coded(24, 16, c, z)).collect())
        .collect();
    let mut src = open(lsm_bytes(&planes, 16, [0.2, 0.2, 1.5], 0), "a.lsm");
    assert_eq!(src.format, Format::Lsm);
    assert_eq!(src.skipped_pages, 3, "thumbnails");
    let s = src.series[0].clone();
    assert_eq!((s.dims.channels, s.dims.z, s.dims.t), (2, 3, 1));
    assert_eq!(s.calibration.source, PixelSizeSource::Lsm);
    assert!((s.calibration.pixel_um - 0.2).abs() < 1e-9);
    assert!((s.calibration.z_um.unwrap() - 1.5).abs() < 1e-9);
    check_planes(&mut src, 0, 2, 3, 24, 16);
    // 8-bit, x–z scan (ScanType 1): rows are z steps of VoxelSizeZ.
    let one: Vec<Vec<Gray>> = vec![(0..2).map(|c| coded(24, 10, c, 0)).collect()];
    let mut b = one.clone();
    for g in b[0].iter_mut() {
        g.data
            .iter_mut()
            .for_each(|v| *v = (*v as u32 % 256) as f32);
    }
    let s = open(lsm_bytes(&b, 8, [0.1, 0.1, 0.4], 1), "xz.lsm").series[0].clone();
    assert_eq!(s.view, View::Xz);
    assert!((s.calibration.pixel_y_um - 0.4).abs() < 1e-9 && !s.calibration.is_square());
}

#[test]
fn ome_tiff_in_microns_and_nanometres() {
    let planes: Vec<Vec<Gray>> = (0..2)
        .map(|c| (0..3).map(|z| coded(20, 12, c, z)).collect())
        .collect();
    for (size, unit) in [(0.2, "µm"), (200.0, "nm")] {
        let mut src = open(ome_tiff(&planes, size, unit), "x.ome.tif");
        assert_eq!(src.format, Format::Ome);
        let s = src.series[0].clone();
        assert_eq!(s.name, "doublet");
        assert_eq!((s.dims.channels, s.dims.z, s.dims.t), (2, 3, 1));
        assert_eq!(s.calibration.source, PixelSizeSource::Ome, "{unit}");
        assert!(
            (s.calibration.pixel_um - 0.2).abs() < 1e-9,
            "{unit}: {}",
            s.calibration.pixel_um
        );
        assert!(
            s.calibration.warnings.is_empty(),
            "{:?}",
            s.calibration.warnings
        );
        check_planes(&mut src, 0, 2, 3, 20, 12);
    }
    // A unit that is no length is said, and the default used.
    let s = open(ome_tiff(&planes, 1.0, "pixel"), "p.ome.tif").series[0].clone();
    assert_eq!(s.calibration.source, PixelSizeSource::Default);
    assert!(
        s.calibration.warnings[0].contains("PhysicalSizeXUnit=\"pixel\""),
        "{:?}",
        s.calibration.warnings
    );
}

#[test]
fn imagej_hyperstack_channels_are_not_pages() {
    let planes: Vec<Vec<Gray>> = (0..2)
        .map(|c| (0..3).map(|z| coded(20, 12, c, z)).collect())
        .collect();
    let mut src = open(imagej_hyperstack(&planes, 0.25), "h.tif");
    assert_eq!(src.format, Format::Imagej);
    let s = src.series[0].clone();
    assert_eq!((s.dims.channels, s.dims.z), (2, 3));
    assert_eq!(s.calibration.source, PixelSizeSource::Imagej);
    assert!((s.calibration.pixel_um - 0.25).abs() < 1e-6);
    assert_eq!(s.calibration.z_um, Some(0.5));
    check_planes(&mut src, 0, 2, 3, 20, 12);
}

#[test]
fn palette_samples_planar_and_zstd() {
    // Palette: the index is the intensity.
    let idx: Vec<u16> = (0..64).map(|i| (i * 3) as u16).collect();
    let cmap: Vec<u16> = (0..768).map(|i| ((i % 256) * 257) as u16).collect();
    let mut p = RawPage::gray(8, 8, 8, vec![idx.clone()]).tag(320, Val::Short(cmap));
    p.photometric = 3;
    let mut src = open(tiff_bytes(&[p]), "lut.tif");
    let g = src.read_plane(0, at(0, 0)).unwrap();
    assert_eq!(g.data, idx.iter().map(|&v| v as f32).collect::<Vec<_>>());
    // Two interleaved samples, then two planar, then Zstd-compressed planar: channels.
    let two = [coded(10, 6, 0, 0), coded(10, 6, 1, 0)];
    let samples: Vec<Vec<u16>> = two.iter().map(common::formats::as_u16).collect();
    for (planar, compression) in [(false, 1), (true, 1), (true, 50000), (false, 50000)] {
        let mut p = RawPage::gray(10, 6, 16, samples.clone());
        p.planar = planar;
        p.compression = compression;
        let mut src = open(tiff_bytes(&[p]), "two.tif");
        assert_eq!(src.series[0].dims.channels, 2);
        check_planes(&mut src, 0, 2, 1, 10, 6);
    }
}

#[test]
fn codecs_without_a_decoder_are_named() {
    let mut p = RawPage::gray(8, 8, 16, vec![vec![1; 64]]);
    p.compression = 34925;
    let mut src = open(tiff_bytes(&[p]), "lzma.tif");
    let e = src.read_plane(0, at(0, 0)).unwrap_err().to_string();
    assert!(e.contains("LZMA") && e.contains("34925"), "{e}");
}

#[test]
fn sub_ifds_and_reduced_resolution_pages_are_skipped() {
    let level = |w: u32, v: u16| RawPage::gray(w, w, 16, vec![vec![v; (w * w) as usize]]);
    let mut full = level(32, 100);
    full.sub = vec![level(16, 200), level(8, 300)];
    let reduced = level(16, 400).tag(254, Val::Long(vec![1]));
    let second = level(32, 500);
    let mut src = open(tiff_bytes(&[full, reduced, second]), "pyr.tif");
    assert_eq!(src.skipped_pages, 1);
    let s = src.series[0].clone();
    assert_eq!((s.width, s.dims.z), (32, 2));
    assert_eq!(src.read_plane(0, at(0, 0)).unwrap().data[0], 100.0);
    assert_eq!(src.read_plane(0, at(0, 1)).unwrap().data[0], 500.0);
}

fn with_res(tags: Vec<(u16, Val)>) -> ImageSource {
    let mut p = RawPage::gray(8, 8, 16, vec![vec![5; 64]]);
    p.tags = tags;
    open(tiff_bytes(&[p]), "res.tif")
}

#[test]
fn placeholders_unitless_and_absurd_sizes_are_not_calibrations() {
    let rat = |n: u32, d: u32| Val::Rational(vec![(n, d)]);
    let cases: Vec<(Vec<(u16, Val)>, &str)> = vec![
        (
            vec![
                (282, rat(72, 1)),
                (283, rat(72, 1)),
                (296, Val::Short(vec![2])),
            ],
            "72 dpi",
        ),
        (
            vec![(282, rat(96, 1)), (296, Val::Short(vec![2]))],
            "96 dpi",
        ),
        (
            vec![(282, rat(4, 1)), (296, Val::Short(vec![1]))],
            "ResolutionUnit none",
        ),
        (vec![(282, rat(4, 1))], "without ResolutionUnit"),
        // 300 px/cm: 33 µm pixels; 1e9 px/cm: 1e-5 µm.
        (
            vec![(282, rat(300, 1)), (296, Val::Short(vec![3]))],
            "outside",
        ),
        (
            vec![(282, rat(1_000_000_000, 1)), (296, Val::Short(vec![3]))],
            "outside",
        ),
    ];
    for (tags, word) in cases {
        let s = with_res(tags).series[0].clone();
        assert_eq!(s.calibration.source, PixelSizeSource::Default, "{word}");
        assert_eq!(s.calibration.pixel_um, 0.25);
        assert!(
            s.calibration
                .warnings
                .iter()
                .any(|w| w.contains(word) && w.contains("default")),
            "{word}: {:?}",
            s.calibration.warnings
        );
    }
    // A real calibration in the tags: 40000 px/cm = 0.25 µm, no warning.
    let s = with_res(vec![(282, rat(40_000, 1)), (296, Val::Short(vec![3]))]).series[0].clone();
    assert_eq!(s.calibration.source, PixelSizeSource::Tiff);
    assert!(s.calibration.warnings.is_empty());
}

#[test]
fn imagej_ome_and_tags_that_disagree_are_a_warning_naming_both() {
    // OME says 0.2 µm; ImageJ-style tags say 0.25 µm.
    let planes = [vec![coded(8, 8, 0, 0)]];
    let mut pages = vec![RawPage::gray(
        8,
        8,
        16,
        vec![common::formats::as_u16(&planes[0][0])],
    )];
    let xml = common::formats::ome_xml(8, 8, 1, 1, 0.2, "µm");
    pages[0].tags.push((270, Val::Ascii(xml)));
    pages[0].tags.extend([
        (282u16, Val::Rational(vec![(40_000, 1)])),
        (296, Val::Short(vec![3])),
    ]);
    let s = open(tiff_bytes(&pages), "both.ome.tif").series[0].clone();
    assert_eq!(s.calibration.source, PixelSizeSource::Ome);
    assert!((s.calibration.pixel_um - 0.2).abs() < 1e-9);
    let w = s.calibration.warnings.join(" | ");
    assert!(
        w.contains("ome says 0.2 µm") && w.contains("tiff says 0.25 µm"),
        "{w}"
    );
    // ImageJ's own layout (px/µm with ResolutionUnit none) is a calibration,
    // not a unitless resolution: no warning.
    let mut p = RawPage::gray(8, 8, 16, vec![vec![5; 64]]);
    p.tags = imagej_res(0.25);
    p.tags
        .push((270, Val::Ascii("ImageJ=1.54f\nunit=micron\n".into())));
    let s = open(tiff_bytes(&[p]), "ij.tif").series[0].clone();
    assert_eq!(s.calibration.source, PixelSizeSource::Imagej);
    assert!(
        s.calibration.warnings.is_empty(),
        "{:?}",
        s.calibration.warnings
    );
}

#[test]
fn non_square_tiff_pixels_are_resampled_with_a_warning() {
    use rouleau::analysis::batch::{analyze_file, BatchSettings};
    let dir = common::tiff_fixture::temp_dir("nonsquare");
    let path = dir.join("aniso.tif");
    let mut p = RawPage::gray(30, 10, 16, vec![vec![500; 300]]);
    p.tags = vec![
        (282, Val::Rational(vec![(40_000, 1)])),
        (283, Val::Rational(vec![(20_000, 1)])),
        (296, Val::Short(vec![3])),
    ];
    std::fs::write(&path, tiff_bytes(&[p])).unwrap();
    let seen = std::sync::Mutex::new(None);
    let on = |_: &Path, _: &_, g: &Gray, _: &_| *seen.lock().unwrap() = Some((g.width, g.height));
    let r = analyze_file(&path, &BatchSettings::default(), &on);
    assert_eq!(r.len(), 1);
    let w = r[0].origin.warnings.join(" | ");
    assert!(
        w.contains("non-square pixels (0.25 x 0.5 µm) resampled"),
        "{w}"
    );
    // A blank page is an error row; it was still resampled first (30 x 20).
    assert!(r[0].outcome.is_err() || seen.lock().unwrap().is_some());
}
