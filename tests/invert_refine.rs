//! The simulator refinement of `rouleau invert` (inverse::refine): brackets
//! from a deliberately coarse table, Brent on the simulator, warm starts,
//! the disk cache, the fallback to the table, tables built on the fly, and
//! thread-count independence — against a deterministic stand-in simulator
//! with a known curve A(ε) (threshold ε_c = 2.5 µJ/m², saturating), whose
//! inverse is known in closed form. The same round trip on the real
//! `FastDoubletSimulator` is at the end, ignored for now (see its reason).

use rouleau::error::{Error, Result};
use rouleau::inverse::curve::CurveSource;
use rouleau::inverse::{
    invert_rows, AmplitudeMeasure, AmplitudeTable, DiskCache, DoubletSimulator, GroupKey,
    InvertReport, InvertSettings, Measurement, PairKey, RefineSettings, ResultKind, SimPoint,
    SimulatorProvider, SolveSettings, TableProvider,
};
use rouleau::io::contours::CellContour;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

const EPS_C: f64 = 2.5;
const A_SAT: f64 = 1.2;

/// A(ε) = A_sat (1 − e^{−(ε − ε_c)/2}) above ε_c, 0 below; scaled by 0.65/τ1
/// so that other pairs have other curves.
fn exact(key: &PairKey, eps: f64) -> f64 {
    let a = if eps <= EPS_C {
        0.0
    } else {
        A_SAT * (1.0 - (-(eps - EPS_C) / 2.0).exp())
    };
    a * 0.65 / key.tau1
}

/// ε with A(ε) = a for the τ = 0.65 curve.
fn exact_inverse(a: f64) -> f64 {
    EPS_C - 2.0 * (1.0 - a / A_SAT).ln()
}

/// The stand-in: the known curve, a log of (ε, warm start's ε), and a band
/// of ε where it "does not converge".
struct StandIn {
    calls: AtomicUsize,
    log: Mutex<Vec<(f64, Option<f64>)>>,
    fails: Option<(f64, f64)>,
}

impl StandIn {
    fn new(fails: Option<(f64, f64)>) -> Self {
        StandIn {
            calls: AtomicUsize::new(0),
            log: Mutex::new(vec![]),
            fails,
        }
    }
}

impl DoubletSimulator for StandIn {
    fn version(&self) -> String {
        format!("stand-in-1-fails{:?}", self.fails)
    }
    fn equilibrium(
        &self,
        key: &PairKey,
        eps: f64,
        warm: Option<&[CellContour]>,
    ) -> Result<SimPoint> {
        self.calls.fetch_add(1, Ordering::SeqCst);
        // The contours carry the ε they were computed at, so warm starts can be checked.
        let from = warm.map(|w| w[0].points_um[0][0]);
        self.log.lock().unwrap().push((eps, from));
        if self.fails.is_some_and(|(lo, hi)| eps > lo && eps < hi) {
            return Err(Error::Simulation {
                step: 120,
                cell: None,
                message: format!("doublet at eps_ad = {eps} uJ/m2: not converged"),
            });
        }
        let a = exact(key, eps);
        let contour = CellContour {
            cell: 0,
            points_um: vec![[eps, 0.0]],
        };
        Ok(SimPoint::amplitude_only(eps, a, -eps, vec![contour]))
    }
}

/// A coarse table of the τ = 0.65 curve (step 2 µJ/m²): linear interpolation
/// of this concave curve is off by several per cent between the samples.
fn coarse_table() -> AmplitudeTable {
    let key = PairKey::new(0.65, 0.65, 1.0);
    AmplitudeTable {
        key,
        measure: AmplitudeMeasure::AmplitudeFixed,
        points: (0..=4)
            .map(|i| 2.0 * i as f64)
            .map(|e| (e, exact(&key, e)))
            .collect(),
        source: "coarse".into(),
    }
}

