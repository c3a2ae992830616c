//! Where the shipped data are: the default folders (`fixtures/dextran`,
//! `models/tables`) are taken relative to the working directory when they
//! are there, else from the source tree the binary was built from, so the
//! defaults work from any folder of a checkout and say clearly when
//! neither has them.

use std::path::{Path, PathBuf};

/// The shipped `relative` path (a folder of the repository), or an error
/// naming what to pass instead.
pub fn shipped(relative: &str, instead: &str) -> anyhow::Result<PathBuf> {
    let here = PathBuf::from(relative);
    if here.exists() {
        return Ok(here);
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join(relative);
    if built.exists() {
        return Ok(built);
    }
    anyhow::bail!(
        "the shipped {relative} is neither in the working directory nor at {} (the source tree this binary was built from): pass {instead}",
        built.display()
    )
}
