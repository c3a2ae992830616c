//! On-disk cache of simulated equilibria, so a second inversion of the same
//! data costs nothing. Each entry is one JSON file named by a 64-bit FNV-1a
//! hash of its key; the key (every parameter of the simulation and the
//! simulator's model version) is stored inside and compared on read, so a
//! hash collision is a miss, never a wrong answer. Writes are atomic; a
//! failed write does not fail the evaluation (the point is still used) but
//! is kept for the caller to report ([`DiskCache::write_error`]).
//!
//! A failed equilibrium (not converged) is cached too, with its message: the
//! simulator is deterministic for a given version, so asking again would
//! only fail again at the same cost. An in-process memo sits in front of the
//! folder ([`DiskCache::get_or_compute`]): rows of the same cell pair share
//! simulator evaluations through it.

use super::simulated::SimPoint;
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// A stored outcome: the point, or why the simulation failed.
type Outcome = std::result::Result<SimPoint, String>;

/// A folder of cached equilibria, with an in-process memo in front of it.
#[derive(Debug)]
pub struct DiskCache {
    dir: PathBuf,
    memo: Mutex<HashMap<String, Outcome>>,
    write_error: Mutex<Option<String>>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Entry {
    key: String,
    #[serde(default)]
    point: Option<SimPoint>,
    #[serde(default)]
    failure: Option<String>,
}

impl DiskCache {
    /// A cache in `dir` (created on first write).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        DiskCache {
            dir: dir.into(),
            memo: Mutex::new(HashMap::new()),
            write_error: Mutex::new(None),
        }
    }

    /// The cache folder.
    pub(crate) fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &str) -> PathBuf {
        self.dir
            .join(format!("{:016x}.json", fnv1a(key.as_bytes())))
    }

    fn read(&self, key: &str) -> Option<Outcome> {
        let text = std::fs::read_to_string(self.path(key)).ok()?;
        let e: Entry = serde_json::from_str(&text).ok()?;
        if e.key != key {
            return None;
        }
        match (e.point, e.failure) {
            (Some(p), _) => Some(Ok(p)),
            (None, Some(f)) => Some(Err(f)),
            (None, None) => None,
        }
    }

    /// Atomic write with a temporary name unique to this write, so threads
    /// storing the same key at once do not trip over each other's file.
    /// Numbers round-trip exactly (serde_json's `float_roundtrip`), so a point
    /// read back is bit-identical to the one computed.
    fn write(&self, key: &str, outcome: &Outcome) -> Result<()> {
        static WRITES: AtomicU64 = AtomicU64::new(0);
        let e = Entry {
            key: key.to_string(),
            point: outcome.as_ref().ok().cloned(),
            failure: outcome.as_ref().err().cloned(),
        };
        let path = self.path(key);
        let text = serde_json::to_string(&e).map_err(|err| Error::output(&path, err))?;
        std::fs::create_dir_all(&self.dir).map_err(|err| Error::io(&self.dir, err))?;
        let n = WRITES.fetch_add(1, Ordering::Relaxed);
        let tmp = self.dir.join(format!(
            ".{:016x}.{}.{n}.tmp",
            fnv1a(key.as_bytes()),
            std::process::id()
        ));
        std::fs::write(&tmp, text).map_err(|err| Error::io(&tmp, err))?;
        std::fs::rename(&tmp, &path).map_err(|err| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(&path, err)
        })
    }

    /// The first error met while storing an entry, if any: the run goes on
    /// with the computed points, but the next run will not find them.
    pub(crate) fn write_error(&self) -> Option<String> {
        self.write_error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    /// The cached point for `key`, if any (unreadable entries and cached failures are misses).
    #[cfg(test)]
    pub(crate) fn get(&self, key: &str) -> Option<SimPoint> {
        self.read(key).and_then(|o| o.ok())
    }

    /// Store `point` under `key` (errors are returned, not recorded).
    #[cfg(test)]
    pub(crate) fn put(&self, key: &str, point: &SimPoint) -> Result<()> {
        self.write(key, &Ok(point.clone()))
    }

    /// The point for `key`: from memory, else from disk, else computed by
    /// `compute` and stored (a failure as its message, returned as
    /// [`Error::NoSolution`] on every later ask).
    ///
    /// No lock is held while computing: the simulator itself runs on rayon,
    /// and a thread waiting for another's point could be the one that has to
    /// finish it (work stealing), a deadlock. Two threads that miss the same
    /// key at the same moment both compute it; the simulator is
    /// deterministic, so they store the same outcome.
    pub(crate) fn get_or_compute(
        &self,
        key: &str,
        compute: impl FnOnce() -> Result<SimPoint>,
    ) -> Result<SimPoint> {
        let memo = |o: &Outcome| {
            self.memo
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert(key.to_string(), o.clone());
        };
        let known = self
            .memo
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(key)
            .cloned();
        let outcome = match known.or_else(|| self.read(key)) {
            Some(o) => o,
            None => {
                let o = compute().map_err(|e| e.to_string());
                if let Err(e) = self.write(key, &o) {
                    self.write_error
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .get_or_insert(e.to_string());
                }
                o
            }
        };
        memo(&outcome);
        outcome.map_err(Error::NoSolution)
    }
}

/// 64-bit FNV-1a: stable across runs and platforms (unlike std's hasher).
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point() -> SimPoint {
        SimPoint::amplitude_only(2.0, 0.5, -1.0, vec![])
    }

    #[test]
    fn put_get_and_miss() {
        let dir = std::env::temp_dir().join(format!("rouleau-cache-{}", std::process::id()));
        let c = DiskCache::new(&dir);
        let p = point();
        assert!(c.get("k1").is_none());
        c.put("k1", &p).unwrap();
        assert_eq!(c.get("k1"), Some(p));
        assert!(c.get("k2").is_none());
        // Known FNV-1a test vector.
        assert_eq!(fnv1a(b"a"), 0xaf63dc4c8601ec8c);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn failures_are_stored_and_each_key_computed_once() {
        let dir = std::env::temp_dir().join(format!("rouleau-cache-f-{}", std::process::id()));
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let fail = || {
            calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            Err(Error::NoSolution("not converged".into()))
        };
        let c = DiskCache::new(&dir);
        assert!(c.get_or_compute("bad", fail).is_err());
        assert!(c.get_or_compute("bad", fail).is_err());
        // A fresh process (new memo) reads the stored failure from disk.
        let again = DiskCache::new(&dir);
        let e = again.get_or_compute("bad", fail).unwrap_err();
        assert!(e.to_string().contains("not converged"), "{e}");
        assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 1);
        let ok = again.get_or_compute("good", || Ok(point())).unwrap();
        assert_eq!(DiskCache::new(&dir).get("good"), Some(ok));
        std::fs::remove_dir_all(&dir).ok();
    }
}
