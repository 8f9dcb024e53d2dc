//! `rescue-sim demo`: a thin wrapper over [`rescue_sim::app::demo::paper_demo`].
use std::path::Path;

use rescue_sim::app::demo::{paper_demo as run, DemoOptions};

/// Writes the paper demo into `out` and prints where its summary is.
pub fn paper_demo(
    out: &Path,
    seed: Option<u64>,
    time_limit: Option<f64>,
    quick: bool,
) -> anyhow::Result<()> {
    let s = run(
        out,
        &DemoOptions {
            seed,
            time_limit,
            quick,
            ..Default::default()
        },
    )?;
    for f in &s.files {
        println!("{:<26} {}", f.name, f.what);
    }
    println!("summary: {}", out.join("summary.md").display());
    Ok(())
}
