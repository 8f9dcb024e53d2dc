//! A large neighbourhood search on a found joint plan (MAPF-LNS, Li et al., IJCAI 2021; its
//! repair step as in MAPF-LNS2, AAAI 2022): take a few robots' routes out, plan them again one
//! at a time against everyone else's (a space-time A* under the transition rule), keep the
//! result when it is better, else put the old routes back.
//!
//! The plan is handled as LaCAM gives it, a sequence of configurations. Each route planned
//! again keeps the transition rule against every other route at every step, so the result is
//! again a sequence of valid steps from the same first configuration to a last one where every
//! robot is out (or parked): everything `docs/coordination.md` argues of a plan holds of it.
//! [`valid_sequence`] checks that over the whole plan before it is handed on; a plan that
//! failed it (it cannot, by construction) would be dropped for the one the search found.
//!
//! The budget is counted in iterations and in A* expansions, never in wall time: the same
//! problem gives the same plan on every machine.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use crate::geom::dist;

use super::graph::NONE;
use super::lacam::{leg, off_line, vert, Problem, Ties, EXITED};

/// What the search on the plan minimises (`[tasks] objective`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// The last robot's exit first, then the sum of exits.
    Makespan,
    /// The sum of the robots' exit times first, then the last one.
    SumOfTimes,
}

/// The search's budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Refine {
    /// Neighbourhoods tried (0: the plan is kept as found).
    pub iterations: u32,
    /// Robots taken out at a time.
    pub neighbourhood: usize,
    /// Expansions allowed for one robot's route.
    pub expansions: usize,
    /// Work allowed for the whole search: expansions plus the vertices marked unsafe while the
    /// safe intervals are built (the search stops before the iteration that would exceed it).
    pub work: u64,
    /// What counts as better.
    pub objective: Objective,
    /// After the neighbourhoods, every robot is planned again in turn against the others,
    /// preferring among its earliest routes the one nearest the straight lines of its legs,
    /// and keeps the new route where it is out no later: the staircases along the line that
    /// straight drives cut (`sim.shortcuts`).
    pub straighten: bool,
}

impl Refine {
    /// No search on the plan.
    pub const OFF: Refine = Refine {
        iterations: 0,
        neighbourhood: 8,
        expansions: 20_000,
        work: 100_000_000,
        objective: Objective::Makespan,
        straighten: false,
    };
}

/// What the search did, for the report and the benchmarks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RefineStats {
    /// Neighbourhoods tried.
    pub iterations: u32,
    /// Neighbourhoods kept.
    pub improved: u32,
    /// Work done (expansions and unsafe marks; see [`Refine::work`]).
    pub work: u64,
    /// Makespan (steps) before and after.
    pub makespan: (u32, u32),
    /// Sum of exit times (steps) before and after.
    pub sum_of_times: (u64, u64),
}

/// The robots' routes, one state a step (the last repeated from its end on).
struct Routes {
    paths: Vec<Vec<u32>>,
}

impl Routes {
    fn from_sequence(seq: &[Vec<u32>]) -> Self {
        let n = seq.first().map_or(0, Vec::len);
        let paths = (0..n)
            .map(|i| {
                let mut p: Vec<u32> = seq.iter().map(|c| c[i]).collect();
                while p.len() > 1 && p[p.len() - 2] == p[p.len() - 1] {
                    p.pop();
                }
                p
            })
            .collect();
        Self { paths }
    }

    fn state(&self, i: usize, t: usize) -> u32 {
        let p = &self.paths[i];
        p[t.min(p.len() - 1)]
    }

    /// Steps until the last robot is out (or stands where it parks for good).
    fn makespan(&self) -> u32 {
        self.paths
            .iter()
            .map(|p| p.len() as u32 - 1)
            .max()
            .unwrap_or(0)
    }

    /// Steps until robot `i` is out, or parked for good.
    fn cost(&self, i: usize) -> u64 {
        self.paths[i].len() as u64 - 1
    }

    fn sum_of_times(&self) -> u64 {
        (0..self.paths.len()).map(|i| self.cost(i)).sum()
    }

