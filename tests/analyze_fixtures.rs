//! The image side's acceptance levels on the renderer's committed fixture set
//! (fixtures/render/: 40 images with truth.csv and JSON sidecars, made by
//! `rouleau render --set`, see fixtures/PROVENANCE.md).
//!
//! Interfaces are matched to truth by their junctions (sum of the two
//! junction distances, either order, below 8 pixels). Every criterion is
//! asserted at the required level (`fixture_set_acceptance_required_levels`)
//! and, where the pipeline does better, at the level reached
//! (`fixture_set_acceptance_met`).

use rouleau::analysis::batch::{analyze_file, BatchSettings, PageReport, PageSelect};
use rouleau::analysis::{AnalyzeSettings, InterfaceResult, PageAnalysis};
use rouleau::raster::Gray;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/render")
}

fn none(_: &Path, _: &rouleau::io::page_origin::PageOrigin, _: &Gray, _: &PageAnalysis) {}

type Row = BTreeMap<String, String>;
/// Per rouleau chain: (truth index, matched (aggregate, detected index)).
type Chains = BTreeMap<(String, String), Vec<(usize, Option<(usize, usize)>)>>;

fn truth() -> Vec<Row> {
    let mut rd = csv::Reader::from_path(dir().join("truth.csv")).unwrap();
    rd.deserialize().map(|r| r.unwrap()).collect()
}

fn num(r: &Row, k: &str) -> f64 {
    r[k].parse().unwrap_or(f64::NAN)
}

struct Results {
    by_file: BTreeMap<String, Vec<PageReport>>,
}

impl Results {
    fn run(analyze: AnalyzeSettings) -> Self {
        let settings = BatchSettings {
            page: PageSelect::Best,
            default_pixel_um: 0.25,
            analyze,
            ..BatchSettings::default()
        };
        let mut by_file = BTreeMap::new();
        for e in std::fs::read_dir(dir()).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "tif") {
                let name = p.file_name().unwrap().to_string_lossy().to_string();
                by_file.insert(name, analyze_file(&p, &settings, &none));
            }
        }
        Results { by_file }
    }

    /// Detected interfaces of a file: (aggregate, interface).
    fn interfaces(&self, file: &str) -> Vec<(usize, &InterfaceResult)> {
        self.by_file[file]
            .iter()
            .filter_map(|r| r.outcome.as_ref().ok())
            .flat_map(|aggs| aggs.iter().enumerate())
            .flat_map(|(a, agg)| agg.interfaces.iter().map(move |i| (a, i)))
            .collect()
    }

    /// The detected interface matching a truth row.
    fn matched(&self, t: &Row) -> Option<(usize, &InterfaceResult)> {
        let j = [
            [num(t, "x0_px"), num(t, "y0_px")],
            [num(t, "x1_px"), num(t, "y1_px")],
        ];
        let d = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
        self.interfaces(&t["file"])
            .into_iter()
            .map(|(a, i)| {
                let [p, q] = i.junctions_px;
                let e = (d(p, j[0]) + d(q, j[1])).min(d(p, j[1]) + d(q, j[0]));
                (e, a, i)
            })
            .filter(|m| m.0 < 8.0)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, a, i)| (a, i))
    }
}

fn within(got: f64, truth: f64) -> bool {
    (got - truth).abs() <= 0.1 + 0.05 * truth.abs()
}

/// Rates of every criterion, printed for the report.
struct Rates {
    found: (usize, usize),
    doublets_found: (usize, usize),
    sigmoid: (usize, usize),
    bulge: (usize, usize),
    class: (usize, usize),
    false_on_lone: usize,
    order: (usize, usize),
    best_page: (usize, usize),
}

fn rates() -> Rates {
    rates_with(AnalyzeSettings::default())
}

fn rates_with(analyze: AnalyzeSettings) -> Rates {
    let res = Results::run(analyze);
    let rows = truth();
    let mut r = Rates {
        found: (0, 0),
        doublets_found: (0, 0),
        sigmoid: (0, 0),
        bulge: (0, 0),
        class: (0, 0),
        false_on_lone: 0,
        order: (0, 0),
        best_page: (0, 0),
    };
    let inc = |c: &mut (usize, usize), ok: bool| {
        c.1 += 1;
        c.0 += ok as usize;
    };
    let mut chains: Chains = BTreeMap::new();
    for t in rows.iter().filter(|t| t["kind"] == "interface") {
        let m = res.matched(t);
        let cells: usize = t["cells"].parse().unwrap();
        inc(&mut r.found, m.is_some());
        if cells == 2 {
            inc(&mut r.doublets_found, m.is_some());
        } else {
            chains
                .entry((t["file"].clone(), t["aggregate"].clone()))
                .or_default()
                .push((
                    t["interface"].parse().unwrap(),
                    m.map(|(a, i)| (a, i.index)),
                ));
        }
        let Some((_, i)) = m else { continue };
        let a = num(t, "amplitude_um");
        let z = &i.zone;
        match t["class"].as_str() {
            "sigmoid" => inc(&mut r.sigmoid, within(z.amplitude_um, a)),
            "male-female" | "parachute" => inc(
                &mut r.bulge,
                within(z.amplitude_fixed_um, a)
                    && within(z.sagitta_um, num(t, "exact_sagitta_um"))
                    && z.amplitude_min_um <= a + 1e-9
                    && a <= z.amplitude_max_um + 1e-9,
            ),
            _ => {}
        }
        if cells == 2 && t["class"] != "flat" {
            inc(&mut r.class, z.shape.as_str() == t["class"]);
        }
    }
    // Rouleau order: matched interfaces of one chain, in truth order, have
    // monotonic indices in one detected aggregate.
    for chain in chains.values() {
        let idx: Vec<(usize, usize)> = chain.iter().filter_map(|c| c.1).collect();
        if idx.len() < 2 {
            continue;
        }
        let same = idx.iter().all(|x| x.0 == idx[0].0);
        let up = idx.windows(2).all(|w| w[1].1 > w[0].1);
        let down = idx.windows(2).all(|w| w[1].1 < w[0].1);
        inc(&mut r.order, same && (up || down));
    }
    // Lone cells: no detected interface has a junction within 3 µm of one.
    for t in rows.iter().filter(|t| t["kind"] == "lone_cell") {
        let c = [num(t, "x0_px"), num(t, "y0_px")];
        let r_px = 3.0 / num(t, "pixel_um");
        let hit = res.interfaces(&t["file"]).iter().any(|(_, i)| {
            i.junctions_px
                .iter()
                .any(|p| (p[0] - c[0]).hypot(p[1] - c[1]) < r_px)
        });
        r.false_on_lone += hit as usize;
    }
    // Best page of each stack.
    let mut stacks: Vec<(&String, usize)> = rows
        .iter()
        .filter(|t| t["pages"].parse::<usize>().unwrap_or(1) > 1)
        .map(|t| (&t["file"], t["best_page"].parse().unwrap()))
        .collect();
    stacks.dedup();
    for (file, best) in stacks {
        let page = res.by_file[file.as_str()]
            .iter()
            .find(|p| p.outcome.is_ok())
            .and_then(|p| p.origin.page);
        inc(&mut r.best_page, page == Some(best));
    }
    eprintln!(
        "fixtures: found {:?} (doublets {:?}), sigmoid {:?}, bulge {:?}, class {:?}, \
         false on lone cells {}, rouleau order {:?}, best page {:?}",
        r.found,
        r.doublets_found,
        r.sigmoid,
        r.bulge,
        r.class,
        r.false_on_lone,
        r.order,
        r.best_page
    );
    r
}

