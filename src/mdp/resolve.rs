//! Re-solving the shortest model after its blocked mask changed, warm-started from the old
//! solution (see `docs/replanning.md`).
//!
//! **Which values can change.** Let `T` be the cells whose transition model changed: the changed
//! cells and every unblocked neighbour of one (8-neighbourhood). A cell's backup reads only its
//! neighbours' values and blocked states, so on the new map every backup outside `T` is the old
//! one, and the old values still satisfy the old stopping rule there until a neighbour's value
//! moves. For a cell whose old greedy policy's outcome closure (main move and both slips,
//! transitively) avoids `T`, the old policy is still available with the same transitions and
//! costs, so `V_old <= V*_new` there: its value can only rise, through a neighbour that rose.
//! Neither kind of change is monotone in this model (a slip toward a newly blocked cell bumps
//! instead of entering a worse cell; a newly freed pocket can swallow a slip that used to bump),
//! so both are handled alike.
//!
//! **Start.** Cells whose breadth-first distance to the goal changed are those whose route the
//! change cut (collapse) or shortened (clear): their start is the cold solver's lower bound
//! `-f d_new`, raised for a longer route to `V_old - f (d_new - d_old)` (the old cost plus the
//! detour at the bound's pessimistic rate `f = 1 / (1 - 4 slip)`), for a shorter one to `V_old`;
//! cells that lost or gained the goal start from the cold bound; cells that became blocked take
//! the cold solver's blocked value `-far`. Every other cell keeps its old value. This start is not
//! a proven lower bound everywhere (a cell inside the closure whose distance did not change
//! keeps its old value, which may be a little high); correctness does not need one (value
//! iteration on this stochastic shortest path problem converges from any start), only speed:
//! resetting the whole closure to the cold bound, as a strictly monotone scheme would, measured
//! 2 to 3 times the updates on rooms-and-doors 256 x 256.
//!
//! **Sweeps.** Ordered Gauss-Seidel as the cold solver (breadth-first level on the new map, then
//! the cells cut off from the goal by distance from a blocked cell) with the same update
//! (`Kernel::update`, self-loops eliminated; with 4 actions and bumping slips a copy of it
//! specialised to those, the same operations in the same order), but each sweep visits only
//! *dirty* cells: at first `T` and the reset cells, then every neighbour of a cell whose value
//! changed by epsilon or more (one later in the order in the same sweep, an earlier one in the
//! next). It stops when a sweep dirties nothing: every visited cell changed by less than epsilon,
//! and every other cell's inputs moved by less than epsilon since it was last updated (or since
//! the cold solve stopped), the cold stopping rule restricted to the cells whose backups can
//! differ. A change that no cell's backup reads costs nothing. When the change reaches more than
//! a quarter of the free cells (see [`FALLBACK_SHARE`]; predicted before the first sweep from
//! the cells whose distance changed, or found after a sweep), the caller is told to solve the
//! whole problem, from the values reached ([`Resolve::Cold`]).
//!
//! **Policy and distances.** The greedy action is recomputed at every cell whose value changed,
//! at every changed cell, and at their neighbours (a greedy action reads only the neighbours'
//! values and blocked states). The distances are the breadth-first (4 actions) or Dijkstra (8
//! actions) lengths of the new map, bit for bit those of `analysis::shortest_lengths_f32` (the
//! `f64` lengths rounded once, as `GoalPlan::distances` keeps them): with 4 actions the move
//! counts are recovered from the old lengths and repaired around the change (`repair_steps`, at
//! the cost of the cells whose count changed), with 8 both maps' lengths are recomputed whole
//! (the `f64` lengths the lower bounds use cannot be recovered from the `f32`).

use super::problem::{ActionSet, GridMdp, Model};
use super::solver::{bound_factors, Kernel};
use super::{PlanError, SolverOptions};

