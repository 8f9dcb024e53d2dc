//! `sim.coord_graph = "lanes"` (issue 21): standing points beside walls moved toward them, so
//! that a corridor holds as many lanes as discs fit side by side in it. Checked against an
//! independent oracle (every wall cell's square, brute force; segments sampled), on the floor
//! that is one lane on the cell centres and two with lanes, and on generated families.

mod common;

use rayon::prelude::*;

use rescue_sim::coord::{
    lanes_better, lanes_budget, lanes_worth_trying, CoordConfig, CoordError, CoordGraph,
    Coordination, GoalInput, GraphChoice, Lanes, RobotInput, AUTO_LANES_MIN_MEMORY,
    DEFAULT_MEMORY_BUDGET,
};
use rescue_sim::generate::family::{generate, Family};
use rescue_sim::map::{Cell, OccupancyGrid};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::{CoordGraphKind, Scenario};
use rescue_sim::sim::{plan_coordination, plan_from, run_seeds, MissionReport, Prepared};

fn with_lanes(mut scn: Scenario) -> Scenario {
    scn.sim.coord_graph = CoordGraphKind::Lanes;
    scn
}

fn family(kind: Family, seed: u64, robots: usize) -> Scenario {
    let g = generate(kind, seed, robots).unwrap_or_else(|e| panic!("{e}"));
    g.scenario().unwrap_or_else(|e| panic!("{}: {e}", g.name))
}

/// The mission of `scn` with seed 1, asserted clean (every victim out, no contact); its report.
fn run_clean(scn: &Scenario, plans: &Plans) -> MissionReport {
    let prepared = std::sync::Arc::new(Prepared::new(scn, plans));
    let r = run_seeds(scn, plans, &prepared, 1..=1, None).remove(0);
    common::assert_clean(&r);
    r
}

/// The distance from `p` to the nearest wall square (the map's border counts), brute force.
fn oracle_clearance(grid: &OccupancyGrid, blocked: &[bool], p: [f64; 2]) -> f64 {
    let (o, s) = (grid.origin(), grid.resolution());
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let mut best = f64::INFINITY;
    for r in -1..=h {
        for c in -1..=w {
            let inside = c >= 0 && r >= 0 && c < w && r < h;
            if inside && !blocked[(r * w + c) as usize] {
                continue;
            }
            let lo = [o[0] + c as f64 * s, o[1] + r as f64 * s];
            let dx = (lo[0] - p[0]).max(p[0] - lo[0] - s).max(0.0);
            let dy = (lo[1] - p[1]).max(p[1] - lo[1] - s).max(0.0);
            best = best.min(dx.hypot(dy));
        }
    }
    best
}

/// Every moved point keeps the clearance, inside its own cell; every edge from a moved point
/// keeps it along the way (sampled every centimetre), or the neighbour's own where that is less.
fn assert_lanes_safe(scn: &Scenario) {
    let grid = &scn.grid;
    let adm = scn.admissible_mask();
    let need = scn.inflated.radius + scn.inflated.margin;
    let anchors: Vec<[f64; 2]> = scn.robots.iter().map(|r| r.start).collect();
    let lanes = Lanes {
        clearance: need,
        unknown_is_free: scn.unknown_is_free,
    };
    let g = CoordGraph::with_lanes(grid, &adm, &anchors, Some(lanes));
    let plain = CoordGraph::new(grid, &adm, &anchors);
    assert_eq!(
        g.len(),
        plain.len(),
        "{}: lanes move points, not vertices",
        scn.name
    );
    let blocked = grid.blocked_mask(scn.unknown_is_free);
    let mut moved = 0;
    for v in 0..g.len() as u32 {
        let (p, c) = (g.point(v), plain.point(v));
        if p == c {
            continue;
        }
        moved += 1;
        let cell = grid.world_to_cell(p).expect("on the map");
        assert_eq!(
            grid.index(cell),
            g.fine_cell(v),
            "{}: {p:?} left its cell",
            scn.name
        );
        assert_eq!(g.vertex_at(grid, p), v, "{}: {p:?}", scn.name);
        let cl = oracle_clearance(grid, &blocked, p);
        assert!(
            cl >= need - 1e-9,
            "{}: {p:?} clearance {cl} < {need}",
            scn.name
        );
        for u in g.neighbors(v) {
            let q = g.point(u);
            let floor = need.min(oracle_clearance(grid, &blocked, q));
            let len = ((q[0] - p[0]).hypot(q[1] - p[1]) / 0.01).ceil() as usize;
            for k in 0..=len {
                let t = k as f64 / len.max(1) as f64;
                let x = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
                let cl = oracle_clearance(grid, &blocked, x);
                assert!(
                    cl >= floor - 1e-9,
                    "{}: edge {p:?} -> {q:?} passes {cl} m from a wall at {x:?}",
                    scn.name
                );
            }
        }
    }
    assert!(moved > 0, "{}: no point moved", scn.name);
}

