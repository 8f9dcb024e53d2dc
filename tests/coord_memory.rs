//! The joint search's memory budget bounds the memory it takes (`docs/coordination.md`,
//! "Assumptions"). Regression: the budget counted a constraint node as 20 bytes while each held
//! a copy of all its constraints, up to one per robot; `rescue-sim check` on a 256-robot
//! warehouse floor peaked at 2.0 GB against the nominal 256 MB.
//!
//! Here a counting allocator measures the peak of the heap while LaCAM searches a problem that
//! has no plan (two robots that park nearer each other than the coordination distance) and
//! whose other robots keep the search from ever exhausting it, so that it ends by its budget.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use rescue_sim::coord::lacam::{self, AgentSpec, GoalField, Problem, PushMode, Ties};
use rescue_sim::coord::lns::Refine;
use rescue_sim::coord::CoordGraph;
use rescue_sim::map::{Cell, OccupancyGrid};

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call forwards to the system allocator unchanged; the counters only observe.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            // Old and new block are both live while the bytes move: count the larger sum.
            let now = LIVE.fetch_add(new_size, Ordering::Relaxed) + new_size;
            PEAK.fetch_max(now, Ordering::Relaxed);
            LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

const RADIUS: f64 = 0.8;
const MARGIN: f64 = 0.4;

/// An open 40 x 26 room of 1 m cells, walled. Robots 0 and 1 park (as exploring robots do) on
/// targets 1 m apart, nearer than the coordination distance, so no plan exists. The other
/// `free` robots each fetch a victim and leave by one of two exits.
fn problem_parts(free: usize) -> (CoordGraph, Vec<GoalField>, Vec<AgentSpec>) {
    let (w, h) = (40usize, 26usize);
    let mut cells = vec![Cell::Occupied; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            cells[y * w + x] = Cell::Free;
        }
    }
    let grid = OccupancyGrid::new(w, h, 1.0, [0.0, 0.0], cells.clone()).expect("grid");
    let admissible: Vec<bool> = cells.iter().map(|&c| c == Cell::Free).collect();
    let c = |x: usize, y: usize| [x as f64 + 0.5, y as f64 + 0.5];
    let mut starts = vec![c(2, h - 2), c(w - 3, h - 2)];
    let mut victims = Vec::new();
    for k in 0..free {
        // Starts and victims on a lattice 2 cells apart (the coordination distance is 2.0 m).
        let (col, row) = (k % 16, k / 16);
        starts.push(c(3 + 2 * col, 2 + 2 * row));
        victims.push(c(w - 3 - 2 * col, h - 5 - 2 * row));
    }
    let goals_at: Vec<[f64; 2]> = victims
        .iter()
        .copied()
        .chain([c(1, 1), c(w - 2, 1), c(w / 2 - 1, 12), c(w / 2, 12)])
        .collect();
    let anchors: Vec<[f64; 2]> = goals_at.iter().chain(&starts).copied().collect();
    let graph = CoordGraph::new(&grid, &admissible, &anchors);
    let goals: Vec<GoalField> = goals_at
        .iter()
        .map(|&p| {
            let v = graph.vertex_at(&grid, p);
            GoalField {
                vertex: v,
                hops: graph.hops_to(v),
                tie: vec![0.0; graph.len()],
            }
        })
        .collect();
    let (west, east, park) = (free, free + 1, free + 2);
    let n = starts.len();
    let agents = starts
        .iter()
        .enumerate()
        .map(|(i, &p)| AgentSpec {
            radius: RADIUS,
            start: graph.vertex_at(&grid, p),
            victims: if i >= 2 { vec![i - 2] } else { Vec::new() },
            exit: match i {
                0 | 1 => park + i,
                _ if i % 2 == 0 => west,
                _ => east,
            },
            priority: (n - i) as f64 / (n + 1) as f64,
            parks: i < 2,
        })
        .collect();
    (graph, goals, agents)
}

#[test]
fn the_search_stays_within_its_memory_budget() {
    let (graph, goals, agents) = problem_parts(64);
    let n = agents.len();
    // The search's own working memory beside its nodes (the generator's per-robot and
    // per-vertex arrays and, on the first search, the graph's near lists: a few kilobytes
    // here) and one chunk of constraint nodes (80 kB).
    let slack = 192 * 1024;
    for budget in [1usize << 20, 4 << 20] {
        for push in [PushMode::StepAside, PushMode::Strict] {
            let p = Problem {
                graph: &graph,
                goals: &goals,
                agents: agents.clone(),
                margin: MARGIN,
                memory_budget: budget,
                push,
                refine: Refine::OFF,
                ties: Ties::Policy,
            };
            let before = LIVE.load(Ordering::Relaxed);
            PEAK.store(before, Ordering::Relaxed);
            let result = lacam::solve(&p);
            let peak = PEAK.load(Ordering::Relaxed) - before;
            let failure = result.expect_err("two robots parked too near each other");
            eprintln!(
                "{n} robots, {push:?}, budget {budget} B: {} configurations, peak {peak} B",
                failure.nodes
            );
            assert!(
                !failure.exhausted,
                "{n} robots, {push:?}: the search should end by its budget, not exhaust the space"
            );
            // The count is the memory, up to the slack of the growing node vector and
            // explored set (a few bytes a configuration) and one chunk of the arena.
            assert!(
                peak <= budget + budget / 10 + slack,
                "{n} robots, {push:?}, budget {budget} B: the search peaked at {peak} B"
            );
            // And the budget is spent, not left mostly unused by an over-count.
            assert!(
                peak >= budget / 2,
                "{n} robots, {push:?}, budget {budget} B: the search used only {peak} B"
            );
        }
    }
}
