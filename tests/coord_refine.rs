//! The search on the joint plan (`sim.coord_refine`, `coord::lns`, issue 21): it never makes a
//! plan worse by its objective, its plans keep the transition rule (every conflicting pair of
//! visits ordered; `coord_families.rs` checks the rule step by step from the routes, with the
//! default search on) and execute without contact, the same problem gives the same plan, and it
//! also shortens the one-after-another fallback.

mod common;

use rayon::prelude::*;

use rescue_sim::coord::Coordination;
use rescue_sim::generate::family::{generate, Family};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::{Objective, Scenario};
use rescue_sim::sim::{plan_coordination, plan_from, run_seeds, Prepared};

fn family(kind: Family, seed: u64, robots: usize, refine: u32) -> Scenario {
    let g = generate(kind, seed, robots).unwrap_or_else(|e| panic!("{e}"));
    let mut scn = g.scenario().unwrap_or_else(|e| panic!("{}: {e}", g.name));
    scn.sim.coord_refine = refine;
    // Without the straightening pass of the straight drives (each robot planned again once,
    // which is a search on the plan of its own): these tests compare the neighbourhoods' plan
    // with LaCAM's.
    scn.sim.shortcuts = false;
    // On one graph: "auto" (the default) may choose the other graph for the plain and the
    // refined plan of the same problem, and these tests compare two plans of one search.
    scn.sim.coord_graph = rescue_sim::scenario::CoordGraphKind::Centres;
    scn
}

/// (makespan, sum of exit steps) of a plan.
fn cost(c: &Coordination) -> (u32, u64) {
    let soc = c.plan.exits.iter().map(|e| e.map_or(0, u64::from)).sum();
    (c.plan.makespan, soc)
}

fn assert_ordered(c: &Coordination, scn: &Scenario) {
    let radii: Vec<f64> = scn.robots.iter().map(|r| r.radius).collect();
    assert_eq!(
        c.schedule.check_pairwise(&c.graph, &radii, c.margin),
        None,
        "{}: two conflicting visits are not ordered",
        scn.name
    );
}

/// On every family at 8 and 16 robots: the refined plan is no worse than the plan found, by
/// either objective, and strictly better somewhere; its missions complete without contact.
#[test]
fn refined_plans_are_never_worse_and_run_clean() {
    let mut cases = Vec::new();
    for kind in Family::SOLVABLE {
        for n in [8, 16] {
            for objective in [Objective::Makespan, Objective::SumOfTimes] {
                cases.push((kind, 700 + n as u64, n, objective));
            }
        }
    }
    let gains: Vec<bool> = cases
        .par_iter()
        .map(|&(kind, seed, n, objective)| {
            let mut plain = family(kind, seed, n, 0);
            plain.tasks.objective = objective;
            let mut refined = plain.clone();
            refined.sim.coord_refine = 200;
            let plans = Plans::solve(&plain).expect("plans");
            let a = plan_coordination(&plain, &plans).expect("a plan");
            let b = plan_coordination(&refined, &plans).expect("a plan");
            let (ka, kb) = (cost(&a), cost(&b));
            let better_or_same = match objective {
                Objective::Makespan => kb <= ka,
                Objective::SumOfTimes => (kb.1, kb.0) <= (ka.1, ka.0),
            };
            assert!(
                better_or_same,
                "{} {objective:?}: {ka:?} -> {kb:?}",
                plain.name
            );
            assert_eq!(b.plan.refined.makespan, (ka.0, kb.0), "{}", plain.name);
            assert!(b.plan.refined.improved <= b.plan.refined.iterations);
            assert_ordered(&b, &refined);
            let prepared = std::sync::Arc::new(Prepared::new(&refined, &plans));
            for r in run_seeds(&refined, &plans, &prepared, 1..=2, None) {
                common::assert_clean(&r);
            }
            kb < ka
        })
        .collect();
    assert!(
        gains.iter().filter(|&&g| g).count() * 2 >= gains.len(),
        "the search improved only {} of {} plans",
        gains.iter().filter(|&&g| g).count(),
        gains.len()
    );
}

/// The same problem gives the same refined plan.
#[test]
fn refined_plans_are_deterministic() {
    let scn = family(Family::Rooms, 4, 12, 200);
    let plans = Plans::solve(&scn).expect("plans");
    let a = plan_coordination(&scn, &plans).expect("plan");
    let b = plan_coordination(&scn, &plans).expect("plan");
    assert_eq!(a.plan.routes, b.plan.routes);
    assert_eq!(a.plan.exits, b.plan.exits);
    assert_eq!(a.schedule.deps, b.schedule.deps);
    assert!(a.plan.refined.improved > 0, "{:?}", a.plan.refined);
}

/// With a search budget too small for LaCAM, the robots are planned one after another, each
/// against the routes before it (the prioritized fallback): robots whose routes do not meet
/// drive at once in the plan, so it stays within twice the plan's bound (8 robots served one
/// at a time would take about 8 times it); the search on the plan never makes it worse, and
/// it executes in order.
#[test]
fn the_fallback_plan_drives_robots_at_once_and_is_refined_too() {
    let scn = family(Family::Warehouse, 9, 8, 200);
    let plans = Plans::solve(&scn).expect("plans");
    let states = common::first_states(&scn, &plans);
    let tiny = 4 << 10;
    let mut plain = scn.clone();
    plain.sim.coord_refine = 0;
    let a = plan_from(&plain, &plans, &states, tiny).expect("the fallback plans");
    let b = plan_from(&scn, &plans, &states, tiny).expect("the fallback plans");
    assert_eq!(
        (a.plan.method, b.plan.method),
        ("prioritized", "prioritized")
    );
    assert!(
        b.plan.makespan <= a.plan.makespan,
        "{} -> {}",
        a.plan.makespan,
        b.plan.makespan
    );
    assert!(
        a.plan.makespan < 2 * a.bound_steps,
        "{} steps against a bound of {} steps",
        a.plan.makespan,
        a.bound_steps
    );
    assert_ordered(&b, &scn);
}

/// With straight drives on, the straightening pass (every robot planned again in turn,
/// preferring the line; `Refine::straighten`) never makes a plan worse by either objective,
/// with or without the neighbourhoods before it, and its plans keep the transition rule's
/// order.
#[test]
fn straightened_plans_are_never_worse() {
    let cases: Vec<(Family, usize, u32)> = Family::SOLVABLE
        .into_iter()
        .flat_map(|k| [(k, 8, 0), (k, 16, 200)])
        .collect();
    cases.par_iter().for_each(|&(kind, n, refine)| {
        let plain = family(kind, 720 + n as u64, n, refine);
        let mut straight = plain.clone();
        straight.sim.shortcuts = true;
        let plans = Plans::solve(&plain).expect("plans");
        let a = plan_coordination(&plain, &plans).expect("a plan");
        let b = plan_coordination(&straight, &plans).expect("a plan");
        let (ka, kb) = (cost(&a), cost(&b));
        assert!(
            kb.0 <= ka.0 && kb.1 <= ka.1,
            "{} (refine {refine}): {ka:?} -> {kb:?}",
            plain.name
        );
        assert_ordered(&b, &straight);
    });
}
