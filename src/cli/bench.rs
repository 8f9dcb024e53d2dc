//! `rescue-sim bench`: planner and simulation benchmarks, printed as markdown tables.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use rayon::prelude::*;

use rescue_sim::generate::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::generate::floors::rooms_and_doors;
use rescue_sim::map::{load_map, InflatedMap, LoadOptions, OccupancyGrid};
use rescue_sim::mdp::{ActionSet, GridMdp, Model, SolverOptions, ValueIteration};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::defaults::{INFLATION_MARGIN, ROBOT_RADIUS};
use rescue_sim::scenario::{default_crash_cost, Scenario};
use rescue_sim::sim::{Mission, MissionOptions};
use rescue_sim::viz::NoopRecorder;

use super::alloc;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Suite {
    /// Value iteration on generated floors and the shared MovingAI maps.
    Planner,
    /// Real-time factor of the paper mission and of 16 robots on a shared map.
    Sim,
    /// Contacts as actuation noise grows, with the collision monitor on and off.
    Noise,
    /// Missions per second of the paper scenario, one thread against all cores.
    Throughput,
    /// Planned coordination on generated families and on den520d with 16 to 256 robots (and
    /// `coord-graphs`, `coord-shortcuts`).
    Coord,
    /// The coordination graphs (`sim.coord_graph`: cell centres, lanes) side by side on the
    /// corridor and rooms families.
    CoordGraphs,
    /// Straight drives past stops (`sim.shortcuts`) off and on, side by side on the crowd,
    /// rooms and warehouse families.
    CoordShortcuts,
    /// Re-solving every goal after a collapse or a clear (`Scenario::set_cells` + `Plans::resolve`).
    Replan,
    /// The lidar's rays, the belief map's update, missions with lidars on and off.
    Sensing,
    /// Rescue in an unknown building: the known-map oracle, nearest and coordinated frontier
    /// exploration side by side on generated families and real maps.
    Explore,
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
    if matches!(a.suite, Suite::Replan | Suite::All) {
        replan(a.quick)?;
    }
    if matches!(a.suite, Suite::Sim | Suite::All) {
        sim(&a)?;
    }
    if matches!(a.suite, Suite::Noise | Suite::All) {
        noise(&a)?;
    }
    if matches!(a.suite, Suite::Throughput | Suite::All) {
        // Without the counting allocator, whose shared counters make threads contend (as
        // `batch` and `sweep` run: they never count).
        alloc::disable();
        throughput(if a.quick { 40 } else { 400 })?;
        alloc::enable();
    }
    if matches!(a.suite, Suite::Sensing | Suite::All) {
        super::bench_sensing::sensing(a.quick, den520d(&a, 16)?)?;
    }
    if matches!(a.suite, Suite::Explore | Suite::All) {
        super::bench_explore::explore(a.quick, shared_maps(&a).as_deref())?;
    }
    if matches!(a.suite, Suite::Coord | Suite::All) {
        let den = shared_maps(&a).map(|d| d.join("movingai/den520d.map"));
        super::bench_coord::coord(a.quick, den.as_deref())?;
    }
    if a.suite == Suite::CoordGraphs {
        super::bench_coord::graphs_side_by_side(a.quick)?;
    }
    if a.suite == Suite::CoordShortcuts {
        super::bench_coord::shortcuts_side_by_side(a.quick)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// A benchmark problem: a grid and its goal (the admissible cell nearest the middle).
struct Problem {
    name: String,
    grid: OccupancyGrid,
    blocked: Vec<bool>,
    goal: (usize, usize),
    states: usize,
}

impl Problem {
    fn new(name: &str, grid: OccupancyGrid) -> anyhow::Result<Self> {
        let inflated = InflatedMap::new(&grid, ROBOT_RADIUS, INFLATION_MARGIN, false);
        let blocked: Vec<bool> = inflated.admissible.iter().map(|a| !a).collect();
        let (w, h) = (grid.width(), grid.height());
        let goal = (0..grid.len())
            .filter(|&i| inflated.admissible[i])
            .min_by_key(|&i| {
                let (c, r) = ((i % w) as i64, (i / w) as i64);
                (c - w as i64 / 2).pow(2) + (r - h as i64 / 2).pow(2)
            })
            .context("no admissible cell")?;
        let states = inflated.admissible_count();
        Ok(Self {
            name: name.to_string(),
            grid,
            blocked,
            goal: (goal % w, goal / w),
            states,
        })
    }

    fn mdp(&self, model: &str) -> anyhow::Result<GridMdp> {
        let (m, gamma) = match model {
            "paper" => (
                Model::Paper {
                    goal_reward: 10_000.0,
                },
                0.9,
            ),
            _ => (
                Model::Shortest {
                    crash_cost: default_crash_cost(&self.grid),
                    slip_crash: false,
                },
                1.0,
            ),
        };
        Ok(GridMdp::new(
            self.grid.width(),
            self.grid.height(),
            self.grid.resolution(),
            self.blocked.clone(),
            self.goal,
            ActionSet::Four,
            0.1,
            m,
            gamma,
        )?)
    }
}

/// One planner row: the whole `plan_goal` path (problem, solve, greedy policy, shortest-path
/// distances), timed for the solve and measured for peak heap, both per admissible state.
fn solve_row(
    p: &Problem,
    model: &str,
    method: &str,
    opts: SolverOptions,
) -> anyhow::Result<Vec<f64>> {
    let base = alloc::reset_peak();
    // The problem owns its copy of the planning mask, as in `plan_goal`.
    let mdp = p.mdp(model)?;
    let t = Instant::now();
    let sol = ValueIteration::new(opts).solve(&mdp, |_, _| {})?;
    let secs = t.elapsed().as_secs_f64();
    let policy = rescue_sim::mdp::Policy::greedy(&mdp, &sol);
    let distances = rescue_sim::mdp::analysis::shortest_lengths_f32(&mdp);
    let peak = alloc::peak().saturating_sub(base);
    let n = p.states;
    let ns = secs * 1e9 / (sol.sweeps as f64 * n as f64 * 4.0);
    println!(
        "| {} | {n} | {} | {model} | {method} | {} | {secs:.3} | {ns:.2} | {:.1} |",
        p.name,
        p.grid.len(),
        sol.sweeps,
        peak as f64 / n as f64
    );
    drop((policy, distances));
    Ok(sol.values)
}

/// The two C references: the plain OpenMP loop and the same loop written for speed.
const C_REFERENCES: [(&str, &str); 2] = [
    (
        "C OpenMP Jacobi, plain (tools/jacobi_ref.c)",
        include_str!("../../tools/jacobi_ref.c"),
    ),
    (
        "C OpenMP Jacobi, written for speed (tools/jacobi_expert.c)",
        include_str!("../../tools/jacobi_expert.c"),
    ),
];

/// A C OpenMP Jacobi loop (`SOURCE`, one of [`C_REFERENCES`]), compiled now with the system
/// `cc`, on the paper model of `p`; returns its sweeps, seconds and values, or why it could not
/// run.
fn c_reference(p: &Problem, source: &str) -> anyhow::Result<(usize, f64, Vec<f64>)> {
    use std::io::Write;
    let dir = std::env::temp_dir().join(format!("rescue-sim-cref-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let src = dir.join("jacobi_ref.c");
    let exe = dir.join("jacobi_ref");
    std::fs::write(&src, source)?;
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = std::process::Command::new(&cc)
        .args(["-O3", "-march=native", "-fopenmp", "-ffp-contract=off"])
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .arg("-lm")
        .output()
        .with_context(|| format!("running {cc}"))?;
    anyhow::ensure!(
        out.status.success(),
        "{cc} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mdp = p.mdp("paper")?;
    let o = SolverOptions::paper();
    let (w, h) = (mdp.width(), mdp.height());
    let goal_reward = match mdp.model() {
        Model::Paper { goal_reward } => goal_reward,
        _ => unreachable!(),
    };
    let input = dir.join("problem.bin");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&input)?);
    for x in [w, h, p.goal.0, p.goal.1, 0, o.max_sweeps] {
        f.write_all(&(x as u64).to_le_bytes())?;
    }
    for x in [
        1.0 - 2.0 * mdp.slip(),
        mdp.slip(),
        mdp.gamma(),
        goal_reward,
        o.threshold(mdp.gamma()),
    ] {
        f.write_all(&x.to_le_bytes())?;
    }
    for x in rescue_sim::mdp::closer_payoffs_of(&mdp) {
        f.write_all(&x.to_le_bytes())?;
    }
    drop(f);
    let output = dir.join("values.bin");
    let run = std::process::Command::new(&exe)
        .env("OMP_NUM_THREADS", rayon::current_num_threads().to_string())
        .arg(&input)
        .arg(&output)
        .output()?;
    anyhow::ensure!(run.status.success(), "the C reference failed: {run:?}");
    let text = String::from_utf8_lossy(&run.stdout);
    let mut it = text.split_whitespace();
    let sweeps: usize = it.next().context("no sweeps")?.parse()?;
    let secs: f64 = it.next().context("no seconds")?.parse()?;
    let bytes = std::fs::read(&output)?;
    let values = bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    Ok((sweeps, secs, values))
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The paper model against the C reference on the same problem, in this run.
fn paper_against_c(p: &Problem) -> anyhow::Result<()> {
    let values = solve_row(
        p,
        "paper",
        "Jacobi, temporal blocking",
        SolverOptions::paper(),
    )?;
    let one = solve_row(
        p,
        "paper",
        "Jacobi, 1 sweep per pass",
        SolverOptions {
            tile_sweeps: 1,
            ..SolverOptions::paper()
        },
    )?;
    let generic = ValueIteration::new(SolverOptions {
        fast: false,
        ..SolverOptions::paper()
    })
    .solve(&p.mdp("paper")?, |_, _| {})?;
    anyhow::ensure!(
        same_bits(&values, &generic.values) && same_bits(&one, &generic.values),
        "blocked Jacobi differs from the generic backup"
    );
    let t = Instant::now();
    let mut rust = f64::INFINITY;
    let mut rust_one = f64::INFINITY;
    // Best of 3 for each, interleaved, so that a slow moment of the machine hits all alike.
    let mut c_best = [f64::INFINITY; C_REFERENCES.len()];
    let mut c_sweeps = 0;
    let mdp = p.mdp("paper")?;
    let one_sweep = SolverOptions {
        tile_sweeps: 1,
        ..SolverOptions::paper()
    };
    for _ in 0..3 {
        let s = Instant::now();
        let sol = ValueIteration::new(SolverOptions::paper()).solve(&mdp, |_, _| {})?;
        rust = rust.min(s.elapsed().as_secs_f64());
        let s = Instant::now();
        ValueIteration::new(one_sweep).solve(&mdp, |_, _| {})?;
        rust_one = rust_one.min(s.elapsed().as_secs_f64());
        for (k, (name, source)) in C_REFERENCES.iter().enumerate() {
            match c_reference(p, source) {
                Ok((sweeps, secs, cv)) => {
                    anyhow::ensure!(
                        sweeps == sol.sweeps,
                        "{name}: {sweeps} sweeps, Rust {}",
                        sol.sweeps
                    );
                    anyhow::ensure!(
                        same_bits(&cv, &sol.values),
                        "{name}: values differ from Rust's"
                    );
                    c_best[k] = c_best[k].min(secs);
                    c_sweeps = sweeps;
                }
                Err(e) => {
                    println!("\n(C reference not run: {e:#})\n");
                    return Ok(());
                }
            }
        }
    }
    let n = p.states as f64;
    for (k, (name, _)) in C_REFERENCES.iter().enumerate() {
        println!(
            "| {} | {} | {} | paper | {name} | {c_sweeps} | {:.3} | {:.2} | |",
            p.name,
            p.states,
            p.grid.len(),
            c_best[k],
            c_best[k] * 1e9 / (c_sweeps as f64 * n * 4.0)
        );
    }
    println!(
        "\nPaper model, {}: Rust {rust:.3} s (1 sweep per pass: {rust_one:.3} s), plain C {:.3} s, \
         C written for speed {:.3} s (best of 3 each, interleaved, same values bit for bit): \
         **{:.2}x** the fast C, {:.2}x the plain C; the same algorithm (1 sweep per pass) {:.2}x \
         the fast C ({:.1} s of benchmark)\n",
        p.name,
        c_best[0],
        c_best[1],
        c_best[1] / rust,
        c_best[0] / rust,
        c_best[1] / rust_one,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Writes `grid` as an ASCII map ('#' blocked, '.' free; top row first).
pub(super) fn write_ascii(grid: &OccupancyGrid, path: &std::path::Path) -> anyhow::Result<()> {
    std::fs::write(path, rescue_sim::map::formats::to_ascii(grid))?;
    Ok(())
}

/// Every goal of an automatic scenario (16 victims, 2 exits) on a generated floor, shortest
/// model: `Plans::solve` as a mission runs it.
fn many_goals(n: usize) -> anyhow::Result<()> {
    let scn = auto_floor(
        n,
        "goals",
        &AutoLayout {
            robots: 16,
            exits: 2,
            ..Default::default()
        },
    )?;
    let goals = scn.victims.len() + scn.exits.len();
    let mut times = Vec::new();
    let mut sweeps = 0;
    for _ in 0..5 {
        let t = Instant::now();
        let plans = Plans::solve(&scn)?;
        times.push(t.elapsed().as_secs_f64());
        sweeps = plans
            .victims
            .iter()
            .chain(&plans.exits)
            .map(|p| p.solution.sweeps)
            .sum();
    }
    times.sort_by(f64::total_cmp);
    println!(
        "| rooms-and-doors {n}x{n} | {goals} | {} | {} | {sweeps} | {:.3} | {:.3} |",
        scn.inflated.admissible_count(),
        format!("{:?}", scn.planner.model).to_lowercase(),
        times[times.len() / 2],
        times[0]
    );
    Ok(())
}

fn planner(a: &BenchArgs) -> anyhow::Result<()> {
    println!("## Planner: value iteration, 4 actions, slip 0.1\n");
    println!(
        "States are admissible cells. Seconds: the solve. Peak heap: the whole `plan_goal` path \
         (problem, solve, greedy policy, shortest-path distances), per state. {}\n",
        describe_cpu()
    );
    println!("| map | states | cells | model | method | sweeps | seconds | ns / state-action | peak bytes / state |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let sizes: &[usize] = if a.quick {
        &[64, 256]
    } else {
        &[64, 256, 1024]
    };
    let mut big = None;
    for &n in sizes {
        let p = Problem::new(
            &format!("rooms-and-doors {n}x{n}"),
            rooms_and_doors(n, n, 15, 4, 1.0, 7),
        )?;
        solve_row(&p, "paper", "Jacobi", SolverOptions::paper())?;
        solve_row(&p, "shortest", "Ordered", SolverOptions::shortest())?;
        big = Some(p);
    }
    if let Some(dir) = shared_maps(a) {
        let mut maps: Vec<PathBuf> = std::fs::read_dir(dir.join("movingai"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "map"))
            .collect();
        maps.sort();
        for path in maps {
            // MovingAI maps at 0.25 m per cell, so that their passages admit a 0.8 m robot.
            let grid = load_map(
                &path,
                &LoadOptions {
                    resolution: 0.25,
                    origin: [0.0, 0.0],
                    ..Default::default()
                },
            )?;
            let name = path
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            if InflatedMap::new(&grid, ROBOT_RADIUS, INFLATION_MARGIN, false).admissible_count()
                == 0
            {
                continue;
            }
            let p = Problem::new(&name, grid)?;
            solve_row(&p, "paper", "Jacobi", SolverOptions::paper())?;
            solve_row(&p, "shortest", "Ordered", SolverOptions::shortest())?;
        }
    } else {
        println!("\n(shared maps not found: MovingAI rows skipped)");
    }
    println!();
    if let Some(p) = &big {
        println!(
            "### Shortest model, {}: the ordered sweep's implementations\n",
            p.name
        );
        println!("All give the same values, bit for bit (checked here).\n");
        println!("| map | states | cells | model | method | sweeps | seconds | ns / state-action | peak bytes / state |");
        println!("|---|---|---|---|---|---|---|---|---|");
        let product = solve_row(
            p,
            "shortest",
            "Ordered, compact AVX2, 2 threads",
            SolverOptions::shortest(),
        )?;
        let one = solve_row(
            p,
            "shortest",
            "Ordered, compact AVX2, 1 thread",
            SolverOptions {
                parallel: false,
                ..SolverOptions::shortest()
            },
        )?;
        let generic = solve_row(
            p,
            "shortest",
            "Ordered, generic update, 1 thread (the old loop)",
            SolverOptions {
                parallel: false,
                fast: false,
                ..SolverOptions::shortest()
            },
        )?;
        anyhow::ensure!(
            same_bits(&product, &generic) && same_bits(&one, &generic),
            "the ordered sweeps differ"
        );
        println!();
    }
    if let Some(p) = big {
        let n = p.grid.width();
        // A second floor of the same size with larger rooms (fewer walls, more states), so
        // that a ratio is not one floor's.
        let other = Problem::new(
            &format!("rooms-and-doors {n}x{n}, 31 m rooms"),
            rooms_and_doors(n, n, 31, 4, 1.0, 11),
        )?;
        for p in [p, other] {
            println!(
                "### Paper model against C OpenMP Jacobi loops, {}\n",
                p.name
            );
            println!("| map | states | cells | model | method | sweeps | seconds | ns / state-action | peak bytes / state |");
            println!("|---|---|---|---|---|---|---|---|---|");
            paper_against_c(&p)?;
        }
    }
    println!("### Many goals: `Plans::solve` of an automatic scenario (16 victims, 2 exits)\n");
    println!(
        "| floor | goals | states | model | sweeps (all goals) | seconds (median of 5) | (best) |"
    );
    println!("|---|---|---|---|---|---|---|");
    many_goals(256)?;
    println!();
    Ok(())
}

fn describe_cpu() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        format!(
            "AVX-512F: {}.",
            if std::arch::is_x86_feature_detected!("avx512f") {
                "yes (the blocked Jacobi kernel uses it)"
            } else {
                "no (scalar kernel)"
            }
        )
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        String::new()
    }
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

/// The den520d scenario of `n` robots (auto layout, 2 exits), when the maps are there.
fn den520d(a: &BenchArgs, n: usize) -> anyhow::Result<Option<Scenario>> {
    let Some(dir) = shared_maps(a) else {
        return Ok(None);
    };
    let map = dir.join("movingai/den520d.map");
    let toml = auto_scenario_toml(
        &map,
        &std::fs::canonicalize(&map)?.display().to_string(),
        &AutoLayout {
            robots: n,
            exits: 2,
            ..Default::default()
        },
    )?;
    let tmp =
        std::env::temp_dir().join(format!("rescue-sim-bench-{}-{n}.toml", std::process::id()));
    std::fs::write(&tmp, toml)?;
    let scn = Scenario::load(&tmp);
    let _ = std::fs::remove_file(&tmp);
    Ok(Some(scn?))
}

/// Counts allocations in and out of Rapier's code (its steps, its body writes), tick by tick.
#[derive(Default)]
struct AllocProbe {
    mark: usize,
    rapier: usize,
}

impl rescue_sim::sim::Probe for AllocProbe {
    fn rapier(&mut self, starting: bool) {
        let now = alloc::calls();
        if starting {
            self.mark = now;
        } else {
            self.rapier += now - self.mark;
        }
    }
}

/// Notes whether a tick did more than steer: anything but holds, yields and resumes (a pick-up,
/// an exit, a round, a replan, a map change: work that allocates by design).
#[derive(Default)]
struct Eventful(bool);

impl rescue_sim::sim::Recorder for Eventful {
    fn event(&mut self, e: &rescue_sim::sim::Event) {
        use rescue_sim::sim::EventKind as K;
        if !matches!(
            e.kind,
            K::Hold { .. } | K::Resume { .. } | K::Yield { .. } | K::ClearWay { .. }
        ) {
            self.0 = true;
        }
    }
}

/// Allocations per control tick of this crate's code (outside Rapier's steps) in steady state
/// (after a warm-up of 100 ticks, on ticks that only steer), and Rapier's own per step.
fn allocations(a: &BenchArgs) -> anyhow::Result<()> {
    println!(
        "## Simulation: allocations per control tick (counting allocator, seed 1)
"
    );
    println!("Steady ticks only steer (holds, yields and resumes at most); the others pick up, leave, plan a round or replan, which allocate by design. The first 100 ticks are warm-up.\n");
    println!("| scenario | steady ticks | allocations of this crate, steady ticks | per steady tick | other ticks | their allocations | Rapier's allocations per tick (its steps, its body writes) |");
    println!("|---|---|---|---|---|---|---|");
    let mut rows = vec![("paper".to_string(), Scenario::paper()?)];
    if let Some(scn) = den520d(a, 64)? {
        rows.push(("den520d, 64 robots".to_string(), scn));
    }
    for (label, scn) in rows {
        let plans = Plans::solve(&scn)?;
        let mut m = Mission::new(&scn, &plans, MissionOptions::default());
        let (mut rec, mut probe) = (Eventful::default(), AllocProbe::default());
        m.start(&mut rec);
        let (mut steady, mut steady_allocs, mut other, mut other_allocs) =
            (0u64, 0usize, 0u64, 0usize);
        let mut ticks = 0u64;
        for tick in 0u64.. {
            rec.0 = false;
            let (before, rapier_before) = (alloc::calls(), probe.rapier);
            let ended = m.tick_probed(&mut rec, &mut probe).is_some();
            ticks += 1;
            let ours = alloc::calls() - before - (probe.rapier - rapier_before);
            if tick >= 100 && !ended {
                if rec.0 {
                    other += 1;
                    other_allocs += ours;
                } else {
                    steady += 1;
                    steady_allocs += ours;
                }
            }
            if ended {
                break;
            }
        }
        println!(
            "| {label} | {steady} | {steady_allocs} | {:.3} | {other} | {other_allocs} | {:.1} |",
            steady_allocs as f64 / steady.max(1) as f64,
            probe.rapier as f64 / ticks as f64
        );
    }
    println!();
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
    allocations(a)?;
    println!("## Simulation: real-time factor, headless, one thread per mission\n");
    println!("| scenario | robots | cells | planning s | real-time factor (median) | (worst) | successes |");
    println!("|---|---|---|---|---|---|---|");
    let seeds = if a.quick { 5 } else { 20 };
    rtf_row("paper", &Scenario::paper()?, seeds)?;
    for n in [16usize, 64] {
        if let Some(scn) = den520d(a, n)? {
            let label = format!("den520d, {n} robots (auto layout, 2 exits)");
            rtf_row(&label, &scn, seeds.min(if n > 16 { 2 } else { 5 }))?;
        }
    }
    println!();
    Ok(())
}

/// Missions per second of the paper scenario: one after another on one thread, then in
/// parallel on every core (as `batch` and `sweep` run them: one `Prepared` for all seeds).
fn throughput(seeds: u64) -> anyhow::Result<()> {
    use rescue_sim::sim::Prepared;
    let scn = Scenario::paper()?;
    let plans = Plans::solve(&scn)?;
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    let run = |s: u64| {
        Mission::new(
            &scn,
            &plans,
            MissionOptions {
                seed: Some(s),
                prepared: Some(prepared.clone()),
                ..Default::default()
            },
        )
        .run(&mut NoopRecorder)
        .success
    };
    let t = Instant::now();
    let ok1 = (1..=seeds).filter(|&s| run(s)).count();
    let single = seeds as f64 / t.elapsed().as_secs_f64();
    let t = Instant::now();
    let ok2 = (1..=seeds).into_par_iter().filter(|&s| run(s)).count();
    let parallel = seeds as f64 / t.elapsed().as_secs_f64();
    let cores = rayon::current_num_threads();
    println!("## Throughput: the paper mission, {seeds} seeds, headless\n");
    println!("| one thread, missions/s | {cores} threads, missions/s | single rate x {cores} | parallel / (single x cores) | successes |");
    println!("|---|---|---|---|---|");
    println!(
        "| {single:.1} | {parallel:.1} | {:.1} | {:.0} % | {ok1}/{seeds}, {ok2}/{seeds} |\n",
        single * cores as f64,
        100.0 * parallel / (single * cores as f64)
    );
    Ok(())
}

/// The noise-robustness table: the points of `studies/noise.toml` (embedded), run as `sweep`
/// runs them, printed in BENCHMARKS.md's layout.
fn noise(a: &BenchArgs) -> anyhow::Result<()> {
    use rescue_sim::study::{prepare_variants, run_missions, summary, Meta, Shard, Study};
    const STUDY: &str = include_str!("../../studies/noise.toml");
    let mut study = Study::parse(STUDY, std::path::Path::new("studies/noise.toml"))?;
    if a.quick {
        study.seeds = 20;
    }
    let meta = Meta {
        rescue_sim_records: rescue_sim::study::records::RECORDS_VERSION,
        kind: "sweep".into(),
        study: study.name.clone(),
        points: study
            .points
            .iter()
            .map(|p| rescue_sim::study::spec::params(p))
            .collect(),
        seeds: study.seeds,
        first_seed: study.first_seed,
        shard: Shard::ALL,
        plots: Vec::new(),
        fingerprint: None,
    };
    let needed = vec![true; study.points.len()];
    let points = prepare_variants(
        &study.input,
        &study.base,
        &study.points,
        &needed,
        None,
        &|scn| Ok(Plans::solve(scn)?),
    )?;
    let runs = rescue_sim::study::shard_runs(&meta, Shard::ALL);
    let records = std::sync::Mutex::new(Vec::new());
    run_missions(&points.variants, &runs, false, None, &|p, r| {
        let rec = rescue_sim::study::Record::new(p, meta.points[p].clone(), r);
        records.lock().expect("records").push(rec);
    });
    let sums = summary::summarize(&meta, &records.into_inner().expect("records"));
    let seeds = study.seeds;
    println!("## Noise robustness: the paper mission, {seeds} seeds per row, collision monitor (`sim.safety`) on and off (`studies/noise.toml`)\n");
    println!("| noise | monitor | successes | wall contacts | runs with a wall contact | robot contacts | smallest wall clearance m |");
    println!("|---|---|---|---|---|---|---|");
    for s in &sums {
        let v = |k: &str| {
            s.params
                .iter()
                .find(|p| p.key == k)
                .map_or("-".to_string(), |p| {
                    p.value
                        .parse::<f64>()
                        .map_or(p.value.clone(), |x| format!("{x}"))
                })
        };
        let label = if v("sim.noise") == "slip" {
            format!("slip p {}", v("sim.slip_probability"))
        } else {
            format!(
                "gaussian speed_sigma {}, heading_sigma {} deg",
                v("sim.speed_sigma"),
                v("sim.heading_sigma_deg")
            )
        };
        let monitor = if v("sim.safety") == "true" {
            "on"
        } else {
            "off"
        };
        let b = &s.batch;
        println!(
            "| {label} | {monitor} | {}/{} | {} | {} | {} | {:.2} |",
            s.successes,
            b.runs,
            b.wall_contacts,
            s.runs_with_wall_contact,
            b.robot_contacts,
            b.min_wall_clearance_m
        );
    }
    println!();
    Ok(())
}

/// A rooms-and-doors floor of `n x n` cells with an automatic layout of 10 victims and 2 exits.
fn replan_scenario(n: usize, model: &str) -> anyhow::Result<Scenario> {
    auto_floor(
        n,
        "replan",
        &AutoLayout {
            robots: 10,
            exits: 2,
            model: model.to_string(),
            ..Default::default()
        },
    )
}

/// The rooms-and-doors floor of `n x n` cells (rooms of 15, doors of 4, seed 7) with the
/// automatic `layout`, written to a temporary folder (`tag` in its name) and loaded.
fn auto_floor(n: usize, tag: &str, layout: &AutoLayout) -> anyhow::Result<Scenario> {
    let grid = rooms_and_doors(n, n, 15, 4, 1.0, 7);
    let dir = std::env::temp_dir().join(format!("rescue-sim-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let map = dir.join("floor.txt");
    write_ascii(&grid, &map)?;
    let toml = auto_scenario_toml(&map, &map.display().to_string(), layout)?;
    let path = dir.join("floor.toml");
    std::fs::write(&path, toml)?;
    let scn = Scenario::load(&path);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(scn?)
}

/// Per cell, summed over goals, how many cells' greedy rollouts pass through it (the size of
/// its subtree in each goal's policy tree).
fn route_use(plans: &Plans) -> Vec<u64> {
    let mut total: Vec<u64> = Vec::new();
    for g in plans.victims.iter().chain(&plans.exits) {
        let n = g.distances.len();
        if total.is_empty() {
            total = vec![0; n];
        }
        let mut order: Vec<usize> = (0..n).filter(|&i| g.distances[i].is_finite()).collect();
        order.sort_by(|&a, &b| g.distances[b].total_cmp(&g.distances[a]));
        let mut count = vec![1u64; n];
        for &x in &order {
            if let Some(y) = g.policy.next_cell(x) {
                if g.distances[y] < g.distances[x] {
                    count[y] += count[x];
                }
            }
            total[x] += count[x];
        }
    }
    total
}

/// The 3 x 3 block of cells centred on `i`.
fn block3(w: usize, i: usize) -> Vec<usize> {
    let (c, r) = (i % w, i / w);
    let mut v = Vec::new();
    for rr in r - 1..=r + 1 {
        for cc in c - 1..=c + 1 {
            v.push(rr * w + cc);
        }
    }
    v
}

fn mean_max(v: &[usize]) -> (f64, usize) {
    if v.is_empty() {
        return (0.0, 0);
    }
    (
        v.iter().sum::<usize>() as f64 / v.len() as f64,
        v.iter().copied().max().unwrap_or(0),
    )
}

/// One change: `set_cells` + `Plans::resolve` from copies of `scn` and `plans` (best of `reps`
/// for the times); returns the changed scenario and plans.
fn replan_row(
    label: &str,
    what: &str,
    scn: &Scenario,
    plans: &Plans,
    cells: &[usize],
    blocked: bool,
    reps: usize,
) -> anyhow::Result<(Scenario, Plans)> {
    let mut best: Option<(
        f64,
        f64,
        Scenario,
        Plans,
        rescue_sim::plans::ResolveStats,
        usize,
    )> = None;
    for _ in 0..reps {
        let (mut s, mut p) = (scn.clone(), plans.clone());
        let t = Instant::now();
        let changed = s.set_cells(cells, blocked);
        let t_set = t.elapsed().as_secs_f64();
        let st = p.resolve(&s, &changed)?;
        let total = t.elapsed().as_secs_f64();
        if best.as_ref().is_none_or(|b| total < b.0 + b.1) {
            best = Some((t_set, total - t_set, s, p, st, changed.len()));
        }
    }
    let (t_set, t_res, s, p, st, changed) = best.context("no repetition")?;
    let (rm, rx) = mean_max(&st.region_cells);
    let (sm, sx) = mean_max(&st.sweeps);
    let (um, ux) = mean_max(&st.updates);
    println!(
        "| {label} | {what} | {changed} | {} | {} | {} | {rm:.0} / {rx} | {sm:.1} / {sx} | {um:.0} / {ux} | {t_set:.4} | {t_res:.4} | **{:.4}** |",
        st.resolved.len(),
        st.cold.len(),
        st.buried.len(),
        t_set + t_res
    );
    Ok((s, p))
}

/// `bench replan`: a cold solve of 12 goals, then collapses and clears re-solved warm.
fn replan(quick: bool) -> anyhow::Result<()> {
    println!("## Replanning after a map change: `set_cells` + `Plans::resolve`, 12 goals\n");
    println!(
        "Rooms-and-doors floors (rooms of 15 cells, doors of 4, seed 7, 1 m cells), the automatic \
         layout of 10 victims and 2 exits; 4 actions, slip 0.1. Changes: a 3 x 3 collapse centred \
         on the doorway cell the goals' greedy routes use most (it closes the door), a 3 x 3 \
         collapse in the middle of the room the routes use least, and each cleared again. \
         Region: cells whose value changed, mean / max over the goals re-solved (paper model: \
         every cell). Sweeps: mean / max (shortest model: sweeps over the dirty cells only); cell updates: \
         mean / max. A goal the change reaches in more than a quarter of its free cells is solved \
         whole by the cold solver from the warm values (\"of which cold\"; its region: all its \
         free cells, its sweeps and updates: the whole solve's, not counting the few dirty sweeps \
         before the switch). Seconds: best of {} on \
         256 x 256, one run on 1024 x 1024 (cold `Plans::solve`: best of 3). {}\n",
        if quick { 1 } else { 3 },
        describe_cpu()
    );
    println!("| floor | change | mask cells changed | goals re-solved | of which cold | buried | region cells | sweeps | cell updates | set_cells s | resolve s | total s |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut cold_rows = Vec::new();
    let cases: &[(usize, &str)] = if quick {
        &[(256, "shortest"), (256, "paper")]
    } else {
        &[(256, "shortest"), (256, "paper"), (1024, "shortest")]
    };
    for &(n, model) in cases {
        let scn = replan_scenario(n, model)?;
        let mut cold = f64::INFINITY;
        let mut plans = None;
        for _ in 0..3 {
            let t = Instant::now();
            let p = Plans::solve(&scn)?;
            cold = cold.min(t.elapsed().as_secs_f64());
            plans = Some(p);
        }
        let plans = plans.context("no plans")?;
        let label = format!("{n}x{n}, {model}");
        cold_rows.push((label.clone(), cold, scn.inflated.admissible_count()));
        let w = n;
        let usage = route_use(&plans);
        let pitch = 16;
        let wall = |i: usize| {
            let (c, r) = (i % w, i / w);
            (c % pitch == 0) != (r % pitch == 0) && c > 1 && r > 1 && c + 2 < w && r + 2 < w
        };
        let door = (0..w * w)
            .filter(|&i| wall(i) && scn.grid.cells()[i] == rescue_sim::map::Cell::Free)
            .max_by_key(|&i| (usage[i], std::cmp::Reverse(i)))
            .context("no door")?;
        // Room centres (rooms of 15 cells: centre at 8 + 16 k), the least used.
        let side = (0..w / pitch)
            .flat_map(|a| (0..w / pitch).map(move |b| (a * pitch + 8, b * pitch + 8)))
            .filter(|&(c, r)| c + 2 < w && r + 2 < w)
            .map(|(c, r)| r * w + c)
            .min_by_key(|&i| (usage[i], i))
            .context("no room")?;
        let reps = if quick || n > 256 { 1 } else { 3 };
        let a = block3(w, door);
        let (s1, p1) = replan_row(
            &label,
            "(a) collapse 3x3 on the busiest doorway",
            &scn,
            &plans,
            &a,
            true,
            reps,
        )?;
        replan_row(&label, "(c) clear (a) again", &s1, &p1, &a, false, reps)?;
        let b = block3(w, side);
        let (s2, p2) = replan_row(
            &label,
            "(b) collapse 3x3 in the least used room",
            &scn,
            &plans,
            &b,
            true,
            reps,
        )?;
        replan_row(&label, "(c) clear (b) again", &s2, &p2, &b, false, reps)?;
    }
    println!("\nCold `Plans::solve` of the same 12 goals (best of 3):\n");
    println!("| floor | states | seconds |");
    println!("|---|---|---|");
    for (label, t, states) in cold_rows {
        println!("| {label} | {states} | {t:.3} |");
    }
    println!();
    Ok(())
}
