//! Planned coordination on generated families of floors (not on layouts drawn for the tests):
//! every mission succeeds with no deadlock and no contact, the schedule orders every pair of
//! conflicting visits, and the infeasible family is reported as infeasible, never as a deadlock.

mod common;

use rayon::prelude::*;

use rescue_sim::coord::CoordError;
use rescue_sim::generate::family::{generate, Family};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{
    plan_coordination, run_seeds, Mission, MissionOptions, MissionReport, Prepared,
};
use rescue_sim::viz::NoopRecorder;

fn scenario(kind: Family, seed: u64, robots: usize) -> Scenario {
    let g = generate(kind, seed, robots).unwrap_or_else(|e| panic!("{e}"));
    g.scenario().unwrap_or_else(|e| panic!("{}: {e}", g.name))
}

/// Runs `seeds` missions of one generated scenario (one floor); returns the reports.
fn missions(scn: &Scenario, seeds: std::ops::Range<u64>) -> Vec<MissionReport> {
    let plans = Plans::solve(scn).expect("plans");
    let prepared = std::sync::Arc::new(Prepared::new(scn, &plans));
    let coord = prepared
        .coordination()
        .unwrap_or_else(|| panic!("{}: {:?}", scn.name, prepared.coordination_error()))
        .clone();
    let radii: Vec<f64> = scn.robots.iter().map(|r| r.radius).collect();
    assert_eq!(
        coord
            .schedule
            .check_pairwise(&coord.graph, &radii, coord.margin),
        None,
        "{}: two conflicting visits are not ordered by the schedule",
        scn.name
    );
    // The plan's critical path (a depth-first longest path over the temporal plan graph)
    // against stepping the schedule in time, and between the single-robot bound and the
    // plan's own makespan.
    let ends: Vec<usize> = coord
        .schedule
        .routes
        .iter()
        .map(|r| r.len().saturating_sub(1))
        .collect();
    let critical = coord.schedule.critical_steps(&ends).expect("no cycle");
    assert_eq!(
        Some(critical),
        coord.schedule.asap_steps(&ends),
        "{}",
        scn.name
    );
    assert!(
        coord.bound_steps <= critical && critical <= coord.plan.makespan,
        "{}: bound {} critical {critical} makespan {}",
        scn.name,
        coord.bound_steps,
        coord.plan.makespan
    );
    let reports = run_seeds(scn, &plans, &prepared, seeds, None);
    for r in &reports {
        let (b, c, m) = (
            r.bound_s.unwrap(),
            r.plan_critical_s.unwrap(),
            r.plan_makespan_s.unwrap(),
        );
        // Robots leave within the exit radius of the exit vertex: a step before it at most.
        let step = coord.graph.cell / scn.sim.max_speed;
        assert!(
            b <= c + step + 1e-9 && c <= m + 1e-9,
            "{}: {b} {c} {m}",
            scn.name
        );
        for x in &r.robots {
            let w = x.wait_s.unwrap();
            assert!(
                (0.0..=r.sim_time_s + 1e-9).contains(&w),
                "{}: wait {w}",
                scn.name
            );
        }
        assert!(r.replans.is_some() && r.rounds.is_some() && r.replan_time_s.is_some());
    }
    reports
}

/// 4 families x N in {2, 3, 4, 8, 16} x 3 floors x 4 seeds = 240 missions.
#[test]
fn every_family_and_robot_count_completes_without_contact() {
    let mut cases = Vec::new();
    for kind in Family::SOLVABLE {
        for n in [2, 3, 4, 8, 16] {
            for floor in 0..3u64 {
                cases.push((kind, n, 100 + floor * 7 + n as u64));
            }
        }
    }
    let reports: Vec<MissionReport> = cases
        .par_iter()
        .flat_map(|&(kind, n, seed)| missions(&scenario(kind, seed, n), 1..5))
        .collect();
    assert_eq!(reports.len(), 240);
    for r in &reports {
        common::assert_clean(r);
    }
}

