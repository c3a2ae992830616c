//! `rouleau analyze` end to end: outputs, exit code, and thread-count independence.

mod common;
use common::draw::{doublet, lone_cell, Scene};
use common::tiff_fixture::{temp_dir, write_u16, Res};
use std::process::Command;
use tiff::encoder::Compression;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rouleau"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn batch_outputs_and_failure_exit() {
    let dir = temp_dir("cli");
    let data = dir.join("data");
    std::fs::create_dir_all(data.join("sub")).unwrap();
    let scenes = [
        ("a.tif", doublet("sigmoid", 0.8, 8.0, 2.0, 6.0, 12.0)),
        ("sub/b.tif", doublet("bulge", 1.0, 8.0, 2.0, 6.0, 12.0)),
        (
            "c.tif",
            Scene {
                lines: lone_cell(8.0, 2.0, 12.0, 12.0).lines,
            },
        ),
    ];
    for (k, (name, s)) in scenes.into_iter().enumerate() {
        let img = s.render(96, 100, 0.25, 0.15, 20.0, k as u64);
        write_u16(
            &data.join(name),
            &[img],
            Compression::Lzw,
            Res::Imagej(0.25),
        );
    }
    std::fs::write(data.join("broken.tif"), "not an image").unwrap();
    std::fs::write(data.join("readme.txt"), "ignored: not an image name").unwrap();
    let design = dir.join("design.csv");
    std::fs::write(
        &design,
        "file,agent,concentration_mg_ml,cell_state,operator\na.tif,dextran70,40,discocyte,x\nsub/b.tif,dextran70,40,discocyte,y\nc.tif,dextran70,60,discocyte,x\n",
    )
    .unwrap();
    let out = |name: &str| dir.join(name).display().to_string();
    let d = data.display().to_string();
    let overlay = out("overlay");
    let des = design.display().to_string();
    let o1 = run(&[
        "analyze",
        &d,
        "--out",
        &out("r1.csv"),
        "--out",
        &out("r1.json"),
        "--overlay",
        &overlay,
        "--design",
        &des,
        "--quiet",
        "--threads",
        "1",
    ]);
    assert!(!o1.status.success(), "a broken file must fail the run");
    let stderr = String::from_utf8_lossy(&o1.stderr);
    assert!(
        stderr.contains("4 files") && stderr.contains("1 failed"),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(dir.join("r1.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "file,series,series_name,channel,channel_choice,page,z,t,tile,n_channels,n_pages,pixel_um,pixel_size_source,warnings,aggregate,cells,interface,shape,flat,amplitude_um,amplitude_fixed_um,amplitude_min_um,amplitude_max_um,sagitta_um,wavelength_um,phase_rad,offset_um,rms_um,r2,contact_length_um,cell_diameter_um,quality,amplitude_err_um,tau1,tau2,tau1_err,tau2_err,x0_px,y0_px,x1_px,y1_px,status"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(rows
        .iter()
        .any(|r| r.contains("broken.tif") && r.contains("error: not a TIFF, LIF or PNG")));
    assert!(rows
        .iter()
        .any(|r| r.contains("c.tif") && r.ends_with("no interface")));
    assert!(rows
        .iter()
        .any(|r| r.contains("a.tif") && r.contains(",sigmoid,") && r.contains(",imagej,")));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("r1.json")).unwrap()).unwrap();
    let files = json["files"].as_array().unwrap();
    assert_eq!(files.len(), 4);
    let a = files
        .iter()
        .find(|f| f["file"].as_str().unwrap().ends_with("a.tif"))
        .unwrap();
    assert_eq!(a["status"], "ok");
    assert_eq!(a["page"], 0);
    let itf = &a["aggregates"][0]["interfaces"][0];
    for key in [
        "index",
        "junctions_px",
        "amplitude_um",
        "amplitude_fixed_um",
        "amplitude_min_um",
        "amplitude_max_um",
        "sagitta_um",
        "wavelength_um",
        "phase_rad",
        "offset_um",
        "rms_um",
        "r2",
        "contact_length_um",
        "cell_diameter_um",
        "shape",
        "flat",
    ] {
        assert!(!itf[key].is_null(), "missing {key}");
    }
    assert_eq!(a["aggregates"][0]["n_cells"], 2);
    assert_eq!(
        a["aggregates"][0]["cells"].as_array().map(|c| c.len()),
        Some(2)
    );
    assert_eq!(a["aggregates"][0]["touches_border"], false);
    let broken = files
        .iter()
        .find(|f| f["file"].as_str().unwrap().ends_with("broken.tif"))
        .unwrap();
    assert_eq!(broken["status"], "error");
    assert!(broken["error"].as_str().unwrap().contains("not a TIFF"));
    // One overlay per analysed page (beside the list of what was written).
    let n_overlays = std::fs::read_dir(&overlay)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert_eq!(n_overlays, 3);
    let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let s: Vec<&str> = summary.lines().collect();
    assert!(
        s[0].starts_with(
            "agent,concentration_mg_ml,cell_state,operator,n_files,n,mean_amplitude_um"
        ),
        "{}",
        s[0]
    );
    assert_eq!(s.len(), 3, "{summary}");
    assert!(
        s[1].starts_with("dextran70,40.000000,discocyte,x|y,2,2,"),
        "{}",
        s[1]
    );
    for p in [
        "amplitude_vs_concentration",
        "shape_fractions_vs_concentration",
    ] {
        assert!(dir.join(format!("{p}.png")).exists() && dir.join(format!("{p}.svg")).exists());
    }
    // Same results on two threads.
    let o2 = run(&[
        "analyze",
        &d,
        "--out",
        &out("r2.csv"),
        "--quiet",
        "--threads",
        "2",
    ]);
    assert!(!o2.status.success());
    assert_eq!(csv, std::fs::read_to_string(dir.join("r2.csv")).unwrap());
}
