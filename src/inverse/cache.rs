//! On-disk cache of simulated equilibria, so a second inversion of the same
//! data costs nothing. Each entry is one JSON file named by a 64-bit FNV-1a
//! hash of its key; the key (every parameter of the simulation and the
//! simulator's model version) is stored inside and compared on read, so a
//! hash collision is a miss, never a wrong answer. Writes are atomic.

use super::simulated::SimPoint;
use crate::error::Result;
use crate::io::atomic::write_atomic;
use std::path::{Path, PathBuf};

/// A folder of cached equilibria.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DiskCache {
    dir: PathBuf,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Entry {
    key: String,
    point: SimPoint,
}

impl DiskCache {
    /// A cache in `dir` (created on first write).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        DiskCache { dir: dir.into() }
    }

    /// The cache folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &str) -> PathBuf {
        self.dir
            .join(format!("{:016x}.json", fnv1a(key.as_bytes())))
    }

    /// The cached point for `key`, if any (unreadable entries are misses).
    pub fn get(&self, key: &str) -> Option<SimPoint> {
        let text = std::fs::read_to_string(self.path(key)).ok()?;
        let e: Entry = serde_json::from_str(&text).ok()?;
        (e.key == key).then_some(e.point)
    }

    /// Store `point` under `key`.
    pub fn put(&self, key: &str, point: &SimPoint) -> Result<()> {
        let e = Entry {
            key: key.to_string(),
            point: point.clone(),
        };
        let text = serde_json::to_string(&e)
            .map_err(|err| crate::error::Error::output(self.path(key), err))?;
        write_atomic(&self.path(key), text.as_bytes())
    }
}

/// 64-bit FNV-1a: stable across runs and platforms (unlike std's hasher).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn put_get_and_miss() {
        let dir = std::env::temp_dir().join(format!("rouleau-cache-{}", std::process::id()));
        let c = DiskCache::new(&dir);
        let p = SimPoint {
            eps_uj_m2: 2.0,
            amplitude_um: 0.5,
            amplitude_fixed_um: 0.45,
            sagitta_um: 0.4,
            energy_j_m: -1.0,
            contours: vec![],
        };
        assert!(c.get("k1").is_none());
        c.put("k1", &p).unwrap();
        assert_eq!(c.get("k1"), Some(p));
        assert!(c.get("k2").is_none());
        // Known FNV-1a test vector.
        assert_eq!(fnv1a(b"a"), 0xaf63dc4c8601ec8c);
        std::fs::remove_dir_all(&dir).ok();
    }
}
