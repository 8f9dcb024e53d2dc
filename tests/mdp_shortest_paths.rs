//! The shortest model without slip is a shortest-path solver: on the MovingAI benchmark maps
//! the greedy rollouts of its policy have the published optimal lengths (8 actions, octile
//! costs, no corner cutting), and with 4 actions they have the lengths of a BFS written here.
mod common;

use std::collections::VecDeque;
use std::path::Path;
use std::time::Instant;

use common::maps_dir;
use rescue_sim::map::{load_map, LoadOptions, OccupancyGrid};
use rescue_sim::mdp::analysis::{shortest_lengths, shortest_lengths_f32, RolloutEnd, Rollouts};
use rescue_sim::mdp::{ActionSet, GridMdp, Model, Policy, SolverOptions, ValueIteration};

/// One row of a `.scen` file, converted to our cells (row 0 at the bottom).
#[derive(Debug, Clone, Copy)]
struct Row {
    bucket: usize,
    start: (usize, usize),
    goal: (usize, usize),
    optimal: f64,
}

fn read_scen(path: &Path, grid: &OccupancyGrid) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split('\t').collect();
        assert_eq!(f.len(), 9, "{}:{}: {line}", path.display(), k + 1);
        let num = |j: usize| f[j].parse::<usize>().unwrap();
        assert_eq!((num(2), num(3)), (grid.width(), grid.height()));
        let h = grid.height();
        // MovingAI: x = column, y = row counted from the top.
        rows.push(Row {
            bucket: num(0),
            start: (num(4), h - 1 - num(5)),
            goal: (num(6), h - 1 - num(7)),
            optimal: f[8].parse().unwrap(),
        });
    }
    rows
}

/// `count` rows spread over the buckets: buckets 0, stride, 2 stride, ... in turn, each time
/// the first unused row of the lowest bucket at or above it.
fn sample(rows: &[Row], count: usize) -> Vec<Row> {
    let max_bucket = rows.iter().map(|r| r.bucket).max().unwrap();
    let mut out = Vec::new();
    let mut used = vec![false; rows.len()];
    let stride = (max_bucket + 1).div_ceil(count).max(1);
    let mut b = 0;
    while out.len() < count {
        if let Some(k) = (0..rows.len())
            .filter(|&k| !used[k] && rows[k].bucket >= b)
            .min_by_key(|&k| (rows[k].bucket, k))
        {
            used[k] = true;
            out.push(rows[k]);
        }
        b += stride;
        if b > max_bucket {
            b = 0;
        }
        if used.iter().all(|&u| u) {
            break;
        }
    }
    out
}

fn solve(grid: &OccupancyGrid, goal: (usize, usize), actions: ActionSet) -> (GridMdp, Policy) {
    let blocked = grid.blocked_mask(false);
    // The crash cost must exceed every path length, or cells farther than it from the goal
    // rightly prefer to crash: with the default 1000 m, brc202d has free cells more than
    // 1000 m of walking from some goals, and their greedy move enters a wall.
    let crash_cost = 10.0 * (grid.width() * grid.height()) as f64 * grid.resolution();
    let mdp = GridMdp::new(
        grid.width(),
        grid.height(),
        grid.resolution(),
        blocked,
        goal,
        actions,
        0.0,
        Model::Shortest {
            crash_cost,
            slip_crash: false,
        },
        1.0,
    )
    .unwrap();
    let sol = ValueIteration::new(SolverOptions::shortest())
        .solve(&mdp, |_, _| {})
        .unwrap();
    let pol = Policy::greedy(&mdp, &sol);
    (mdp, pol)
}

/// 4-connected BFS move counts from `goal` over free cells (`usize::MAX` = unreachable).
fn bfs(grid: &OccupancyGrid, goal: usize) -> Vec<usize> {
    let (w, h) = (grid.width(), grid.height());
    let blocked = grid.blocked_mask(false);
    let mut d = vec![usize::MAX; w * h];
    d[goal] = 0;
    let mut q = VecDeque::from([goal]);
    while let Some(x) = q.pop_front() {
        let (c, r) = (x % w, x / w);
        let mut nbrs = Vec::with_capacity(4);
        if c > 0 {
            nbrs.push(x - 1);
        }
        if c + 1 < w {
            nbrs.push(x + 1);
        }
        if r > 0 {
            nbrs.push(x - w);
        }
        if r + 1 < h {
            nbrs.push(x + w);
        }
        for y in nbrs {
            if !blocked[y] && d[y] == usize::MAX {
                d[y] = d[x] + 1;
                q.push_back(y);
            }
        }
    }
    d
}

