//! `report.html` of `rouleau run fixtures/dextran`: self-contained (no
//! external reference in the file), and in a real headless Chromium the
//! page loads without fetching anything (its Content-Security-Policy would
//! record any attempt), without a console error, with the groups table,
//! every interface in the interfaces table and a card per page in the
//! gallery; the filter in the address (`#flag=flat`) leaves exactly the
//! flat interfaces of `results.csv`; a screenshot at 1280 px is not blank.
//!
//! Without Chromium (`/usr/bin/chromium`) the browser test says SKIP and
//! passes, unless `ROULEAU_REQUIRE_CHROMIUM=1` (as CI sets it), when it fails.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";

fn say(text: &str) {
    let _ = writeln!(std::io::stderr(), "{text}");
}

/// One run for both tests: its output folder.
fn run_once() -> &'static PathBuf {
    static OUT: OnceLock<PathBuf> = OnceLock::new();
    OUT.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let out = std::env::temp_dir().join(format!("rouleau-report-{}", std::process::id()));
        let run = Command::new(env!("CARGO_BIN_EXE_rouleau"))
            .current_dir(root)
            .args(["run", "fixtures/dextran", "--quiet", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        out
    })
}

/// Interfaces and flat interfaces in `results.csv`.
fn counts(out: &Path) -> (usize, usize) {
    let mut rdr = csv::Reader::from_path(out.join("results.csv")).unwrap();
    let headers = rdr.headers().unwrap().clone();
    let col = |n: &str| headers.iter().position(|h| h == n).unwrap();
    let (interface, flat) = (col("interface"), col("flat"));
    let (mut n, mut nflat) = (0, 0);
    for r in rdr.records() {
        let r = r.unwrap();
        if !r[interface].is_empty() {
            n += 1;
            nflat += (&r[flat] == "true") as usize;
        }
    }
    (n, nflat)
}

#[test]
fn report_has_no_external_reference() {
    let out = run_once();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // The only URL allowed is the SVG namespace name (an identifier, never fetched).
    let stripped = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for bad in [
        "http:", "https:", "ftp:", "file:", "src=", "<link", "url(", "@import", "//cdn",
    ] {
        assert!(!stripped.contains(bad), "report.html contains `{bad}`");
    }
    for (at, _) in html.match_indices("href=\"") {
        let v = &html[at + 6..];
        assert!(
            v.starts_with('#') || v.starts_with("data:image/png;base64,"),
            "href to {}",
            &v[..v.len().min(60)]
        );
    }
    assert!(html.contains("Content-Security-Policy") && html.contains("default-src 'none'"));
    let (n, _) = counts(out);
    let in_table = html.matches("<tr class=\"itf").count();
    // Each interface twice: the interfaces table and its card.
    assert_eq!(in_table, 2 * n, "interface rows");
    assert_eq!(
        html.matches("<div class=\"card").count(),
        40,
        "one card per page"
    );
}

/// Run Chromium on `args`, at most two minutes (a hung browser fails the test).
fn chromium(profile: &Path, args: &[String]) -> Output {
    let (stdout, stderr) = (profile.with_extension("out"), profile.with_extension("err"));
    let mut child = Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        // Files, not pipes: a full pipe nobody reads would stall the browser.
        .stdout(Stdio::from(std::fs::File::create(&stdout).unwrap()))
        .stderr(Stdio::from(std::fs::File::create(&stderr).unwrap()))
        .spawn()
        .expect("starting chromium");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("chromium did not finish in two minutes");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Output {
        status: child.wait().unwrap(),
        stdout: std::fs::read(&stdout).unwrap(),
        stderr: std::fs::read(&stderr).unwrap(),
    }
}

fn attr(dom: &str, tag: &str, name: &str) -> Option<String> {
    let start = dom.find(&format!("<{tag}"))?;
    let end = start + dom[start..].find('>')?;
    let head = &dom[start..end];
    let at = head.find(&format!(" {name}=\""))? + name.len() + 3;
    Some(head[at..at + head[at..].find('"')?].to_string())
}

#[test]
fn report_in_headless_chromium() {
    let required = std::env::var("ROULEAU_REQUIRE_CHROMIUM").is_ok_and(|v| v == "1");
    if !Path::new(CHROMIUM).is_file() {
        assert!(
            !required,
            "ROULEAU_REQUIRE_CHROMIUM=1 but {CHROMIUM} is not installed (apt-get install chromium)"
        );
        say(&format!(
            "SKIP report_in_headless_chromium: {CHROMIUM} not installed (apt-get install \
             chromium; set ROULEAU_REQUIRE_CHROMIUM=1 to make this a failure)"
        ));
        return;
    }
    let out = run_once();
    let report = out.join("report.html");
    let url = format!("file://{}", report.display());
    let profile = out.join("chromium-profile");
    let (n, nflat) = counts(out);
    assert!(
        nflat > 0 && nflat < n,
        "the fixture has flat and curved contacts"
    );

    let dump = chromium(&profile, &["--dump-dom".into(), format!("{url}#flag=flat")]);
    let dom = String::from_utf8_lossy(&dump.stdout);
    let log = String::from_utf8_lossy(&dump.stderr);
    assert!(dump.status.success(), "chromium failed: {log}");
    assert_eq!(
        attr(&dom, "body", "data-js").as_deref(),
        Some("ready"),
        "script did not finish: {log}"
    );
    assert_eq!(
        attr(&dom, "html", "data-csp-violations"),
        None,
        "a fetch was attempted: {log}"
    );
    for line in log.lines().filter(|l| l.contains("CONSOLE")) {
        assert!(
            !line.contains("Uncaught") && !line.contains("Error"),
            "console: {line}"
        );
    }
    for id in [
        "id=\"groups\"",
        "id=\"interfaces\"",
        "id=\"gallery\"",
        "id=\"provenance\"",
    ] {
        assert!(dom.contains(id), "no {id} in the DOM");
    }
    assert_eq!(
        attr(&dom, "body", "data-shown-rows").and_then(|v| v.parse().ok()),
        Some(nflat),
        "#flag=flat shows the flat interfaces only"
    );

    let shot = out.join("report.png");
    let grab = chromium(
        &profile,
        &[
            "--hide-scrollbars".into(),
            "--window-size=1280,2000".into(),
            format!("--screenshot={}", shot.display()),
            url,
        ],
    );
    assert!(
        grab.status.success(),
        "{}",
        String::from_utf8_lossy(&grab.stderr)
    );
    let img = image::open(&shot).unwrap().to_luma8();
    assert_eq!(img.width(), 1280);
    let px: Vec<f64> = img.pixels().map(|p| p.0[0] as f64).collect();
    let mean = px.iter().sum::<f64>() / px.len() as f64;
    let sd = (px.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / px.len() as f64).sqrt();
    let dark = px.iter().filter(|&&v| v < 128.0).count() as f64 / px.len() as f64;
    // A blank page is one grey; the report has text, tables and plots on a light page.
    assert!(
        sd > 10.0 && dark > 0.005 && mean > 150.0,
        "blank? mean {mean:.1}, sd {sd:.1}, dark {dark:.4}"
    );
    std::fs::remove_dir_all(&profile).ok();
}