/// A re-solved shortest-model problem.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// Values on the new map.
    pub values: Vec<f64>,
    /// Greedy actions (as `ValueIteration::greedy_actions`).
    pub actions: Vec<u8>,
    /// Shortest path lengths on the new map, rounded to `f32` (as
    /// `analysis::shortest_lengths_f32`, what `GoalPlan::distances` keeps).
    pub distances: Vec<f32>,
    /// Distinct cells updated at least once (the affected region).
    pub region_cells: usize,
    /// Sweeps over the dirty cells.
    pub sweeps: usize,
    /// Cell updates in all.
    pub updates: usize,
    /// Largest change of the last sweep.
    pub residual: f64,
}

/// What [`resolve_shortest`] did.
#[derive(Debug, Clone)]
pub enum Resolve {
    /// Re-solved by the dirty sweeps.
    Warm(Resolved),
    /// The change reaches more than `1 / FALLBACK_SHARE` of the free cells: solve the whole
    /// problem (`ValueIteration::solve_from`, the compact two-thread sweep) from `start` (the
    /// warm start, or the values the dirty sweeps had reached when they gave up); `distances`
    /// are the new map's (as `Resolved::distances`).
    Cold {
        /// Values to start the whole solve from.
        start: Vec<f64>,
        /// Shortest path lengths on the new map (as `Resolved::distances`).
        distances: Vec<f32>,
    },
}

/// When the warm sweeps have changed the values of more than one free cell in this many, the
/// change reaches most of the goal's value function (a collapse beside the goal shifts every
/// value upstream of it), and the dirty sweeps would visit nearly every cell about as often as a
/// cold solve does (measured on rooms-and-doors 1024 x 1024, a doorway next to a goal: 234
/// dirty sweeps reaching 565 000 of 739 000 cells; the cold solve of the changed map, 261
/// sweeps) at about five times the cost per update of the cold solver's compact kernel, and on
/// one thread where the cold solver has two. [`resolve_shortest`] then returns
/// [`Resolve::Cold`], and the caller solves the whole problem with the cold solver from the
/// warm start (`Plans::resolve` does so after the other goals, with both threads).
pub const FALLBACK_SHARE: usize = 4;

