//! `DIR/manifest.json`: what a job folder holds — the arguments, the shard
//! count, the tool version and the input files' values — and what was
//! submitted from it. A rerun compares its own job with the recorded one
//! field by field, so shards of two different jobs are never merged.

use super::job::ShardedJob;
use crate::error::{Error, Result};
use crate::io::atomic::write_text_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Format of `manifest.json`; bump when a field changes meaning.
pub(crate) const MANIFEST_FORMAT: u32 = 1;

/// The version of the tool writing the manifest.
pub(crate) const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The record of one job folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Manifest {
    /// Format of this file (1); bumped when a field changes meaning.
    pub(crate) format: u32,
    /// Tool version that wrote the scripts (shards of two versions may differ).
    pub(crate) tool_version: String,
    /// Program the tasks run.
    pub(crate) program: PathBuf,
    /// Working directory of the tasks.
    pub(crate) workdir: PathBuf,
    /// Arguments defining the result (see [`ShardedJob::arguments`]).
    pub(crate) arguments: Vec<String>,
    /// Values of the input files (see [`ShardedJob::inputs`]).
    pub(crate) inputs: serde_json::Value,
    /// Number of shards K (array tasks 0..K-1).
    pub(crate) shards: usize,
    /// Output file of each shard.
    pub(crate) shard_outputs: Vec<PathBuf>,
    /// Output file of the merge.
    pub(crate) merge_output: PathBuf,
    /// Every submission made from this folder, oldest first.
    #[serde(default)]
    pub(crate) submissions: Vec<Submission>,
}

/// One `sbatch` round: the array of the shards it ran and the merge after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Submission {
    /// Job id of the array (none when every shard was already done).
    pub array_job: Option<u64>,
    /// Shard indices the array ran.
    pub shards: Vec<usize>,
    /// Job id of the merge (none if its sbatch failed).
    pub merge_job: Option<u64>,
    /// When, in seconds since the Unix epoch.
    pub(crate) submitted_unix_s: u64,
}

impl Manifest {
    /// The manifest of `job` with no submissions yet.
    pub(crate) fn of(job: &ShardedJob) -> Self {
        Manifest {
            format: MANIFEST_FORMAT,
            tool_version: TOOL_VERSION.to_string(),
            program: job.program.clone(),
            workdir: job.workdir.clone(),
            arguments: job.arguments.clone(),
            inputs: job.inputs.clone(),
            shards: job.shards.len(),
            shard_outputs: job.shards.iter().map(|s| s.output.clone()).collect(),
            merge_output: job.merge_output.clone(),
            submissions: Vec::new(),
        }
    }

    /// Read `path`; `None` when it does not exist.
    pub(crate) fn read(path: &Path) -> Result<Option<Self>> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::io(path, e)),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| Error::Input {
                path: path.to_path_buf(),
                row: None,
                message: format!("not a job manifest: {e}"),
            })
    }

    /// Write to `path` atomically.
    pub(crate) fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::output(path, e))?;
        write_text_atomic(path, &(text + "\n"))
    }

    /// How `self` (the recorded job) and `new` differ in what defines the
    /// result: tool version, arguments, input values, shard count. Empty
    /// when a rerun may reuse the shards. Paths of the program, the working
    /// directory and the merge output are not compared: they do not change
    /// what a shard contains.
    pub(crate) fn differences(&self, new: &Manifest) -> Vec<String> {
        let mut out = Vec::new();
        if self.format != new.format {
            out.push(format!("manifest format {} → {}", self.format, new.format));
        }
        if self.tool_version != new.tool_version {
            out.push(format!(
                "tool version {} → {}",
                self.tool_version, new.tool_version
            ));
        }
        if self.arguments != new.arguments {
            out.push(format!(
                "arguments `{}` → `{}`",
                self.arguments.join(" "),
                new.arguments.join(" ")
            ));
        }
        if let Some(d) = first_difference(&self.inputs, &new.inputs, "inputs") {
            out.push(d);
        }
        if self.shards != new.shards {
            out.push(format!("shard count {} → {}", self.shards, new.shards));
        } else if self.shard_outputs != new.shard_outputs {
            out.push("shard output paths differ".to_string());
        }
        out
    }

    /// Job ids of every submission (arrays and merges).
    pub(crate) fn job_ids(&self) -> Vec<u64> {
        self.submissions
            .iter()
            .flat_map(|s| s.array_job.into_iter().chain(s.merge_job))
            .collect()
    }
}

