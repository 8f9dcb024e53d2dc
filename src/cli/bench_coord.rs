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
    /// Per successful mission, the median robot's driven path over its any-angle reference
    /// ([`path_over_reference`]), with the pick-up and exit radii taken off and through the
    /// stops themselves; measured up to [`PATH_ROBOTS`] robots.
    path_ratio: Vec<f64>,
    path_ratio_stops: Vec<f64>,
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

/// Most robots of a mission whose paths are measured against their any-angle references (the
/// references of larger teams on large floors take minutes).
const PATH_ROBOTS: usize = 64;

/// The any-angle reference of a robot's trips (`map::anyangle`, Theta* over the admissible
/// cells' corners): from its start through each trip's victims to the trip's exit, the next
/// trip from that exit, each leg shortened by the pick-up or exit radius at each end that is
/// one (a robot's trip counts a victim picked up, and an exit taken, that far away). Legs are
/// cached by their ends, for the scenario's seeds.
struct References<'a> {
    scn: &'a Scenario,
    admissible: Vec<bool>,
    legs: std::sync::Mutex<std::collections::HashMap<[u64; 4], Option<f64>>>,
}

impl<'a> References<'a> {
    fn new(scn: &'a Scenario) -> Self {
        Self {
            scn,
            admissible: scn.admissible_mask(),
            legs: Default::default(),
        }
    }

    fn leg(&self, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
        let key = [
            a[0].to_bits(),
            a[1].to_bits(),
            b[0].to_bits(),
            b[1].to_bits(),
        ];
        if let Some(&l) = self.legs.lock().expect("no panic holds it").get(&key) {
            return l;
        }
        let l =
            rescue_sim::map::anyangle::theta_star_length(&self.scn.grid, &self.admissible, a, b);
        self.legs.lock().expect("no panic holds it").insert(key, l);
        l
    }

    /// The robot `k`'s references in `r`, metres: with each leg shortened by the radii, and
    /// through the stops themselves (`None` when a trip did not end at an exit).
    fn robot(&self, r: &MissionReport, k: usize) -> Option<(f64, f64)> {
        let scn = self.scn;
        let (pick, out) = (scn.sim.pickup_radius, scn.sim.exit_radius);
        let mut at = (scn.robots[k].start, 0.0);
        let (mut total, mut through) = (0.0, 0.0);
        for trip in &r.robots[k].trips {
            let exit = scn
                .exits
                .iter()
                .find(|e| Some(&e.name) == trip.exit.as_ref())?;
            let stops = trip
                .victims
                .iter()
                .map(|n| {
                    scn.victims
                        .iter()
                        .find(|v| &v.name == n)
                        .map(|v| (v.position, pick))
                })
                .chain(std::iter::once(Some((exit.position, out))));
            for stop in stops {
                let stop = stop?;
                let leg = self.leg(at.0, stop.0)?;
                total += (leg - at.1 - stop.1).max(0.0);
                through += leg;
                at = stop;
            }
        }
        Some((total, through))
    }
}

/// The medians over the robots that drove of driven path over each any-angle reference (the
/// radii off, through the stops).
fn path_over_reference(refs: &References<'_>, r: &MissionReport) -> Option<(f64, f64)> {
    let ratios: Vec<(f64, f64)> = (0..r.robots.len())
        .into_par_iter()
        .filter_map(|k| {
            let (reference, through) = refs.robot(r, k)?;
            let path = r.robots[k].path_length_m;
            (reference > 1.0).then(|| (path / reference, path / through))
        })
        .collect();
    let (mut a, mut b): (Vec<f64>, Vec<f64>) = ratios.into_iter().unzip();
    (!a.is_empty()).then(|| (median(&mut a), median(&mut b)))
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
        let refs = References::new(scn);
        for r in &reports {
            if r.success && scn.robots.len() <= PATH_ROBOTS {
                if let Some((radii, stops)) = path_over_reference(&refs, r) {
                    row.path_ratio.push(radii);
                    row.path_ratio_stops.push(stops);
                }
            }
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
        "| {label} | {n} | {} | {}/{} | {} | {} | {} | {:.0} | {:.0} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} / {:.1} | {:.0} | {} | {:.1} | {:.0} |",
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
        if r.path_ratio.is_empty() {
            "-".to_string()
        } else {
            format!(
                "{:.3} / {:.3}",
                median(&mut r.path_ratio),
                median(&mut r.path_ratio_stops)
            )
        },
        median(&mut r.plan_ms),
        median(&mut r.rtf)
    );
}

fn header() {
    println!("| family | robots | missions | successes | deadlocks | robot contacts | wall contacts | makespan s (median) | lower bound s | makespan / bound | plan / plan bound | critical / plan bound | executed / planned | executed / critical | replans / rounds (mean) | robot wait s (median) | path / any-angle, radii off / through the stops (median) | joint planning ms | real-time factor |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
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

/// Straight drives past stops (`sim.shortcuts`, the default) against the staircase, stop by
/// stop, side by side: the same floors and seeds.
pub fn shortcuts_side_by_side(quick: bool) -> anyhow::Result<()> {
    let (floors, seeds, counts): (u64, u64, &[usize]) =
        if quick { (2, 2, &[8]) } else { (5, 2, &[16]) };
    println!("\n## Straight drives side by side: `sim.shortcuts` false and true, the default ({floors} floors x {seeds} seeds per row)\n");
    let mut rows = Vec::new();
    for family in [Family::Crowd, Family::Rooms, Family::Warehouse] {
        for &n in counts {
            for on in [false, true] {
                let mut scenarios = family_floors(family, floors, n)?;
                for s in &mut scenarios {
                    s.sim.shortcuts = on;
                }
                let label = format!(
                    "{} ({})",
                    family.name(),
                    if on {
                        "straight drives"
                    } else {
                        "stop by stop"
                    }
                );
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
    for family in Family::SOLVABLE {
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
    shortcuts_side_by_side(quick)?;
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
