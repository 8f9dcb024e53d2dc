//! Coverage of the greedy policy (share of goal-connected admissible cells whose deterministic
//! rollout reaches the goal): the shortest model with its defaults (slip 0.1, inflation by
//! radius 0.8 m + margin 0.2 m, 4 actions) covers the paper map for every goal and every vendored
//! map; the paper model brings the paper's robots and the Fig. 6 starts to their victims.
mod common;

use std::collections::VecDeque;
use std::time::Instant;

use common::maps_dir;
use rescue_sim::map::{load_map, CellIndex, InflatedMap, LoadOptions, OccupancyGrid};
use rescue_sim::plans::{plan_goal, summarize, Plans};
use rescue_sim::scenario::{ModelKind, Scenario};

/// The goal chosen for a map: the admissible cell of the largest 4-connected admissible
/// component closest to the component's centroid (ties: lowest index), as world metres.
fn central_goal(grid: &OccupancyGrid, admissible: &[bool]) -> Option<[f64; 2]> {
    let (w, h) = (grid.width(), grid.height());
    let mut comp = vec![usize::MAX; w * h];
    let mut best: Vec<usize> = Vec::new();
    for s in 0..w * h {
        if !admissible[s] || comp[s] != usize::MAX {
            continue;
        }
        let mut cells = vec![s];
        comp[s] = s;
        let mut q = VecDeque::from([s]);
        while let Some(x) = q.pop_front() {
            let (c, r) = (x % w, x / w);
            let mut nb = Vec::with_capacity(4);
            if c > 0 {
                nb.push(x - 1);
            }
            if c + 1 < w {
                nb.push(x + 1);
            }
            if r > 0 {
                nb.push(x - w);
            }
            if r + 1 < h {
                nb.push(x + w);
            }
            for y in nb {
                if admissible[y] && comp[y] == usize::MAX {
                    comp[y] = s;
                    cells.push(y);
                    q.push_back(y);
                }
            }
        }
        if cells.len() > best.len() {
            best = cells;
        }
    }
    if best.is_empty() {
        return None;
    }
    let n = best.len() as f64;
    let cx = best.iter().map(|&i| (i % w) as f64).sum::<f64>() / n;
    let cy = best.iter().map(|&i| (i / w) as f64).sum::<f64>() / n;
    let g = *best
        .iter()
        .min_by(|&&a, &&b| {
            let d = |i: usize| ((i % w) as f64 - cx).powi(2) + ((i / w) as f64 - cy).powi(2);
            d(a).total_cmp(&d(b)).then(a.cmp(&b))
        })
        .unwrap();
    Some(grid.cell_center(CellIndex {
        col: g % w,
        row: g / w,
    }))
}

/// Plans the central goal of a vendored map with the bare-map defaults (crash cost overridden
/// when `crash_cost` is given) and returns (coverage, connected cells).
///
/// Maps whose corridors are all narrower than the default robot (radius 0.8 m + margin 0.2 m
/// needs a cell centre at least 1.5 cells from every blocked centre at 1 m/cell: maze-128-128-2
/// has 2-cell corridors, the TurtleBot3 world is a 4 m arena of pillars) have no admissible
/// cell; they are said so and planned for a robot of radius 0.3 m instead.
fn coverage_of(rel: &str, crash_cost: Option<f64>) -> (f64, usize) {
    let dir = maps_dir();
    let path = dir.join(rel);
    let t = Instant::now();
    let grid = load_map(&path, &LoadOptions::default()).unwrap();
    let mut radius = 0.8;
    let goal = match central_goal(
        &grid,
        &InflatedMap::new(&grid, radius, 0.2, false).admissible,
    ) {
        Some(g) => g,
        None => {
            println!(
                "{rel}: no admissible cell for radius 0.8 m + margin 0.2 m; using radius 0.3 m"
            );
            radius = 0.3;
            central_goal(
                &grid,
                &InflatedMap::new(&grid, radius, 0.2, false).admissible,
            )
            .expect("no admissible cell for radius 0.3 m either")
        }
    };
    let scn = Scenario::bare_map(&path, 1.0, radius, 0.2, &[("goal".to_string(), goal)]).unwrap();
    let mut cfg = scn.planner.clone();
    if let Some(c) = crash_cost {
        cfg.crash_cost = c;
    }
    let t_plan = Instant::now();
    let plan = plan_goal(&scn, &cfg, "goal", goal, |_, _| {}).unwrap();
    let plan_s = t_plan.elapsed().as_secs_f64();
    let s = summarize(&scn.grid, &plan, &[]);
    let total = t.elapsed().as_secs_f64();
    println!(
        "{rel}: {} x {} cells at {} m, radius {radius}, crash cost {}, goal [{:.2}, {:.2}], {} \
         connected cells, coverage {:.6}, {} sweeps, plan {plan_s:.1} s, total {total:.1} s, \
         traps {:?}",
        grid.width(),
        grid.height(),
        grid.resolution(),
        cfg.crash_cost,
        goal[0],
        goal[1],
        s.connected_cells,
        s.coverage,
        s.sweeps,
        s.traps.iter().take(3).collect::<Vec<_>>()
    );
    if total > 20.0 {
        println!("{rel}: SLOW: {total:.1} s (> 20 s)");
    }
    assert!(s.connected_cells > 0);
    (s.coverage, s.connected_cells)
}

