//! `rescue-sim bench coord`: planned coordination on generated families and on den520d.

use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use rescue_sim::generate::family::{generate, Family};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::{CoordGraphKind, Scenario};
use rescue_sim::sim::{run_seeds, Mission, MissionOptions, MissionReport, Prepared};
use rescue_sim::viz::NoopRecorder;

/// The makespan's lower bound: the mission time of the slowest robot alone on the map, without
/// noise (each robot is run by itself, with the same plans).
fn lower_bound(scn: &Scenario, plans: &Plans) -> f64 {
    (0..scn.robots.len())
        .into_par_iter()
        .map(|k| {
            // The robot with its own victim only (the families give each robot its victim).
            let mut alone = scn.clone();
            let mut robot = scn.robots[k].clone();
            let mut own = plans.clone();
            if let Some(v) = robot.victim {
                alone.victims = vec![scn.victims[v].clone()];
                own.victims = vec![plans.victims[v].clone()];
                robot.victim = Some(0);
            }
            alone.robots = vec![robot];
            alone.sim.priority = vec![scn.robots[k].name.clone()];
            let r = Mission::new(
                &alone,
                &own,
                MissionOptions {
                    noise: Some(rescue_sim::scenario::NoiseConfig::None),
                    ..Default::default()
                },
            )
            .run(&mut NoopRecorder);
            if r.success {
                r.sim_time_s
            } else {
                f64::NAN
            }
        })
        .reduce(|| 0.0, f64::max)
}

