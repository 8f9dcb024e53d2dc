//! Writes the paper demo: `cargo run --release --example paper_demo -- --out DIR [--seed N]
//! [--time-limit S] [--quick]`. See `rescue_sim::app::demo::paper_demo`.
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use rescue_sim::app::demo::{paper_demo, DemoOptions};

/// The paper's two-robot rescue: a Rerun recording, Figs. 4-10 from our run, the epsilon study
/// and the model comparison.
#[derive(Debug, Parser)]
struct Args {
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the recorded mission.
    #[arg(long)]
    seed: Option<u64>,
    /// Simulated seconds before the mission stops (smoke tests).
    #[arg(long)]
    time_limit: Option<f64>,
    /// Skip the epsilon study and the model comparison.
    #[arg(long)]
    quick: bool,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let opts = DemoOptions {
        seed: a.seed,
        time_limit: a.time_limit,
        quick: a.quick,
        ..Default::default()
    };
    match paper_demo(&a.out, &opts) {
        Ok(s) => {
            for f in &s.files {
                println!("{:<26} {}", f.name, f.what);
            }
            println!("summary: {}", a.out.join("summary.md").display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("paper_demo: {e}");
            ExitCode::FAILURE
        }
    }
}