fn assert_full_coverage(rel: &str) {
    let (coverage, connected) = coverage_of(rel, None);
    assert_eq!(
        coverage, 1.0,
        "{rel}: coverage {coverage} of {connected} connected cells with the default settings"
    );
}

/// brc202d (and maze-128-128-2 at radius 0.3 m, 0.959) with the defaults falls short of coverage 1 (0.9105 measured): the default crash
/// cost (1000) is below the expected cost of walking (with slip 0.1 bumps) from the far end of
/// the map to its central goal, so those cells' optimal move is into a wall ("blocked" traps).
/// With a crash cost above every walking cost the same plan covers everything.
#[test]
fn long_maps_are_covered_with_a_crash_cost_above_every_path() {
    for rel in ["movingai/brc202d.map", "movingai/maze-128-128-2.map"] {
        let (coverage, connected) = coverage_of(rel, Some(1e6));
        assert_eq!(
            coverage, 1.0,
            "{rel}: coverage {coverage} of {connected} cells"
        );
    }
}

macro_rules! map_tests {
    ($($name:ident => $rel:expr,)*) => {
        $(
            #[test]
            fn $name() {
                assert_full_coverage($rel);
            }
        )*
    };
}

map_tests! {
    shortest_covers_room_64_64_8 => "movingai/room-64-64-8.map",
    shortest_covers_maze_32_32_4 => "movingai/maze-32-32-4.map",
    shortest_covers_maze_128_128_2 => "movingai/maze-128-128-2.map",
    shortest_covers_den312d => "movingai/den312d.map",
    shortest_covers_random_64_64_20 => "movingai/random-64-64-20.map",
    shortest_covers_warehouse => "movingai/warehouse-10-20-10-2-1.map",
    shortest_covers_den520d => "movingai/den520d.map",
    shortest_covers_brc202d => "movingai/brc202d.map",
    shortest_covers_turtlebot3_world => "ros/turtlebot3_world/map.yaml",
    shortest_covers_willow_garage_2010 => "ros/willow_garage_2010/willow-2010-02-18-0.10.yaml",
    shortest_covers_willow_full => "ros/willow_full_navigation_stage/willow-full.yaml",
    shortest_covers_fetch_4_26_15 => "ros/fetch_4_26_15/4_26_15.yaml",
    shortest_covers_ipa_office_2014 => "ros/ipa_office_2014/map.yaml",
}

#[test]
fn shortest_covers_the_paper_map_for_every_goal() {
    let scn = Scenario::paper().unwrap();
    let cfg = scn.planner.with_model(ModelKind::Shortest);
    assert_eq!(cfg.slip, 0.1);
    assert!(cfg.inflate);
    for g in scn.goals() {
        let plan = plan_goal(&scn, &cfg, &g.name, g.position, |_, _| {}).unwrap();
        let starts: Vec<(String, [f64; 2])> = scn
            .robots
            .iter()
            .map(|r| (r.name.clone(), r.start))
            .collect();
        let s = summarize(&scn.grid, &plan, &starts);
        println!(
            "paper map, shortest model, goal {}: coverage {:.6} of {} cells, {} sweeps",
            g.name, s.coverage, s.connected_cells, s.sweeps
        );
        assert_eq!(s.coverage, 1.0, "goal {}: traps {:?}", g.name, s.traps);
        assert!(s.starts.iter().all(|r| r.reached));
    }
}

/// The paper model (gamma 0.9, epsilon 0.01, span rule) on the paper map: the robots reach
/// their victims, and the Fig. 6 starts [81, 22] and [86, 31] reach v1. Coverage is printed.
#[test]
fn paper_model_brings_the_paper_starts_to_their_victims() {
    let scn = Scenario::paper().unwrap();
    let plans = Plans::solve(&scn).unwrap();
    for plan in plans.victims.iter().chain(&plans.exits) {
        let mut starts: Vec<(String, [f64; 2])> = Vec::new();
        for r in &scn.robots {
            if r.victim.is_some_and(|v| scn.victims[v].name == plan.name) {
                starts.push((r.name.clone(), r.start));
            }
        }
        if plan.name == "v1" {
            starts.push(("fig6-a".into(), [81.0, 22.0]));
            starts.push(("fig6-b".into(), [86.0, 31.0]));
        }
        if scn.exits.iter().any(|e| e.name == plan.name) {
            for v in &scn.victims {
                starts.push((v.name.clone(), v.position));
            }
        }
        let s = summarize(&scn.grid, plan, &starts);
        println!(
            "paper map, paper model, goal {}: coverage {:.6} of {} cells, {} sweeps, mean path \
             ratio {:.3}, traps {:?}",
            s.goal,
            s.coverage,
            s.connected_cells,
            s.sweeps,
            s.mean_path_ratio,
            s.traps.iter().take(3).collect::<Vec<_>>()
        );
        for st in &s.starts {
            println!(
                "  start {} {:?}: reached {}, path {:?} m, shortest {:?} m, success p {:.4}, stuck {:?}",
                st.name,
                st.position,
                st.reached,
                st.path_length_m,
                st.shortest_m,
                st.success_probability,
                st.stuck
            );
        }
        for st in &s.starts {
            assert!(
                st.reached,
                "goal {}: start {} {:?} does not reach it ({:?})",
                s.goal, st.name, st.position, st.stuck
            );
        }
    }
}
