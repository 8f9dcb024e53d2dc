//! Command-line arguments and the commands they run.

pub mod alloc;
mod bench;
mod bench_coord;
mod bench_explore;
mod bench_sensing;
mod commands;
mod demo;
mod generate;
mod input;
mod interrupt;
mod study;
mod viewer;
mod web;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use rescue_sim::scenario::defaults::{INFLATION_MARGIN, ROBOT_RADIUS};

pub use viewer::ViewerArgs;
pub use web::{LiveArgs, WebArgs};

/// Plan (grid MDPs, value iteration) and simulate (Rapier) autonomous rescue robots.
///
/// With no command, runs the paper's two-robot rescue from the embedded scenario and prints a
/// summary.
#[derive(Debug, Parser)]
#[command(name = "rescue-sim", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one mission and print its report.
    Run(RunArgs),
    /// Run many seeds of a mission in parallel and summarise them.
    Batch(BatchArgs),
    /// Validate a scenario, print a short summary and say what `run` does at time 0 (exit 1
    /// when it would fail there: no joint plan).
    Check(CheckArgs),
    /// Solve the MDP of goals and report the policy's quality.
    Plan(PlanArgs),
    /// Occupancy-map tools.
    Map {
        #[command(subcommand)]
        command: MapCommand,
    },
    /// Benchmarks of the planner and the simulation (markdown tables).
    Bench(bench::BenchArgs),
    /// Write the paper demo: a recording and the paper's figures from our own run.
    Demo(DemoArgs),
    /// Run a study: a grid or list of parameter points, seeds per point; writes per-run
    /// records, summary tables (markdown, CSV) and plots.
    Sweep(study::SweepArgs),
    /// Put records of shards (of `batch --records` or `sweep --shard`) together: summary,
    /// tables, plots; refuses duplicates, reports missing runs.
    Merge(study::MergeArgs),
    /// Open a recording (.rrd) in the Rerun viewer; with --web, a recording or a study's
    /// folder (sweep or merge --out) in the browser, served by the bundled web viewer.
    View(ViewArgs),
    /// Generate a scenario of a family (corridor, rooms, warehouse, crowd, dead-end): a map
    /// and a scenario file to run, check or edit.
    Generate(generate::GenerateArgs),
}

#[derive(Debug, Subcommand)]
pub enum MapCommand {
    /// Size, resolution and cell counts of a map file (.txt, .map, .yaml).
    Info(MapInfoArgs),
}

