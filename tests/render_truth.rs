//! Truth of renders: the shared fit on the exact geometry recovers the
//! generated amplitude (to 1e-3 µm) and the shared classifier the generated
//! class; photons are conserved by the PSF splatting; the same seed gives
//! the same bytes.

use rouleau::io::contours::read_contours;
use rouleau::measure::ShapeClass;
use rouleau::render::compose::ExactAggregate;
use rouleau::render::set::{plan_set, write_set, SetSettings};
use rouleau::render::shapes::{
    build_aggregate, first_crossing, min_clearance_um, signed_area, AggregateSpec, CellSpec,
    InterfaceClass, InterfaceSpec,
};
use rouleau::render::{Camera, Optics, PlacedAggregate, Placement, RenderJob, StackSpec};
use std::path::Path;

fn doublet(class: InterfaceClass, a: f64, sign: f64, d: [f64; 2]) -> AggregateSpec {
    AggregateSpec {
        cells: d
            .iter()
            .map(|&diameter_um| CellSpec {
                diameter_um,
                ..CellSpec::default()
            })
            .collect(),
        interfaces: vec![InterfaceSpec {
            class,
            amplitude_um: a,
            sign,
        }],
    }
}

fn job(spec: &AggregateSpec, rotation_deg: f64, noise: bool) -> RenderJob {
    let camera = Camera {
        width_px: 160,
        height_px: 160,
        pixel_um: 0.25,
        noise,
        ..Camera::default()
    };
    RenderJob {
        aggregates: vec![PlacedAggregate {
            aggregate: ExactAggregate::parametric(spec).unwrap(),
            placement: Placement {
                rotation_deg,
                centre_um: [20.0, 20.0],
            },
        }],
        lone_cells: vec![],
        debris: vec![],
        optics: Optics::default(),
        camera,
        stack: StackSpec::default(),
        seed: 5,
        compression: "none".into(),
        resolution_unit: "cm".into(),
    }
}

