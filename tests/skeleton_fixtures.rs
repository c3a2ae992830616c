//! Thinning equals scikit-image 0.26 `skeletonize` pixel for pixel on the
//! committed masks (fixtures/skeleton/, made by make_skeletons.py there).

use rouleau::analysis::skeleton::skeletonize;
use rouleau::raster::Mask;
use std::path::Path;

fn load(path: &Path) -> Mask {
    let img = image::open(path).unwrap().to_luma8();
    Mask {
        width: img.width() as usize,
        height: img.height() as usize,
        data: img
            .into_raw()
            .into_iter()
            .map(|v| (v > 127) as u8)
            .collect(),
    }
}

#[test]
fn skeletons_equal_scikit_image() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/skeleton");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let Some(stem) = name.strip_suffix("_mask.png") else {
            continue;
        };
        let mask = load(&path);
        let expected = load(&dir.join(format!("{stem}_skel.png")));
        let got = skeletonize(&mask);
        let diff = got
            .data
            .iter()
            .zip(&expected.data)
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(diff, 0, "{stem}: {diff} pixels differ");
        assert!(
            expected.count() > 0 || mask.count() == 0,
            "{stem}: empty skeleton"
        );
        n += 1;
    }
    assert_eq!(n, 8, "expected 8 committed masks");
}