#[derive(Debug, Args)]
pub struct MapInfoArgs {
    /// The map file.
    pub file: PathBuf,
    /// Metres per cell, for formats that carry none (.txt, .map).
    #[arg(long, default_value_t = 1.0)]
    pub resolution: f64,
    /// Also count the admissible cells for a robot of this radius (metres).
    #[arg(long, value_name = "RADIUS")]
    pub inflate: Option<f64>,
    /// Safety margin added to the radius when inflating, metres.
    #[arg(long, default_value_t = INFLATION_MARGIN)]
    pub margin: f64,
    /// Treat unknown cells as free when inflating (default: blocked).
    #[arg(long)]
    pub unknown_free: bool,
    /// Print JSON (keys width, height, resolution, free, occupied, unknown, admissible).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

/// The cell budget of map loading.
#[derive(Debug, Clone, Copy, Default, Args)]
pub struct BudgetArgs {
    /// Refuse maps of more cells than this (default 67108864 = 64 Mi; overrides the scenario's
    /// map.max_cells).
    #[arg(long, value_name = "CELLS", value_parser = clap::value_parser!(u64).range(1..))]
    pub max_cells: Option<u64>,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scenario file (TOML); the embedded paper scenario when omitted.
    pub scenario: Option<PathBuf>,
    /// Load the plans from this file (`plan --save-plans`) instead of solving them, as `run
    /// --plans` does (refused when solved for another scenario).
    #[arg(long, value_name = "FILE")]
    pub plans: Option<PathBuf>,
    #[command(flatten)]
    pub set: input::SetArgs,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NoiseArg {
    /// Speed times (1 + N(0, speed_sigma)), heading plus N(0, heading_sigma_deg), each tick.
    Gaussian,
    /// At each decision the command turns 90 degrees with probability p each side.
    Slip,
    /// No actuation noise.
    None,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML); the embedded paper scenario when omitted.
    pub scenario: Option<PathBuf>,
    /// Seed of the noise (overrides sim.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Actuation noise model (overrides sim.noise; its parameters come from the scenario).
    #[arg(long, value_enum)]
    pub noise: Option<NoiseArg>,
    /// Simulated seconds before the mission fails (overrides sim.time_limit).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON report to this file.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Print the event log (pick-ups, yields, contacts, exits) as the mission runs.
    #[arg(long)]
    pub events: bool,
    /// Pace the mission: simulated seconds per wall-clock second, in [0.001, 1e6] (default:
    /// as fast as it goes; 1 with --spawn, --connect or --web, so a live viewer shows it in
    /// real time).
    #[arg(long, value_name = "FACTOR")]
    pub speed: Option<f64>,
    /// Load the plans from this file (`plan --save-plans`) instead of solving them.
    #[arg(long, value_name = "FILE")]
    pub plans: Option<PathBuf>,
    #[command(flatten)]
    pub set: input::SetArgs,
    #[command(flatten)]
    pub viewer: ViewerArgs,
    /// `--web`: streams live to the web viewer (with --save too), keeps serving after the
    /// mission until Ctrl-C, then exits with the mission's code.
    #[command(flatten)]
    pub web: WebArgs,
    #[command(flatten)]
    pub live: LiveArgs,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

#[derive(Debug, Args)]
pub struct ViewArgs {
    /// A recording (.rrd), or with --web a study's folder (sweep or merge --out).
    pub path: PathBuf,
    #[command(flatten)]
    pub web: WebArgs,
}

#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Scenario file (TOML); the embedded paper scenario when omitted.
    pub scenario: Option<PathBuf>,
    /// Number of seeds to run (at least 1).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: u64,
    /// First seed (seeds are first, first+1, ..., all at most 18446744073709551615).
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// Parallel jobs, planning included (default: one per core).
    #[arg(long, value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// Actuation noise model (overrides sim.noise).
    #[arg(long, value_enum)]
    pub noise: Option<NoiseArg>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write one record per mission to this file as it finishes (see --format).
    #[arg(long, value_name = "FILE")]
    pub records: Option<PathBuf>,
    /// Continue the --records file: skip the (point, seed) runs it holds, cut a partial last
    /// line, append the rest; refused (exit 2) when its header is not the one this batch
    /// would write.
    #[arg(long, requires = "records")]
    pub resume: bool,
    #[command(flatten)]
    pub runs: study::RunsArgs,
    #[command(flatten)]
    pub set: input::SetArgs,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// The paper's shaped payoff.
    Paper,
    /// Stochastic shortest path.
    Shortest,
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Scenario file (TOML); the embedded paper scenario when neither it nor --map is given.
    #[arg(conflicts_with = "map")]
    pub scenario: Option<PathBuf>,
    /// Plan on a bare map file instead of a scenario (needs --goal-at).
    #[arg(long, requires = "goal_at")]
    pub map: Option<PathBuf>,
    /// With --map: metres per cell for .txt and .map files.
    #[arg(long, default_value_t = 1.0, requires = "map")]
    pub resolution: f64,
    /// With --map: robot radius for inflation, metres.
    #[arg(long, default_value_t = ROBOT_RADIUS, requires = "map")]
    pub radius: f64,
    /// With --map: the goal, world metres "X,Y".
    #[arg(long, value_name = "X,Y", value_parser = parse_point, requires = "map")]
    pub goal_at: Option<[f64; 2]>,
    /// Extra start points to report, world metres "X,Y" (repeatable).
    #[arg(long = "from", value_name = "X,Y", value_parser = parse_point)]
    pub from: Vec<[f64; 2]>,
    /// Only this goal (a victim or exit name); all goals when omitted.
    #[arg(long)]
    pub goal: Option<String>,
    /// Payoff model (overrides planner.model).
    #[arg(long, value_enum)]
    pub model: Option<ModelArg>,
    /// 4 or 8 actions (overrides planner.actions).
    #[arg(long, value_parser = clap::value_parser!(u32).range(4..=8))]
    pub actions: Option<u32>,
    /// Slip probability each side, in [0, 0.5] (overrides planner.slip).
    #[arg(long)]
    pub slip: Option<f64>,
    /// Stopping threshold (overrides planner.epsilon).
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// Discount (overrides planner.gamma).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Shortest model: cost of a crash into a blocked cell (overrides planner.crash_cost).
    #[arg(long)]
    pub crash_cost: Option<f64>,
    /// Plan on the raw map instead of the inflated one (starts and goals are then checked
    /// against the raw map).
    #[arg(long)]
    pub no_inflate: bool,
    /// Print JSON (one object per goal, in a list).
    #[arg(long)]
    pub json: bool,
    /// Write value-function heatmaps with policy arrows into this folder.
    #[arg(long, value_name = "DIR")]
    pub png: Option<PathBuf>,
    /// Save the plans of every goal to this file (for `run`, `batch` and `sweep --plans`).
    #[arg(long, value_name = "FILE", conflicts_with = "goal")]
    pub save_plans: Option<PathBuf>,
    #[command(flatten)]
    pub set: input::SetArgs,
    #[command(flatten)]
    pub viewer: ViewerArgs,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "demo")]
    pub out: PathBuf,
    /// Seed of the mission.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Stop the mission after this many simulated seconds (smoke tests).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Skip the epsilon study and model comparison (faster).
    #[arg(long)]
    pub quick: bool,
    /// Then serve OUT/paper.rrd in the web viewer until Ctrl-C.
    #[command(flatten)]
    pub web: WebArgs,
}

