//! `rescue-sim bench`: planner and simulation benchmarks, printed as markdown tables.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use rayon::prelude::*;

use rescue_sim::map::generate::rooms_and_doors;
use rescue_sim::map::{load_map, InflatedMap, LoadOptions, OccupancyGrid};
use rescue_sim::mdp::{ActionSet, GridMdp, Model, SolverOptions, ValueIteration};
use rescue_sim::scenario::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::scenario::defaults::{INFLATION_MARGIN, ROBOT_RADIUS};
use rescue_sim::scenario::{default_crash_cost, NoiseConfig, Plans, Scenario};
use rescue_sim::sim::{Mission, MissionOptions};
use rescue_sim::viz::NoopRecorder;

use super::alloc;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Suite {
    /// Value iteration on generated floors and the shared MovingAI maps.
    Planner,
    /// Real-time factor of the paper mission and of 16 robots on a shared map.
    Sim,
    /// Contacts as actuation noise grows.
    Noise,
    /// Everything.
    All,
}

/// Benchmark options.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Which suite.
    #[arg(value_enum, default_value = "all")]
    pub suite: Suite,
    /// Fewer sizes and seeds (a quick look, not for BENCHMARKS.md).
    #[arg(long)]
    pub quick: bool,
    /// Folder of the shared maps (default: $RESCUE_SIM_MAPS or tests/data/maps, the vendored copy).
    #[arg(long)]
    pub maps: Option<PathBuf>,
}

fn shared_maps(a: &BenchArgs) -> Option<PathBuf> {
    let d = a
        .maps
        .clone()
        .or_else(|| std::env::var_os("RESCUE_SIM_MAPS").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("tests/data/maps"));
    d.is_dir().then_some(d)
}

