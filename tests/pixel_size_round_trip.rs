//! Pixel sizes written by `rouleau render` (resolution tags in cm, inch or
//! ImageJ's px/µm, and the ImageJ description) are read back by the reader
//! `rouleau analyze` uses, for every image of the committed fixture set.

use std::path::Path;

#[test]
fn render_fixtures_round_trip_through_the_analyze_reader() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/render");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "tif") {
            continue;
        }
        let truth: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path.with_extension("json")).unwrap())
                .unwrap();
        let want = truth["pixel_um"].as_f64().unwrap();
        let img = rouleau::io::image_read::read_image_file(&path, None, 0.25).unwrap();
        assert!(
            (img.pixel_um - want).abs() < 1e-9,
            "{}: read {} want {}",
            path.display(),
            img.pixel_um,
            want
        );
        assert_ne!(
            format!("{:?}", img.pixel_size_source).to_lowercase(),
            "default",
            "{}",
            path.display()
        );
        assert_eq!(img.pages.len(), truth["pages"].as_u64().unwrap() as usize);
        n += 1;
    }
    assert!(n >= 30, "only {n} fixture images");
}