const FILES: [(&str, usize, usize); 3] = [
    // (map, rows checked with 8 actions, goals checked with 4 actions)
    ("random-64-64-20", 40, 10),
    ("den520d", 40, 6),
    ("brc202d", 40, 4),
];

#[test]
fn eight_action_rollouts_have_the_benchmark_optimal_lengths() {
    let dir = maps_dir();
    for (name, count, _) in FILES {
        let t = Instant::now();
        let grid = load_map(
            &dir.join("movingai").join(format!("{name}.map")),
            &LoadOptions::default(),
        )
        .unwrap();
        let rows = sample(
            &read_scen(
                &dir.join("movingai").join(format!("{name}-random-1.scen")),
                &grid,
            ),
            count,
        );
        let mut worst = 0.0f64;
        for row in &rows {
            let (mdp, pol) = solve(&grid, row.goal, ActionSet::Eight);
            let roll = Rollouts::compute(&mdp, &pol);
            let s = row.start.1 * grid.width() + row.start.0;
            assert_eq!(
                roll.end[s],
                RolloutEnd::Goal,
                "{name}: {row:?}: rollout does not reach the goal"
            );
            let err = (roll.length_m[s] - row.optimal).abs();
            assert!(
                err < 1e-6,
                "{name}: {row:?}: greedy path {} m, optimal {} m",
                roll.length_m[s],
                row.optimal
            );
            // The crate's Dijkstra agrees, and every rollout reaching the goal is shortest.
            let dist = shortest_lengths(&mdp);
            assert!((dist[s] - row.optimal).abs() < 1e-6);
            // What plans keep (the lazy 8-action search into `f32`): these lengths rounded
            // once, bit for bit.
            let d32 = shortest_lengths_f32(&mdp);
            assert!(
                d32.iter()
                    .zip(&dist)
                    .all(|(a, &b)| a.to_bits() == (b as f32).to_bits()),
                "{name}: f32 lengths differ from the f64 ones rounded"
            );
            for i in 0..mdp.num_states() {
                if dist[i].is_finite() && i != mdp.goal() {
                    assert_eq!(roll.end[i], RolloutEnd::Goal, "{name}: cell {i}");
                    assert!(
                        (roll.length_m[i] - dist[i]).abs() < 1e-6,
                        "{name}: goal {:?}, cell {i}: rollout {} m, Dijkstra {} m",
                        row.goal,
                        roll.length_m[i],
                        dist[i]
                    );
                }
            }
            worst = worst.max(err);
        }
        println!(
            "{name}: {} rows (buckets {}..{}), worst |rollout - optimal| {worst:.2e} m, {:.1} s",
            rows.len(),
            rows.iter().map(|r| r.bucket).min().unwrap(),
            rows.iter().map(|r| r.bucket).max().unwrap(),
            t.elapsed().as_secs_f64()
        );
    }
}

#[test]
fn four_action_rollouts_have_bfs_lengths() {
    let dir = maps_dir();
    for (name, _, goals) in FILES {
        let t = Instant::now();
        let grid = load_map(
            &dir.join("movingai").join(format!("{name}.map")),
            &LoadOptions::default(),
        )
        .unwrap();
        let rows = sample(
            &read_scen(
                &dir.join("movingai").join(format!("{name}-random-1.scen")),
                &grid,
            ),
            goals,
        );
        let mut cells = 0usize;
        for row in &rows {
            let (mdp, pol) = solve(&grid, row.goal, ActionSet::Four);
            let roll = Rollouts::compute(&mdp, &pol);
            let d = bfs(&grid, mdp.goal());
            for i in 0..mdp.num_states() {
                if mdp.is_blocked(i) || i == mdp.goal() {
                    continue;
                }
                if d[i] == usize::MAX {
                    assert_ne!(roll.end[i], RolloutEnd::Goal, "{name}: cell {i}");
                    continue;
                }
                assert_eq!(
                    roll.end[i],
                    RolloutEnd::Goal,
                    "{name}: goal {:?}, cell {i} misses",
                    row.goal
                );
                assert_eq!(roll.steps[i] as usize, d[i], "{name}: cell {i}");
                assert!((roll.length_m[i] - d[i] as f64).abs() < 1e-6);
                cells += 1;
            }
        }
        println!(
            "{name}: 4 actions, {} goals, {cells} cells equal BFS, {:.1} s",
            rows.len(),
            t.elapsed().as_secs_f64()
        );
    }
}