#[test]
fn dead_end_head_on_is_reported_infeasible_before_and_during_the_mission() {
    for seed in 1..=5 {
        let scn = scenario(Family::DeadEnd, seed, 2);
        let plans = Plans::solve(&scn).expect("plans");
        match plan_coordination(&scn, &plans) {
            Err(CoordError::Infeasible {
                robots,
                starts,
                exhausted,
                ..
            }) => {
                assert!(
                    exhausted,
                    "seed {seed}: the search must prove it, not run out of budget"
                );
                assert_eq!(robots, vec!["r1".to_string(), "r2".to_string()]);
                let own: Vec<[f64; 2]> = scn.robots.iter().map(|r| r.start).collect();
                assert_eq!(
                    starts, own,
                    "seed {seed}: the starts named are the robots' own"
                );
            }
            other => panic!("seed {seed}: expected infeasible, got {other:?}"),
        }
        let r = Mission::new(&scn, &plans, MissionOptions::default()).run(&mut NoopRecorder);
        let why = r.failure.clone().unwrap_or_default();
        assert!(!r.success && !r.deadlock, "seed {seed}: {r:?}");
        // Who cannot pass whom, from where they start; then where the search left them.
        let [a, b] = [scn.robots[0].start, scn.robots[1].start];
        let head = format!(
            "infeasible: r1 (start [{:.1}, {:.1}]) and r2 (start [{:.1}, {:.1}]) cannot pass each other: no joint plan exists",
            a[0], a[1], b[0], b[1]
        );
        assert!(why.starts_with(&head), "{why}\nexpected: {head}");
        let deepest = why
            .split_once("; most advanced configuration searched: r1 at [")
            .unwrap_or_else(|| panic!("{why}"))
            .1;
        assert!(deepest.contains("], r2 at ["), "{why}");
        assert!(
            r.sim_time_s < 1.0,
            "an infeasible mission ends at once, not by the watchdog"
        );
    }
}

#[test]
fn a_corridor_with_passing_places_is_feasible_where_a_dead_end_is_not() {
    // The same one-lane width: the niches are what makes the difference.
    let scn = scenario(Family::Corridor, 9, 2);
    let plans = Plans::solve(&scn).expect("plans");
    let c = plan_coordination(&scn, &plans).expect("a corridor with niches has a joint plan");
    assert!(c.plan.makespan > 0);
}

#[test]
fn joint_plans_are_deterministic() {
    let scn = scenario(Family::Rooms, 4, 8);
    let plans = Plans::solve(&scn).expect("plans");
    let a = plan_coordination(&scn, &plans).expect("plan");
    let b = plan_coordination(&scn, &plans).expect("plan");
    assert_eq!(a.plan.routes, b.plan.routes);
    assert_eq!(a.schedule.deps, b.schedule.deps);
}

#[test]
fn generated_scenarios_are_the_same_for_the_same_seed_and_differ_across_seeds() {
    let a = generate(Family::Warehouse, 3, 8).unwrap();
    let b = generate(Family::Warehouse, 3, 8).unwrap();
    let c = generate(Family::Warehouse, 4, 8).unwrap();
    assert_eq!(a.map_text, b.map_text);
    assert_eq!(a.toml, b.toml);
    assert!(a.map_text != c.map_text || a.toml != c.toml);
}

/// Every step of a joint plan keeps the transition rule, checked here from the plan's routes and
/// exit steps alone (independently of the search's own check): each robot stays or moves to a
/// neighbour, never comes back in, and for every two robots in the building the places after
/// the step, and each one's place before against the other's after, are `r_i + r_j + margin`
/// apart. Returns the plan's immediate reversals (a robot at `u`, `v`, `u` on three stops).
fn check_rule(c: &rescue_sim::coord::Coordination, name: &str) -> usize {
    let plan = &c.plan;
    let n = plan.routes.len();
    let at = |i: usize, t: u32| -> Option<u32> {
        if plan.exits[i].is_none_or(|e| t >= e) {
            return None;
        }
        plan.routes[i]
            .iter()
            .take_while(|s| s.t <= t)
            .last()
            .map(|s| s.v)
    };
    for t in 0..plan.makespan {
        let before: Vec<Option<u32>> = (0..n).map(|i| at(i, t)).collect();
        let after: Vec<Option<u32>> = (0..n).map(|i| at(i, t + 1)).collect();
        for i in 0..n {
            if let (Some(a), Some(b)) = (before[i], after[i]) {
                assert!(
                    a == b || c.graph.adjacent(a, b),
                    "{name}: robot {i} jumps at step {t}"
                );
            }
            assert!(
                !(before[i].is_none() && after[i].is_some()),
                "{name}: robot {i} comes back in at step {t}"
            );
        }
        for i in 0..n {
            for j in i + 1..n {
                let d = c.radii[i] + c.radii[j] + c.margin;
                let far = |u: Option<u32>, v: Option<u32>| match (u, v) {
                    (Some(u), Some(v)) => {
                        let (p, q) = (c.graph.point(u), c.graph.point(v));
                        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() >= d
                    }
                    _ => true,
                };
                assert!(
                    far(after[i], after[j]) && far(before[i], after[j]) && far(after[i], before[j]),
                    "{name}: robots {i} and {j} too close across step {t}"
                );
            }
        }
    }
    plan.routes
        .iter()
        .map(|r| r.windows(3).filter(|w| w[0].v == w[2].v).count())
        .sum()
}

