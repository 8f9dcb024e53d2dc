//! The specialised kernels against the generic backup, bit for bit: the paper model's
//! temporally blocked Jacobi kernel (several sweeps per pass, two threads with overlapped rows,
//! AVX-512 where the CPU has it) and the shortest model's compact, level-parallel ordered sweep.
//! Same sweeps, same residual after every sweep, same values and greedy policy, on maps of odd
//! sizes, goals on edges, corners and inside, passes of every length (tile edges), and on every
//! scenario in `maps/`; `Plans::solve` (all goals together) equals `plan_goal` goal by goal.
mod common;

use common::XorShift;
use rescue_sim::generate::floors::rooms_and_doors;
use rescue_sim::mdp::{
    ActionSet, GridMdp, Model, Policy, Solution, SolverOptions, StopRule, Sweep, ValueIteration,
};
use rescue_sim::plans::{plan_goal, Plans};
use rescue_sim::scenario::{ModelKind, Scenario};

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn bits32(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Solves and returns the solution with the residual of every sweep (as bits).
fn run(mdp: &GridMdp, o: SolverOptions) -> (Solution, Vec<u64>) {
    let mut trace = Vec::new();
    let sol = ValueIteration::new(o)
        .solve(mdp, |k, r| {
            assert_eq!(k, trace.len() + 1, "sweeps are reported in order");
            trace.push(r.to_bits());
        })
        .unwrap();
    (sol, trace)
}

fn same(mdp: &GridMdp, a: &(Solution, Vec<u64>), b: &(Solution, Vec<u64>), label: &str) {
    assert_eq!(a.0.sweeps, b.0.sweeps, "{label}: sweeps");
    assert_eq!(a.1, b.1, "{label}: residuals");
    assert_eq!(a.0.residual.to_bits(), b.0.residual.to_bits(), "{label}");
    assert_eq!(bits(&a.0.values), bits(&b.0.values), "{label}: values");
    assert_eq!(
        Policy::greedy(mdp, &a.0).raw(),
        Policy::greedy(mdp, &b.0).raw(),
        "{label}: policy"
    );
}

/// A random grid: walls of random density, some rectangles, goal at `goal` (made free).
fn random_mask(w: usize, h: usize, seed: u64, goal: (usize, usize)) -> Vec<bool> {
    let mut rng = XorShift::new(seed);
    let mut blocked: Vec<bool> = (0..w * h).map(|_| rng.unit() < 0.12).collect();
    for _ in 0..(w * h / 200).max(1) {
        let (c, r) = (rng.unit() * w as f64, rng.unit() * h as f64);
        let (c, r) = (c as usize, r as usize);
        for rr in r..(r + 3).min(h) {
            for cc in c..(c + 5).min(w) {
                blocked[rr * w + cc] = true;
            }
        }
    }
    blocked[goal.1 * w + goal.0] = false;
    blocked
}

fn paper(w: usize, h: usize, blocked: Vec<bool>, goal: (usize, usize), slip: f64) -> GridMdp {
    GridMdp::new(
        w,
        h,
        0.5,
        blocked,
        goal,
        ActionSet::Four,
        slip,
        Model::Paper {
            goal_reward: 10_000.0,
        },
        0.9,
    )
    .unwrap()
}

fn shortest(w: usize, h: usize, blocked: Vec<bool>, goal: (usize, usize)) -> GridMdp {
    GridMdp::new(
        w,
        h,
        0.5,
        blocked,
        goal,
        ActionSet::Four,
        0.1,
        Model::Shortest {
            crash_cost: 5_000.0,
            slip_crash: false,
        },
        1.0,
    )
    .unwrap()
}

/// The goals tried on a `w x h` grid: corners, edges, the goal column at the first and last
/// interior columns, and inside.
fn goals(w: usize, h: usize) -> Vec<(usize, usize)> {
    let mut g = vec![
        (0, 0),
        (w - 1, h - 1),
        (0, h / 2),
        (w - 1, h / 3),
        (w / 2, 0),
        (w / 3, h - 1),
        (1, h / 2),
        (w - 2, h / 2),
        (w / 2, h / 2),
    ];
    g.sort();
    g.dedup();
    g
}

#[test]
fn blocked_jacobi_equals_generic_backup() {
    // Odd sizes, rows shorter than a SIMD vector, and grids of a few rows (the overlapped rows
    // of the two threads cover all of them).
    let sizes = [
        (3, 3),
        (3, 17),
        (17, 3),
        (5, 7),
        (9, 8),
        (16, 16),
        (17, 31),
        (33, 65),
        (129, 130),
        (250, 71),
        (7, 300),
        // Two threads from 16 384 cells: a narrow tall grid (interior narrower than a vector)
        // and a wide one of 5 rows (the overlapped rows reach past both ends).
        (5, 3301),
        (4001, 5),
    ];
    let mut cases = 0;
    for (k, &(w, h)) in sizes.iter().enumerate() {
        for (gi, &goal) in goals(w, h).iter().enumerate() {
            let blocked = random_mask(w, h, (k * 31 + gi) as u64, goal);
            let slip = [0.1, 0.0, 0.2][gi % 3];
            let mdp = paper(w, h, blocked, goal, slip);
            let stop = [StopRule::Span, StopRule::Literal, StopRule::MaxChange][gi % 3];
            let base = SolverOptions {
                epsilon: 1e-3,
                stop,
                sweep: Sweep::Jacobi,
                max_sweeps: 100_000,
                parallel: false,
                fast: false,
                tile_sweeps: 0,
            };
            let generic = run(&mdp, base);
            for parallel in [false, true] {
                // Passes of 1, 2, 3, 5, 8 and 13 sweeps, and the default.
                for t in [1usize, 2, 3, 5, 8, 13, 0] {
                    let fast = run(
                        &mdp,
                        SolverOptions {
                            parallel,
                            fast: true,
                            tile_sweeps: t,
                            ..base
                        },
                    );
                    same(
                        &mdp,
                        &fast,
                        &generic,
                        &format!(
                            "{w}x{h} goal {goal:?} slip {slip} {stop:?} parallel {parallel} T {t}"
                        ),
                    );
                    cases += 1;
                }
            }
        }
    }
    println!("{cases} blocked-kernel runs identical to the generic backup");
}

#[test]
fn blocked_jacobi_sweep_cap_is_exact() {
    // The cap lands inside a pass: the values are those after exactly `cap` sweeps.
    let (w, h) = (37, 41);
    let goal = (20, 11);
    let mdp = paper(w, h, random_mask(w, h, 7, goal), goal, 0.1);
    for cap in [1usize, 2, 7, 11, 12, 13, 25] {
        let o = SolverOptions {
            epsilon: 1e-12,
            stop: StopRule::Span,
            sweep: Sweep::Jacobi,
            max_sweeps: cap,
            parallel: true,
            fast: true,
            tile_sweeps: 0,
        };
        let fast = ValueIteration::new(o).solve(&mdp, |_, _| {});
        let generic =
            ValueIteration::new(SolverOptions { fast: false, ..o }).solve(&mdp, |_, _| {});
        match (fast, generic) {
            (
                Err(rescue_sim::mdp::PlanError::NotConverged {
                    sweeps: a,
                    residual: ra,
                    ..
                }),
                Err(rescue_sim::mdp::PlanError::NotConverged {
                    sweeps: b,
                    residual: rb,
                    ..
                }),
            ) => {
                assert_eq!((a, ra.to_bits()), (b, rb.to_bits()), "cap {cap}");
                assert_eq!(a, cap);
            }
            other => panic!("cap {cap}: {other:?}"),
        }
    }
}

#[test]
fn ordered_compact_sweep_equals_generic_update() {
    // Large enough for the two-thread sweep (40 000 updated cells), and small ones; walls that
    // cut off parts of the map (cells that cannot reach the goal).
    let mut cases = 0;
    for (k, &(w, h)) in [(5usize, 4usize), (31, 17), (64, 64), (250, 230), (301, 199)]
        .iter()
        .enumerate()
    {
        for (gi, &goal) in goals(w, h).iter().enumerate().step_by(2) {
            let mut blocked = random_mask(w, h, 1000 + (k * 17 + gi) as u64, goal);
            if w > 10 {
                // A wall across the map at column w/2 (a pocket cut off), unless it would cut
                // the goal's column.
                let c = if goal.0 == w / 2 { w / 2 + 1 } else { w / 2 };
                for r in 0..h {
                    blocked[r * w + c] = true;
                }
                let gap = h / 3;
                blocked[gap * w + c] = goal.0 != c && (gi % 4 != 0);
                blocked[goal.1 * w + goal.0] = false;
            }
            let mdp = shortest(w, h, blocked, goal);
            let base = SolverOptions {
                fast: false,
                parallel: false,
                ..SolverOptions::shortest()
            };
            let generic = run(&mdp, base);
            for parallel in [false, true] {
                let fast = run(
                    &mdp,
                    SolverOptions {
                        fast: true,
                        parallel,
                        ..base
                    },
                );
                same(
                    &mdp,
                    &fast,
                    &generic,
                    &format!("{w}x{h} goal {goal:?} parallel {parallel}"),
                );
                cases += 1;
            }
        }
    }
    // A generated floor, the product's kind of map, big enough for two threads.
    let grid = rooms_and_doors(256, 256, 15, 4, 1.0, 7);
    let blocked = grid.blocked_mask(false);
    let goal = (0..grid.len())
        .find(|&i| !blocked[i] && i > 128 * 256)
        .unwrap();
    let mdp = shortest(256, 256, blocked, (goal % 256, goal / 256));
    let generic = run(
        &mdp,
        SolverOptions {
            fast: false,
            parallel: false,
            ..SolverOptions::shortest()
        },
    );
    let fast = run(&mdp, SolverOptions::shortest());
    same(&mdp, &fast, &generic, "rooms-and-doors 256");
    println!("{} ordered runs identical to the generic update", cases + 1);
}

/// Every scenario in `maps/`, both models, every goal: the product's solver (fast kernels,
/// parallel) against the generic updates, and `Plans::solve` against `plan_goal` goal by goal.
#[test]
fn repo_scenarios_plan_identically() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps");
    let mut tomls: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    tomls.sort();
    assert!(!tomls.is_empty());
    for path in tomls {
        let scn = Scenario::load(&path).unwrap();
        for model in [ModelKind::Paper, ModelKind::Shortest] {
            let cfg = scn.planner.with_model(model);
            for g in scn.goals() {
                let a = plan_goal(&scn, &cfg, &g.name, g.position, |_, _| {}).unwrap();
                let generic = ValueIteration::new(SolverOptions {
                    fast: false,
                    parallel: false,
                    ..rescue_sim::plans::solver_options(&cfg)
                })
                .solve(&a.mdp, |_, _| {})
                .unwrap();
                let label = format!("{} {model:?} {}", path.display(), g.name);
                assert_eq!(a.solution.sweeps, generic.sweeps, "{label}");
                assert_eq!(bits(&a.solution.values), bits(&generic.values), "{label}");
                assert_eq!(
                    a.policy.raw(),
                    Policy::greedy(&a.mdp, &generic).raw(),
                    "{label}"
                );
                // The distances (breadth first with 4 actions) against Dijkstra written here:
                // the `f64` lengths bit for bit, and the plan's `f32` as those rounded once.
                let oracle = dijkstra(&a.mdp);
                assert_eq!(
                    bits(&rescue_sim::mdp::analysis::shortest_lengths(&a.mdp)),
                    bits(&oracle),
                    "{label}"
                );
                let rounded: Vec<f32> = oracle.iter().map(|&d| d as f32).collect();
                assert_eq!(bits32(&a.distances), bits32(&rounded), "{label}");
            }
        }
        // All goals together against one by one.
        let plans = Plans::solve(&scn).unwrap();
        for (p, g) in plans.victims.iter().chain(&plans.exits).zip(scn.goals()) {
            let one = plan_goal(&scn, &scn.planner, &g.name, g.position, |_, _| {}).unwrap();
            assert_eq!(p.name, one.name);
            assert_eq!(p.solution.sweeps, one.solution.sweeps);
            assert_eq!(bits(&p.solution.values), bits(&one.solution.values));
            assert_eq!(p.policy.raw(), one.policy.raw());
            assert_eq!(bits32(&p.distances), bits32(&one.distances));
        }
    }
}

/// Shortest path lengths by Dijkstra over the problem's moves, written here.
fn dijkstra(mdp: &GridMdp) -> Vec<f64> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = mdp.num_states();
    let mut d = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    d[mdp.goal()] = 0.0;
    heap.push(Reverse((0u64, mdp.goal())));
    while let Some(Reverse((bits, x))) = heap.pop() {
        let dx = f64::from_bits(bits);
        if dx > d[x] {
            continue;
        }
        for &a in mdp.action_set().actions() {
            if !mdp.available(x, a) {
                continue;
            }
            if let Some(y) = mdp.neighbor(x, a) {
                if mdp.is_blocked(y) {
                    continue;
                }
                let nd = dx + mdp.move_length(a);
                if nd < d[y] {
                    d[y] = nd;
                    // Non-negative floats order like their bits.
                    heap.push(Reverse((nd.to_bits(), y)));
                }
            }
        }
    }
    d
}