/// Re-solves the shortest model `new` (the problem `old` with another blocked mask, same goal,
/// size and parameters) from the old solution: `old_values` (converged values of `old`),
/// `old_actions` (their greedy actions), `old_distances` (`shortest_lengths_f32(old)`, as `GoalPlan::distances`), and
/// `changed`, every cell whose blocked state differs (any order; a superset is allowed).
/// [`Resolve::Cold`] when the change reaches more than `1 / FALLBACK_SHARE` of the free cells,
/// predicted before the first sweep (the breadth-first distance of more than that share changed)
/// or found by the sweeps.
pub fn resolve_shortest(
    old: &GridMdp,
    new: &GridMdp,
    old_values: &[f64],
    old_actions: &[u8],
    old_distances: &[f32],
    changed: &[usize],
    options: &SolverOptions,
) -> Result<Resolve, PlanError> {
    let Model::Shortest {
        crash_cost,
        slip_crash,
    } = new.model()
    else {
        return Err(PlanError::BadParameter(
            "resolve_shortest needs the shortest model".into(),
        ));
    };
    let n = new.num_states();
    let bad = |m: &str| Err(PlanError::BadParameter(m.to_string()));
    if old.num_states() != n
        || old.width() != new.width()
        || old.goal() != new.goal()
        || old.model() != new.model()
        || old.action_set() != new.action_set()
        || old_values.len() != n
        || old_actions.len() != n
        || old_distances.len() != n
    {
        return bad("resolve_shortest: old and new problems or solutions do not match");
    }
    if changed.iter().any(|&c| c >= n) {
        return bad("resolve_shortest: changed cell off the grid");
    }
    let (w, h) = (new.width(), new.height());
    let goal = new.goal();
    let res = new.resolution();
    let four = new.action_set() == ActionSet::Four;
    // Distances on the new map (and, with 4 actions, the move counts), and the cells whose
    // distance may differ from the old one (`moved`).
    // Distances in `f64` on the old and new maps (and, with 4 actions, the new move counts),
    // and the cells whose distance may differ from the old one (`moved`). They are kept in
    // `f64` here, as the cold solver's lower bound uses them, and rounded to `f32` on return.
    let (distances, old_d, steps, moved): (Vec<f64>, Vec<f64>, Vec<u32>, Vec<usize>) = if four {
        // The old move counts from the old lengths (`s` additions of `res` in `f64`, then one
        // rounding to `f32`: the relative error is below 2^-24 + s 2^-53, under half a move
        // for `s` below 2^22), repaired around the change instead of a whole breadth-first
        // search. Longer routes (never on a grid of a few million cells) are counted afresh.
        let mut old_steps: Vec<u32> = old_distances
            .iter()
            .map(|&d| {
                if d.is_finite() {
                    (d as f64 / res).round() as u32
                } else {
                    u32::MAX
                }
            })
            .collect();
        if old_steps.iter().any(|&s| s != u32::MAX && s >= 1 << 22) {
            old_steps = super::solver::bfs_steps(old);
        }
        let mut steps = old_steps.clone();
        let moved = repair_steps(new, &mut steps, changed);
        let max = steps
            .iter()
            .chain(&old_steps)
            .copied()
            .filter(|&s| s != u32::MAX)
            .max()
            .unwrap_or(0) as usize;
        // Level lengths by repeated addition, as the breadth-first `shortest_lengths` adds them.
        let mut lv = Vec::with_capacity(max + 1);
        let mut d = 0.0f64;
        for _ in 0..=max {
            lv.push(d);
            d += res;
        }
        let len = |s: u32| {
            if s == u32::MAX {
                f64::INFINITY
            } else {
                lv[s as usize]
            }
        };
        let dist = steps.iter().map(|&s| len(s)).collect();
        let old_d = old_steps.iter().map(|&s| len(s)).collect();
        (dist, old_d, steps, moved)
    } else {
        // With 8 actions the `f64` lengths cannot be recovered from the stored `f32`: both maps
        // are searched afresh.
        let dist = super::analysis::shortest_lengths(new);
        let old_d = super::analysis::shortest_lengths(old);
        let steps = dist
            .iter()
            .map(|&d| {
                if d.is_finite() {
                    (d / res).floor() as u32
                } else {
                    u32::MAX
                }
            })
            .collect();
        let moved = (0..n).filter(|&i| dist[i] != old_d[i]).collect();
        (dist, old_d, steps, moved)
    };
    let rounded = |d: &[f64]| -> Vec<f32> { d.iter().map(|&x| x as f32).collect() };
    let (level, levels) = sweep_levels(new, &steps);
    let (f, far) = bound_factors(new, crash_cost);
    // The cold lower bound (with 4 actions from the move count, as `initial_values`).
    let lb = |i: usize| -> f64 {
        if !distances[i].is_finite() {
            -far
        } else if four {
            -f * (steps[i] as f64 * res)
        } else {
            -f * distances[i]
        }
    };
    let mut v = old_values.to_vec();
    // The 4-neighbourhood first, then the diagonals.
    const ALL8: [(isize, isize); 8] = [
        (0, 1),
        (0, -1),
        (-1, 0),
        (1, 0),
        (1, 1),
        (-1, 1),
        (-1, -1),
        (1, -1),
    ];
    let within = |x: usize, dirs: &'static [(isize, isize)]| {
        let (c, r) = ((x % w) as isize, (x / w) as isize);
        dirs.iter().filter_map(move |&(dc, dr)| {
            let (nc, nr) = (c + dc, r + dr);
            (nc >= 0 && nr >= 0 && nc < w as isize && nr < h as isize)
                .then(|| nr as usize * w + nc as usize)
        })
    };
    let nbrs: &'static [(isize, isize)] = if four { &ALL8[..4] } else { &ALL8 };
    let around = |x: usize| within(x, nbrs);
    let around8 = |x: usize| within(x, &ALL8);
    let updatable = |i: usize| i != goal && !new.is_blocked(i);
    // Dirty cells: the current sweep's (in `buckets`, below) and the next sweep's.
    const IN_CUR: u8 = 1;
    const IN_NEXT: u8 = 2;
    let mut state = vec![0u8; n];
    let mut next: Vec<u32> = Vec::new();
    for &c in changed {
        if new.is_blocked(c) {
            v[c] = -far;
        }
        for y in std::iter::once(c).chain(around8(c)) {
            if updatable(y) && state[y] & IN_NEXT == 0 {
                state[y] |= IN_NEXT;
                next.push(y as u32);
            }
        }
    }
    // Free cells other than the goal: the cold solve's updated cells.
    let free = (0..n).filter(|&i| updatable(i)).count();
    // Reset the cells whose route changed.
    let mut reset = 0usize;
    for &i in &moved {
        if !updatable(i) {
            continue;
        }
        let (dn, dold) = (distances[i], old_d[i]);
        if dn == dold {
            continue;
        }
        let start = if dn.is_finite() && dold.is_finite() {
            if dn > dold {
                lb(i).max(old_values[i] - f * (dn - dold))
            } else {
                lb(i).max(old_values[i])
            }
        } else {
            lb(i)
        };
        v[i] = start;
        reset += 1;
        if state[i] & IN_NEXT == 0 {
            state[i] |= IN_NEXT;
            next.push(i as u32);
        }
    }
    // Predicted fallback, before any sweep: the breadth-first distance of more than the share
    // changed, so their values all move. (A wider prediction, the cells with a shortest route
    // through a dirty cell, caught the doorway goals but was measured slower on 1024 x 1024: the
    // few warm sweeps before the late switch below give the whole solve a better start.)
    if reset > free / FALLBACK_SHARE {
        return Ok(Resolve::Cold {
            start: v,
            distances: rounded(&distances),
        });
    }
    let k = Kernel::new(new);
    let fast = (four && !slip_crash).then(|| Fast4 {
        w,
        h,
        pm: 1.0 - 2.0 * new.slip(),
        ps: new.slip(),
        g: new.gamma(),
        crash: crash_cost,
        cost: (1.0 - 2.0 * new.slip()) * res + 2.0 * new.slip() * res,
    });
    let blocked = new.blocked();
    let eps = options.threshold(new.gamma());
    let mut touched = vec![false; n];
    let mut touched_list: Vec<u32> = Vec::new();
    // One bucket per level of the order; a sweep runs through the levels of its dirty cells.
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); levels];
    let mut sweeps = 0usize;
    let mut updates = 0usize;
    let mut residual = 0.0f64;
    while !next.is_empty() {
        if sweeps >= options.max_sweeps {
            return Err(PlanError::NotConverged {
                sweeps,
                residual,
                threshold: eps,
            });
        }
        let (mut lo, mut hi) = (usize::MAX, 0usize);
        for &i in &next {
            let i = i as usize;
            state[i] = (state[i] & !IN_NEXT) | IN_CUR;
            let l = level[i] as usize;
            buckets[l].push(i as u32);
            lo = lo.min(l);
            hi = hi.max(l);
        }
        next.clear();
        sweeps += 1;
        residual = 0.0;
        let mut l = lo;
        while l <= hi {
            let cells = std::mem::take(&mut buckets[l]);
            for &x in &cells {
                let x = x as usize;
                state[x] &= !IN_CUR;
                let nv = match &fast {
                    Some(f) => f.update(&v, blocked, x),
                    None => k.update(&v, x),
                };
                updates += 1;
                let d = (nv - v[x]).abs();
                if nv != v[x] {
                    v[x] = nv;
                    if !touched[x] {
                        touched[x] = true;
                        touched_list.push(x as u32);
                    }
                }
                residual = residual.max(d);
                if !(d < eps) {
                    for y in around(x) {
                        if !updatable(y) {
                            continue;
                        }
                        let ly = level[y] as usize;
                        if ly > l {
                            if state[y] & IN_CUR == 0 {
                                state[y] |= IN_CUR;
                                buckets[ly].push(y as u32);
                                hi = hi.max(ly);
                            }
                        } else if state[y] & IN_NEXT == 0 {
                            state[y] |= IN_NEXT;
                            next.push(y as u32);
                        }
                    }
                }
            }
            let mut cells = cells;
            cells.clear();
            buckets[l] = cells;
            l += 1;
        }
        if touched_list.len() > free / FALLBACK_SHARE {
            return Ok(Resolve::Cold {
                start: v,
                distances: rounded(&distances),
            });
        }
    }
    // Greedy actions where a value or a blocked state they read changed.
    let mut actions = old_actions.to_vec();
    let mut redo = vec![false; n];
    let mut list: Vec<usize> = Vec::new();
    let mut mark = |i: usize, list: &mut Vec<usize>| {
        if !redo[i] {
            redo[i] = true;
            list.push(i);
        }
    };
    for &c in changed {
        mark(c, &mut list);
        for y in around8(c) {
            mark(y, &mut list);
        }
    }
    for &x in &touched_list {
        let x = x as usize;
        mark(x, &mut list);
        for y in around8(x) {
            mark(y, &mut list);
        }
    }
    for &i in &list {
        actions[i] = if i == goal || new.is_blocked(i) {
            u8::MAX
        } else {
            k.backup(&v, i).1
        };
    }
    Ok(Resolve::Warm(Resolved {
        values: v,
        actions,
        distances: rounded(&distances),
        region_cells: touched_list.len(),
        sweeps,
        updates,
        residual,
    }))
}

