//! `rouleau mai` on a top view drawn by the tests' own, independent line
//! drawer (`common::draw`: each pixel the Gaussian of its distance to the
//! nearest membrane, so a shared line is no brighter than a free one; no
//! glow inside the cells; additive Gaussian noise; 0.2 µm pixels) — other
//! optics than the renderer the analysis was developed on. The cells are
//! placed by hand with known truth: single discs, discs flattened against
//! each other along a shared chord (a pair and a chain of three), a pair
//! 1.3 µm apart (resolved, not a contact) and a rouleau of four on its side.

mod common;
use common::draw::{rouleau, Scene};
use rouleau::topview::field::analyze_field;
use rouleau::topview::settings::MaiSettings;
use std::f64::consts::PI;

const PX: f64 = 0.2;
const R: f64 = 3.8;

/// The arcs of a circle between x = lo and x = hi (as separate polylines
/// above and below the centre), and the chords closing it at lo and hi.
fn clipped_circle(c: [f64; 2], lo: f64, hi: f64) -> Vec<Vec<[f64; 2]>> {
    let arc = |from: f64, to: f64| -> Vec<[f64; 2]> {
        (0..=90)
            .map(|k| from + (to - from) * k as f64 / 90.0)
            .map(|t| [c[0] + R * t.cos(), c[1] + R * t.sin()])
            .filter(|p| p[0] >= lo - 1e-9 && p[0] <= hi + 1e-9)
            .collect()
    };
    let mut lines = vec![arc(0.0, PI), arc(PI, 2.0 * PI)];
    for x in [lo, hi] {
        let dx = x - c[0];
        if dx.abs() < R {
            let h = (R * R - dx * dx).sqrt();
            lines.push(vec![[x, c[1] - h], [x, c[1] + h]]);
        }
    }
    lines
}

fn disc(c: [f64; 2]) -> Vec<Vec<[f64; 2]>> {
    clipped_circle(c, f64::NEG_INFINITY, f64::INFINITY)
}

#[test]
fn hand_drawn_field_with_known_contacts() {
    let mut lines = Vec::new();
    // (centre, aggregated) of every cell.
    let mut cells: Vec<([f64; 2], bool)> = Vec::new();
    for c in [[10.0, 10.0], [30.0, 10.0], [10.0, 54.0], [54.0, 52.0]] {
        lines.extend(disc(c));
        cells.push((c, false));
    }
    // A pair flattened along a 4.1 µm chord.
    let (a, b) = ([42.8, 12.0], [49.2, 12.0]);
    lines.extend(clipped_circle(a, f64::NEG_INFINITY, 46.0));
    lines.extend(clipped_circle(b, 46.0, f64::INFINITY));
    cells.extend([(a, true), (b, true)]);
    // Two discs 1.3 µm apart.
    for c in [[10.0, 32.0], [18.9, 32.0]] {
        lines.extend(disc(c));
        cells.push((c, false));
    }
    // A chain of three along two chords.
    let chain = [[30.0, 32.0], [36.4, 32.0], [42.8, 32.0]];
    lines.extend(clipped_circle(chain[0], f64::NEG_INFINITY, 33.2));
    lines.extend(clipped_circle(chain[1], 33.2, 39.6));
    lines.extend(clipped_circle(chain[2], 39.6, f64::INFINITY));
    cells.extend(chain.iter().map(|&c| (c, true)));
    // A rouleau of four cells 2.2 µm thick and 8 µm across, on its side.
    lines.extend(rouleau(4, 2.2, 8.0, 0.3, 36.0, 52.0).lines);
    cells.extend((0..4).map(|k| ([36.0 + 1.1 + 2.2 * k as f64, 52.0], true)));
    let scene = Scene {
        lines: lines.into_iter().filter(|l| l.len() >= 2).collect(),
    };
    let g = scene.render(320, 320, PX, 0.2, 60.0, 11);
    let (a, _) = analyze_field(&g, PX, &MaiSettings::default()).unwrap();
    let counted: Vec<_> = a.cells.iter().filter(|c| c.counted).collect();
    assert_eq!(counted.len(), cells.len(), "{counted:?}");
    for (c, aggregated) in &cells {
        let near: Vec<_> = counted
            .iter()
            .filter(|k| (k.x_px * PX - c[0]).hypot(k.y_px * PX - c[1]) < 1.5)
            .collect();
        assert_eq!(near.len(), 1, "cell at {c:?}: {near:?}");
        assert_eq!(near[0].aggregated, *aggregated, "cell at {c:?}");
    }
    assert!((a.summary.mai - 9.0 / 15.0).abs() < 1e-12);
    // Two clusters of flat cells and the rouleau.
    assert_eq!(a.summary.n_clusters, 3);
}
