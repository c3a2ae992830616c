//! `rouleau analyze --roi DIR` on the shipped renders and the dextran
//! series: one RoiSet per page, read back with the test reader (written
//! from ImageJ's published layout), holding every interface of the results
//! table as a polyline, its fitted sine and its two junctions, at the
//! table's junction coordinates plus half a pixel (ImageJ's pixel corners).

#[path = "common/imagej_roi_reader.rs"]
mod imagej_roi_reader;

use imagej_roi_reader::read_roi_set;
use std::path::Path;
use std::process::Command;

fn check_set(folder: &str) -> usize {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!(
        "rouleau-roi-{}-{}",
        folder.replace('/', "_"),
        std::process::id()
    ));
    let json = out.join("results.json");
    let run = Command::new(env!("CARGO_BIN_EXE_rouleau"))
        .current_dir(root)
        .args(["analyze", folder, "--quiet", "--roi"])
        .arg(out.join("rois"))
        .arg("--out")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let mut interfaces = 0;
    for page in doc["files"].as_array().unwrap() {
        let file = page["file"].as_str().unwrap();
        let stem = Path::new(file)
            .with_extension("")
            .display()
            .to_string()
            .replace('/', "__");
        let image = format!("{stem}_p{}", page["page"].as_u64().unwrap());
        let zip = out.join("rois").join(format!("{image}.zip"));
        let aggs = page["aggregates"].as_array().unwrap();
        let n: usize = aggs
            .iter()
            .map(|a| a["interfaces"].as_array().unwrap().len())
            .sum();
        if n == 0 {
            assert!(
                !zip.exists(),
                "{} written for a page without interfaces",
                zip.display()
            );
            continue;
        }
        let set = read_roi_set(&std::fs::read(&zip).unwrap()).unwrap();
        assert_eq!(set.len(), 3 * n, "{}", zip.display());
        for (a, agg) in aggs.iter().enumerate() {
            for itf in agg["interfaces"].as_array().unwrap() {
                let i = itf["index"].as_u64().unwrap();
                let j = itf["junctions_px"].as_array().unwrap();
                let j: Vec<[f64; 2]> = j
                    .iter()
                    .map(|p| [p[0].as_f64().unwrap() + 0.5, p[1].as_f64().unwrap() + 0.5])
                    .collect();
                let find = |kind: &str| {
                    let name = format!("{image}_a{a}_i{i}_{kind}");
                    let (entry, roi) = set
                        .iter()
                        .find(|(_, r)| r.name == name)
                        .unwrap_or_else(|| panic!("{name} missing in {}", zip.display()));
                    assert_eq!(entry, &format!("{name}.roi"));
                    roi.clone()
                };
                let near = |p: [f32; 2], q: [f64; 2]| {
                    (p[0] as f64 - q[0]).abs() < 1e-4 && (p[1] as f64 - q[1]).abs() < 1e-4
                };
                let line = find("interface");
                assert_eq!(line.type_code, 5);
                assert!(near(line.points[0], j[0]) && near(*line.points.last().unwrap(), j[1]));
                let points = find("junctions");
                assert_eq!((points.type_code, points.points.len()), (10, 2));
                assert!(near(points.points[0], j[0]) && near(points.points[1], j[1]));
                let sine = find("sine");
                assert_eq!((sine.type_code, sine.points.len()), (5, 41));
                for roi in [&line, &points, &sine] {
                    assert_eq!(roi.version, 228);
                    assert_ne!(roi.options & 128, 0, "sub-pixel option");
                    // Bounds hold every point; integer points within a pixel of the floats.
                    for (p, q) in roi.points.iter().zip(&roi.integer_points) {
                        assert!(p[0] >= roi.left as f32 && p[0] <= roi.right as f32);
                        assert!(p[1] >= roi.top as f32 && p[1] <= roi.bottom as f32);
                        assert!(
                            (p[0] - q[0] as f32).abs() < 1.0 && (p[1] - q[1] as f32).abs() < 1.0
                        );
                    }
                }
                interfaces += 1;
            }
        }
    }
    std::fs::remove_dir_all(&out).ok();
    interfaces
}

#[test]
fn every_interface_of_the_renders_is_in_its_roi_set() {
    assert!(check_set("fixtures/render") >= 5);
}

#[test]
fn every_interface_of_the_dextran_series_is_in_its_roi_set() {
    assert_eq!(check_set("fixtures/dextran"), 39);
}