/// The level of every cell in the sweep order, and the number of levels: the move count (4
/// actions; with 8, the path length in cells, rounded down) for cells that reach the goal, then,
/// for those cut off from it, one level per move away from a cell next to a blocked one (as the
/// cold order), then the rest. Within a level of a 4-connected grid no cell reads another (the
/// grid graph is bipartite), so the order inside a level does not matter.
fn sweep_levels(mdp: &GridMdp, steps: &[u32]) -> (Vec<u32>, usize) {
    let n = mdp.num_states();
    let max = steps
        .iter()
        .filter(|&&s| s != u32::MAX)
        .max()
        .copied()
        .unwrap_or(0);
    let base = max + 1;
    let mut level: Vec<u32> = steps.to_vec();
    let nb4 = |x: usize| mdp.neighbors4(x);
    let blocked = mdp.blocked();
    let mut frontier: Vec<usize> = (0..n)
        .filter(|&x| steps[x] == u32::MAX && !blocked[x] && nb4(x).any(|y| blocked[y]))
        .collect();
    let mut top = base;
    if !frontier.is_empty() {
        let mut lv = base;
        for &x in &frontier {
            level[x] = lv;
        }
        let mut nextf = Vec::new();
        while !frontier.is_empty() {
            top = lv;
            for &x in &frontier {
                for y in nb4(x) {
                    if !blocked[y] && level[y] == u32::MAX {
                        level[y] = lv + 1;
                        nextf.push(y);
                    }
                }
            }
            std::mem::swap(&mut frontier, &mut nextf);
            nextf.clear();
            lv += 1;
        }
    }
    let last = top + 1;
    for l in level.iter_mut() {
        if *l == u32::MAX {
            *l = last; // blocked cells and cut-off cells without a blocked neighbour
        }
    }
    (level, last as usize + 1)
}

