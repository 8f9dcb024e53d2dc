//! What a user checks of a policy: coverage, greedy paths against the true shortest paths,
//! and the probability of reaching the goal under the slip model.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::problem::{Action, GridMdp};
use super::Policy;

/// Where a greedy rollout ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RolloutEnd {
    /// At the goal.
    Goal,
    /// It entered a blocked cell.
    Blocked(usize),
    /// It came back to a cell it had visited: a loop (the cell where the loop closed).
    Loop(usize),
    /// The move left the map, or no action was defined.
    Dead(usize),
}

/// Result of following the policy's intended moves (no slip) from every cell.
#[derive(Debug, Clone)]
pub struct Rollouts {
    /// For every cell, where its rollout ended.
    pub end: Vec<RolloutEnd>,
    /// For every cell reaching the goal: its number of moves and path length in metres.
    pub steps: Vec<u32>,
    /// Path length in metres (meaningful where `end == Goal`).
    pub length_m: Vec<f64>,
}

impl Rollouts {
    /// Follows the policy from every cell (blocked cells are terminal), in linear time (each cell has one successor, so the
    /// cells form a functional graph whose paths are resolved once).
    pub fn compute(mdp: &GridMdp, policy: &Policy) -> Self {
        let n = mdp.num_states();
        const UNSEEN: u8 = 0;
        const ON_STACK: u8 = 1;
        const DONE: u8 = 2;
        let mut state = vec![UNSEEN; n];
        let mut end = vec![RolloutEnd::Dead(0); n];
        let mut steps = vec![0u32; n];
        let mut length = vec![0.0f64; n];
        let mut stack: Vec<usize> = Vec::new();
        for s in 0..n {
            if state[s] == DONE {
                continue;
            }
            stack.clear();
            let mut x = s;
            // Walk until a resolved cell, a terminal, or a cycle.
            let tail: (RolloutEnd, u32, f64) = loop {
                if state[x] == DONE {
                    break (end[x], steps[x], length[x]);
                }
                if state[x] == ON_STACK {
                    break (RolloutEnd::Loop(x), 0, 0.0);
                }
                if x == mdp.goal() {
                    state[x] = DONE;
                    end[x] = RolloutEnd::Goal;
                    break (RolloutEnd::Goal, 0, 0.0);
                }
                if mdp.is_blocked(x) {
                    state[x] = DONE;
                    end[x] = RolloutEnd::Blocked(x);
                    break (RolloutEnd::Blocked(x), 0, 0.0);
                }
                match policy.next_cell(x) {
                    Some(y) => {
                        state[x] = ON_STACK;
                        stack.push(x);
                        x = y;
                    }
                    None => {
                        state[x] = DONE;
                        end[x] = RolloutEnd::Dead(x);
                        break (RolloutEnd::Dead(x), 0, 0.0);
                    }
                }
            };
            let (e, mut st, mut len) = tail;
            while let Some(y) = stack.pop() {
                if e == RolloutEnd::Goal {
                    let a = policy.action(y).expect("cells on the stack have an action");
                    st += 1;
                    len += mdp.move_length(a);
                }
                state[y] = DONE;
                end[y] = e;
                steps[y] = st;
                length[y] = len;
            }
        }
        Self {
            end,
            steps,
            length_m: length,
        }
    }
}

/// A Dijkstra heap entry: the least length first (a min-heap on `BinaryHeap`), ties by cell.
#[derive(PartialEq)]
struct Item(f64, usize);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// Shortest path lengths in metres from every cell to the goal over unblocked cells with the
/// problem's moves (diagonals without corner cutting), by Dijkstra from the goal.
/// `f64::INFINITY` where the goal cannot be reached.
///
/// With 4 actions every move has the same length, so a breadth-first search that adds the
/// length once per move gives the same numbers, bit for bit: every cell of breadth-first level
/// `k` is reached from one of level `k - 1`, whose distances are all the same float, and the
/// rounded sum is monotone, so no longer path can come out shorter.
pub fn shortest_lengths(mdp: &GridMdp) -> Vec<f64> {
    if mdp.action_set() == super::ActionSet::Four {
        return bfs_lengths(mdp, f64::INFINITY, |d| d);
    }
    let n = mdp.num_states();
    let mut dist = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    dist[mdp.goal()] = 0.0;
    heap.push(Item(0.0, mdp.goal()));
    while let Some(Item(d, x)) = heap.pop() {
        if d > dist[x] {
            continue;
        }
        // Moves are symmetric (a diagonal's corner rule involves the same two cells from
        // either end), so the reverse search uses the forward moves.
        for &a in mdp.action_set().actions() {
            if !mdp.available(x, a) {
                continue;
            }
            if let Some(y) = mdp.neighbor(x, a) {
                if mdp.is_blocked(y) {
                    continue;
                }
                let nd = d + mdp.move_length(a);
                if nd < dist[y] {
                    dist[y] = nd;
                    heap.push(Item(nd, y));
                }
            }
        }
    }
    dist
}

