//! `rescue-sim bench`.
use std::process::ExitCode;

/// Benchmark options.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {}

pub fn bench(_a: BenchArgs) -> anyhow::Result<ExitCode> {
    Ok(ExitCode::SUCCESS)
}