/// `Kernel::update` specialised to 4 actions with bumping slips: the same operations in the
/// same order (so the same values bit for bit), without the generic action loop's lookups.
struct Fast4 {
    w: usize,
    h: usize,
    pm: f64,
    ps: f64,
    g: f64,
    crash: f64,
    /// `p_main * resolution + 2 p_slip * resolution`, every action's expected length.
    cost: f64,
}

impl Fast4 {
    #[inline(always)]
    fn update(&self, v: &[f64], blocked: &super::Mask, i: usize) -> f64 {
        let (c, r) = (i % self.w, i / self.w);
        // North (up), south (down), west (left), east (right).
        let nb = [
            (r + 1 < self.h).then(|| i + self.w),
            (r > 0).then(|| i - self.w),
            (c > 0).then(|| i - 1),
            (c + 1 < self.w).then(|| i + 1),
        ];
        let mut best = f64::NEG_INFINITY;
        for (a, slips) in [(0usize, [2usize, 3]), (1, [2, 3]), (2, [0, 1]), (3, [0, 1])] {
            let mut ev = 0.0;
            let mut p_self = 0.0;
            match nb[a] {
                None => p_self += self.pm,
                Some(t) if blocked[t] => ev += self.pm * -self.crash,
                Some(t) => ev += self.pm * (self.g * v[t]),
            }
            for s in slips {
                match nb[s] {
                    None => p_self += self.ps,
                    Some(l) if blocked[l] => p_self += self.ps,
                    Some(l) => ev += self.ps * (self.g * v[l]),
                }
            }
            let stay = 1.0 - self.g * p_self;
            if stay <= 1e-12 {
                continue;
            }
            let q = (ev - self.cost) / stay;
            if q > best {
                best = q;
            }
        }
        best
    }
}