/// The first place two JSON values differ, as `path: old → new`.
fn first_difference(
    old: &serde_json::Value,
    new: &serde_json::Value,
    path: &str,
) -> Option<String> {
    use serde_json::Value;
    match (old, new) {
        (Value::Object(a), Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let (x, y) = (a.get(k), b.get(k));
                let here = format!("{path}.{k}");
                match (x, y) {
                    (Some(x), Some(y)) => first_difference(x, y, &here),
                    (x, y) => Some(format!(
                        "{here}: {} → {}",
                        x.map_or("absent".into(), Value::to_string),
                        y.map_or("absent".into(), Value::to_string)
                    )),
                }
            })
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => a
            .iter()
            .zip(b)
            .enumerate()
            .find_map(|(i, (x, y))| first_difference(x, y, &format!("{path}[{i}]"))),
        _ if old == new => None,
        _ => Some(format!("{path}: {old} → {new}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::job::Shard;
    use serde_json::json;

    fn job() -> ShardedJob {
        ShardedJob {
            name: "t".into(),
            program: "/opt/bin/tool".into(),
            workdir: "/home/u".into(),
            arguments: vec!["sweep".into(), "--n".into(), "64".into()],
            inputs: json!({"model": {"cell": {"kappa_j": 4e-19, "tau": 0.65}}, "file": null}),
            shards: (0..2)
                .map(|i| Shard {
                    args: vec!["sweep".into(), format!("{i}/2")],
                    output: format!("/d/shards/shard-{i}.csv").into(),
                })
                .collect(),
            merge_args: vec!["sweep".into(), "--merge".into()],
            merge_output: "/d/merged.csv".into(),
        }
    }

    #[test]
    fn round_trip_keeps_every_field_and_float_bit() {
        let dir = std::env::temp_dir().join(format!("rouleau-manifest-{}", std::process::id()));
        let path = dir.join("manifest.json");
        let mut m = Manifest::of(&job());
        // A value with no short decimal form must come back to the bit.
        m.inputs["model"]["cell"]["kappa_j"] = json!(0.1 + 0.2);
        m.submissions.push(Submission {
            array_job: Some(41),
            shards: vec![0, 1],
            merge_job: Some(42),
            submitted_unix_s: 1_700_000_000,
        });
        m.write(&path).unwrap();
        let back = Manifest::read(&path).unwrap().unwrap();
        assert_eq!(back, m);
        assert_eq!(
            back.inputs["model"]["cell"]["kappa_j"].as_f64().unwrap(),
            0.1 + 0.2
        );
        assert!(back.differences(&m).is_empty());
        assert_eq!(back.job_ids(), vec![41, 42]);
        assert!(Manifest::read(&dir.join("absent.json")).unwrap().is_none());
        std::fs::write(&path, "{\"format\": 1}").unwrap();
        let err = Manifest::read(&path).unwrap_err().to_string();
        assert!(err.contains("not a job manifest"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn differences_name_what_changed() {
        let old = Manifest::of(&job());
        let mut j = job();
        j.arguments[2] = "128".into();
        j.inputs["model"]["cell"]["kappa_j"] = json!(5e-19);
        j.shards.pop();
        let d = old.differences(&Manifest::of(&j));
        assert_eq!(d.len(), 3, "{d:?}");
        assert_eq!(d[0], "arguments `sweep --n 64` → `sweep --n 128`");
        assert_eq!(d[1], "inputs.model.cell.kappa_j: 4e-19 → 5e-19");
        assert_eq!(d[2], "shard count 2 → 1");
        let mut v = Manifest::of(&job());
        v.tool_version = "9.9.9".into();
        assert_eq!(
            old.differences(&v),
            vec![format!("tool version {TOOL_VERSION} → 9.9.9")]
        );
        // Where the program lives or the merge goes does not change a shard.
        let mut moved = job();
        moved.program = "/elsewhere/tool".into();
        moved.merge_output = "/d/other.csv".into();
        assert!(old.differences(&Manifest::of(&moved)).is_empty());
        // A value that changes kind (none → a file).
        let mut extra = job();
        extra.inputs["file"] = json!("/m.toml");
        assert_eq!(
            old.differences(&Manifest::of(&extra)),
            vec!["inputs.file: null → \"/m.toml\"".to_string()]
        );
    }
}
