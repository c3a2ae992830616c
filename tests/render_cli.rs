//! `rouleau render` on the command line: one image with its sidecar, and
//! clear errors (non-zero exit, the offending flag named) for bad values.

use std::process::Command;

fn rouleau(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rouleau"))
        .args(args)
        .output()
        .expect("run rouleau")
}

#[test]
fn one_image_and_its_truth() {
    let dir = std::env::temp_dir().join(format!("rouleau_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("a.tif");
    let o = rouleau(&[
        "render",
        "--shape",
        "rouleau",
        "--cells",
        "4",
        "--class",
        "sigmoid",
        "--amplitude-um",
        "0.9",
        "--rotation-deg",
        "-25",
        "--pixel-um",
        "0.2",
        "--bits",
        "16",
        "--pages",
        "3",
        "--z-step-um",
        "0.4",
        "--lone-cells",
        "1",
        "--debris",
        "2",
        "--seed",
        "4",
        "--size",
        "160",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("a.json")).unwrap()).unwrap();
    assert_eq!(t["pages"], 3);
    assert_eq!(t["best_page"], 1);
    assert_eq!(t["bits"], 16);
    assert_eq!(
        t["aggregates"][0]["interfaces"].as_array().unwrap().len(),
        3
    );
    let amp = t["aggregates"][0]["interfaces"][2]["exact"]["amplitude_um"]
        .as_f64()
        .unwrap();
    assert!((amp - 0.9).abs() < 1e-3);
    assert_eq!(t["lone_cells"].as_array().unwrap().len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_values_are_named() {
    let cases: [(&[&str], &str); 6] = [
        (&["--class", "banana"], "--class"),
        (&["--bits", "12"], "--bits"),
        (&["--amplitude-um", "9"], "--amplitude-um"),
        (&["--pixel-um", "0"], "--pixel-um"),
        (&["--psf-um=-1"], "--psf-um"),
        (&["--pages", "3", "--out", "x.png"], "PNG"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["render"];
        args.extend_from_slice(extra);
        if !extra.contains(&"--out") {
            args.extend(["--out", "/nonexistent-dir-rouleau/x.tif"]);
        }
        let o = rouleau(&args);
        assert!(!o.status.success(), "{extra:?} succeeded");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
}