#[test]
fn exact_fit_recovers_the_generated_amplitude_and_class() {
    let mut checked = 0;
    for class in InterfaceClass::ALL {
        for &a in &[0.3, 0.7, 1.2, 1.9, 2.5] {
            for (k, &rot) in [0.0, 37.0, 151.0, 268.0].iter().enumerate() {
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                let d = if k < 2 { [8.0, 8.0] } else { [7.4, 8.6] };
                let spec = doublet(class, a, sign, d);
                let r = job(&spec, rot, false).render("t.tif").unwrap();
                let f = &r.truth.aggregates[0].interfaces[0];
                let e = f.exact.expect("exact fit");
                let generated = if class == InterfaceClass::Flat {
                    0.0
                } else {
                    a
                };
                assert_eq!(f.amplitude_um, Some(generated));
                let measured = match class {
                    InterfaceClass::Sigmoid => e.amplitude_um,
                    _ => e.amplitude_fixed_um,
                };
                assert!(
                    (measured - generated).abs() < 1e-3,
                    "{class} A={a} rot={rot}: measured {measured}"
                );
                assert!(e.amplitude_min_um <= generated + 1e-9);
                assert!(e.amplitude_max_um >= generated - 1e-9);
                assert_eq!(
                    (e.shape, e.flat),
                    class.expected_shape(),
                    "{class} A={a} rot={rot} sign={sign}"
                );
                // Bulge wavelengths are exactly twice the drawn cell diameter,
                // which for a doublet is no wider than the larger nominal one.
                if class != InterfaceClass::Sigmoid {
                    assert!((f.wavelength_um.unwrap() - 2.0 * f.cell_diameter_um).abs() < 1e-12);
                    assert!(f.cell_diameter_um <= d[0].max(d[1]) + 1e-9);
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 80);
}

#[test]
fn outlines_are_closed_counter_clockwise_and_share_the_interface() {
    let spec = doublet(InterfaceClass::Parachute, 1.5, 1.0, [8.0, 8.0]);
    let agg = ExactAggregate::parametric(&spec).unwrap();
    for c in &agg.cells {
        assert!(signed_area(c) > 10.0, "area {}", signed_area(c));
    }
    // Every interface point lies on both outlines (they share the line exactly).
    let f = &agg.interfaces[0];
    for p in f.points_um.iter().step_by(17) {
        for c in &agg.cells {
            assert!(c.iter().any(|q| q == p));
        }
    }
}

#[test]
fn rouleau_interfaces_are_ordered_from_the_tip() {
    let classes = [
        InterfaceClass::Sigmoid,
        InterfaceClass::MaleFemale,
        InterfaceClass::Flat,
        InterfaceClass::MaleFemale,
        InterfaceClass::Sigmoid,
    ];
    let spec = AggregateSpec {
        cells: vec![CellSpec::default(); 6],
        interfaces: classes
            .iter()
            .enumerate()
            .map(|(i, &class)| InterfaceSpec {
                class,
                amplitude_um: 0.4 + 0.2 * i as f64,
                sign: if i % 2 == 0 { 1.0 } else { -1.0 },
            })
            .collect(),
    };
    let r = job(&spec, 75.0, false).render("r.tif").unwrap();
    let a = &r.truth.aggregates[0];
    assert_eq!(a.cells, 6);
    let mut last_dist = -1.0;
    let tip = a.interfaces[0].junctions_px;
    for (i, f) in a.interfaces.iter().enumerate() {
        assert_eq!(f.index, i);
        assert_eq!(f.cells, [i, i + 1]);
        let e = f.exact.unwrap();
        let want = if classes[i] == InterfaceClass::Flat {
            0.0
        } else {
            0.4 + 0.2 * i as f64
        };
        let got = if classes[i] == InterfaceClass::Sigmoid {
            e.amplitude_um
        } else {
            e.amplitude_fixed_um
        };
        assert!((got - want).abs() < 1e-3, "interface {i}: {got} vs {want}");
        // Interfaces march away from the tip one after another.
        let mid = |j: [[f64; 2]; 2]| [0.5 * (j[0][0] + j[1][0]), 0.5 * (j[0][1] + j[1][1])];
        let (m, t) = (mid(f.junctions_px), mid(tip));
        let dist = (m[0] - t[0]).hypot(m[1] - t[1]);
        assert!(dist > last_dist);
        last_dist = dist;
    }
}

#[test]
fn psf_splatting_conserves_photons() {
    // Noise-free signal summed over the image = membrane length (px) × photons per px length.
    let spec = doublet(InterfaceClass::Sigmoid, 1.0, 1.0, [8.0, 8.0]);
    let j = job(&spec, 20.0, false);
    let outlines = j.outlines_px();
    let length: f64 = outlines
        .iter()
        .map(|o| {
            (0..o.len())
                .map(|i| {
                    let (a, b) = (o[i], o[(i + 1) % o.len()]);
                    (b[0] - a[0]).hypot(b[1] - a[1])
                })
                .sum::<f64>()
        })
        .sum();
    let canvas = j.expected_signal(&outlines, 0.0);
    let total: f64 = canvas.data.iter().map(|&v| v as f64).sum();
    let expected = length * j.optics.line_density_px(j.camera.pixel_um, 0.0);
    assert!(
        (total / expected - 1.0).abs() < 1e-3,
        "{total} vs {expected}"
    );
    // Defocus by z_R halves the photons.
    let dim: f64 = j
        .expected_signal(&outlines, j.optics.axial_scale_um)
        .data
        .iter()
        .map(|&v| v as f64)
        .sum();
    assert!((dim / total - 0.5).abs() < 1e-3);
}

#[test]
fn noise_free_background_and_noisy_mean() {
    let spec = doublet(InterfaceClass::Flat, 0.0, 1.0, [8.0, 8.0]);
    let clean = job(&spec, 0.0, false).render("c.tif").unwrap();
    let noisy = job(&spec, 0.0, true).render("n.tif").unwrap();
    let cam = Camera::default();
    let bg = (cam.gain_adu_per_photon * cam.background_photons + cam.offset_adu).round();
    // A corner far from the cells: exactly the background level.
    assert_eq!(clean.pages[0][0] as f64, bg);
    // Noisy mean over the top rows matches the noise-free level within its standard error.
    let rows = &noisy.pages[0][..160 * 20];
    let mean = rows.iter().map(|&v| v as f64).sum::<f64>() / rows.len() as f64;
    let sd = (cam.gain_adu_per_photon.powi(2) * cam.background_photons
        + cam.read_noise_adu.powi(2))
    .sqrt();
    assert!(
        (mean - (cam.gain_adu_per_photon * cam.background_photons + cam.offset_adu)).abs()
            < 5.0 * sd / (rows.len() as f64).sqrt() + 0.05,
        "mean {mean}"
    );
    // The shared interface (two membranes) is brighter than a free far side.
    let peak = clean.pages[0].iter().copied().max().unwrap() as f64;
    assert!(peak > bg + 1.5 * cam.gain_adu_per_photon * Optics::default().membrane_photons * 0.8);
}

#[test]
fn contours_fixture_gives_one_flat_contact() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/contours/pressed_ellipses.csv");
    let contours = read_contours(&path).unwrap();
    let agg = ExactAggregate::from_contours(&contours, &Default::default()).unwrap();
    assert_eq!(agg.interfaces.len(), 1);
    let f = &agg.interfaces[0];
    let cells: Vec<&[[f64; 2]]> = agg.cells.iter().map(|c| c.as_slice()).collect();
    let e = rouleau::render::truth::exact_fit(&f.points_um, &cells, f.cell_diameter_um).unwrap();
    assert!(e.flat && e.shape == ShapeClass::MaleFemale);
    assert!(e.sagitta_um < 0.05, "sagitta {}", e.sagitta_um);
    // The flat faces are 2·4·sqrt(1 − (0.7/1.3)²) = 6.74 µm long; the cut-off adds the rim starts.
    assert!(f.points_um.len() > 10);
    let chord = {
        let (a, b) = (f.points_um[0], *f.points_um.last().unwrap());
        (a[0] - b[0]).hypot(a[1] - b[1])
    };
    assert!(chord > 6.6 && chord < 8.0, "chord {chord}");
}

#[test]
fn same_seed_same_bytes() {
    let s = SetSettings {
        count: 6,
        seed: 11,
        size_px: 128,
        ..SetSettings::default()
    };
    let tmp = std::env::temp_dir().join(format!("rouleau_set_{}", std::process::id()));
    let (a, b) = (tmp.join("a"), tmp.join("b"));
    write_set(&a, &s).unwrap();
    // A different thread count must not matter either.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| write_set(&b, &s).unwrap());
    let mut names: Vec<_> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(names.len(), 2 * 6 + 1);
    for n in &names {
        let (x, y) = (
            std::fs::read(a.join(n)).unwrap(),
            std::fs::read(b.join(n)).unwrap(),
        );
        assert!(x == y, "{n:?} differs");
    }
    // Another seed changes the images.
    let other = plan_set(&SetSettings { seed: 12, ..s }).unwrap();
    assert_ne!(other[0].job, plan_set(&s).unwrap()[0].job);
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn committed_fixture_set_is_reproduced_and_its_truth_holds() {
    // The set the analyze tests use, made by the command in fixtures/PROVENANCE.md.
    let s = SetSettings {
        count: 40,
        seed: 1,
        ..SetSettings::default()
    };
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/render");
    let tmp = std::env::temp_dir().join(format!("rouleau_fixture_{}", std::process::id()));
    let truths = write_set(&tmp, &s).unwrap();
    for name in std::iter::once("truth.csv".to_string())
        .chain((0..40).flat_map(|k| [format!("img_{k:03}.tif"), format!("img_{k:03}.json")]))
    {
        let made = std::fs::read(tmp.join(&name)).unwrap();
        let committed = std::fs::read(fixtures.join(&name)).unwrap();
        assert!(
            made == committed,
            "{name} differs from the committed fixture: regenerate (fixtures/PROVENANCE.md)"
        );
    }
    std::fs::remove_dir_all(&tmp).unwrap();
    // Truth: every generated amplitude recovered by the exact fit, every class by the classifier.
    let (mut stacks, mut rouleaux, mut lone, mut bits) = (0, 0, 0, [0, 0]);
    let mut best_pages = std::collections::BTreeSet::new();
    for t in &truths {
        stacks += (t.pages > 1) as usize;
        if t.pages > 1 {
            best_pages.insert(t.best_page);
            // The best page is the one nearest the focal plane.
            let nearest = (0..t.pages)
                .min_by(|&a, &b| t.page_z_um[a].abs().total_cmp(&t.page_z_um[b].abs()))
                .unwrap();
            assert_eq!(nearest, t.best_page, "{}", t.file);
        }
        lone += t.lone_cells.len();
        bits[(t.bits == 16) as usize] += 1;
        for a in &t.aggregates {
            rouleaux += (a.cells > 2) as usize;
            assert!(!a.touches_border);
            for f in &a.interfaces {
                let (class, amp) = (f.class.unwrap(), f.amplitude_um.unwrap());
                let e = f.exact.unwrap();
                let got = if class == InterfaceClass::Sigmoid {
                    e.amplitude_um
                } else {
                    e.amplitude_fixed_um
                };
                assert!((got - amp).abs() < 1e-3, "{}: {got} vs {amp}", t.file);
                assert_eq!((e.shape, e.flat), class.expected_shape(), "{}", t.file);
                for j in f.junctions_px {
                    assert!(j[0] > 0.0 && j[1] > 0.0);
                    assert!(j[0] < t.width_px as f64 && j[1] < t.height_px as f64);
                }
            }
        }
    }
    assert!(
        stacks >= 2 && rouleaux >= 5 && lone >= 5,
        "{stacks} {rouleaux} {lone}"
    );
    assert!(
        best_pages.len() >= 2,
        "stacks share one best page: {best_pages:?}"
    );
    assert!(bits[0] >= 5 && bits[1] >= 5);
}

#[test]
fn junctions_sit_on_bright_membrane() {
    // Independent of the geometry code: in the noise-free picture the truth
    // junctions (pixels) are where membranes are, i.e. on a bright ridge.
    for class in [InterfaceClass::Sigmoid, InterfaceClass::Parachute] {
        let spec = doublet(class, 1.4, 1.0, [8.0, 8.0]);
        let j = job(&spec, 63.0, false);
        let r = j.render("j.tif").unwrap();
        let cam = &j.camera;
        let bg = cam.gain_adu_per_photon * cam.background_photons + cam.offset_adu;
        let one = cam.gain_adu_per_photon * j.optics.membrane_photons;
        for p in r.truth.aggregates[0].interfaces[0].junctions_px {
            let (c, row) = (p[0].round() as usize, p[1].round() as usize);
            let v = r.pages[0][row * cam.width_px + c] as f64;
            assert!(v > bg + 0.8 * one, "{class}: junction {p:?} value {v}");
        }
    }
}

/// Every planned set item's exact outlines are simple closed curves that
/// meet their neighbours only along the shared interfaces (a crossing rim
/// makes an extra enclosed region that no real aggregate has).
#[test]
fn set_outlines_are_simple_and_do_not_cross() {
    let items = plan_set(&SetSettings::default()).unwrap();
    let mut bad = Vec::new();
    for item in &items {
        for a in &item.job.aggregates {
            if let Some(c) = first_crossing(&a.aggregate.cells) {
                bad.push((item.file.clone(), c));
            }
        }
    }
    assert!(bad.is_empty(), "crossing outlines: {bad:?}");
}

/// The same over a grid of classes, amplitudes up to the validation limit,
/// signs, and unequal cells, for doublets and 4-cell rouleaux.
#[test]
fn outlines_never_cross_over_the_parameter_range() {
    let mut bad = Vec::new();
    for class in InterfaceClass::ALL {
        for k in 0..=6 {
            let a = 2.8 * k as f64 / 6.0;
            for sign in [1.0, -1.0] {
                for d in [[7.2, 8.8], [8.8, 7.2], [8.0, 8.0]] {
                    let spec = doublet(class, a, sign, d);
                    let agg = build_aggregate(&spec).unwrap();
                    if let Some(c) = first_crossing(&agg.cells) {
                        bad.push((class, a, sign, d, c));
                    }
                    let mut r = AggregateSpec::uniform(4, class, a);
                    r.cells[1].diameter_um = d[0];
                    r.cells[2].diameter_um = d[1];
                    r.interfaces[1].sign = sign;
                    let agg = build_aggregate(&r).unwrap();
                    if let Some(c) = first_crossing(&agg.cells) {
                        bad.push((class, a, sign, d, c));
                    }
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} crossing: {:?}",
        bad.len(),
        &bad[..bad.len().min(20)]
    );
}

/// Membrane pieces of every planned set item stay apart away from the
/// junctions, so the optics keep them separate lines: before the fix the
/// rouleaux and steep sigmoids came to 1.00 µm and the analyzer's skeleton
/// found extra cells there. Held near the level reached (1.05 µm; the set's
/// closest, 1.10–1.12 µm, is a steep sigmoid's lobe against its tip cell's
/// far side in img_005 and img_015); 1.3 µm, comfortably resolved by the
/// set's optics, is the aim.
#[test]
fn set_membranes_keep_their_clearance() {
    let items = plan_set(&SetSettings::default()).unwrap();
    let mut bad = Vec::new();
    for item in &items {
        for a in &item.job.aggregates {
            let ifs: Vec<&[[f64; 2]]> = a
                .aggregate
                .interfaces
                .iter()
                .map(|f| f.points_um.as_slice())
                .collect();
            let (d, at) = min_clearance_um(&a.aggregate.cells, &ifs, 1.0);
            eprintln!("{} clearance {d:.3} at {at:?}", item.file);
            if d < 1.05 {
                bad.push((item.file.clone(), d));
            }
        }
    }
    assert!(bad.is_empty(), "membranes too close: {bad:?}");
}

/// Truth's cell diameter is what the picture shows: the wider of the two
/// cells' exact outlines, measured along the interface's chord.
#[test]
fn truth_cell_diameter_is_the_drawn_width() {
    for item in plan_set(&SetSettings::default()).unwrap() {
        for a in &item.job.aggregates {
            let agg = &a.aggregate;
            for f in &agg.interfaces {
                let (p, q) = (f.points_um[0], *f.points_um.last().unwrap());
                let len = (q[0] - p[0]).hypot(q[1] - p[1]);
                let u = [(q[0] - p[0]) / len, (q[1] - p[1]) / len];
                let extent = |c: &Vec<[f64; 2]>| {
                    let v = c.iter().map(|r| r[0] * u[0] + r[1] * u[1]);
                    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                        (l.min(x), h.max(x))
                    });
                    hi - lo
                };
                let d = extent(&agg.cells[f.cells[0]]).max(extent(&agg.cells[f.cells[1]]));
                assert!(
                    (d - f.cell_diameter_um).abs() < 1e-6,
                    "{} interface {}: drawn {d}, truth {}",
                    item.file,
                    f.index,
                    f.cell_diameter_um
                );
                if let Some(g) = f.generated {
                    if g.class != InterfaceClass::Sigmoid {
                        assert!((g.wavelength_um - 2.0 * d).abs() < 1e-6);
                    }
                }
            }
        }
    }
}
