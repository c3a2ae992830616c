//! Running a sharded job on a cluster scheduler (Slurm job arrays).
//!
//! A subcommand that can run one shard of its work (`--shard i/k`) and merge
//! shard outputs (`--merge`) describes itself as a [`ShardedJob`]; this
//! module turns it into a job folder ([`Layout`]) with a manifest and two
//! plain sbatch scripts, finds on a rerun which shards are missing or failed,
//! and submits just those with the merge after them ([`prepare`],
//! [`Plan::submit`]). The user-facing guide is `docs/cluster.md`.

mod folder;
mod job;
mod manifest;
mod slurm;

pub use folder::{prepare, Layout, Plan, ShardState};
pub use job::{Shard, ShardedJob};
pub use slurm::{index_list, SlurmOptions};
