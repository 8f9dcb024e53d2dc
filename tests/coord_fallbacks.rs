//! The joint planner's fallbacks when LaCAM's search runs out of budget
//! (`docs/coordination.md`): prioritized planning, then the one-after-another plan. On random
//! small rooms with random starts, victims and exits, packed so that both fallbacks fail
//! sometimes:
//! - without parking robots, the prioritized plan exists exactly where the one-after-another
//!   plan does (the argument in the docs: each asks of the robot served next a route clear of
//!   the starts still waiting), and on these rooms it is never longer;
//! - every plan either gives keeps the transition rule, checked here from its routes alone (an
//!   oracle independent of the planner's own check): moves to neighbours only, every two robots
//!   in the building at least the coordination distance apart at each step and across it, the
//!   victims visited in order, each robot out by its exit.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rescue_sim::coord::lacam::{self, AgentSpec, GoalField, JointPlan, Problem, PushMode, Ties};
use rescue_sim::coord::lns::Refine;
use rescue_sim::coord::CoordGraph;
use rescue_sim::geom::dist;
use rescue_sim::map::{Cell, OccupancyGrid};

const RADIUS: f64 = 0.8;
const MARGIN: f64 = 0.4;

struct Case {
    graph: CoordGraph,
    goals: Vec<GoalField>,
    agents: Vec<AgentSpec>,
}

/// A `w` x `h` room of 1 m cells, walled round, with a few pillars, `n` robots at starts at
/// least the coordination distance apart, one victim each for half of them, and two exits.
fn case(seed: u64, w: usize, h: usize, n: usize) -> Option<Case> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cells = vec![Cell::Free; w * h];
    for y in 0..h {
        for x in 0..w {
            if x == 0 || y == 0 || x == w - 1 || y == h - 1 || rng.random_bool(0.06) {
                cells[y * w + x] = Cell::Occupied;
            }
        }
    }
    let grid = OccupancyGrid::new(w, h, 1.0, [0.0, 0.0], cells.clone()).ok()?;
    let admissible: Vec<bool> = cells.iter().map(|&c| c == Cell::Free).collect();
    let free: Vec<[f64; 2]> = (0..w * h)
        .filter(|&i| admissible[i])
        .map(|i| [(i % w) as f64 + 0.5, (i / w) as f64 + 0.5])
        .collect();
    let d = 2.0 * RADIUS + MARGIN;
    let mut starts: Vec<[f64; 2]> = Vec::new();
    for _ in 0..50 * n {
        if starts.len() == n {
            break;
        }
        let p = free[rng.random_range(0..free.len())];
        if starts.iter().all(|&q| dist(p, q) >= d) {
            starts.push(p);
        }
    }
    if starts.len() < n {
        return None;
    }
    let exits = [free[0], free[free.len() - 1]];
    let victims: Vec<[f64; 2]> = (0..n / 2)
        .map(|_| free[rng.random_range(0..free.len())])
        .collect();
    let anchors: Vec<[f64; 2]> = victims
        .iter()
        .chain(&exits)
        .chain(&starts)
        .copied()
        .collect();
    let graph = CoordGraph::new(&grid, &admissible, &anchors);
    let mut goals = Vec::new();
    for &p in victims.iter().chain(&exits) {
        let v = graph.vertex_at(&grid, p);
        goals.push(GoalField {
            vertex: v,
            hops: graph.hops_to(v),
            tie: vec![0.0; graph.len()],
        });
    }
    let nv = victims.len();
    let mut agents = Vec::new();
    for (i, &p) in starts.iter().enumerate() {
        let start = graph.vertex_at(&grid, p);
        let trip: Vec<usize> = if i < nv { vec![i] } else { Vec::new() };
        let exit = nv + rng.random_range(0..2usize);
        // Every goal of the trip reachable, else the case is not a planning problem.
        let mut at = start;
        for &g in trip.iter().chain(std::iter::once(&exit)) {
            if goals[g].hops[at as usize] == u32::MAX {
                return None;
            }
            at = goals[g].vertex;
        }
        agents.push(AgentSpec {
            radius: RADIUS,
            start,
            victims: trip,
            exit,
            priority: (n - i) as f64 / (n + 1) as f64,
            parks: false,
        });
    }
    Some(Case {
        graph,
        goals,
        agents,
    })
}

