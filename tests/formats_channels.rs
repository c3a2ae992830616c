//! Acceptance: two-channel ImageJ and OME hyperstacks — a rendered doublet
//! (fixtures/render, the project's renderer) as the membrane channel and a
//! transmitted-light-like channel (cells as soft dark blobs on a bright,
//! shaded, noisy field) — give the doublet's interface with `--channel
//! auto` and with the membrane's channel number, in either channel order;
//! the other channel gives no interface. Each file has two z-planes per
//! channel (in focus, defocused), so `--page best` must also choose.

mod common;
use common::formats::{imagej_hyperstack, ome_tiff};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rouleau::analysis::batch::{analyze_file, BatchSettings, PageReport};
use rouleau::analysis::enhance::gaussian_blur;
use rouleau::analysis::selection::ChannelSelect;
use rouleau::analysis::{analyze_page, AnalyzeSettings};
use rouleau::io::image_read::read_image_file;
use rouleau::io::page_origin::ChannelChoice;
use rouleau::raster::Gray;
use std::path::Path;

fn fixture(name: &str) -> (Gray, f64, f64) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/render");
    let f = read_image_file(&dir.join(name), None, 0.25).unwrap();
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join(name).with_extension("json")).unwrap(),
    )
    .unwrap();
    let amp = truth["aggregates"][0]["interfaces"][0]["amplitude_um"]
        .as_f64()
        .unwrap_or(f64::NAN);
    (f.pages[0].as_ref().unwrap().clone(), f.pixel_um, amp)
}

/// Bright field, cells as soft dark blobs where the membranes are, a shading ramp, noise.
fn transmitted(membrane: &Gray, pixel_um: f64, seed: u64) -> Gray {
    let mut b = membrane.clone();
    gaussian_blur(&mut b, 2.0 / pixel_um);
    let (lo, hi) = b.range().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 25.0).unwrap();
    let mut g = b.clone();
    for (i, v) in g.data.iter_mut().enumerate() {
        let x = (i % b.width) as f32;
        let dark = (b.data[i] - lo) / (hi - lo);
        *v = 2400.0 - 900.0 * dark + 1.5 * x + noise.sample(&mut rng) as f32;
    }
    g
}

fn defocused(g: &Gray) -> Gray {
    let mut d = g.clone();
    gaussian_blur(&mut d, 3.0);
    let mean = d.data.iter().sum::<f32>() / d.data.len() as f32;
    d.data
        .iter_mut()
        .for_each(|v| *v = mean + (*v - mean) * 0.5);
    d
}

fn interfaces(r: &PageReport) -> usize {
    r.outcome
        .as_ref()
        .map_or(0, |a| a.iter().map(|g| g.interfaces.len()).sum())
}

fn amplitude(r: &PageReport) -> f64 {
    r.outcome.as_ref().unwrap()[0].interfaces[0]
        .zone
        .amplitude_um
}

#[test]
fn the_membrane_channel_gives_the_interface_and_the_other_none() {
    let dir = common::tiff_fixture::temp_dir("channels");
    let mut checked = 0;
    for (name, seed) in [("img_000.tif", 1), ("img_005.tif", 2)] {
        let (membrane, px, truth_amp) = fixture(name);
        let direct = analyze_page(&membrane, px, &AnalyzeSettings::default()).unwrap();
        assert_eq!(
            direct
                .aggregates
                .iter()
                .map(|a| a.interfaces.len())
                .sum::<usize>(),
            1
        );
        let direct_amp = direct.aggregates[0].interfaces[0].zone.amplitude_um;
        assert!(
            (direct_amp - truth_amp).abs() < 0.3,
            "{name}: {direct_amp} vs truth {truth_amp}"
        );
        let tl = transmitted(&membrane, px, seed);
        let m_planes = vec![membrane.clone(), defocused(&membrane)];
        let t_planes = vec![tl.clone(), defocused(&tl)];
        for membrane_channel in [0, 1] {
            let planes = if membrane_channel == 0 {
                vec![m_planes.clone(), t_planes.clone()]
            } else {
                vec![t_planes.clone(), m_planes.clone()]
            };
            let files = [
                ("imagej", imagej_hyperstack(&planes, px)),
                ("ome_um", ome_tiff(&planes, px, "µm")),
                ("ome_nm", ome_tiff(&planes, px * 1000.0, "nm")),
            ];
            for (kind, bytes) in files {
                let path = dir.join(format!("{kind}_m{membrane_channel}_{name}"));
                std::fs::write(&path, bytes).unwrap();
                let what = format!("{} ", path.display());
                let none = |_: &Path, _: &_, _: &Gray, _: &_| {};
                let run = |channel| {
                    let s = BatchSettings {
                        channel,
                        ..BatchSettings::default()
                    };
                    let r = analyze_file(&path, &s, &none);
                    assert_eq!(r.len(), 1, "{what}{r:?}");
                    r.into_iter().next().unwrap()
                };
                for (sel, choice) in [
                    (ChannelSelect::Auto, ChannelChoice::Auto),
                    (ChannelSelect::Index(membrane_channel), ChannelChoice::Flag),
                ] {
                    let r = run(sel);
                    let o = &r.origin;
                    assert_eq!(
                        (o.channel, o.channel_choice),
                        (membrane_channel, choice),
                        "{what}"
                    );
                    assert_eq!((o.n_channels, o.n_pages, o.z), (2, 2, 0), "{what}");
                    assert!((o.pixel_um - px).abs() < 1e-6, "{what}{}", o.pixel_um);
                    assert_eq!(interfaces(&r), 1, "{what}{:?}", r.outcome);
                    // The same pixels as the fixture: the same measurement.
                    assert!(
                        (amplitude(&r) - direct_amp).abs() < 1e-5,
                        "{what}{} vs {direct_amp}",
                        amplitude(&r)
                    );
                }
                let wrong = run(ChannelSelect::Index(1 - membrane_channel));
                assert_eq!(interfaces(&wrong), 0, "{what}{:?}", wrong.outcome);
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 12);
}
