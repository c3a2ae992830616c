//! Names of per-image outputs (overlays), unique within a batch and stable
//! from run to run: the image's path relative to the batch's root (the
//! deepest folder holding every input), components joined by `__`, without
//! the extension; where two inputs give the same name (`x.tif` and `x.png`,
//! or `a/b__c.tif` and `a__b/c.tif`) the extension is kept, and any that
//! still collide get `~2`, `~3`, ... in path order.
//!
//! A folder of outputs keeps a list of what the last run wrote
//! ([`MANIFEST`]); a new run removes the files of that list it did not
//! write again, so a rerun with fewer or renamed images leaves no stale
//! overlay behind, and files the tool did not write are never touched.

use crate::error::{Error, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};

/// The list of outputs the last run wrote into a folder.
pub(crate) const MANIFEST: &str = ".rouleau-outputs";

/// Unique, stable names of a batch's files.
#[derive(Debug, Clone, Default)]
pub(crate) struct OutputNames {
    names: BTreeMap<PathBuf, String>,
}

fn joined(rel: &Path, keep_extension: bool) -> String {
    let path = if keep_extension {
        rel.to_path_buf()
    } else {
        rel.with_extension("")
    };
    let parts: Vec<String> = path
        .components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect();
    parts.join("__")
}

impl OutputNames {
    /// Names for `files` (any order; the result does not depend on it).
    pub(crate) fn new(files: &[PathBuf]) -> Self {
        let mut sorted: Vec<&PathBuf> = files.iter().collect();
        sorted.sort();
        sorted.dedup();
        let root = common_folder(&sorted);
        let rel = |f: &Path| f.strip_prefix(&root).unwrap_or(f).to_path_buf();
        let mut count: BTreeMap<String, usize> = BTreeMap::new();
        for f in &sorted {
            *count.entry(joined(&rel(f), false)).or_default() += 1;
        }
        let mut taken: BTreeSet<String> = BTreeSet::new();
        let mut names = BTreeMap::new();
        for f in sorted {
            let plain = joined(&rel(f), false);
            let base = if count[&plain] > 1 {
                joined(&rel(f), true)
            } else {
                plain
            };
            let mut name = base.clone();
            let mut k = 2;
            while !taken.insert(name.clone()) {
                name = format!("{base}~{k}");
                k += 1;
            }
            names.insert(f.clone(), name);
        }
        OutputNames { names }
    }

    /// The name of `file` (its path joined by `__` when it was not in the batch).
    pub(crate) fn of(&self, file: &Path) -> String {
        self.names
            .get(file)
            .cloned()
            .unwrap_or_else(|| joined(file, false))
    }
}

/// The deepest folder that holds every file.
fn common_folder(files: &[&PathBuf]) -> PathBuf {
    let mut it = files.iter();
    let Some(first) = it.next() else {
        return PathBuf::new();
    };
    let mut root: Vec<Component> = first
        .parent()
        .map(|p| p.components().collect())
        .unwrap_or_default();
    for f in it {
        let parts: Vec<Component> = f
            .parent()
            .map(|p| p.components().collect())
            .unwrap_or_default();
        let same = root.iter().zip(&parts).take_while(|(a, b)| a == b).count();
        root.truncate(same);
    }
    root.iter().collect()
}

/// Remove from `dir` the outputs the last run listed and this run did not
/// write (`written`, file names), then list `written` for the next run.
pub(crate) fn replace_manifest(dir: &Path, written: &BTreeSet<String>) -> Result<()> {
    let manifest = dir.join(MANIFEST);
    if let Ok(old) = std::fs::read_to_string(&manifest) {
        for name in old
            .lines()
            .filter(|n| !n.is_empty() && !written.contains(*n))
        {
            // Only plain names in this folder, never a path elsewhere.
            if Path::new(name).components().count() == 1 {
                let p = dir.join(name);
                if p.is_file() {
                    std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
                }
            }
        }
    }
    if written.is_empty() && !dir.exists() {
        return Ok(());
    }
    let text: String = written.iter().map(|n| format!("{n}\n")).collect();
    crate::io::atomic::write_text_atomic(&manifest, &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_relative_to_the_root_and_independent_of_order() {
        let files: Vec<PathBuf> = [
            "/d/x.tif",
            "/d/x.png",
            "/d/a/b__c.tif",
            "/d/a__b/c.tif",
            "/d/y.tif",
        ]
        .iter()
        .map(PathBuf::from)
        .collect();
        let n = OutputNames::new(&files);
        let mut rev = files.clone();
        rev.reverse();
        let m = OutputNames::new(&rev);
        let all: BTreeSet<String> = files.iter().map(|f| n.of(f)).collect();
        assert_eq!(all.len(), files.len(), "{all:?}");
        for f in &files {
            assert_eq!(n.of(f), m.of(f));
        }
        assert_eq!(n.of(Path::new("/d/y.tif")), "y");
        assert_eq!(n.of(Path::new("/d/x.png")), "x.png");
        assert_eq!(n.of(Path::new("/d/a/b__c.tif")), "a__b__c.tif");
        assert_eq!(n.of(Path::new("/d/a__b/c.tif")), "a__b__c.tif~2");
    }

    #[test]
    fn a_rerun_removes_only_its_own_stale_outputs() {
        let d = std::env::temp_dir().join(format!("rouleau-names-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        for f in ["a.png", "b.png", "mine.png"] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        let first: BTreeSet<String> = ["a.png".to_string(), "b.png".to_string()].into();
        replace_manifest(&d, &first).unwrap();
        let second: BTreeSet<String> = ["a.png".to_string()].into();
        replace_manifest(&d, &second).unwrap();
        let left: BTreeSet<String> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        std::fs::remove_dir_all(&d).ok();
        let want: BTreeSet<String> = ["a.png", "mine.png", MANIFEST]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(left, want);
    }
}