/// The 4 m closed corridor of the old dead-end floor (vendored with the golden missions): one
/// lane on the cell centres (no joint plan exists, the search proves it), two with lanes, where
/// the two robots pass each other without contact.
#[test]
fn a_four_metre_corridor_is_one_lane_on_centres_and_two_with_lanes() {
    let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/golden/dead-end-s51-n2.toml");
    let mut scn = Scenario::load(&file).expect("golden scenario");
    scn.sim.coord_graph = CoordGraphKind::Centres;
    let plans = Plans::solve(&scn).expect("plans");
    match plan_coordination(&scn, &plans) {
        Err(CoordError::Infeasible { exhausted, .. }) => assert!(exhausted),
        other => panic!("one lane on the cell centres: {other:?}"),
    }
    let scn = with_lanes(scn);
    let c = plan_coordination(&scn, &plans).expect("two lanes give a joint plan");
    // The corridor's rows (centres 2.5 and 3.5, 1 m apart) stand 1.005 m from their walls.
    let rows: std::collections::BTreeSet<i64> = (0..c.graph.len() as u32)
        .map(|v| (c.graph.point(v)[1] * 1000.0).round() as i64)
        .collect();
    assert!(rows.contains(&2005) && rows.contains(&3995), "{rows:?}");
    let radii: Vec<f64> = scn.robots.iter().map(|r| r.radius).collect();
    assert_eq!(c.schedule.check_pairwise(&c.graph, &radii, c.margin), None);
    assert_lanes_safe(&scn);
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    for r in run_seeds(&scn, &plans, &prepared, 1..=4, None) {
        common::assert_clean(&r);
    }
}

/// The dead-end family stays infeasible by construction with either graph (its corridor is
/// 3 m: one lane for 0.8 m discs however the points stand).
#[test]
fn the_dead_end_family_is_infeasible_on_both_graphs() {
    for seed in 1..=4 {
        let scn = with_lanes(family(Family::DeadEnd, seed, 2));
        let plans = Plans::solve(&scn).expect("plans");
        match plan_coordination(&scn, &plans) {
            Err(CoordError::Infeasible { exhausted, .. }) => assert!(exhausted, "seed {seed}"),
            other => panic!("seed {seed}: expected infeasible, got {other:?}"),
        }
    }
}

/// Moved points and their edges keep the clearance on every family and on a real map.
#[test]
fn moved_points_keep_their_clearance_on_families_and_real_maps() {
    for (kind, seed, n) in [
        (Family::Corridor, 3, 8),
        (Family::Rooms, 4, 8),
        (Family::Warehouse, 5, 8),
        (Family::Crowd, 6, 8),
    ] {
        assert_lanes_safe(&family(kind, seed, n));
    }
    let path = common::maps_dir().join("movingai/den312d.map");
    let toml = rescue_sim::generate::auto::auto_scenario_toml(
        &path,
        &path.display().to_string(),
        &rescue_sim::generate::auto::AutoLayout {
            robots: 4,
            exits: 2,
            ..Default::default()
        },
    )
    .expect("auto layout");
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("auto.toml");
    std::fs::write(&file, toml).unwrap();
    let scn = Scenario::load(&file).expect("den312d");
    assert_lanes_safe(&scn);
}