/// Joint plans keep the transition rule after their needless loops are taken out
/// (`lacam::remove_loops`), on every family at growing robot counts, and the loops are gone:
/// the 16-robot rooms floor of seed 1000 had 738 immediate reversals before, 53 after (two robots
/// stepping between two vertices 240 times each while they waited).
#[test]
fn plans_keep_the_transition_rule_with_their_loops_taken_out() {
    let mut cases = Vec::new();
    for kind in Family::SOLVABLE {
        for n in [4, 8, 16, 24] {
            cases.push((kind, 1000 + n as u64, n));
        }
    }
    cases.push((Family::Rooms, 1000, 16));
    let reversals: Vec<usize> = cases
        .par_iter()
        .map(|&(kind, seed, n)| {
            let scn = scenario(kind, seed, n);
            let plans = Plans::solve(&scn).expect("plans");
            let c = plan_coordination(&scn, &plans).unwrap_or_else(|e| panic!("{}: {e}", scn.name));
            check_rule(&c, &scn.name)
        })
        .collect();
    let rooms16 = *reversals.last().unwrap();
    assert!(
        rooms16 < 200,
        "rooms-s1000-n16: {rooms16} immediate reversals"
    );
}

/// FNV-1a of `generate warehouse --seed 1000 --robots 128`'s map and scenario before the family
/// went past 128 robots.
const MAP_128: u64 = 0xb149_94d3_6fd6_3af7;
const TOML_128: u64 = 0xa292_d05f_cc80_ea48;

/// The warehouse family lays out up to 256 robots (issue 21: it stopped at 128), each robot and
/// victim on an admissible cell of a floor that validates, and at 128 robots and fewer the
/// same floors as before the limit moved (the FNV-1a of seed 1000's map and scenario at 128
/// robots, recorded before the change).
#[test]
fn the_warehouse_family_lays_out_256_robots_and_keeps_its_smaller_floors() {
    for (n, seed) in [(129, 1000u64), (200, 1001), (256, 1000), (256, 1002)] {
        let g = generate(Family::Warehouse, seed, n).unwrap_or_else(|e| panic!("{e}"));
        let scn = g.scenario().unwrap_or_else(|e| panic!("{}: {e}", g.name));
        assert_eq!(scn.robots.len(), n);
        assert_eq!(scn.victims.len(), n);
        let (w, h) = (scn.grid.width() as f64, scn.grid.height() as f64);
        assert!(w < 320.0 && h < 80.0, "{}: {w} x {h} m", g.name);
    }
    let fnv = |s: &str| {
        s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        })
    };
    let g = generate(Family::Warehouse, 1000, 128).unwrap();
    assert_eq!(
        (fnv(&g.map_text), fnv(&g.toml)),
        (MAP_128, TOML_128),
        "the 128-robot warehouse of seed 1000 changed"
    );
    assert!(generate(Family::Warehouse, 1, 257).is_err());
}

#[test]
fn starts_closer_than_the_coordination_distance_are_an_error_naming_both_robots() {
    // The dead-end family is a straight one-lane corridor along y = 2.5 (r1 at x = 6.5): moving
    // r2 to x = 8.4 puts it on an admissible cell, 1.9 m from r1, less than 0.8 + 0.8 + 0.4.
    let g = generate(Family::DeadEnd, 2, 2).unwrap();
    let scn0 = g.scenario().unwrap();
    let p = scn0.robots[0].start;
    let old = format!(
        "start = [{:.1}, {:.1}]",
        scn0.robots[1].start[0], scn0.robots[1].start[1]
    );
    let mut g2 = g.clone();
    g2.toml = g.toml.replacen(
        &old,
        &format!("start = [{:.1}, {:.1}]", p[0] + 1.9, p[1]),
        1,
    );
    let scn = g2.scenario().expect("the moved start is admissible");
    let plans = Plans::solve(&scn).expect("plans");
    match plan_coordination(&scn, &plans) {
        Err(e @ CoordError::StartsTooClose { .. }) => {
            let m = e.to_string();
            assert!(
                m.contains("r1") && m.contains("r2") && m.contains("sim.coord_margin"),
                "{m}"
            );
        }
        other => panic!("expected StartsTooClose, got {other:?}"),
    }
}