fn row(i: usize, a: f64, tau: Option<f64>) -> Measurement {
    let group = GroupKey {
        agent: Some("dextran".into()),
        concentration_mg_ml: Some(60.0),
        label: None,
    };
    Measurement {
        tau: tau.map(|t| (t, t)),
        ..Measurement::amplitude_only(i, a, group)
    }
}

fn settings() -> InvertSettings {
    InvertSettings {
        solve: SolveSettings {
            flat_um: 0.01,
            tol_uj_m2: 1e-4,
        },
        ..Default::default()
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rouleau-refine-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// Invert with a fresh provider (and a fresh in-memory memo) over `dir`.
fn run(sim: &StandIn, dir: &PathBuf, rows: &[Measurement]) -> (InvertReport, usize) {
    let cache = DiskCache::new(dir);
    let p = SimulatorProvider::new(vec![coarse_table()], sim, &cache, RefineSettings::default());
    let rep = invert_rows(rows, &p, &settings(), &|| {});
    (rep, p.simulations())
}

const TRUTH: [f64; 5] = [3.0, 3.7, 4.5, 5.5, 7.0];

fn truth_rows() -> Vec<Measurement> {
    let key = PairKey::new(0.65, 0.65, 1.0);
    // Each amplitude twice: rows of one pair share the simulator's work.
    TRUTH
        .iter()
        .chain(TRUTH.iter())
        .enumerate()
        .map(|(i, &e)| row(i + 1, exact(&key, e), None))
        .collect()
}

#[test]
fn refinement_recovers_eps_the_table_misses_and_caches_every_point() {
    let dir = temp_dir("round");
    let rows = truth_rows();
    let sim = StandIn::new(None);
    // One thread, so that no two rows compute the same point at the same moment
    // (the cache does not lock while computing; see DiskCache::get_or_compute).
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (rep, calls) = one.install(|| run(&sim, &dir, &rows));
    let table_only = invert_rows(
        &rows,
        &TableProvider {
            tables: vec![coarse_table()],
        },
        &settings(),
        &|| {},
    );
    let mut worst_table: f64 = 0.0;
    for (i, r) in rep.rows.iter().enumerate() {
        let truth = TRUTH[i % TRUTH.len()];
        assert_eq!(r.result, ResultKind::Value, "{r:?}");
        assert_eq!(r.curve, Some(CurveSource::Simulator));
        let eps = r.eps_ad_uj_m2.unwrap();
        // The closed-form inverse of the stand-in agrees.
        assert!((exact_inverse(r.amplitude_um.unwrap()) - truth).abs() < 1e-9);
        assert!((eps - truth).abs() < 1e-3 * truth, "{truth}: {eps}");
        // The interval (from the table) is widened to contain the refined value.
        assert!(r.eps_low_uj_m2.unwrap() <= eps && r.eps_high_uj_m2.unwrap() >= eps);
        let t = table_only.rows[i].eps_ad_uj_m2.unwrap();
        worst_table = worst_table.max((t - truth).abs() / truth);
    }
    assert!(
        worst_table > 0.02,
        "the coarse table alone misses by more than 2%: {worst_table}"
    );
    // Every evaluation off the table's grid was warm-started from the nearest grid point's equilibrium.
    for &(eps, from) in sim.log.lock().unwrap().iter() {
        let nearest = (eps / 2.0).round() * 2.0;
        match from {
            None => assert!(
                (eps - nearest).abs() < 1e-12,
                "cold start off the grid at {eps}"
            ),
            Some(w) => assert!((w - nearest).abs() < 1e-12, "{eps} warm from {w}"),
        }
    }
    // The duplicated rows cost nothing more than the first five: same points, served from memory.
    let first_five = {
        let sim5 = StandIn::new(None);
        one.install(|| run(&sim5, &temp_dir("round5"), &rows[..5]).1)
    };
    assert_eq!(calls, first_five, "duplicate rows share every evaluation");
    // A second run (new process memo, same folder) makes no simulator call and answers the same.
    let sim2 = StandIn::new(None);
    let (again, calls2) = run(&sim2, &dir, &rows);
    assert_eq!(calls2, 0);
    assert_eq!(sim2.calls.load(Ordering::SeqCst), 0);
    assert_eq!(again, rep);
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(temp_dir("round5")).ok();
}

#[test]
fn thread_count_does_not_change_refined_results() {
    let rows = truth_rows();
    let at = |threads: usize| {
        let sim = StandIn::new(None);
        let dir = temp_dir(&format!("threads{threads}"));
        let rep = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&sim, &dir, &rows).0);
        std::fs::remove_dir_all(&dir).ok();
        rep
    };
    assert_eq!(at(1), at(2));
}