pub(crate) fn parse_jobs(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=1024).contains(&n) => Ok(n),
        _ => Err(format!(
            "expected a number of threads in 1..=1024, got '{s}'"
        )),
    }
}

fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(format!("expected X,Y in metres, got '{s}'"));
    }
    let x: f64 = parts[0]
        .parse()
        .map_err(|_| format!("'{}' is not a number", parts[0]))?;
    let y: f64 = parts[1]
        .parse()
        .map_err(|_| format!("'{}' is not a number", parts[1]))?;
    if !(x.is_finite() && y.is_finite()) {
        return Err(format!("'{s}' is not a finite point"));
    }
    Ok([x, y])
}

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        None => commands::run(RunArgs {
            scenario: None,
            seed: None,
            noise: None,
            time_limit: None,
            json: false,
            report: None,
            events: false,
            speed: None,
            plans: None,
            set: input::SetArgs::default(),
            viewer: ViewerArgs::default(),
            web: WebArgs::default(),
            live: LiveArgs::default(),
            budget: BudgetArgs::default(),
        }),
        Some(Command::Run(a)) => commands::run(a),
        Some(Command::Batch(a)) => study::batch(a),
        Some(Command::Sweep(a)) => study::sweep(a),
        Some(Command::Merge(a)) => study::merge(a),
        Some(Command::Check(a)) => commands::check(a),
        Some(Command::Plan(a)) => commands::plan(a),
        Some(Command::Map {
            command: MapCommand::Info(a),
        }) => commands::map_info(a),
        Some(Command::Bench(a)) => {
            // Peak-memory figures need the counting allocator; no other command pays for it.
            alloc::enable();
            bench::bench(a)
        }
        Some(Command::Demo(a)) => commands::demo(a),
        Some(Command::Generate(a)) => generate::generate(a),
        Some(Command::View(a)) => commands::view(a),
    }
}