fn problem(c: &Case, refine: Refine) -> Problem<'_> {
    Problem {
        graph: &c.graph,
        goals: &c.goals,
        agents: c.agents.clone(),
        margin: MARGIN,
        memory_budget: 1 << 20,
        push: PushMode::StepAside,
        refine,
        ties: Ties::Policy,
    }
}

/// Where robot `i` stands at step `t` (`None`: out).
fn at(plan: &JointPlan, i: usize, t: u32) -> Option<u32> {
    if plan.exits[i].is_some_and(|e| t >= e) {
        return None;
    }
    plan.routes[i].iter().rev().find(|s| s.t <= t).map(|s| s.v)
}

/// The transition rule and the trips, from the plan's routes alone.
fn check(c: &Case, plan: &JointPlan, what: &str) {
    let g = &c.graph;
    let d = 2.0 * RADIUS + MARGIN;
    for (i, a) in c.agents.iter().enumerate() {
        let route = &plan.routes[i];
        assert_eq!(route[0].v, a.start, "{what}: robot {i} starts elsewhere");
        for w in route.windows(2) {
            assert!(g.adjacent(w[0].v, w[1].v), "{what}: robot {i} jumps");
            assert!(w[0].t < w[1].t, "{what}: robot {i}'s times do not grow");
        }
        let mut k = 0;
        for &v in a.victims.iter().map(|&goal| &c.goals[goal].vertex) {
            k += route[k..]
                .iter()
                .position(|s| s.v == v)
                .unwrap_or_else(|| panic!("{what}: robot {i} misses its victim"));
        }
        let exit = c.goals[a.exit].vertex;
        assert_eq!(route.last().map(|s| s.v), Some(exit), "{what}: robot {i}");
        let out = plan.exits[i].unwrap_or_else(|| panic!("{what}: robot {i} never leaves"));
        assert!(route.last().is_some_and(|s| s.t < out), "{what}: robot {i}");
    }
    let n = c.agents.len();
    for t in 0..plan.makespan {
        for i in 0..n {
            for j in 0..n {
                if i == j {
                    continue;
                }
                // Now against now and now against next (the other way round is the pair j, i).
                for (ti, tj) in [(t, t), (t, t + 1)] {
                    if let (Some(u), Some(v)) = (at(plan, i, ti), at(plan, j, tj)) {
                        let gap = dist(g.point(u), g.point(v));
                        assert!(
                            gap >= d - 1e-9,
                            "{what}: robots {i} and {j} {gap:.2} m apart at steps {ti}/{tj}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn prioritized_plans_exist_exactly_where_one_after_another_ones_do_and_keep_the_rule() {
    let (mut cases, mut both, mut neither) = (0, 0, 0);
    for seed in 0..160u64 {
        let n = 3 + (seed % 6) as usize;
        let Some(c) = case(seed, 9 + (seed % 4) as usize, 8, n) else {
            continue;
        };
        cases += 1;
        let p = problem(&c, Refine::OFF);
        let sequential = lacam::sequential(&p);
        let prioritized = lacam::prioritized(&p);
        match (&sequential, &prioritized) {
            (Some(s), Some(q)) => {
                both += 1;
                check(&c, s, &format!("seed {seed}, one after another"));
                check(&c, q, &format!("seed {seed}, prioritized"));
                assert!(
                    q.makespan <= s.makespan,
                    "seed {seed}: prioritized {} steps, one after another {}",
                    q.makespan,
                    s.makespan
                );
            }
            (None, None) => neither += 1,
            (s, q) => panic!(
                "seed {seed}: one after another {}, prioritized {}",
                s.is_some(),
                q.is_some()
            ),
        }
        // The search on the plan keeps the rule on the prioritized plan too.
        let refined = problem(
            &c,
            Refine {
                iterations: 20,
                ..Refine::OFF
            },
        );
        if let Some(q) = lacam::prioritized(&refined) {
            check(&c, &q, &format!("seed {seed}, prioritized and refined"));
        }
    }
    // The rooms are packed enough that both outcomes occur.
    assert!(cases >= 100, "{cases} cases");
    assert!(
        both >= 20 && neither >= 20,
        "both {both}, neither {neither}"
    );
}