#[test]
fn planned_missions_are_deterministic_bit_for_bit() {
    let scn = scenario(Family::Crowd, 7, 8);
    let plans = Plans::solve(&scn).expect("plans");
    let run = || {
        let mut rec = rescue_sim::viz::MemoryRecorder::default();
        let r = Mission::new(
            &scn,
            &plans,
            MissionOptions {
                seed: Some(3),
                ..Default::default()
            },
        )
        .run(&mut rec);
        let bits: Vec<u64> = rec
            .frames
            .iter()
            .flat_map(|f| {
                f.robots
                    .iter()
                    .flat_map(|r| [r.position[0].to_bits(), r.position[1].to_bits()])
            })
            .collect();
        (r.sim_time_s.to_bits(), rec.events.len(), bits)
    };
    let (a, b) = (run(), run());
    assert!(!a.2.is_empty());
    assert_eq!(a, b, "same scenario and seed, same run");
}

/// Regression (review B1): the `Strict` push heuristic, run by itself on crowded floors, gives
/// plans whose every pair of conflicting visits is ordered.
#[test]
fn the_strict_heuristic_alone_keeps_the_transition_rule() {
    use rescue_sim::coord::lacam::{solve, AgentSpec, GoalField, Problem, PushMode};
    use rescue_sim::coord::{CoordGraph, Schedule};
    for (kind, seed, n) in [
        (Family::Crowd, 3, 16),
        (Family::Rooms, 4, 12),
        (Family::Corridor, 6, 8),
    ] {
        let scn = scenario(kind, seed, n);
        let adm = scn.admissible_mask();
        let goals: Vec<[f64; 2]> = scn
            .victims
            .iter()
            .map(|v| v.position)
            .chain(scn.exits.iter().map(|e| e.position))
            .collect();
        let anchors: Vec<[f64; 2]> = goals
            .iter()
            .copied()
            .chain(scn.robots.iter().map(|r| r.start))
            .collect();
        let graph = CoordGraph::new(&scn.grid, &adm, &anchors);
        let fields: Vec<GoalField> = goals
            .iter()
            .map(|&g| {
                let v = graph.vertex_at(&scn.grid, g);
                GoalField {
                    vertex: v,
                    hops: graph.hops_to(v),
                    tie: vec![0.0; graph.len()],
                }
            })
            .collect();
        let plans = rescue_sim::plans::Plans::solve(&scn).expect("plans");
        let trips = rescue_sim::tasks::initial_trips(&scn, &plans);
        let agents: Vec<AgentSpec> = scn
            .robots
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let t = trips[k]
                    .as_ref()
                    .expect("a family gives every robot a victim");
                AgentSpec {
                    radius: r.radius,
                    start: graph.vertex_at(&scn.grid, r.start),
                    victims: t.victims.clone(),
                    exit: scn.victims.len() + t.exit,
                    priority: (n - k) as f64 / (n + 1) as f64,
                    parks: false,
                }
            })
            .collect();
        let problem = Problem {
            graph: &graph,
            goals: &fields,
            agents,
            margin: 0.4,
            memory_budget: 64 << 20,
            push: PushMode::Strict,
            refine: rescue_sim::coord::lns::Refine::OFF,
            ties: Default::default(),
        };
        if let Ok(plan) = solve(&problem) {
            let radii: Vec<f64> = scn.robots.iter().map(|r| r.radius).collect();
            let sched = Schedule::new(&graph, &plan, &radii, 0.4);
            assert_eq!(
                sched.check_pairwise(&graph, &radii, 0.4),
                None,
                "{}",
                scn.name
            );
        }
    }
}

/// Regression (review B2): with pick-up and exit radii below the stop tolerance, robots hold on
/// the exact victim and exit positions instead of driving past them.
#[test]
fn tiny_pickup_and_exit_radii_still_complete() {
    let mut scn = scenario(Family::Rooms, 2, 4);
    scn.sim.pickup_radius = 0.05;
    scn.sim.exit_radius = 0.05;
    let reports = missions(&scn, 1..3);
    for r in &reports {
        common::assert_clean(r);
    }
}
