//! `rouleau mai` and the top-view renders end to end: the shipped fixture
//! series against its truth and design, the outputs, a bad file, thread
//! independence and seeded rendering.

mod common;
use common::tiff_fixture::temp_dir;
use std::path::{Path, PathBuf};
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rouleau"))
        .args(args)
        .output()
        .unwrap()
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/mai")
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    std::iter::once(head)
        .chain(
            r.records()
                .map(|x| x.unwrap().iter().map(String::from).collect()),
        )
        .collect()
}

fn col(rows: &[Vec<String>], name: &str) -> usize {
    rows[0].iter().position(|h| h == name).unwrap()
}

#[test]
fn fixture_series_prints_groups_and_follows_its_truth() {
    let out = temp_dir("mai-fixture");
    let fx = fixtures();
    let o = run(&[
        "mai",
        fx.to_str().unwrap(),
        "--design",
        fx.join("design.csv").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8(o.stdout).unwrap();
    assert!(
        table.contains("dextran") && table.contains("fibrinogen"),
        "{table}"
    );
    for f in [
        "mai.csv",
        "mai_cells.csv",
        "mai_groups.csv",
        "mai.json",
        "mai_vs_concentration.png",
        "mai_vs_concentration.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let overlays = std::fs::read_dir(out.join("overlays")).unwrap().count();
    let images = std::fs::read_dir(&fx)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "tif")
        })
        .count();
    assert_eq!(overlays, images);
    // Each image against the rendered truth (the design's fields are of the
    // tuning kind but of their own seed): MAI within 0.05, cells within 3 %.
    let measured = csv_rows(&out.join("mai.csv"));
    let truth = csv_rows(&fx.join("truth.csv"));
    assert_eq!(measured.len(), images + 1);
    for t in &truth[1..] {
        let m = measured[1..]
            .iter()
            .find(|m| m[0].ends_with(&t[0]))
            .unwrap_or_else(|| panic!("{} not analysed", t[0]));
        let get = |rows: &[Vec<String>], r: &[String], name: &str| -> f64 {
            r[col(rows, name)].parse().unwrap()
        };
        let (mai_t, mai_m) = (get(&truth, t, "mai"), get(&measured, m, "mai"));
        assert!(
            (mai_t - mai_m).abs() <= 0.05,
            "{}: MAI {mai_m} vs truth {mai_t}",
            t[0]
        );
        let (n_t, n_m) = (get(&truth, t, "n_cells"), get(&measured, m, "n_cells"));
        assert!(
            (n_m / n_t - 1.0).abs() <= 0.03,
            "{}: {n_m} cells vs {n_t}",
            t[0]
        );
    }
    // The design's shape: a bell over dextran, a rise with fibrinogen.
    let groups = csv_rows(&out.join("mai_groups.csv"));
    let mean = |agent: &str, c: f64| -> f64 {
        let g = groups[1..]
            .iter()
            .find(|g| g[0] == agent && (g[1].parse::<f64>().unwrap() - c).abs() < 1e-9)
            .unwrap();
        assert_eq!(g[col(&groups, "n_images")], "2");
        assert!(!g[col(&groups, "mai_se")].is_empty());
        g[col(&groups, "mai_mean")].parse().unwrap()
    };
    let (d10, d50, d120) = (
        mean("dextran", 10.0),
        mean("dextran", 50.0),
        mean("dextran", 120.0),
    );
    assert!(
        d50 > d10 + 0.2 && d50 > d120 + 0.2,
        "dextran {d10} {d50} {d120}"
    );
    assert!(mean("fibrinogen", 12.0) > mean("fibrinogen", 2.0) + 0.1);
    // Per-cell rows are the counted cells.
    let cells = csv_rows(&out.join("mai_cells.csv"));
    assert_eq!(
        cells[0],
        [
            "file",
            "cell",
            "x_px",
            "y_px",
            "area_um2",
            "cluster",
            "aggregated"
        ]
    );
    let counted: usize = measured[1..]
        .iter()
        .map(|m| m[col(&measured, "n_cells")].parse::<usize>().unwrap())
        .sum();
    assert_eq!(cells.len() - 1, counted);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn bad_file_is_a_row_and_threads_do_not_matter() {
    let dir = temp_dir("mai-bad");
    let data = dir.join("data");
    std::fs::create_dir_all(&data).unwrap();
    let fx = fixtures();
    for name in ["dex_010mg_0.tif", "fib_012mg_1.tif"] {
        std::fs::copy(fx.join(name), data.join(name)).unwrap();
    }
    std::fs::write(data.join("broken.tif"), "not an image").unwrap();
    let outputs: Vec<PathBuf> = ["1", "2"]
        .iter()
        .map(|t| {
            let out = dir.join(format!("out{t}"));
            let o = run(&[
                "mai",
                data.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--threads",
                t,
                "--no-overlays",
            ]);
            assert!(!o.status.success(), "a bad file must fail the run");
            assert!(String::from_utf8_lossy(&o.stderr).contains("broken.tif"));
            out
        })
        .collect();
    let rows = csv_rows(&outputs[0].join("mai.csv"));
    assert_eq!(rows.len(), 4);
    let bad = rows.iter().find(|r| r[0].ends_with("broken.tif")).unwrap();
    assert!(bad[col(&rows, "error")].contains("not a TIFF"), "{bad:?}");
    assert!(bad[col(&rows, "mai")].is_empty());
    for r in rows[1..].iter().filter(|r| !r[0].ends_with("broken.tif")) {
        assert!(r[col(&rows, "error")].is_empty());
        assert!(r[col(&rows, "mai")].parse::<f64>().is_ok());
    }
    for f in ["mai.csv", "mai_cells.csv", "mai.json"] {
        assert_eq!(
            std::fs::read(outputs[0].join(f)).unwrap(),
            std::fs::read(outputs[1].join(f)).unwrap(),
            "{f} differs between 1 and 2 threads"
        );
    }
    // --json prints the same files[] and groups[] on stdout.
    let o = run(&[
        "mai",
        data.join("dex_010mg_0.tif").to_str().unwrap(),
        "--out",
        dir.join("json").to_str().unwrap(),
        "--json",
        "--no-overlays",
    ]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["files"].as_array().unwrap().len(), 1);
    assert!(v["groups"].as_array().unwrap().is_empty());
    assert!(v["files"][0]["mai"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mai_set_is_seeded_and_complete() {
    let dir = temp_dir("mai-set");
    let made: Vec<Vec<u8>> = ["a", "b"]
        .iter()
        .map(|sub| {
            let d = dir.join(sub);
            let o = run(&[
                "render",
                "--mai-set",
                d.to_str().unwrap(),
                "--count",
                "2",
                "--seed",
                "9",
                "--size",
                "256",
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            for f in [
                "field_000.tif",
                "field_001.json",
                "truth.csv",
                "truth_cells.csv",
            ] {
                assert!(d.join(f).is_file(), "{f} missing");
            }
            std::fs::read(d.join("field_001.tif")).unwrap()
        })
        .collect();
    assert_eq!(made[0], made[1], "same seed, same bytes");
    let o = run(&[
        "render",
        "--top-view",
        "--out",
        dir.join("one.png").to_str().unwrap(),
        "--size",
        "200",
        "--density-per-mm2",
        "15000",
        "--aggregated",
        "0.5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("one.json")).unwrap()).unwrap();
    assert!(truth["summary"]["n_cells"].as_u64().unwrap() > 5);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn committed_series_is_reproduced() {
    // The command in fixtures/PROVENANCE.md: --mai-series --per-group 2 --seed 21 --size 576.
    use rouleau::render::top_view::set::{plan_mai_series, write_plan, MaiSeriesSettings};
    let plans = plan_mai_series(&MaiSeriesSettings {
        per_group: 2,
        seed: 21,
        size_px: 576,
        ..MaiSeriesSettings::default()
    })
    .unwrap();
    let dir = temp_dir("mai-series");
    // The first and the last field: every stream is its own, so these stand for all.
    for plan in [&plans[0], &plans[plans.len() - 1]] {
        write_plan(&dir, plan).unwrap();
        for name in [plan.file.clone(), plan.file.replace(".tif", ".json")] {
            assert!(
                std::fs::read(dir.join(&name)).unwrap()
                    == std::fs::read(fixtures().join(&name)).unwrap(),
                "{name} differs from the committed fixture: regenerate (fixtures/PROVENANCE.md)"
            );
        }
    }
    let design = std::fs::read_to_string(fixtures().join("design.csv")).unwrap();
    assert_eq!(design.lines().count(), plans.len() + 1);
    std::fs::remove_dir_all(&dir).unwrap();
}