/// Repairs the breadth-first move counts `steps` (4 actions, `u32::MAX` unreachable or
/// blocked) of the old mask to those of `new`'s mask, which differs at `changed` only; returns
/// the cells whose count was rewritten (each once; some may end where they were).
///
/// First every cell that lost its support is invalidated, in increasing old count: a cell at
/// count `s` keeps it when an unblocked neighbour still has `s - 1` (by induction the old
/// counts left are lengths of paths on the new map, so upper bounds). Then the invalidated and
/// freed cells are seeded from their neighbours and a bucket-ordered (unit weights) Dijkstra
/// lowers every count it can: a cell left too high has, on its shortest path, a first cell
/// that is too high, next to one that is right, and only seeded cells or cells lowered by the
/// search can be so (two kept cells satisfy the old, consistent counts). The result is the
/// breadth-first search's, exactly (the counts are integers).
fn repair_steps(new: &GridMdp, steps: &mut [u32], changed: &[usize]) -> Vec<usize> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = new.num_states();
    let blocked = new.blocked();
    let goal = new.goal();
    let nb4 = |x: usize| new.neighbors4(x);
    let mut marked = vec![false; n];
    let mut moved: Vec<usize> = Vec::new();
    let mut mark = |i: usize, moved: &mut Vec<usize>| {
        if !marked[i] {
            marked[i] = true;
            moved.push(i);
        }
    };
    let mut heap: BinaryHeap<Reverse<(u32, u32)>> = BinaryHeap::new();
    let mut seeds: Vec<usize> = Vec::new();
    for &c in changed {
        if blocked[c] {
            let s = steps[c];
            if s != u32::MAX {
                steps[c] = u32::MAX;
                mark(c, &mut moved);
                for y in nb4(c) {
                    if !blocked[y] && steps[y] == s + 1 {
                        heap.push(Reverse((s + 1, y as u32)));
                    }
                }
            }
        } else {
            seeds.push(c);
        }
    }
    while let Some(Reverse((s, u))) = heap.pop() {
        let u = u as usize;
        if steps[u] != s || u == goal {
            continue;
        }
        if nb4(u).any(|y| !blocked[y] && steps[y] == s - 1) {
            continue;
        }
        steps[u] = u32::MAX;
        mark(u, &mut moved);
        seeds.push(u);
        for y in nb4(u) {
            if !blocked[y] && steps[y] == s + 1 {
                heap.push(Reverse((s + 1, y as u32)));
            }
        }
    }
    for &x in &seeds {
        if blocked[x] || x == goal {
            continue;
        }
        let t = nb4(x)
            .filter(|&y| !blocked[y] && steps[y] != u32::MAX)
            .map(|y| steps[y] + 1)
            .min();
        if let Some(t) = t {
            if t < steps[x] {
                steps[x] = t;
                mark(x, &mut moved);
                heap.push(Reverse((t, x as u32)));
            }
        }
    }
    while let Some(Reverse((s, u))) = heap.pop() {
        let u = u as usize;
        if steps[u] != s {
            continue;
        }
        for y in nb4(u) {
            if !blocked[y] && steps[y] > s + 1 {
                steps[y] = s + 1;
                mark(y, &mut moved);
                heap.push(Reverse((s + 1, y as u32)));
            }
        }
    }
    moved
}
