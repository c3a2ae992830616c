//! Acceptance table of the image side on rendered folders: for each folder
//! given (made by `rouleau render --set` or `--design-set`), interfaces
//! found and false, amplitude errors, flat calls of curved contacts, and
//! per-cell τ errors with the coverage of the stated `tau_err`; for a
//! design set a second line, `… ε>0`, scores its adhering doublets alone.
//!
//! `cargo run --release --example evaluate_image -- DIR [DIR ...]`

use rouleau::workflow::evaluate::{evaluate_dir, table_line, TABLE_HEADER};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let dirs: Vec<String> = std::env::args().skip(1).collect();
    if dirs.is_empty() {
        anyhow::bail!("usage: evaluate_image DIR [DIR ...]");
    }
    println!("{TABLE_HEADER}");
    for d in &dirs {
        let s = evaluate_dir(Path::new(d))?;
        let name = Path::new(d)
            .file_name()
            .map_or(d.clone(), |n| n.to_string_lossy().to_string());
        println!("{}", table_line(&name, &s.all));
        if let Some(a) = &s.adhering {
            println!("{}", table_line(&format!("{name} ε>0"), a));
        }
    }
    Ok(())
}
