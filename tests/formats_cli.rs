//! `rouleau analyze` on a folder of microscope files: every supported
//! extension is scanned (.lif, .lsm, .ome.tif, .tif, .png) and what is
//! passed over is listed; `--series` and `--channel` select; rows name
//! series, channel, page (z, t), n_channels, n_pages and warnings.

mod common;
use common::formats::{lsm_bytes, RawPage, Val};
use common::tiff_fixture::temp_dir;
use std::path::Path;
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rouleau"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_folder_of_microscope_files() {
    let dir = temp_dir("formats_cli");
    let data = dir.join("data");
    std::fs::create_dir_all(&data).unwrap();
    let lif = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/formats/PR2729_frameOrderCombinedScanTypes.lif");
    std::fs::copy(&lif, data.join("real.lif")).unwrap();
    let g = rouleau::raster::Gray::zeros(16, 16);
    std::fs::write(
        data.join("z.lsm"),
        lsm_bytes(&[vec![g.clone(), g]], 8, [0.2, 0.2, 1.0], 0),
    )
    .unwrap();
    // A 72-dpi TIFF: analysed at the default pixel, with the warning on its row.
    let p = RawPage::gray(16, 16, 8, vec![vec![9; 256]])
        .tag(282, Val::Rational(vec![(72, 1)]))
        .tag(296, Val::Short(vec![2]));
    std::fs::write(data.join("photo.tif"), common::formats::tiff_bytes(&[p])).unwrap();
    std::fs::write(data.join("notes.txt"), "sample 3").unwrap();
    std::fs::write(data.join("scan.czi"), "ZISRAW").unwrap();
    let json = dir.join("r.json");
    let csv = dir.join("r.csv");
    let d = data.to_str().unwrap();
    let out = run(&[
        "analyze",
        d,
        "--out",
        json.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
        "--page",
        "all",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("skipped 2 file(s)")
            && stderr.contains("1 .czi")
            && stderr.contains("notes.txt"),
        "{stderr}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = v["files"].as_array().unwrap();
    let lif_rows: Vec<_> = rows
        .iter()
        .filter(|r| r["file"].as_str().unwrap().ends_with("real.lif"))
        .collect();
    // 3 z × 2 t × 4 tiles of one channel.
    assert_eq!(lif_rows.len(), 24, "{lif_rows:?}");
    let r0 = lif_rows[0];
    assert_eq!(r0["series_name"], "TileScan_001");
    assert_eq!(r0["n_channels"], 2);
    assert_eq!(r0["n_pages"], 24);
    assert_eq!(r0["channel_choice"], "auto");
    assert_eq!(r0["pixel_size_source"], "lif");
    assert!((r0["pixel_um"].as_f64().unwrap() - 3.968).abs() < 5e-4);
    let last = lif_rows[23];
    assert_eq!(
        (
            last["z"].as_u64(),
            last["t"].as_u64(),
            last["tile"].as_u64()
        ),
        (Some(2), Some(1), Some(3))
    );
    let photo = rows
        .iter()
        .find(|r| r["file"].as_str().unwrap().ends_with("photo.tif"))
        .unwrap();
    assert_eq!(photo["pixel_size_source"], "default");
    assert!(
        photo["warnings"][0].as_str().unwrap().contains("72 dpi"),
        "{photo}"
    );
    assert!(rows
        .iter()
        .any(|r| r["file"].as_str().unwrap().ends_with("z.lsm")));
    let table = std::fs::read_to_string(&csv).unwrap();
    assert!(
        table
            .lines()
            .any(|l| l.contains("photo.tif") && l.contains("72 dpi")),
        "{table}"
    );
    // --series by name and --channel N; a missing series is a clear row error.
    let one = run(&[
        "analyze",
        data.join("real.lif").to_str().unwrap(),
        "--series",
        "TileScan_001",
        "--channel",
        "1",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    let rows = v["files"].as_array().unwrap();
    assert_eq!(rows.len(), 8, "best z per t and tile");
    assert!(rows
        .iter()
        .all(|r| r["channel"] == 1 && r["channel_choice"] == "flag"));
    let missing = run(&[
        "analyze",
        data.join("real.lif").to_str().unwrap(),
        "--series",
        "Nope",
        "--json",
    ]);
    assert!(!missing.status.success());
    let v: serde_json::Value = serde_json::from_slice(&missing.stdout).unwrap();
    assert!(v["files"][0]["error"]
        .as_str()
        .unwrap()
        .contains("\"TileScan_001\""));
}
