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
//! a quarter of the free cells (see [`FALLBACK_SHARE`]), the caller is told to solve cold.
//!
//! **Policy and distances.** The greedy action is recomputed at every cell whose value changed,
//! at every changed cell, and at their neighbours (a greedy action reads only the neighbours'
//! values and blocked states). The distances are the breadth-first (4 actions) or Dijkstra (8
//! actions) lengths of the new map, recomputed whole (linear, a few milliseconds on a million
//! cells) and bit for bit those of `analysis::shortest_lengths`.

use super::problem::{ActionSet, GridMdp, Model};
use super::solver::{bfs_steps, bound_factors, Kernel};
use super::{PlanError, SolverOptions};

/// A re-solved shortest-model problem.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// Values on the new map.
    pub values: Vec<f64>,
    /// Greedy actions (as `ValueIteration::greedy_actions`).
    pub actions: Vec<u8>,
    /// Shortest path lengths on the new map (as `analysis::shortest_lengths`).
    pub distances: Vec<f64>,
    /// Distinct cells updated at least once (the affected region).
    pub region_cells: usize,
    /// Sweeps over the dirty cells.
    pub sweeps: usize,
    /// Cell updates in all.
    pub updates: usize,
    /// Largest change of the last sweep.
    pub residual: f64,
}

/// When the warm sweeps have changed the values of more than one free cell in this many, the
/// change reaches most of the goal's value function (a collapse beside the goal shifts every
/// value upstream of it), and the dirty sweeps would visit nearly every cell about as often as a
/// cold solve does (measured on rooms-and-doors 1024 x 1024, a doorway next to a goal: 234
/// dirty sweeps reaching 565 000 of 739 000 cells; the cold solve of the changed map, 261
/// sweeps) at about five times the cost per update of the cold solver's compact kernel, and on
/// one thread where the cold solver has two. [`resolve_shortest`] then returns `None`, and the
/// caller solves cold (`Plans::resolve` does so after the other goals, with both threads).
pub const FALLBACK_SHARE: usize = 4;

/// Re-solves the shortest model `new` (the problem `old` with another blocked mask, same goal,
/// size and parameters) from the old solution: `old_values` (converged values of `old`),
/// `old_actions` (their greedy actions), `old_distances` (`shortest_lengths(old)`), and
/// `changed`, every cell whose blocked state differs (any order; a superset is allowed).
/// `None` when the change reaches more than `1 / FALLBACK_SHARE` of the free cells: solve cold.
pub fn resolve_shortest(
    old: &GridMdp,
    new: &GridMdp,
    old_values: &[f64],
    old_actions: &[u8],
    old_distances: &[f64],
    changed: &[usize],
    options: &SolverOptions,
) -> Result<Option<Resolved>, PlanError> {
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
    // Distances on the new map (and, with 4 actions, the move counts).
    let (distances, steps): (Vec<f64>, Vec<u32>) = if four {
        let steps = bfs_steps(new);
        let max = steps
            .iter()
            .filter(|&&s| s != u32::MAX)
            .max()
            .copied()
            .unwrap_or(0) as usize;
        // Level lengths by repeated addition, as the breadth-first `shortest_lengths` adds them.
        let mut lv = Vec::with_capacity(max + 1);
        let mut d = 0.0f64;
        for _ in 0..=max {
            lv.push(d);
            d += res;
        }
        let dist = steps
            .iter()
            .map(|&s| {
                if s == u32::MAX {
                    f64::INFINITY
                } else {
                    lv[s as usize]
                }
            })
            .collect();
        (dist, steps)
    } else {
        let dist = super::analysis::shortest_lengths(new);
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
        (dist, steps)
    };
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
    let nbrs: &[(isize, isize)] = if four {
        &[(0, 1), (0, -1), (-1, 0), (1, 0)]
    } else {
        &[
            (0, 1),
            (0, -1),
            (-1, 0),
            (1, 0),
            (1, 1),
            (-1, 1),
            (-1, -1),
            (1, -1),
        ]
    };
    let around = |x: usize| {
        let (c, r) = ((x % w) as isize, (x / w) as isize);
        nbrs.iter().filter_map(move |&(dc, dr)| {
            let (nc, nr) = (c + dc, r + dr);
            (nc >= 0 && nr >= 0 && nc < w as isize && nr < h as isize)
                .then(|| nr as usize * w + nc as usize)
        })
    };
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
    let around8 = |x: usize| {
        let (c, r) = ((x % w) as isize, (x / w) as isize);
        ALL8.iter().filter_map(move |&(dc, dr)| {
            let (nc, nr) = (c + dc, r + dr);
            (nc >= 0 && nr >= 0 && nc < w as isize && nr < h as isize)
                .then(|| nr as usize * w + nc as usize)
        })
    };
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
    // Reset the cells whose route changed.
    for i in 0..n {
        if !updatable(i) {
            continue;
        }
        let (dn, dold) = (distances[i], old_distances[i]);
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
        if state[i] & IN_NEXT == 0 {
            state[i] |= IN_NEXT;
            next.push(i as u32);
        }
    }
    // Free cells other than the goal: the cold solve's updated cells.
    let free = (0..n).filter(|&i| updatable(i)).count();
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
            return Ok(None);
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
    Ok(Some(Resolved {
        values: v,
        actions,
        distances,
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
    let (w, h, n) = (mdp.width(), mdp.height(), mdp.num_states());
    let max = steps
        .iter()
        .filter(|&&s| s != u32::MAX)
        .max()
        .copied()
        .unwrap_or(0);
    let base = max + 1;
    let mut level: Vec<u32> = steps.to_vec();
    let nb4 = |x: usize| {
        let c = x % w;
        [
            (x + w < n).then(|| x + w),
            (x >= w).then(|| x - w),
            (c > 0).then(|| x - 1),
            (c + 1 < w).then(|| x + 1),
        ]
        .into_iter()
        .flatten()
    };
    let _ = h;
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
    fn update(&self, v: &[f64], blocked: &[bool], i: usize) -> f64 {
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