/// [`shortest_lengths`] rounded to `f32`, as [`crate::plans::GoalPlan`] stores them (4
/// bytes a cell instead of 8): bit for bit `shortest_lengths(mdp)[i] as f32`, without the `f64`
/// array. The sums are formed in `f64` as there and each is rounded once when stored: with 4
/// actions by the same breadth-first search; with 8 by Dijkstra with lazy deletion, where a
/// cell's length is stored when it is settled and the tentative lengths live only in the heap
/// (a cell is settled at the least `f64` sum offered to it, which is the eager search's length,
/// so only the frontier's lengths are kept in `f64`).
pub fn shortest_lengths_f32(mdp: &GridMdp) -> Vec<f32> {
    if mdp.action_set() == super::ActionSet::Four {
        return bfs_lengths(mdp, f32::INFINITY, |d| d as f32);
    }
    let n = mdp.num_states();
    let mut dist = vec![f32::INFINITY; n];
    let mut heap = BinaryHeap::new();
    heap.push(Item(0.0, mdp.goal()));
    while let Some(Item(d, x)) = heap.pop() {
        if dist[x] != f32::INFINITY {
            continue;
        }
        dist[x] = d as f32;
        for &a in mdp.action_set().actions() {
            if !mdp.available(x, a) {
                continue;
            }
            if let Some(y) = mdp.neighbor(x, a) {
                if !mdp.is_blocked(y) && dist[y] == f32::INFINITY {
                    heap.push(Item(d + mdp.move_length(a), y));
                }
            }
        }
    }
    dist
}

/// [`shortest_lengths`] with 4 actions, breadth first, each length stored as `conv(length)`
/// (`inf` where not reached).
fn bfs_lengths<T: Copy + PartialEq>(mdp: &GridMdp, inf: T, conv: impl Fn(f64) -> T) -> Vec<T> {
    let (w, n) = (mdp.width(), mdp.num_states());
    let len = mdp.resolution();
    let blocked = mdp.blocked();
    let mut dist = vec![inf; n];
    dist[mdp.goal()] = conv(0.0);
    // Level by level: only the frontier is kept (a few rows' worth of cells, not a queue of
    // the whole grid).
    let mut frontier: Vec<u32> = vec![mdp.goal() as u32];
    let mut next: Vec<u32> = Vec::new();
    let mut d = 0.0f64;
    while !frontier.is_empty() {
        let nd = d + len;
        for &x in &frontier {
            let x = x as usize;
            let c = x % w;
            let nb = [
                (x + w < n).then(|| x + w),
                (x >= w).then(|| x - w),
                (c > 0).then(|| x - 1),
                (c + 1 < w).then(|| x + 1),
            ];
            for y in nb.into_iter().flatten() {
                if !blocked[y] && dist[y] == inf {
                    dist[y] = conv(nd);
                    next.push(y as u32);
                }
            }
        }
        std::mem::swap(&mut frontier, &mut next);
        next.clear();
        d = nd;
    }
    dist
}

