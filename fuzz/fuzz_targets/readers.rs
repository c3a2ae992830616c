//! Fuzz the readers: the first byte picks the reader, the rest is the
//! file. Images (TIFF/OME/LSM, LIF, PNG) are opened from memory and every
//! plane is read under small limits; CSV measurements and contours go
//! through a temporary file, as the command line reads them. Any panic,
//! abort or hang is a finding; errors are the expected outcome.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rouleau::io::source::{ImageSource, PlaneIndex};
use rouleau::limits::ReadLimits;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&kind, body)) = data.split_first() else {
        return;
    };
    match kind % 3 {
        0 => images(body),
        1 => text(body, "fuzz-measurements.csv", |p| {
            let _ = rouleau::inverse::read_measurements(
                p,
                rouleau::inverse::AmplitudeMeasure::AmplitudeFixed,
                None,
            );
        }),
        _ => text(body, "fuzz-contours.csv", |p| {
            let _ = rouleau::io::contours::read_contours(p);
        }),
    }
});

fn images(body: &[u8]) {
    let limits = ReadLimits {
        max_page_pixels: 1 << 20,
        max_file_pixels: 1 << 22,
    };
    let Ok(src) = ImageSource::from_bytes(body.to_vec(), Path::new("fuzz.tif"), None, 0.1) else {
        return;
    };
    let mut src = src.with_limits(limits);
    for s in 0..src.series.len().min(4) {
        let d = src.series[s].dims;
        for channel in 0..d.channels.min(4) {
            for z in 0..d.z.min(4) {
                let at = PlaneIndex { channel, z, t: 0, tile: 0 };
                let _ = src.read_plane(s, at);
            }
        }
    }
}

fn text(body: &[u8], name: &str, read: impl Fn(&Path)) {
    let path = std::env::temp_dir().join(format!("{}-{name}", std::process::id()));
    if std::fs::write(&path, body).is_ok() {
        read(&path);
    }
    let _ = std::fs::remove_file(&path);
}
