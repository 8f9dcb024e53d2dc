//! Runs and records a multi-robot scenario: `cargo run --release --example showcase -- --out DIR
//! [--map FILE --resolution R --robots N --exits K]`. Without `--map` it runs `maps/office.toml`
//! (four robots, four victims, two exits); with `--map` it lays a scenario out on the map, writes
//! it as `DIR/scenario.toml` (edit it and rerun with `rescue-sim run DIR/scenario.toml`) and runs it.
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use rescue_sim::app::demo::{showcase, ShowcaseOptions};
use rescue_sim::generate::auto::AutoLayout;
use rescue_sim::sim::TableStyle;

/// Records a multi-robot rescue to DIR/<name>.rrd and DIR/<name>_trajectories.png.
#[derive(Debug, Parser)]
struct Args {
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// A scenario file to run instead of maps/office.toml.
    #[arg(long, conflicts_with = "map")]
    scenario: Option<PathBuf>,
    /// Lay a scenario out automatically on this map (ROS .yaml, MovingAI .map, .txt).
    #[arg(long)]
    map: Option<PathBuf>,
    /// With --map: metres per cell for formats that carry none.
    #[arg(long, default_value_t = 1.0)]
    resolution: f64,
    /// With --map: number of robots.
    #[arg(long, default_value_t = 4)]
    robots: usize,
    /// With --map: number of victims, assigned to the robots by the optimal rule (default: one
    /// per robot, each robot given its own).
    #[arg(long)]
    victims: Option<usize>,
    /// With --map: number of exits (1 or 2).
    #[arg(long, default_value_t = 1)]
    exits: usize,
    /// Seed of the mission.
    #[arg(long)]
    seed: Option<u64>,
    /// Simulated seconds before the mission stops.
    #[arg(long)]
    time_limit: Option<f64>,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let opts = ShowcaseOptions {
        scenario: a.scenario,
        map: a.map,
        layout: AutoLayout {
            robots: a.robots,
            victims: a.victims,
            exits: a.exits,
            resolution: a.resolution,
            ..Default::default()
        },
        seed: a.seed,
        time_limit: a.time_limit,
    };
    let s = match showcase(&a.out, &opts) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("showcase: {e}");
            return ExitCode::FAILURE;
        }
    };
    for e in &s.events {
        println!("{e}");
    }
    print!("{}", s.report.summary(TableStyle::Aligned));
    for f in &s.files {
        println!("{}: {}", a.out.join(&f.name).display(), f.what);
    }
    println!("scenario: {}", s.scenario.display());
    if s.report.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