/// Missions on the lanes graph: every family, 2 to 8 robots, two floors and two seeds each,
/// complete with no deadlock and no contact, and their schedules order every conflicting pair.
#[test]
fn families_with_lanes_complete_without_contact() {
    let mut cases = Vec::new();
    for kind in Family::SOLVABLE {
        for n in [2, 4, 8] {
            for floor in 0..2u64 {
                cases.push((kind, n, 300 + floor * 11 + n as u64));
            }
        }
    }
    let failures: Vec<String> = cases
        .par_iter()
        .flat_map(|&(kind, n, seed)| {
            let scn = with_lanes(family(kind, seed, n));
            let plans = Plans::solve(&scn).expect("plans");
            let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
            let Some(c) = prepared.coordination() else {
                return vec![format!("{}: {:?}", scn.name, prepared.coordination_error())];
            };
            let radii: Vec<f64> = scn.robots.iter().map(|r| r.radius).collect();
            let mut out = Vec::new();
            if let Some(pair) = c.schedule.check_pairwise(&c.graph, &radii, c.margin) {
                out.push(format!(
                    "{}: unordered conflicting visits {pair:?}",
                    scn.name
                ));
            }
            for r in run_seeds(&scn, &plans, &prepared, 1..=2, None) {
                if !(r.success && !r.deadlock && r.robot_contacts == 0 && r.wall_contacts() == 0) {
                    out.push(format!("{} seed {}: {:?}", scn.name, r.seed, r.failure));
                }
            }
            out
        })
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
}

/// `sim.coord_graph = "auto"` plans on lanes where the cell centres have no plan: the 4 m
/// closed corridor, one lane on the centres (two robots cannot pass), gets the lanes graph's
/// plan, and the report says which graph it stands on.
#[test]
fn auto_plans_on_lanes_where_the_centres_have_no_plan() {
    let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/golden/dead-end-s51-n2.toml");
    let mut scn = Scenario::load(&file).expect("golden scenario");
    scn.sim.coord_graph = CoordGraphKind::Auto;
    let plans = Plans::solve(&scn).expect("plans");
    let auto = plan_coordination(&scn, &plans).expect("a plan on lanes");
    assert!(auto.on_lanes);
    assert_eq!(auto.choice, GraphChoice::CentresInfeasible);
    let lanes = plan_coordination(&with_lanes(scn.clone()), &plans).expect("lanes");
    assert_eq!(auto.plan.routes, lanes.plan.routes);
    assert_eq!(auto.margin, lanes.margin);
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    for r in run_seeds(&scn, &plans, &prepared, 1..=2, None) {
        common::assert_clean(&r);
        assert_eq!(r.plan_graph.as_deref(), Some("lanes"));
    }
}

/// "auto" (the default): a small team whose plan on the cell centres is near its bound keeps
/// it and never searches lanes; `maps/rescue.toml`, 3 robots (on lanes first, as "auto" was in
/// sessions 18 and 19, 23 of its 100 seeds lost a victim: docs/coordination.md, "Auto").
#[test]
fn auto_keeps_the_cell_centres_for_a_plan_near_its_bound() {
    let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/rescue.toml");
    let scn = Scenario::load(&file).expect("maps/rescue.toml");
    assert_eq!(scn.sim.coord_graph, CoordGraphKind::Auto, "the default");
    let plans = Plans::solve(&scn).expect("plans");
    let auto = plan_coordination(&scn, &plans).expect("a plan");
    assert!(!auto.on_lanes);
    assert_eq!(auto.choice, GraphChoice::NearBound);
    assert!(!lanes_worth_trying(auto.plan.makespan, auto.bound_steps));
    let mut centres = scn.clone();
    centres.sim.coord_graph = CoordGraphKind::Centres;
    let alone = plan_coordination(&centres, &plans).expect("a plan on the centres");
    assert_eq!(auto.plan.routes, alone.plan.routes);
}

/// "auto" on a crowded floor: 16 robots on the corridor family (seed 3), whose plan on the
/// centres is far above its bound, get the lanes graph's plan, the very plan "lanes" makes,
/// because it is shorter by more than the gain asked; the mission is clean.
#[test]
fn auto_takes_the_lanes_plan_where_it_is_shorter() {
    let scn = family(Family::Corridor, 3, 16);
    assert_eq!(scn.sim.coord_graph, CoordGraphKind::Auto, "the default");
    let plans = Plans::solve(&scn).expect("plans");
    let auto = plan_coordination(&scn, &plans).expect("a plan");
    let GraphChoice::Compared { centres, lanes } = auto.choice else {
        panic!("both graphs were to be planned: {:?}", auto.choice);
    };
    assert!(
        auto.on_lanes && lanes_better(centres, lanes),
        "{centres} {lanes}"
    );
    assert_eq!(lanes, u64::from(auto.plan.makespan));
    let mut on_centres = scn.clone();
    on_centres.sim.coord_graph = CoordGraphKind::Centres;
    let c = plan_coordination(&on_centres, &plans).expect("centres");
    assert_eq!(centres, u64::from(c.plan.makespan));
    assert!(lanes_worth_trying(c.plan.makespan, c.bound_steps));
    let l = plan_coordination(&with_lanes(scn.clone()), &plans).expect("lanes");
    assert_eq!(auto.plan.routes, l.plan.routes);
    let r = &run_clean(&scn, &plans);
    assert_eq!(r.plan_graph.as_deref(), Some("lanes"));
}