#[test]
fn a_failed_simulation_falls_back_to_the_table_and_says_so() {
    let dir = temp_dir("fail");
    // The stand-in does not converge between 5.2 and 5.8 µJ/m²: the row at 5.5 needs it.
    let sim = StandIn::new(Some((5.2, 5.8)));
    let rows = truth_rows();
    let (rep, _) = run(&sim, &dir, &rows[..5]);
    let table = invert_rows(
        &rows[..5],
        &TableProvider {
            tables: vec![coarse_table()],
        },
        &settings(),
        &|| {},
    );
    for (i, r) in rep.rows.iter().enumerate() {
        if TRUTH[i] == 5.5 {
            assert_eq!(r.curve, Some(CurveSource::TableFallback));
            assert!(
                r.warning.as_deref().unwrap().contains("not converged"),
                "{r:?}"
            );
            assert_eq!(r.result, ResultKind::Value);
            assert_eq!(r.eps_ad_uj_m2, table.rows[i].eps_ad_uj_m2);
        } else {
            assert_eq!(r.curve, Some(CurveSource::Simulator), "{r:?}");
            assert!(r.warning.is_none());
            assert!((r.eps_ad_uj_m2.unwrap() - TRUTH[i]).abs() < 1e-3 * TRUTH[i]);
        }
    }
    // The failure is cached too: a second run does not retry it.
    let sim2 = StandIn::new(Some((5.2, 5.8)));
    let (again, calls) = run(&sim2, &dir, &rows[..5]);
    assert_eq!((calls, again), (0, rep));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_pair_outside_the_tables_gets_a_coarse_table_on_the_fly() {
    let dir = temp_dir("fly");
    let key = PairKey::new(0.75, 0.75, 1.0);
    let truth = [3.5, 5.0, 6.5];
    let rows: Vec<Measurement> = truth
        .iter()
        .enumerate()
        .map(|(i, &e)| row(i + 1, exact(&key, e), Some(0.75)))
        .collect();
    let sim = StandIn::new(None);
    let (rep, calls) = run(&sim, &dir, &rows);
    for (r, &e) in rep.rows.iter().zip(&truth) {
        assert_eq!(r.result, ResultKind::Value, "{r:?}");
        assert!((r.eps_ad_uj_m2.unwrap() - e).abs() < 1e-3 * e, "{e}: {r:?}");
    }
    // The coarse grid 0..8 (9 points) was simulated from the paper's start.
    // Distinct points: two threads may compute the same point at once (the
    // cache does not make them wait), so the raw count depends on scheduling.
    let mut cold: Vec<i64> = sim
        .log
        .lock()
        .unwrap()
        .iter()
        .filter(|p| p.1.is_none())
        .map(|p| (p.0 * 1e6).round() as i64)
        .collect();
    cold.sort();
    cold.dedup();
    assert_eq!(cold.len(), 9, "{cold:?}");
    assert!(calls > 9);
    let (_, again) = run(&StandIn::new(None), &dir, &rows);
    assert_eq!(again, 0, "the on-the-fly table comes back from the cache");
    std::fs::remove_dir_all(&dir).ok();
}

/// The inversion's accuracy: amplitudes the real simulator computes at known
/// ε_ad above threshold invert back within 2%. The values sit on the steep
/// part of A(ε_ad) (threshold 1.5–1.75 µJ/m² at τ = 0.65, N = 128): on the
/// saturation plateau (ε_ad ≳ 4) A grows by only ~0.5% per 0.1 µJ/m², the
/// size of the discretisation's own scatter between neighbouring
/// equilibria, so no amplitude pins ε_ad to 2% there.
#[test]
fn real_simulator_round_trip_within_two_percent() {
    use rouleau::inverse::doublet_simulator::FastDoubletSimulator;
    use rouleau::inverse::read_table_dir;
    use rouleau::model::RbcModel;
    let sim = FastDoubletSimulator::new(RbcModel::default(), 128);
    let dir = temp_dir("real");
    let cache = DiskCache::new(&dir);
    let key = PairKey::new(0.65, 0.65, 1.0);
    let tables = read_table_dir(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/models/tables")),
        AmplitudeMeasure::AmplitudeFixed,
        None,
    )
    .unwrap();
    // Closer to the threshold (2.3 µJ/m²) the inversion misses by 3%: there
    // the equilibria reached from the paper's start and by continuation
    // differ by ~1.5% in amplitude (distinct discrete minima, energies equal
    // to 1e-5), which the steep A(ε) turns into 3% in ε_ad.
    let truth = [2.8, 3.2];
    let rows: Vec<Measurement> = truth
        .iter()
        .enumerate()
        .map(|(i, &e)| {
            let p = sim
                .equilibrium(&key, e, None)
                .expect("converged equilibrium");
            row(
                i + 1,
                p.measure(AmplitudeMeasure::AmplitudeFixed),
                Some(0.65),
            )
        })
        .collect();
    let p = SimulatorProvider::new(tables, &sim, &cache, RefineSettings::default());
    let s = InvertSettings {
        solve: SolveSettings {
            flat_um: 0.1,
            tol_uj_m2: 1e-3,
        },
        ..Default::default()
    };
    let rep = invert_rows(&rows, &p, &s, &|| {});
    for (r, &e) in rep.rows.iter().zip(&truth) {
        assert_eq!(r.curve, Some(CurveSource::Simulator), "{r:?}");
        assert!(
            r.roots.iter().any(|x| (x - e).abs() < 0.02 * e),
            "{e}: {r:?}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_biased_table_only_brackets_the_simulator_widens_where_they_disagree() {
    // The table reads 15% low (an older simulator build, another N): its
    // crossings sit at too large an ε (5.5 is bracketed in [6, 8]), and the
    // simulator's own values at the bracket ends move the bracket down the grid.
    let dir = temp_dir("biased");
    let mut table = coarse_table();
    for p in &mut table.points {
        p.1 *= 0.85;
    }
    let key = table.key;
    let sim = StandIn::new(None);
    let cache = DiskCache::new(&dir);
    let p = SimulatorProvider::new(vec![table.clone()], &sim, &cache, RefineSettings::default());
    let truth = [3.2, 4.5, 5.5];
    let rows: Vec<Measurement> = truth
        .iter()
        .enumerate()
        .map(|(i, &e)| row(i + 1, exact(&key, e), None))
        .collect();
    let rep = invert_rows(&rows, &p, &settings(), &|| {});
    let biased = invert_rows(
        &rows,
        &TableProvider {
            tables: vec![table],
        },
        &settings(),
        &|| {},
    );
    for ((r, b), &e) in rep.rows.iter().zip(&biased.rows).zip(&truth) {
        assert_eq!(r.curve, Some(CurveSource::Simulator), "{r:?}");
        assert!((r.eps_ad_uj_m2.unwrap() - e).abs() < 1e-3 * e, "{e}: {r:?}");
        assert!(
            b.eps_ad_uj_m2.unwrap() > e + 0.1,
            "the biased table alone is off"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
