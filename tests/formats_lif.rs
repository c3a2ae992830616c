//! Leica LIF: the real sample file (fixtures/formats, see PROVENANCE.md)
//! against the facts of its own XML, and files from the test writer (x–z
//! side views, 16-bit, two channels, several series) read back value by value.

mod common;
use common::formats::{lif_bytes, LifDim, LifImage};
use rouleau::io::pixel_size::PixelSizeSource;
use rouleau::io::source::{Format, ImageSource, PlaneIndex, View};
use std::path::Path;

fn real() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/formats/PR2729_frameOrderCombinedScanTypes.lif")
}

fn at(channel: usize, z: usize, t: usize, tile: usize) -> PlaneIndex {
    PlaneIndex {
        channel,
        z,
        t,
        tile,
    }
}

#[test]
fn the_real_lif_reads_with_its_own_calibration_and_dimensions() {
    let mut src = ImageSource::open(&real(), None, 0.25).unwrap();
    assert_eq!(src.format, Format::Lif);
    assert_eq!(src.series.len(), 1, "{:?}", src.series);
    let s = src.series[0].clone();
    assert_eq!(s.name, "TileScan_001");
    assert_eq!((s.width, s.height), (64, 64));
    assert_eq!(
        (s.dims.channels, s.dims.z, s.dims.t, s.dims.tiles),
        (2, 3, 2, 4)
    );
    assert_eq!(s.view, View::Xy);
    // 2.5e-4 m over 64 elements: Length / (N - 1) = 3.968 µm.
    assert_eq!(s.calibration.source, PixelSizeSource::Lif);
    assert!(
        (s.calibration.pixel_um - 250.0 / 63.0).abs() < 1e-9,
        "{}",
        s.calibration.pixel_um
    );
    assert!((s.calibration.pixel_um - 3.968).abs() < 5e-4);
    assert!(s.calibration.is_square() && s.calibration.warnings.is_empty());
    // z: |−1.245523e-5| m over 3 planes.
    assert!((s.calibration.z_um.unwrap() - 12.45523 / 2.0).abs() < 1e-6);
    assert_eq!(s.channel_names, vec!["Green", "Red"]);
    // Every plane reads; the first plane's bytes are the block's first 4096
    // (channel 0 of z 0, t 0, tile 0: BytesInc 0, x stride 1, y stride 64).
    let bytes = std::fs::read(real()).unwrap();
    let xml_chars = u32::from_le_bytes([bytes[9], bytes[10], bytes[11], bytes[12]]) as usize;
    let mut p = 13 + 2 * xml_chars;
    let mut data_start = None;
    while p < bytes.len() {
        let size = u64::from_le_bytes(bytes[p + 9..p + 17].try_into().unwrap()) as usize;
        let n = u32::from_le_bytes(bytes[p + 18..p + 22].try_into().unwrap()) as usize;
        let d = p + 22 + 2 * n;
        if size == 196_608 {
            data_start = Some(d);
        }
        p = d + size;
    }
    let d0 = data_start.unwrap();
    for (c, z, t, tile) in [(0, 0, 0, 0), (1, 2, 1, 3), (0, 1, 1, 2)] {
        let g = src.read_plane(0, at(c, z, t, tile)).unwrap();
        let off = d0 + c * 4096 + z * 8192 + tile * 24_576 + t * 98_304;
        let want: Vec<f32> = bytes[off..off + 4096]
            .iter()
            .map(|&b| f32::from(b))
            .collect();
        assert_eq!(g.data, want, "c{c} z{z} t{t} tile{tile}");
    }
    assert!(src.read_plane(0, at(2, 0, 0, 0)).is_err());
}

fn xz_two_channel_16bit() -> LifImage {
    LifImage {
        name: "Position 1/XZ scan".into(),
        luts: vec!["Green", "Gray"],
        // x 40 px over 3.9 µm (0.1 µm), z 12 steps over 3.3 µm (0.3 µm), 2 time points.
        dims: vec![
            LifDim {
                id: 1,
                n: 40,
                length: 3.9e-6,
                unit: "m",
            },
            LifDim {
                id: 3,
                n: 12,
                length: 3.3e-6,
                unit: "m",
            },
            LifDim {
                id: 4,
                n: 2,
                length: 10.0,
                unit: "s",
            },
        ],
        bits: 12,
        planar_channels: true,
        value: |c, i| (1000 * c + 37 * i[0] + 501 * i[1] + 3 * i[2]) as u16,
    }
}