/// "auto" searches lanes, its second opinion, on a quarter of the memory budget
/// (`lanes_budget`), at the edge where that matters: 16 robots on the rooms family's floor
/// of seed 1001, whose lanes plan comes from LaCAM's third attempt after two that run out of
/// budget, and takes about 54 MiB. With the default budget (64 MiB for lanes) "auto" gets the
/// very plan "lanes" makes with 64 MiB; with half the default, "lanes" alone still finds a
/// plan shorter by at least the gain, but "auto", whose second search has 32 MiB, finds none
/// there and keeps the centres' plan.
#[test]
fn auto_searches_lanes_on_a_quarter_of_the_budget() {
    let scn = family(Family::Rooms, 1001, 16);
    let plans = Plans::solve(&scn).expect("plans");
    let states = common::first_states(&scn, &plans);
    let lanes = with_lanes(scn.clone());
    let full = plan_from(&scn, &plans, &states, DEFAULT_MEMORY_BUDGET).expect("auto");
    assert!(
        matches!(full.choice, GraphChoice::Compared { .. }) && full.on_lanes,
        "{:?}",
        full.choice
    );
    assert_eq!(full.attempt, Some(2));
    let quarter = plan_from(&lanes, &plans, &states, lanes_budget(DEFAULT_MEMORY_BUDGET))
        .expect("lanes on a quarter");
    assert_eq!(full.plan.routes, quarter.plan.routes);

    let half = DEFAULT_MEMORY_BUDGET / 2;
    let alone = plan_from(&lanes, &plans, &states, half).expect("lanes on half");
    let auto = plan_from(&scn, &plans, &states, half).expect("auto on half");
    assert_eq!(auto.choice, GraphChoice::LanesFailed, "{:?}", auto.choice);
    assert!(!auto.on_lanes);
    assert!(lanes_better(
        u64::from(auto.plan.makespan),
        u64::from(alone.plan.makespan)
    ));
}

/// The two thresholds of "auto" at their edges, in exact integer arithmetic: lanes are tried
/// above 1.2 times the bound, not at it; a lanes plan is taken at 0.9 of the centres' objective,
/// not above it; a zero bound (every robot at its exit) never tries lanes; the lanes search's
/// budget is a quarter of the whole, at least 32 MiB, at most the whole.
#[test]
fn the_auto_thresholds_hold_at_their_edges() {
    assert!(!lanes_worth_trying(120, 100));
    assert!(lanes_worth_trying(121, 100));
    assert!(!lanes_worth_trying(6, 5));
    assert!(lanes_worth_trying(7, 5));
    assert!(!lanes_worth_trying(0, 0));
    assert!(lanes_worth_trying(1, 0));
    assert!(lanes_better(100, 90));
    assert!(!lanes_better(100, 91));
    assert!(!lanes_better(10, 10));
    assert!(lanes_worth_trying(u32::MAX, u32::MAX / 2));
    // The lanes search's budget: a quarter, never below the replans' 32 MiB, never above the
    // whole.
    assert_eq!(
        lanes_budget(DEFAULT_MEMORY_BUDGET),
        DEFAULT_MEMORY_BUDGET / 4
    );
    assert_eq!(lanes_budget(256 << 20), 64 << 20);
    assert_eq!(lanes_budget(128 << 20), AUTO_LANES_MIN_MEMORY);
    assert_eq!(lanes_budget(129 << 20), (129 << 20) / 4);
    assert_eq!(lanes_budget(32 << 20), 32 << 20);
    assert_eq!(lanes_budget(8 << 20), 8 << 20);
    assert_eq!(lanes_budget(0), 0);
    assert_eq!(lanes_budget(usize::MAX), usize::MAX / 4);
    assert!(!lanes_better(
        u64::from(u32::MAX) * 1000,
        u64::from(u32::MAX) * 1000
    ));
}