pub fn bench(a: BenchArgs) -> anyhow::Result<ExitCode> {
    println!(
        "rescue-sim bench ({} threads)\n",
        rayon::current_num_threads()
    );
    if matches!(a.suite, Suite::Planner | Suite::All) {
        planner(&a)?;
    }
    if matches!(a.suite, Suite::Sim | Suite::All) {
        sim(&a)?;
    }
    if matches!(a.suite, Suite::Noise | Suite::All) {
        noise(&a)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn solve_row(
    name: &str,
    grid: &OccupancyGrid,
    model: &str,
    opts: SolverOptions,
) -> anyhow::Result<()> {
    let inflated = InflatedMap::new(grid, ROBOT_RADIUS, INFLATION_MARGIN, false);
    let blocked: Vec<bool> = inflated.admissible.iter().map(|a| !a).collect();
    // The goal: the admissible cell nearest the middle of the map.
    let (w, h) = (grid.width(), grid.height());
    let goal = (0..grid.len())
        .filter(|&i| inflated.admissible[i])
        .min_by_key(|&i| {
            let (c, r) = ((i % w) as i64, (i / w) as i64);
            (c - w as i64 / 2).pow(2) + (r - h as i64 / 2).pow(2)
        })
        .context("no admissible cell")?;
    let (m, gamma) = match model {
        "paper" => (
            Model::Paper {
                goal_reward: 10_000.0,
            },
            0.9,
        ),
        _ => (
            Model::Shortest {
                crash_cost: default_crash_cost(grid),
                slip_crash: false,
            },
            1.0,
        ),
    };
    let base = alloc::reset_peak();
    let mdp = GridMdp::new(
        w,
        h,
        grid.resolution(),
        blocked,
        (goal % w, goal / w),
        ActionSet::Four,
        0.1,
        m,
        gamma,
    )?;
    let t = Instant::now();
    let sol = ValueIteration::new(opts).solve(&mdp, |_, _| {})?;
    let secs = t.elapsed().as_secs_f64();
    let policy = rescue_sim::mdp::Policy::greedy(&mdp, &sol);
    let peak = alloc::peak().saturating_sub(base);
    let n = grid.len();
    let ns = secs * 1e9 / (sol.sweeps as f64 * n as f64 * 4.0);
    println!(
        "| {name} | {n} | {model} | {:?} | {} | {secs:.3} | {ns:.2} | {:.1} |",
        opts.sweep,
        sol.sweeps,
        peak as f64 / n as f64
    );
    drop(policy);
    Ok(())
}

fn planner(a: &BenchArgs) -> anyhow::Result<()> {
    println!("## Planner: value iteration, 4 actions, slip 0.1\n");
    println!(
        "Peak heap is everything allocated for the solve (problem, values, policy), per state.\n"
    );
    println!("| map | states | model | sweep | sweeps | seconds | ns / state-action | peak bytes / state |");
    println!("|---|---|---|---|---|---|---|---|");
    let sizes: &[usize] = if a.quick {
        &[64, 256]
    } else {
        &[64, 256, 1024]
    };
    for &n in sizes {
        let grid = rooms_and_doors(n, n, 15, 4, 1.0, 7);
        let name = format!("rooms-and-doors {n}x{n}");
        solve_row(&name, &grid, "paper", SolverOptions::paper())?;
        solve_row(&name, &grid, "shortest", SolverOptions::shortest())?;
    }
    if let Some(dir) = shared_maps(a) {
        let mut maps: Vec<PathBuf> = std::fs::read_dir(dir.join("movingai"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "map"))
            .collect();
        maps.sort();
        for p in maps {
            // MovingAI maps at 0.25 m per cell, so that their passages admit a 0.8 m robot.
            let grid = load_map(
                &p,
                &LoadOptions {
                    resolution: 0.25,
                    origin: [0.0, 0.0],
                    ..Default::default()
                },
            )?;
            let name = p
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            if InflatedMap::new(&grid, ROBOT_RADIUS, INFLATION_MARGIN, false).admissible_count()
                == 0
            {
                continue;
            }
            solve_row(&name, &grid, "paper", SolverOptions::paper())?;
            solve_row(&name, &grid, "shortest", SolverOptions::shortest())?;
        }
    } else {
        println!("\n(shared maps not found: MovingAI rows skipped)");
    }
    println!();
    Ok(())
}

fn rtf_row(name: &str, scn: &Scenario, seeds: u64) -> anyhow::Result<()> {
    let t = Instant::now();
    let plans = Plans::solve(scn)?;
    let plan_s = t.elapsed().as_secs_f64();
    let mut rtf = Vec::new();
    let mut ok = 0;
    for seed in 1..=seeds {
        let r = Mission::new(
            scn,
            &plans,
            MissionOptions {
                seed: Some(seed),
                ..Default::default()
            },
        )
        .run(&mut NoopRecorder);
        rtf.push(r.sim_time_s / r.wall_time_s);
        ok += r.success as usize;
    }
    rtf.sort_by(f64::total_cmp);
    println!(
        "| {name} | {} | {} | {plan_s:.2} | {:.0} | {:.0} | {ok}/{seeds} |",
        scn.robots.len(),
        scn.grid.len(),
        rtf[rtf.len() / 2],
        rtf[0]
    );
    Ok(())
}

/// Wall time of the paper mission headless and recorded to an .rrd, and the file's size.
fn recording(seeds: u64) -> anyhow::Result<()> {
    use rescue_sim::viz::rerun_recorder::RerunRecorder;
    let scn = Scenario::paper()?;
    let plans = Plans::solve(&scn)?;
    let dir = std::env::temp_dir().join(format!("rescue-sim-bench-rrd-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (mut headless, mut recorded, mut size) = (Vec::new(), Vec::new(), 0u64);
    for seed in 1..=seeds {
        let opts = MissionOptions {
            seed: Some(seed),
            ..Default::default()
        };
        let t = Instant::now();
        Mission::new(&scn, &plans, opts.clone()).run(&mut NoopRecorder);
        headless.push(t.elapsed().as_secs_f64());
        let path = dir.join(format!("paper-{seed}.rrd"));
        let t = Instant::now();
        {
            let rec = rerun::RecordingStreamBuilder::new("rescue-sim").save(&path)?;
            let mut r = RerunRecorder::new(rec);
            Mission::new(&scn, &plans, opts).run(&mut r);
            if let Some(e) = r.take_error() {
                anyhow::bail!("recording failed: {e}");
            }
            r.stream().flush_blocking()?;
        }
        recorded.push(t.elapsed().as_secs_f64());
        size = std::fs::metadata(&path)?.len();
    }
    let _ = std::fs::remove_dir_all(&dir);
    headless.sort_by(f64::total_cmp);
    recorded.sort_by(f64::total_cmp);
    let (h, r) = (headless[headless.len() / 2], recorded[recorded.len() / 2]);
    println!(
        "## Recording overhead: the paper mission, median of {seeds} seeds
"
    );
    println!("| headless s | recorded to .rrd s | ratio | .rrd size |");
    println!("|---|---|---|---|");
    println!(
        "| {h:.4} | {r:.4} | {:.2}x | {:.0} KB |\n",
        r / h,
        size as f64 / 1024.0
    );
    Ok(())
}

fn sim(a: &BenchArgs) -> anyhow::Result<()> {
    recording(if a.quick { 3 } else { 10 })?;
    println!("## Simulation: real-time factor, headless, one thread per mission\n");
    println!("| scenario | robots | cells | planning s | real-time factor (median) | (worst) | successes |");
    println!("|---|---|---|---|---|---|---|");
    let seeds = if a.quick { 5 } else { 20 };
    rtf_row("paper", &Scenario::paper()?, seeds)?;
    if let Some(dir) = shared_maps(a) {
        let map = dir.join("movingai/den520d.map");
        let toml = auto_scenario_toml(
            &map,
            &std::fs::canonicalize(&map)?.display().to_string(),
            &AutoLayout {
                robots: 16,
                ..Default::default()
            },
        )?;
        let tmp =
            std::env::temp_dir().join(format!("rescue-sim-bench-{}.toml", std::process::id()));
        std::fs::write(&tmp, toml)?;
        let scn = Scenario::load(&tmp);
        let _ = std::fs::remove_file(&tmp);
        rtf_row("den520d, 16 robots (auto layout)", &scn?, seeds.min(5))?;
    }
    println!();
    Ok(())
}

fn noise(a: &BenchArgs) -> anyhow::Result<()> {
    let scn = Scenario::paper()?;
    let plans = Plans::solve(&scn)?;
    let seeds: u64 = if a.quick { 20 } else { 100 };
    let row = |label: String, noise: NoiseConfig| {
        let reports: Vec<_> = (1..=seeds)
            .into_par_iter()
            .map(|s| {
                Mission::new(
                    &scn,
                    &plans,
                    MissionOptions {
                        seed: Some(s),
                        noise: Some(noise),
                        ..Default::default()
                    },
                )
                .run(&mut NoopRecorder)
            })
            .collect();
        let ok = reports.iter().filter(|r| r.success).count();
        let walls: u32 = reports.iter().map(|r| r.wall_contacts()).sum();
        let with_walls = reports.iter().filter(|r| r.wall_contacts() > 0).count();
        let robots: u32 = reports.iter().map(|r| r.robot_contacts).sum();
        let clear = reports
            .iter()
            .flat_map(|r| r.robots.iter().map(|x| x.min_wall_clearance_m))
            .fold(f64::INFINITY, f64::min);
        println!("| {label} | {ok}/{seeds} | {walls} | {with_walls} | {robots} | {clear:.2} |");
    };
    println!("## Noise robustness: the paper mission, {seeds} seeds per row\n");
    println!("| noise | successes | wall contacts | runs with a wall contact | robot contacts | smallest wall clearance m |");
    println!("|---|---|---|---|---|---|");
    for (ss, hs) in [
        (0.0, 0.0),
        (0.1, 8.0),
        (0.2, 8.0),
        (0.4, 8.0),
        (0.1, 15.0),
        (0.1, 25.0),
        (0.1, 40.0),
        (0.4, 40.0),
        (0.1, 60.0),
        (0.1, 90.0),
        (0.4, 60.0),
        (0.8, 90.0),
    ] {
        row(
            format!("gaussian speed_sigma {ss}, heading_sigma {hs} deg"),
            NoiseConfig::Gaussian {
                speed_sigma: ss,
                heading_sigma_deg: hs,
            },
        );
    }
    for p in [0.02, 0.05, 0.1, 0.2] {
        row(format!("slip p {p}"), NoiseConfig::Slip { p });
    }
    println!();
    Ok(())
}