    fn to_sequence(&self) -> Vec<Vec<u32>> {
        let t_len = self.makespan() as usize + 1;
        (0..t_len)
            .map(|t| (0..self.paths.len()).map(|i| self.state(i, t)).collect())
            .collect()
    }
}

/// The objective's key: smaller is better.
fn key(r: &Routes, objective: Objective) -> (u64, u64) {
    let (m, s) = (r.makespan() as u64, r.sum_of_times());
    match objective {
        Objective::Makespan => (m, s),
        Objective::SumOfTimes => (s, m),
    }
}

/// A deterministic generator for the neighbourhoods (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// The safe intervals of every vertex, flat: vertex `v`'s are `runs[start[v]..start[v + 1]]`,
/// in increasing order, disjoint and not adjacent.
struct SafeIntervals {
    start: Vec<u32>,
    runs: Vec<(u32, u32)>,
}

impl SafeIntervals {
    /// The complement on each of `n` vertices of the unsafe runs `(vertex, first, last)`
    /// (in any order): bucketed by vertex (a counting sort), each bucket sorted.
    fn from_unsafe(n: usize, unsafe_runs: &[(u32, u32, u32)]) -> Self {
        let mut first = vec![0u32; n + 1];
        for &(u, _, _) in unsafe_runs {
            first[u as usize + 1] += 1;
        }
        for v in 0..n {
            first[v + 1] += first[v];
        }
        let mut fill = first.clone();
        let mut bucketed = vec![(0u32, 0u32); unsafe_runs.len()];
        for &(u, a, b) in unsafe_runs {
            bucketed[fill[u as usize] as usize] = (a, b);
            fill[u as usize] += 1;
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut runs = Vec::with_capacity(n + unsafe_runs.len());
        for v in 0..n {
            start.push(runs.len() as u32);
            let here = &mut bucketed[first[v] as usize..first[v + 1] as usize];
            here.sort_unstable();
            let mut next = 0u32; // the first step not known unsafe
            for &(a, b) in here.iter() {
                if a > next {
                    runs.push((next, a - 1));
                }
                if b == u32::MAX {
                    next = u32::MAX;
                    break;
                }
                next = next.max(b + 1);
            }
            if next != u32::MAX {
                runs.push((next, u32::MAX));
            }
        }
        start.push(runs.len() as u32);
        Self { start, runs }
    }

    fn of(&self, v: u32) -> &[(u32, u32)] {
        &self.runs[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }
}

/// One robot's view of the problem: its distance to its goals, the rule against others.
struct Agent<'p, 'a> {
    p: &'p Problem<'a>,
    i: usize,
}

impl Agent<'_, '_> {
    /// Steps left: hops through the rest of its trip, and the step out ([`NONE`]: a goal is
    /// unreachable from `s`).
    fn h(&self, s: u32) -> u32 {
        let hops = self.p.hops_left(self.i, s);
        if hops >= u64::from(NONE) {
            return NONE;
        }
        hops as u32 + u32::from(!self.p.agents[self.i].parks)
    }

    fn d_min(&self, j: usize) -> f64 {
        self.p.agents[self.i].radius + self.p.agents[j].radius + self.p.margin
    }

    /// The safe intervals of every vertex for robot `i` against the other routes in `r`:
    /// per vertex, the maximal runs of steps `[a, b]` (inclusive, `b == u32::MAX`: for good)
    /// at which no other robot stands closer than the coordination distance.
    fn safe_intervals(&self, r: &Routes, work: &mut u64) -> SafeIntervals {
        let g = self.p.graph;
        let rmax = self.p.agents.iter().map(|a| a.radius).fold(0.0, f64::max);
        // The work counted is the stencil's blocks a run (so that budgets end where they always
        // have); the look-ups are the precomputed near vertices of the largest coordination
        // distance, which hold every vertex nearer than `d`.
        let looked = g
            .stencil(self.p.agents[self.i].radius + rmax + self.p.margin)
            .len() as u64;
        let near = g.near(2.0 * rmax + self.p.margin);
        // Every unsafe run as (vertex, first step, last step), in one vector: a vector per
        // vertex cost one allocation per vertex and call, most of the fallback's time with 256
        // robots (session 21).
        let mut unsafe_runs: Vec<(u32, u32, u32)> = Vec::new();
        for (j, path) in r.paths.iter().enumerate() {
            if j == self.i {
                continue;
            }
            let d = self.d_min(j);
            let mut t0 = 0usize;
            while t0 < path.len() {
                let s = path[t0];
                let mut t1 = t0;
                while t1 + 1 < path.len() && path[t1 + 1] == s {
                    t1 += 1;
                }
                if s != EXITED {
                    // The last state of a route stays for good.
                    let end = if t1 + 1 == path.len() {
                        u32::MAX
                    } else {
                        t1 as u32
                    };
                    let v = vert(s);
                    let pv = g.point(v);
                    for &u in near.of(v) {
                        if dist(g.point(u), pv) < d {
                            unsafe_runs.push((u, t0 as u32, end));
                        }
                    }
                    *work += looked;
                }
                t0 = t1 + 1;
            }
        }
        SafeIntervals::from_unsafe(g.len(), &unsafe_runs)
    }

    /// The earliest route of robot `i` from its start against the others' routes in `r` (its
    /// own ignored), within `budget` expansions: safe interval path planning (Phillips and
    /// Likhachev, ICRA 2011) under the transition rule. A move from `v` to `w` at step
    /// `t -> t + 1` is valid exactly when both are safe at `t` and at `t + 1` (the rule's three
    /// conditions against every other robot), so from `v` reached at `a` in its interval
    /// `[., e]` it reaches `w` in its interval `[c, f]` at `max(a, c) + 1` if that is at most
    /// `min(e, f)`. It leaves by its exit at the step after it arrives there with its trip
    /// done, if the exit is safe at that step too; a parking robot is done when it reaches its
    /// target in an interval that lasts for good.
    fn plan(&self, r: &Routes, budget: usize, line: bool, work: &mut u64) -> Option<Vec<u32>> {
        let s0 = r.paths[self.i][0];
        if s0 == EXITED {
            return Some(vec![EXITED]);
        }
        let safe = self.safe_intervals(r, work);
        let parks = self.p.agents[self.i].parks;
        let g = self.p.graph;
        let interval_of = |v: u32, t: u32| safe.of(v).iter().position(|&(a, b)| a <= t && t <= b);
        let k0 = interval_of(vert(s0), 0)?;
        // Nodes: (state, interval, arrival, parent).
        let mut nodes: Vec<(u32, u32, u32, u32)> = vec![(s0, k0 as u32, 0, NONE)];
        let mut best: HashMap<(u32, u32), u32> = HashMap::new();
        best.insert((s0, k0 as u32), 0);
        // Among nodes as promising and as deep, the one nearest the straight line of its leg
        // first when `line` (as the configuration generator does under the line ties), so
        // that an unhindered route is the staircase along the line, not an L.
        let off = |s: u32| -> u32 {
            if !line {
                return 0;
            }
            let (i, l) = (self.i, leg(s));
            let from = g.point(self.p.leg_start(i, l));
            let to = g.point(self.p.goal_on(i, l).vertex);
            off_line(g.point(vert(s)), from, to) as u32
        };
        let mut open = BinaryHeap::new();
        open.push(Reverse((self.h(s0), Reverse(0u32), 0u32, 0u32)));
        let mut expanded = 0usize;
        while let Some(Reverse((_, Reverse(a), _, id))) = open.pop() {
            let (s, k, arr, _) = nodes[id as usize];
            if arr != a || best.get(&(s, k)).is_some_and(|&b| b < a) {
                continue;
            }
            expanded += 1;
            *work += 1;
            if expanded > budget {
                return None;
            }
            let v = vert(s);
            let (_, end) = safe.of(v)[k as usize];
            if self.p.at_last_goal(self.i, s) {
                if parks {
                    if end == u32::MAX {
                        return Some(self.unroll(&nodes, id, None));
                    }
                } else if a < end {
                    return Some(self.unroll(&nodes, id, Some(EXITED)));
                } else {
                    continue;
                }
            }
            for w in g.neighbors(v) {
                let s2 = self.p.arrive(self.i, w, leg(s));
                let h = self.h(s2);
                if h == NONE {
                    continue;
                }
                for (k2, &(c, f)) in safe.of(w).iter().enumerate() {
                    let t = a.max(c);
                    if t == u32::MAX || t >= end.min(f) {
                        if c > end {
                            break;
                        }
                        continue;
                    }
                    let arrive = t + 1;
                    let key = (s2, k2 as u32);
                    if best.get(&key).is_some_and(|&b| b <= arrive) {
                        continue;
                    }
                    best.insert(key, arrive);
                    nodes.push((s2, k2 as u32, arrive, id));
                    open.push(Reverse((
                        arrive.saturating_add(h),
                        Reverse(arrive),
                        off(s2),
                        nodes.len() as u32 - 1,
                    )));
                }
            }
        }
        None
    }

    /// The route, one state a step, to node `id` (waiting where the search waited), then
    /// `last` if given.
    fn unroll(&self, nodes: &[(u32, u32, u32, u32)], mut id: u32, last: Option<u32>) -> Vec<u32> {
        let mut hops = Vec::new();
        while id != NONE {
            let (s, _, a, parent) = nodes[id as usize];
            hops.push((s, a));
            id = parent;
        }
        hops.reverse();
        let mut out = Vec::new();
        for w in hops.windows(2) {
            let ((s, a), (_, b)) = (w[0], w[1]);
            // Stands at `s` from `a` to `b - 1`, then steps on.
            for _ in a..b {
                out.push(s);
            }
        }
        out.push(hops.last().expect("a route has its start").0);
        out.extend(last);
        out
    }
}

/// Prioritized planning (Silver, AIIDE 2005; Erdmann and Lozano-Pérez, 1987): the robots in
/// `order`, each given the earliest route (safe interval path planning under the transition
/// rule, as the neighbourhoods' repairs) against the routes of those planned before it and the
/// start of every robot still to plan, where that one stands for good until its turn. So a
/// robot's start is never crossed before it is planned, and each route found keeps the rule
/// against every route planned and every start waiting; the sequence is checked whole all the
/// same. A robot whose search takes more than `expansions` is passed over for now, as one
/// without a route. `None` when no robot left finds a route, when the work of all the
/// attempts (expansions and unsafe marks, as [`Refine::work`] counts them, and a vertex count
/// an attempt) passes `work_budget` before the last route. `order` lists every robot in the
/// building (the caller's service order).
pub(super) fn prioritized(
    p: &Problem<'_>,
    init: &[u32],
    order: &[usize],
    expansions: usize,
    work_budget: u64,
) -> Option<Vec<Vec<u32>>> {
    let mut r = Routes {
        paths: init.iter().map(|&s| vec![s]).collect(),
    };
    let line = p.ties == Ties::Line;
    let mut work = 0u64;
    // Greedy in `order`: the first robot still to plan that finds a route takes it; each
    // route planned only frees its start, so a robot walled in by starts may find one later.
    let mut left = order.to_vec();
    while !left.is_empty() {
        let (slot, path) = left.iter().enumerate().find_map(|(slot, &i)| {
            if work > work_budget {
                return None;
            }
            // An attempt also sets up and scans the safe intervals of every vertex, which the
            // search's own count leaves out (it is the same for every repair there).
            work += p.graph.len() as u64;
            let path = (Agent { p, i }).plan(&r, expansions, line, &mut work)?;
            Some((slot, path))
        })?;
        let i = left.remove(slot);
        r.paths[i] = path;
    }
    let seq = r.to_sequence();
    valid_sequence(p, &seq).then_some(seq)
}

/// Whether `seq` is a sequence of valid steps under the transition rule (each robot staying,
/// moving to a neighbour, or leaving; every two robots' places, before and after each step, at
/// least the coordination distance apart; no robot coming back in).
pub(super) fn valid_sequence(p: &Problem<'_>, seq: &[Vec<u32>]) -> bool {
    let g = p.graph;
    let n = p.agents.len();
    let at = |s: u32| (s != EXITED).then(|| g.point(vert(s)));
    seq.windows(2).all(|w| {
        let (c, d) = (&w[0], &w[1]);
        (0..n).all(|i| {
            let moved_ok = match (c[i], d[i]) {
                (EXITED, EXITED) => true,
                (EXITED, _) => false,
                (_, EXITED) => true,
                (a, b) => vert(a) == vert(b) || g.adjacent(vert(a), vert(b)),
            };
            moved_ok
                && (i + 1..n).all(|j| {
                    let need = p.agents[i].radius + p.agents[j].radius + p.margin;
                    let far = |x: Option<[f64; 2]>, y: Option<[f64; 2]>| match (x, y) {
                        (Some(x), Some(y)) => dist(x, y) >= need,
                        _ => true,
                    };
                    far(at(d[i]), at(d[j])) && far(at(c[i]), at(d[j])) && far(at(d[i]), at(c[j]))
                })
        })
    })
}

/// Improves the plan `seq` (LaCAM's configurations, loops taken out) within `cfg`'s budget.
pub(super) fn improve(p: &Problem<'_>, seq: &mut Vec<Vec<u32>>, cfg: Refine) -> RefineStats {
    let mut r = Routes::from_sequence(seq);
    let n = r.paths.len();
    let mut stats = RefineStats {
        makespan: (r.makespan(), r.makespan()),
        sum_of_times: (r.sum_of_times(), r.sum_of_times()),
        ..Default::default()
    };
    // Only robots that leave are taken out: a parked robot's place is kept as it is.
    let movable: Vec<usize> = (0..n)
        .filter(|&i| r.paths[i][0] != EXITED && !p.agents[i].parks)
        .collect();
    if cfg.iterations > 0 && movable.len() >= 2 {
        neighbourhoods(p, &mut r, &movable, cfg, &mut stats);
    }
    if cfg.straighten {
        straighten(p, &mut r, &movable, cfg, &mut stats);
    }
    stats.makespan.1 = r.makespan();
    stats.sum_of_times.1 = r.sum_of_times();
    *seq = r.to_sequence();
    stats
}

/// The large neighbourhood search: `cfg.iterations` neighbourhoods of `movable` robots taken
/// out and planned again one after another, kept where the plan is better.
fn neighbourhoods(
    p: &Problem<'_>,
    r: &mut Routes,
    movable: &[usize],
    cfg: Refine,
    stats: &mut RefineStats,
) {
    let n = r.paths.len();
    let line = p.ties == Ties::Line;
    // The earliest each robot could be out alone: its delay is its cost above that.
    let alone: Vec<u64> = (0..n)
        .map(|i| match r.paths[i][0] {
            EXITED => 0,
            s => Agent { p, i }.h(s) as u64,
        })
        .collect();
    let mut rng = Rng(0x5eed_1a5e ^ n as u64);
    let k = cfg.neighbourhood.clamp(1, movable.len());
    let mut tabu = vec![0u32; n];
    for it in 0..cfg.iterations {
        if stats.work >= cfg.work {
            break;
        }
        stats.iterations += 1;
        let chosen = neighbourhood(r, p, movable, &alone, &mut tabu, it, k, &mut rng);
        let before = key(r, cfg.objective);
        let old: Vec<Vec<u32>> = chosen.iter().map(|&i| r.paths[i].clone()).collect();
        // Out of the plan while they are planned again, one after another.
        for &i in &chosen {
            r.paths[i] = vec![EXITED];
        }
        let mut ok = true;
        for (&i, o) in chosen.iter().zip(&old) {
            r.paths[i] = vec![o[0]];
            match (Agent { p, i }).plan(r, cfg.expansions, line, &mut stats.work) {
                Some(path) => r.paths[i] = path,
                None => {
                    ok = false;
                    break;
                }
            }
        }
        if ok && key(r, cfg.objective) < before {
            stats.improved += 1;
        } else {
            for (&i, o) in chosen.iter().zip(old) {
                r.paths[i] = o;
            }
        }
    }
}

/// Every robot of `movable` in turn planned again against the others with the line
/// preferred ([`Refine::straighten`]); its new route kept where it is out no later (so no
/// other robot's time and neither objective gets worse).
fn straighten(
    p: &Problem<'_>,
    r: &mut Routes,
    movable: &[usize],
    cfg: Refine,
    stats: &mut RefineStats,
) {
    for &i in movable {
        let old = std::mem::take(&mut r.paths[i]);
        r.paths[i] = vec![old[0]];
        match (Agent { p, i }).plan(r, cfg.expansions, true, &mut stats.work) {
            Some(path) if path.len() <= old.len() => {
                r.paths[i] = path;
            }
            _ => r.paths[i] = old,
        }
    }
}

/// The robots taken out at iteration `it`: on even iterations the most delayed robot (not
/// taken as such in the last few) and robots whose routes came near its own, shuffled; on odd
/// ones `k` robots at random.
#[allow(clippy::too_many_arguments)]
fn neighbourhood(
    r: &Routes,
    p: &Problem<'_>,
    movable: &[usize],
    alone: &[u64],
    tabu: &mut [u32],
    it: u32,
    k: usize,
    rng: &mut Rng,
) -> Vec<usize> {
    let mut pool: Vec<usize> = movable.to_vec();
    let mut out = Vec::with_capacity(k);
    if it.is_multiple_of(2) {
        let worst = movable
            .iter()
            .copied()
            .filter(|&i| tabu[i] <= it)
            .max_by_key(|&i| (r.cost(i).saturating_sub(alone[i]), Reverse(i)));
        if let Some(a) = worst {
            tabu[a] = it + 8;
            out.push(a);
            let g = p.graph;
            let reach = 2.0 * g.cell;
            let near: Vec<usize> = movable
                .iter()
                .copied()
                .filter(|&j| j != a)
                .filter(|&j| {
                    (0..r.paths[a].len()).any(|t| {
                        let (x, y) = (r.state(a, t), r.state(j, t));
                        x != EXITED && y != EXITED && {
                            let d = p.agents[a].radius + p.agents[j].radius + p.margin;
                            dist(g.point(vert(x)), g.point(vert(y))) < d + reach
                        }
                    })
                })
                .collect();
            pool = near;
        }
    }
    while out.len() < k && !pool.is_empty() {
        out.push(pool.swap_remove(rng.below(pool.len())));
    }
    // The order they are planned in, at random.
    for a in (1..out.len()).rev() {
        out.swap(a, rng.below(a + 1));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{Rng, SafeIntervals};

    /// The safe intervals, flat, against brute force: random unsafe runs (some for good) on
    /// a few vertices, every step up to past the last run checked one by one, and each
    /// vertex's intervals sorted, disjoint, not adjacent, the last one for good unless a run
    /// is.
    #[test]
    fn safe_intervals_are_the_complement_of_the_unsafe_runs() {
        let mut rng = Rng(7);
        for _ in 0..300 {
            let n = 1 + rng.below(6);
            let runs: Vec<(u32, u32, u32)> = (0..rng.below(12))
                .map(|_| {
                    let u = rng.below(n) as u32;
                    let a = rng.below(30) as u32;
                    let b = if rng.below(8) == 0 {
                        u32::MAX
                    } else {
                        a + rng.below(6) as u32
                    };
                    (u, a, b)
                })
                .collect();
            let safe = SafeIntervals::from_unsafe(n, &runs);
            for v in 0..n as u32 {
                let of = safe.of(v);
                for t in 0..60u32 {
                    let unsafe_here = runs.iter().any(|&(u, a, b)| u == v && a <= t && t <= b);
                    let in_safe = of.iter().any(|&(a, b)| a <= t && t <= b);
                    assert_eq!(
                        in_safe, !unsafe_here,
                        "vertex {v} step {t}: {runs:?} -> {of:?}"
                    );
                }
                for w in of.windows(2) {
                    assert!(w[0].1 != u32::MAX && w[0].1 + 1 < w[1].0, "{of:?}");
                }
                let for_good = runs.iter().any(|&(u, _, b)| u == v && b == u32::MAX);
                assert_eq!(
                    of.last().is_some_and(|&(_, b)| b == u32::MAX),
                    !for_good,
                    "{runs:?} -> {of:?}"
                );
            }
        }
    }
}