/// Probability of reaching the goal before any move, intended or slipped, lands in a blocked
/// cell, from every cell, when the policy is followed under the problem's slip model (a bump
/// counts as touching the blocked cell). Solved by Gauss-Seidel policy evaluation to `tol` (max
/// change), starting from 0, so it converges from below and mass that circles forever counts as
/// failure. Returns the probabilities and the sweeps used.
pub fn success_probability(
    mdp: &GridMdp,
    policy: &Policy,
    tol: f64,
    max_sweeps: usize,
) -> (Vec<f64>, usize) {
    let n = mdp.num_states();
    let mut p = vec![0.0f64; n];
    p[mdp.goal()] = 1.0;
    let slip = mdp.slip();
    // For each cell: the (landing cell, probability) of every outcome that stays unblocked.
    let outcomes: Vec<Vec<(usize, f64)>> = (0..n)
        .map(|i| match policy.action(i) {
            Some(a) if !mdp.is_blocked(i) && i != mdp.goal() => {
                let [s1, s2] = a.slips();
                [(a, 1.0 - 2.0 * slip), (s1, slip), (s2, slip)]
                    .into_iter()
                    .filter(|&(_, q)| q > 0.0)
                    .filter_map(|(m, q)| {
                        let j = mdp.neighbor(i, m).unwrap_or(i);
                        (!mdp.is_blocked(j)).then_some((j, q))
                    })
                    .collect()
            }
            _ => Vec::new(),
        })
        .collect();
    let mut sweeps = 0;
    while sweeps < max_sweeps {
        let mut change = 0.0f64;
        let forward = sweeps % 2 == 0;
        for k in 0..n {
            let i = if forward { k } else { n - 1 - k };
            if i == mdp.goal() || policy.action(i).is_none() || mdp.is_blocked(i) {
                continue;
            }
            let s: f64 = outcomes[i].iter().map(|&(j, q)| q * p[j]).sum();
            change = change.max((s - p[i]).abs());
            p[i] = s;
        }
        sweeps += 1;
        if change < tol {
            break;
        }
    }
    (p, sweeps)
}

/// Summary of a policy's quality over the admissible cells.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Quality {
    /// Admissible cells that can reach the goal at all (through admissible cells).
    pub connected: usize,
    /// Share of connected admissible cells whose greedy rollout reaches the goal.
    pub coverage: f64,
    /// Mean of greedy path length over shortest path length, over the covered cells.
    pub mean_path_ratio: f64,
    /// Max of the same ratio.
    pub max_path_ratio: f64,
    /// Where rollouts that miss the goal end, most common first: (cell, how many cells end there, kind).
    pub traps: Vec<Trap>,
}

/// A place where greedy rollouts get stuck.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Trap {
    /// The cell (col, row).
    pub cell: (usize, usize),
    /// How many admissible cells' rollouts end there.
    pub cells: usize,
    /// "loop", "blocked" or "dead-end".
    pub kind: &'static str,
}

impl Quality {
    /// Measures a policy against the shortest paths.
    pub fn measure(mdp: &GridMdp, rollouts: &Rollouts, shortest: &[f64]) -> Self {
        let n = mdp.num_states();
        let w = mdp.width();
        let mut connected = 0usize;
        let mut covered = 0usize;
        let mut sum = 0.0;
        let mut max: f64 = 0.0;
        let mut traps: std::collections::HashMap<(usize, &'static str), usize> = Default::default();
        for (i, &best) in shortest.iter().enumerate().take(n) {
            if mdp.is_blocked(i) || !best.is_finite() || i == mdp.goal() {
                continue;
            }
            connected += 1;
            match rollouts.end[i] {
                RolloutEnd::Goal => {
                    covered += 1;
                    let ratio = rollouts.length_m[i] / best;
                    sum += ratio;
                    max = max.max(ratio);
                }
                RolloutEnd::Blocked(x) => *traps.entry((x, "blocked")).or_default() += 1,
                RolloutEnd::Loop(x) => *traps.entry((x, "loop")).or_default() += 1,
                RolloutEnd::Dead(x) => *traps.entry((x, "dead-end")).or_default() += 1,
            }
        }
        let mut traps: Vec<Trap> = traps
            .into_iter()
            .map(|((x, kind), cells)| Trap {
                cell: (x % w, x / w),
                cells,
                kind,
            })
            .collect();
        traps.sort_by(|a, b| b.cells.cmp(&a.cells).then(a.cell.cmp(&b.cell)));
        traps.truncate(10);
        Self {
            connected,
            coverage: if connected == 0 {
                1.0
            } else {
                covered as f64 / connected as f64
            },
            mean_path_ratio: if covered == 0 {
                f64::NAN
            } else {
                sum / covered as f64
            },
            max_path_ratio: if covered == 0 { f64::NAN } else { max },
            traps,
        }
    }
}

/// The action whose move points from cell `from` to the neighbouring cell `to`, if any.
pub fn action_between(mdp: &GridMdp, from: usize, to: usize) -> Option<Action> {
    mdp.action_set()
        .actions()
        .iter()
        .copied()
        .find(|&a| mdp.neighbor(from, a) == Some(to))
}