fn frac(c: (usize, usize)) -> f64 {
    c.0 as f64 / c.1.max(1) as f64
}

#[test]
fn fixture_set_acceptance_met() {
    let r = rates();
    assert!(r.found.1 >= 40 && r.sigmoid.1 >= 5 && r.bulge.1 >= 15 && r.best_page.1 == 3);
    // Criteria met at the required level.
    assert_eq!(r.false_on_lone, 0, "false interfaces on lone cells");
    assert!(frac(r.class) >= 0.85, "class {:?}", r.class);
    assert_eq!(r.best_page.0, r.best_page.1, "best page {:?}", r.best_page);
    assert_eq!(r.order.0, r.order.1, "rouleau order {:?}", r.order);
    assert!(frac(r.sigmoid) >= 0.90, "sigmoid {:?}", r.sigmoid);
    assert!(frac(r.found) >= 0.95, "found {:?}", r.found);
    assert!(
        frac(r.doublets_found) >= 0.95,
        "doublets found {:?}",
        r.doublets_found
    );
    // Held at the level reached (ends at the membranes' meeting point,
    // src/analysis/contact_end.rs): found 65/65, sigmoid 15/16, bulge 23/24
    // (img_037's windowed range tops at 2.14 µm vs truth 1.99 but its fixed
    // amplitude is 0.45 µm low), class 23/24.
    assert_eq!(r.found, (65, 65), "found {:?}", r.found);
    assert!(r.sigmoid.0 >= 15, "sigmoid {:?}", r.sigmoid);
    assert!(r.bulge.0 >= 23, "bulge {:?}", r.bulge);
    assert!(r.class.0 >= 23, "class {:?}", r.class);
}

/// Without the meeting-point bound (`ridge_end_bound: false`, the ends
/// where the slide towards the leaving membranes puts them, about a pixel
/// beyond the meeting point and up to 2 px along a membrane that continues
/// the interface): bulges 20/24, the rest the same.
#[test]
fn fixture_set_without_ridge_end_bound() {
    let r = rates_with(AnalyzeSettings {
        ridge_end_bound: false,
        ..AnalyzeSettings::default()
    });
    assert_eq!(r.found, (65, 65), "found {:?}", r.found);
    assert_eq!(r.false_on_lone, 0, "false interfaces on lone cells");
    assert_eq!(r.order.0, r.order.1, "rouleau order {:?}", r.order);
    assert!(frac(r.sigmoid) >= 0.90, "sigmoid {:?}", r.sigmoid);
    assert!(r.bulge.0 >= 20, "bulge {:?}", r.bulge);
    assert!(frac(r.class) >= 0.85, "class {:?}", r.class);
}

/// The required levels. Reached with the ends at the membranes' meeting
/// point (src/analysis/contact_end.rs): before it, three faint parachutes
/// (img_002, img_012, img_027) had one junction 1.4–2.2 px too far out
/// along the membrane that continues the interface (sagitta +0.18 to
/// +0.27 µm), and the old half-level bound alone (no blur/angle
/// correction) still left img_002 and img_012 1.2–1.4 px out.
#[test]
fn fixture_set_acceptance_required_levels() {
    let r = rates();
    assert!(frac(r.found) >= 0.95, "found {:?}", r.found);
    assert!(frac(r.sigmoid) >= 0.90, "sigmoid {:?}", r.sigmoid);
    assert!(frac(r.bulge) >= 0.90, "bulge {:?}", r.bulge);
    assert!(frac(r.class) >= 0.85, "class {:?}", r.class);
    assert_eq!(r.false_on_lone, 0, "false interfaces on lone cells");
    assert_eq!(r.order.0, r.order.1, "rouleau order {:?}", r.order);
    assert_eq!(r.best_page.0, r.best_page.1, "best page {:?}", r.best_page);
}