fn xy_interleaved_8bit() -> LifImage {
    LifImage {
        name: "Series002".into(),
        luts: vec!["Red", "Green", "Blue"],
        dims: vec![
            LifDim {
                id: 1,
                n: 16,
                length: 3.0e-6,
                unit: "m",
            },
            LifDim {
                id: 2,
                n: 8,
                length: 1.4e-6,
                unit: "m",
            },
            LifDim {
                id: 3,
                n: 3,
                length: 2.0e-6,
                unit: "m",
            },
            LifDim {
                id: 10,
                n: 2,
                length: 0.0,
                unit: "",
            },
        ],
        bits: 8,
        planar_channels: false,
        value: |c, i| (c * 70 + i[0] * 3 + i[1] * 5 + i[2] * 11 + i[3] * 13) as u16 % 256,
    }
}

#[test]
fn written_lif_files_round_trip() {
    let dir = common::tiff_fixture::temp_dir("lif_rt");
    let path = dir.join("written.lif");
    let images = [xz_two_channel_16bit(), xy_interleaved_8bit()];
    std::fs::write(&path, lif_bytes(&images)).unwrap();
    let mut src = ImageSource::open(&path, None, 0.25).unwrap();
    assert_eq!(src.series.len(), 2);
    let xz = src.series[0].clone();
    assert_eq!(xz.name, "Position 1/XZ scan");
    assert_eq!(xz.view, View::Xz);
    assert_eq!((xz.width, xz.height), (40, 12));
    assert_eq!(
        (xz.dims.channels, xz.dims.z, xz.dims.t, xz.dims.tiles),
        (2, 1, 2, 1)
    );
    let cal = &xz.calibration;
    assert!(
        (cal.pixel_um - 0.1).abs() < 1e-9 && (cal.pixel_y_um - 0.3).abs() < 1e-9,
        "{cal:?}"
    );
    assert!(!cal.is_square());
    for (c, t) in [(0, 0), (1, 1)] {
        let g = src.read_plane(0, at(c, 0, t, 0)).unwrap();
        for (x, z) in [(0, 0), (39, 11), (17, 5)] {
            let want = (1000 * c + 37 * x + 501 * z + 3 * t) as f32;
            assert_eq!(g.at(x, z), want, "c{c} t{t} x{x} z{z}");
        }
    }
    let xy = src.series[1].clone();
    assert_eq!((xy.width, xy.height, xy.view), (16, 8, View::Xy));
    assert_eq!(
        (xy.dims.channels, xy.dims.z, xy.dims.t, xy.dims.tiles),
        (3, 3, 1, 2)
    );
    assert!((xy.calibration.pixel_um - 0.2).abs() < 1e-9);
    assert!((xy.calibration.pixel_y_um - 0.2).abs() < 1e-9);
    let g = src.read_plane(1, at(2, 1, 0, 1)).unwrap();
    for (x, y) in [(0, 0), (15, 7), (4, 3)] {
        let want = ((2 * 70 + x * 3 + y * 5 + 11 + 13) % 256) as f32;
        assert_eq!(g.at(x, y), want);
    }
}

#[test]
fn an_xz_scan_is_analysed_in_square_pixels_and_says_so() {
    use rouleau::analysis::batch::{analyze_file, BatchSettings};
    let dir = common::tiff_fixture::temp_dir("lif_xz");
    let path = dir.join("xz.lif");
    std::fs::write(&path, lif_bytes(&[xz_two_channel_16bit()])).unwrap();
    let none = |_: &Path, _: &_, g: &rouleau::raster::Gray, _: &_| {
        // 40 x 12 at 0.1 x 0.3 µm → 40 x 36 at 0.1 µm.
        assert_eq!((g.width, g.height), (40, 36));
    };
    let settings = BatchSettings {
        channel: rouleau::analysis::selection::ChannelSelect::Index(0),
        ..BatchSettings::default()
    };
    let r = analyze_file(&path, &settings, &none);
    assert_eq!(r.len(), 2, "one row per time point: {r:?}");
    for row in &r {
        assert!((row.origin.pixel_um - 0.1).abs() < 1e-9);
        assert_eq!(row.origin.pixel_size_source, PixelSizeSource::Lif);
        assert!(
            row.origin.warnings.iter().any(|w| w.contains("resampled")),
            "{:?}",
            row.origin.warnings
        );
        assert_eq!(row.origin.series_name, "Position 1/XZ scan");
    }
    assert_eq!((r[0].origin.t, r[1].origin.t), (0, 1));
}
