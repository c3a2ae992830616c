use super::*;

/// A small independent sweep (N = 64 for speed: plumbing, not physics) is
/// identical on 1 and 2 threads, and its CSV reads back and merges.
#[test]
fn sweep_is_thread_independent_and_round_trips() {
    let model = RbcModel::default();
    let base = AggregateParams {
        tau: vec![0.65, 0.65],
        n: 64,
        ..Default::default()
    };
    let eps = [0.5, 1.0];
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run_sweep(&model, &base, &eps, Continuation::Independent, &|| {}))
            .unwrap()
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one, two);
    assert_eq!(one.len(), 2, "{one:?}");
    let dir = std::env::temp_dir().join(format!("rouleau-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sweep.csv");
    write_csv(&path, &one).unwrap();
    assert_eq!(read_csv(&path).unwrap(), one);
    let merged = merge(&[path.clone(), path.clone()]).unwrap();
    assert_eq!(merged, one);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn shards_partition_the_list() {
    let eps: Vec<f64> = (0..7).map(|i| i as f64).collect();
    let mut all: Vec<f64> = (0..3).flat_map(|i| shard(&eps, i, 3).unwrap()).collect();
    all.sort_by(f64::total_cmp);
    assert_eq!(all, eps);
    assert!(shard(&eps, 3, 3).is_err());
}