#[derive(Default)]
struct Row {
    missions: usize,
    ok: usize,
    deadlocks: usize,
    robot_contacts: u32,
    wall_contacts: u32,
    makespans: Vec<f64>,
    bounds: Vec<f64>,
    plan_ms: Vec<f64>,
    rtf: Vec<f64>,
    /// The report's factors (successful missions): the joint plan's makespan and critical
    /// path over its single-robot bound, executed over planned and over the critical path,
    /// replans and rounds, the median robot's wait.
    plan_over_bound: Vec<f64>,
    critical_over_bound: Vec<f64>,
    executed_over_planned: Vec<f64>,
    executed_over_critical: Vec<f64>,
    replans: Vec<f64>,
    rounds: Vec<f64>,
    wait_s: Vec<f64>,
    /// Why missions failed: each reason once, with its count.
    failures: Vec<(String, usize)>,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `seeds` missions on each scenario; planning (MDPs and the joint plan) once per scenario.
fn measure(scenarios: &[Scenario], seeds: u64) -> anyhow::Result<Row> {
    let mut row = Row::default();
    for scn in scenarios {
        let plans = Plans::solve(scn)?;
        let t = Instant::now();
        let prepared = Arc::new(Prepared::new(scn, &plans));
        row.plan_ms.push(1e3 * t.elapsed().as_secs_f64());
        let bound = lower_bound(scn, &plans);
        let reports: Vec<MissionReport> = run_seeds(scn, &plans, &prepared, 1..=seeds, None);
        for r in &reports {
            row.missions += 1;
            row.ok += r.success as usize;
            row.deadlocks += r.deadlock as usize;
            row.robot_contacts += r.robot_contacts;
            row.wall_contacts += r.wall_contacts();
            if r.success {
                row.makespans.push(r.sim_time_s);
                row.bounds.push(bound);
                factors(&mut row, r);
            } else {
                let why = r.failure.clone().unwrap_or_default();
                match row.failures.iter_mut().find(|f| f.0 == why) {
                    Some(f) => f.1 += 1,
                    None => row.failures.push((why, 1)),
                }
            }
            row.rtf.push(r.sim_time_s / r.wall_time_s.max(1e-9));
        }
    }
    Ok(row)
}

/// A successful mission's factors into `row`.
fn factors(row: &mut Row, r: &MissionReport) {
    let (Some(b), Some(p), Some(c)) = (r.bound_s, r.plan_makespan_s, r.plan_critical_s) else {
        return;
    };
    row.plan_over_bound.push(p / b);
    row.critical_over_bound.push(c / b);
    if let Some(x) = r.executed_over_planned {
        row.executed_over_planned.push(x);
    }
    if let Some(m) = r.makespan_s {
        row.executed_over_critical.push(m / c);
    }
    row.replans.push(r.replans.unwrap_or(0) as f64);
    row.rounds.push(r.rounds.unwrap_or(0) as f64);
    let mut waits: Vec<f64> = r.robots.iter().filter_map(|x| x.wait_s).collect();
    row.wait_s.push(median(&mut waits));
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// Prints `rows` as a table, then why any of their missions failed.
fn print_table(rows: Vec<(String, usize, Row)>) {
    header();
    let mut notes = Vec::new();
    for (label, n, mut r) in rows {
        for (why, k) in std::mem::take(&mut r.failures) {
            notes.push(format!("- {label}, {n} robots: {k} x {why}"));
        }
        print_row(&label, n, r);
    }
    if !notes.is_empty() {
        println!("\nFailures:\n");
        for n in notes {
            println!("{n}");
        }
    }
}

fn print_row(label: &str, n: usize, mut r: Row) {
    let ratio: Vec<f64> = r
        .makespans
        .iter()
        .zip(&r.bounds)
        .map(|(m, b)| m / b)
        .collect();
    let mut ratio = ratio;
    println!(
        "| {label} | {n} | {} | {}/{} | {} | {} | {} | {:.0} | {:.0} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} / {:.1} | {:.0} | {:.1} | {:.0} |",
        r.missions,
        r.ok,
        r.missions,
        r.deadlocks,
        r.robot_contacts,
        r.wall_contacts,
        median(&mut r.makespans),
        median(&mut r.bounds),
        median(&mut ratio),
        median(&mut r.plan_over_bound),
        median(&mut r.critical_over_bound),
        median(&mut r.executed_over_planned),
        median(&mut r.executed_over_critical),
        mean(&r.replans),
        mean(&r.rounds),
        median(&mut r.wait_s),
        median(&mut r.plan_ms),
        median(&mut r.rtf)
    );
}

fn header() {
    println!("| family | robots | missions | successes | deadlocks | robot contacts | wall contacts | makespan s (median) | lower bound s | makespan / bound | plan / plan bound | critical / plan bound | executed / planned | executed / critical | replans / rounds (mean) | robot wait s (median) | joint planning ms | real-time factor |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
}

/// The scenarios of `family` with `n` robots on its floors of seeds 1000, 1001, ... (`floors`
/// of them; a floor that fits no layout of `n` robots is left out).
fn family_floors(family: Family, floors: u64, n: usize) -> anyhow::Result<Vec<Scenario>> {
    Ok((0..floors)
        .filter_map(|f| generate(family, 1000 + f, n).ok())
        .map(|g| g.scenario())
        .collect::<Result<_, _>>()?)
}

/// The two coordination graphs (`sim.coord_graph`) side by side on the floors whose corridors
/// and doors are 4 m wide (one lane on the cell centres, two with lanes), where the robots drive
/// both ways: the same floors and seeds, each row once with each graph.
pub fn graphs_side_by_side(quick: bool) -> anyhow::Result<()> {
    let (floors, seeds, counts): (u64, u64, &[usize]) = if quick {
        (2, 2, &[8, 16])
    } else {
        (5, 2, &[16, 32])
    };
    println!("\n## Coordination graphs side by side: `sim.coord_graph` \"centres\" and \"lanes\" ({floors} floors x {seeds} seeds per row)\n");
    let mut rows = Vec::new();
    for family in [Family::Corridor, Family::Rooms] {
        for &n in counts {
            for graph in [CoordGraphKind::Centres, CoordGraphKind::Lanes] {
                let mut scenarios = family_floors(family, floors, n)?;
                for s in &mut scenarios {
                    s.sim.coord_graph = graph;
                }
                let label = format!("{} ({})", family.name(), graph.name());
                rows.push((label, n, measure(&scenarios, seeds)?));
            }
        }
    }
    print_table(rows);
    Ok(())
}

/// The coordination benchmark: each family at growing robot counts (several floors, several
/// seeds each), then den520d with the showcase's auto layout (if `den520d` is given).
pub fn coord(quick: bool, den520d: Option<&std::path::Path>) -> anyhow::Result<()> {
    let (floors, seeds) = if quick { (2u64, 2u64) } else { (5, 4) };
    println!("## Coordination: planned, generated families ({floors} floors x {seeds} seeds per row, 2 x 1 at 128 and 256 robots, gaussian noise)\n");
    let mut rows = Vec::new();
    let mut unfit = Vec::new();
    for family in [
        Family::Corridor,
        Family::Rooms,
        Family::Warehouse,
        Family::Crowd,
    ] {
        // The warehouse family also at 128 and 256 robots (2 floors, 1 seed each: a mission of
        // 256 robots is minutes of work).
        let big: &[usize] = if family == Family::Warehouse && !quick {
            &[128, 256]
        } else {
            &[]
        };
        for n in [2usize, 4, 8, 16, 32]
            .into_iter()
            .chain(big.iter().copied())
        {
            if quick && n > 8 {
                continue;
            }
            let (floors, seeds) = if n > 64 { (2, 1) } else { (floors, seeds) };
            let scenarios = family_floors(family, floors, n)?;
            if scenarios.is_empty() {
                unfit.push(format!("- no {} floor fits {n} robots", family.name()));
                continue;
            }
            rows.push((family.name().to_string(), n, measure(&scenarios, seeds)?));
        }
    }
    print_table(rows);
    for u in unfit {
        println!("{u}");
    }
    graphs_side_by_side(quick)?;
    if let Some(map) = den520d {
        println!();
        println!("## Coordination: den520d, the showcase's auto layout with 2 exits ({seeds} seeds per row, 1 at 128 and 256 robots)\n");
        let counts: &[usize] = if quick {
            &[16, 32, 64]
        } else {
            &[16, 32, 64, 128, 256]
        };
        let mut rows = Vec::new();
        for &n in counts {
            let seeds = if n > 64 { 1 } else { seeds };
            let toml = rescue_sim::generate::auto::auto_scenario_toml(
                map,
                &std::fs::canonicalize(map)?.display().to_string(),
                &rescue_sim::generate::auto::AutoLayout {
                    robots: n,
                    exits: 2,
                    ..Default::default()
                },
            )?;
            let tmp = std::env::temp_dir().join(format!(
                "rescue-sim-bench-coord-{}-{n}.toml",
                std::process::id()
            ));
            std::fs::write(&tmp, toml)?;
            let scn = Scenario::load(&tmp);
            let _ = std::fs::remove_file(&tmp);
            rows.push(("den520d".to_string(), n, measure(&[scn?], seeds)?));
        }
        print_table(rows);
    }
    println!();
    Ok(())
}
