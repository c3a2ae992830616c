//! A sharded job: K independent runs of one program, each writing one
//! output file, and a merge that reads those files into the final result.
//! The caller (a subcommand that already has `--shard i/k` and `--merge`)
//! describes it by argument vectors; the scheduler layer never looks inside.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// One shard: the arguments of its run and the file that run writes.
#[derive(Debug, Clone, PartialEq)]
pub struct Shard {
    /// Arguments after the program (e.g. `sweep … --shard 1/3 --out …`).
    pub args: Vec<String>,
    /// The file the run writes, whole or not at all (absolute, inside the
    /// folder's `shards/`).
    pub output: PathBuf,
}

/// A job split into independent shards plus a merge.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardedJob {
    /// Job name shown by the scheduler (no whitespace).
    pub name: String,
    /// The program every task runs (absolute path).
    pub program: PathBuf,
    /// Working directory of every task (absolute).
    pub workdir: PathBuf,
    /// The arguments that define the result, without shard or output
    /// options: recorded in the manifest, and a rerun must repeat them.
    pub arguments: Vec<String>,
    /// Values read from input files (e.g. the model's parameters), recorded
    /// and compared like `arguments`, so an edited file is noticed.
    pub inputs: serde_json::Value,
    /// The shards, in order (shard `i` is array task `i`).
    pub shards: Vec<Shard>,
    /// Arguments of the merge run (after the program).
    pub merge_args: Vec<String>,
    /// The file the merge writes (absolute).
    pub merge_output: PathBuf,
}

impl ShardedJob {
    /// Check what the scripts rely on: absolute paths, text that a shell
    /// script and sbatch can carry, at least one shard.
    pub(crate) fn validate(&self) -> Result<()> {
        let bad = |what: &str, why: &str| Error::invalid("sharded job", what, why.to_string());
        if self.name.is_empty() || self.name.chars().any(|c| c.is_whitespace() || c == '#') {
            return Err(bad(
                &self.name,
                "job name must be non-empty, without spaces or `#`",
            ));
        }
        for p in [&self.program, &self.workdir, &self.merge_output] {
            absolute_text(p)?;
        }
        if self.shards.is_empty() {
            return Err(bad("0 shards", "need at least one shard"));
        }
        for s in &self.shards {
            absolute_text(&s.output)?;
        }
        let args = self.shards.iter().flat_map(|s| &s.args);
        for a in args.chain(&self.merge_args).chain(&self.arguments) {
            if a.contains('\0') {
                return Err(bad(a, "arguments cannot hold a NUL byte"));
            }
        }
        Ok(())
    }
}

/// The path as UTF-8 text, absolute (scripts run elsewhere, later).
pub(crate) fn absolute_text(p: &Path) -> Result<&str> {
    let text = p
        .to_str()
        .ok_or_else(|| Error::invalid("path", p.display(), "not valid UTF-8"))?;
    if !p.is_absolute() {
        return Err(Error::invalid("path", text, "must be absolute"));
    }
    if text.contains(['\n', '\r', '\0']) {
        return Err(Error::invalid("path", text, "holds a line break or NUL"));
    }
    Ok(text)
}