/// Where two-way traffic fills both lanes of the rooms family's corridor, LaCAM finds no plan
/// on lanes within its budget (`generate rooms --seed 1000 --robots 32`, BENCHMARKS.md); "auto"
/// then plans on the cell centres, and the mission gets every victim out without contact.
#[test]
fn auto_falls_back_to_the_cell_centres_where_lanes_jam() {
    let mut scn = family(Family::Rooms, 1000, 32);
    scn.sim.coord_graph = CoordGraphKind::Auto;
    let plans = Plans::solve(&scn).expect("plans");
    match plan_coordination(&with_lanes(scn.clone()), &plans) {
        Err(CoordError::Infeasible { exhausted, .. }) => assert!(!exhausted),
        other => panic!("lanes were expected to run out of budget here: {other:?}"),
    }
    let c = plan_coordination(&scn, &plans).expect("a plan on the cell centres");
    assert!(!c.on_lanes);
    assert_eq!(c.choice, GraphChoice::LanesFailed);
    let radii: Vec<f64> = scn.robots.iter().map(|r| r.radius).collect();
    assert_eq!(c.schedule.check_pairwise(&c.graph, &radii, c.margin), None);
    let r = &run_clean(&scn, &plans);
    assert_eq!(r.plan_graph.as_deref(), Some("centres"));
}

/// The edge of the margin: robots standing 1.99 m apart, as two lanes of a corridor hold them
/// (closer than the 2.0 m the cell centres keep, farther than the 1.98 m of lanes). A plan
/// "auto" makes on the centres keeps the lanes graph's margin, so the same robots are not "too
/// close" for it; asked for the centres alone, they are.
#[test]
fn auto_on_the_centres_keeps_the_lanes_margin() {
    let (w, h) = (16usize, 16usize);
    let cells: Vec<Cell> = (0..w * h)
        .map(|i| {
            let (c, r) = (i % w, i / w);
            if c == 0 || r == 0 || c == w - 1 || r == h - 1 {
                Cell::Occupied
            } else {
                Cell::Free
            }
        })
        .collect();
    let grid = OccupancyGrid::new(w, h, 1.0, [0.0, 0.0], cells).expect("grid");
    // Centres at least 1 m (radius 0.8 + inflation 0.2) from every wall square.
    let admissible: Vec<bool> = (0..w * h)
        .map(|i| (2..w - 2).contains(&(i % w)) && (2..h - 2).contains(&(i / w)))
        .collect();
    let cost = vec![0.0; w * h];
    let goals = [
        GoalInput {
            name: "west",
            position: [2.5, 7.5],
            cost: &cost,
        },
        GoalInput {
            name: "east",
            position: [13.5, 7.5],
            cost: &cost,
        },
    ];
    let robot = |name: &str, p: [f64; 2], exit: usize| RobotInput {
        name: name.to_string(),
        position: Some(p),
        radius: 0.8,
        victims: Vec::new(),
        exit,
        rank: usize::MAX,
        parks: false,
    };
    let robots = [robot("r1", [7.5, 6.5], 0), robot("r2", [7.5, 8.49], 1)];
    let lanes = Lanes {
        clearance: 1.0,
        unknown_is_free: false,
    };
    // A budget too small for any LaCAM search: the plan comes from the centres' fallbacks.
    let cfg = CoordConfig {
        memory_budget: 1,
        lanes: Some(lanes),
        centres_fallback: true,
        ..CoordConfig::default()
    };
    let c = Coordination::plan(&grid, &admissible, &goals, &robots, cfg).expect("a plan");
    assert!(!c.on_lanes);
    assert!((c.margin - (0.4 - rescue_sim::coord::lanes::LANE_SLACK)).abs() < 1e-12);
    assert_eq!(
        c.schedule.check_pairwise(&c.graph, &[0.8, 0.8], c.margin),
        None
    );
    let centres = CoordConfig {
        lanes: None,
        centres_fallback: false,
        ..cfg
    };
    match Coordination::plan(&grid, &admissible, &goals, &robots, centres) {
        Err(CoordError::StartsTooClose { distance, .. }) => {
            assert!((distance - 1.99).abs() < 1e-9)
        }
        other => panic!("1.99 m apart is too close on the centres alone: {other:?}"),
    }
}
