//! Assignment of victims to rescue robots for one round of a
//! sequential-rounds rescue.
//!
//! # The round
//!
//! Each free robot `r` gets a *trip*: up to `capacity[r]` victims picked up
//! in order, after which the robot drives to the exit of lowest cost from its
//! last victim. Costs are expected path costs in metres.
//!
//! * **Trip cost** ([`trip_cost`]): `to_victim[r][t0] + Σ between[t_i][t_{i+1}]
//!   + out[t_last]`, added left to right in `f64`; the empty trip costs `0`.
//! * Every victim on a trip is out when the trip ends, so the round's
//!   **makespan** is the largest trip cost and its **sum of times** is
//!   `Σ_r len(trip_r) × trip_cost(trip_r)`.
//!
//! # Input conventions (nothing is validated, nothing panics)
//!
//! * `NaN` costs are unreachable (`+∞`); negative costs count as `0`.
//! * Missing entries (short or ragged slices, empty `between`) are
//!   unreachable; a missing `priority` is `0`; a missing `capacity` is `1`;
//!   a capacity of `0` means the robot takes nothing.
//! * The robots are the rows of `to_victim`; the number of victims is the
//!   longest of `out`, `priority` and the rows of `to_victim`.
//! * A trip is *feasible* when its cost is finite. A victim is *reachable*
//!   when some robot of capacity ≥ 1 has a feasible one-victim trip to it;
//!   the others are listed in [`Assignment::unreachable`].
//!
//! # Integer units
//!
//! Comparisons of the optimal rules are made in integer millimetres
//! ([`cost_units`]): a trip's `f64` cost in metres times
//! [`UNITS_PER_METRE`], rounded to the nearest integer and clamped to
//! [`MAX_COST_UNITS`] (10⁹ m: larger finite costs tie with each other).
//! The round's objectives in units are the largest trip's units (makespan)
//! and `Σ len × units` (sum of times).
//!
//! # Rules every valid round follows, in this order
//!
//! 1. **One each before a second**: the round keeps busy as many robots as
//!    any feasible round could (the maximum number of robots that can be
//!    given at least one victim at once), so no robot that could have had a
//!    victim idles while another carries two.
//! 2. **As many as it can**: among those, it assigns the largest number `K`
//!    of victims (with consistent costs `K = min(total capacity, reachable
//!    victims matchable)`; it can be smaller when capacities or reach are
//!    lopsided).
//! 3. **Priority**: among those, the *priority profile* (how many victims of
//!    each priority value are assigned, from the highest priority down) is
//!    lexicographically largest: a victim of priority `p` is not left out
//!    while one of lower priority is taken, unless reach forces it.
//! 4. **Objective**: among those, [`Rule::Optimal`] minimises the objective;
//!    `Makespan` ties are broken by the smaller sum of times.
//!
//! # Algorithms and limits
//!
//! * [`Rule::Optimal`], every capacity 1 (after clamping to the number of
//!   victims): exact. `SumOfTimes` is one Kuhn–Munkres
//!   ([`pathfinding::kuhn_munkres::kuhn_munkres_min`]) on `i128` costs
//!   `units − W(priority) − F`, where `W` and `F` are big-M offsets that make
//!   rules 1–3 dominate the cost (their size is computed with checked
//!   arithmetic; on overflow the round falls back to [`Rule::Greedy`]).
//!   Unreachable pairs get the sentinel `0`, larger than every real cost,
//!   and are dropped from the result. The matrix is transposed when there are
//!   more robots than victims (pathfinding needs rows ≤ columns).
//!   `Makespan` is a bottleneck assignment: binary search over the sorted
//!   distinct pair costs for the smallest threshold `T` whose restricted
//!   Kuhn–Munkres still meets rules 1–3; the solution at `T` has the
//!   smallest sum of times among them.
//! * [`Rule::Optimal`], some capacity > 1, small instance (at most
//!   [`EXACT_MAX_VICTIMS`] victims, at most [`EXACT_MAX_ROBOTS`] robots and
//!   `robots × 3^victims × (min(robots, victims) + 1)` at most
//!   [`EXACT_BUDGET`]): exact. Each robot's best trip for every victim subset
//!   comes from a Held–Karp dynamic programme over pickup orders; a dynamic
//!   programme over robots and subsets then picks the best round (makespan
//!   again by binary search on a threshold).
//! * [`Rule::Optimal`], some capacity > 1, larger instance: **not exact**.
//!   Each robot is replicated into `capacity` slots, the first of which
//!   carries the one-each bonus; slots are matched to victims as above using
//!   one-victim trip costs as a proxy; then each robot's trip is put in its
//!   cheapest pickup order (exact for at most [`ORDER_MAX`] victims, else
//!   kept in proxy order). A trip that is infeasible in every order is cut
//!   to its cheapest single victim; the others wait for the next round.
//! * [`Rule::Greedy`]: nearest free victim first, see [`Rule::Greedy`]. It
//!   may break rules 1–3 (a greedy choice can block a better matching).
//! * Determinism: the same input gives the same output. Greedy breaks ties
//!   by robot index, then victim index; the dynamic programmes keep the
//!   first optimum in index order; Kuhn–Munkres returns the optimum its fixed
//!   index order finds (not necessarily the lexicographically smallest one).

use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;

/// Integer cost units per metre (millimetres).
pub const UNITS_PER_METRE: f64 = 1000.0;
/// Largest cost in units (10⁹ m); larger finite costs are clamped to it.
pub const MAX_COST_UNITS: i64 = 1_000_000_000_000;
/// Most victims for which capacity > 1 is solved exactly.
pub const EXACT_MAX_VICTIMS: usize = 12;
/// Most robots for which capacity > 1 is solved exactly.
pub const EXACT_MAX_ROBOTS: usize = 64;
/// Work bound `robots × 3^victims × (min(robots, victims) + 1)` of the exact
/// capacity > 1 programme.
pub const EXACT_BUDGET: u64 = 30_000_000;
/// Longest trip put in its cheapest pickup order by the non-exact path.
pub const ORDER_MAX: usize = 10;

/// What [`Rule::Optimal`] minimises once the round's rules are met.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Objective {
    /// The largest trip cost; ties broken by the smaller sum of times.
    Makespan,
    /// `Σ len(trip) × trip_cost(trip)`.
    SumOfTimes,
}

/// How a round is assigned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rule {
    /// Best round for the objective under the module's rules (see the module
    /// doc for when it is exact).
    Optimal(Objective),
    /// Nearest free victim first: repeatedly, among robots with spare
    /// capacity (only robots with an empty trip while any of them can take a
    /// victim), take the feasible (robot, victim) pair of highest victim
    /// priority, then smallest step cost from the robot's current trip end
    /// (`to_victim` for the first pickup, `between` afterwards), then
    /// smallest robot index, then smallest victim index.
    Greedy,
}

/// One round's costs and constraints (see the module doc for conventions).
#[derive(Debug, Clone, Copy)]
pub struct Round<'a> {
    /// to_victim[r][v]: cost for robot r from where it is to victim v.
    pub to_victim: &'a [Vec<f64>],
    /// between[v][u]: cost from victim v to victim u (used when capacity > 1;
    /// may be empty when every capacity is 1).
    pub between: &'a [Vec<f64>],
    /// out[v]: cost from victim v to the exit of lowest cost from there.
    pub out: &'a [f64],
    /// capacity[r] >= 1: victims robot r carries at once.
    pub capacity: &'a [usize],
    /// priority[v]: higher first.
    pub priority: &'a [i64],
}

/// The result of one round.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Per robot, its trip: victims in pickup order (empty: nothing this round).
    pub trips: Vec<Vec<usize>>,
    /// Victims no robot can reach this round (every cost infinite): caller reports them.
    pub unreachable: Vec<usize>,
    /// Largest trip cost of `trips` in metres (`0` when no trip).
    pub makespan: f64,
    /// `Σ len × trip cost` of `trips` in metres.
    pub sum_of_times: f64,
}

/// Assigns one round of victims to robots under `rule`.
pub fn assign(round: &Round<'_>, rule: Rule) -> Assignment {
    let inst = Inst::new(round);
    let trips = match rule {
        Rule::Greedy => greedy(&inst),
        Rule::Optimal(objective) => optimal(&inst, objective),
    };
    finish(&inst, trips)
}

/// Trip cost in metres: `to_victim[r][t0] + Σ between[t_i][t_{i+1}] +
/// out[t_last]`, `0` for an empty trip, `+∞` when unreachable (see the module
/// doc for `NaN`, negative and missing costs).
pub fn trip_cost(round: &Round<'_>, r: usize, trip: &[usize]) -> f64 {
    let (first, last) = match (trip.first(), trip.last()) {
        (Some(&f), Some(&l)) => (f, l),
        _ => return 0.0,
    };
    let mut cost = entry(round.to_victim, r, first);
    for pair in trip.windows(2) {
        cost += entry(round.between, pair[0], pair[1]);
    }
    cost + out_cost(round, last)
}

/// Converts metres to integer units (millimetres, rounded, clamped to
/// [`MAX_COST_UNITS`], negative as `0`); `None` when infinite or `NaN`.
pub fn cost_units(metres: f64) -> Option<i64> {
    let m = sanitize(metres);
    if !m.is_finite() {
        return None;
    }
    let units = (m * UNITS_PER_METRE).round();
    if units >= MAX_COST_UNITS as f64 {
        Some(MAX_COST_UNITS)
    } else {
        Some(units as i64)
    }
}

/// NaN becomes `+∞`, negative becomes `0`.
fn sanitize(x: f64) -> f64 {
    if x.is_nan() {
        f64::INFINITY
    } else if x < 0.0 {
        0.0
    } else {
        x
    }
}

/// Sanitized matrix entry, `+∞` when missing.
fn entry(m: &[Vec<f64>], i: usize, j: usize) -> f64 {
    m.get(i)
        .and_then(|row| row.get(j))
        .map_or(f64::INFINITY, |&x| sanitize(x))
}

/// Sanitized exit cost of victim `v`, `+∞` when missing.
fn out_cost(round: &Round<'_>, v: usize) -> f64 {
    round.out.get(v).map_or(f64::INFINITY, |&x| sanitize(x))
}

/// A round with its derived sizes and priority classes.
struct Inst<'r, 'a> {
    round: &'r Round<'a>,
    robots: usize,
    victims: usize,
    /// Effective capacity: `min(capacity, victims)`.
    cap: Vec<usize>,
    /// Priority value per victim (missing = 0).
    prio: Vec<i64>,
    /// Priority class rank per victim, 0 = lowest.
    class: Vec<usize>,
    /// Number of distinct priority values.
    classes: usize,
}

impl<'r, 'a> Inst<'r, 'a> {
    /// Derives sizes, capacities and classes from `round`.
    fn new(round: &'r Round<'a>) -> Self {
        let robots = round.to_victim.len();
        let rows = round.to_victim.iter().map(Vec::len).max().unwrap_or(0);
        let victims = round.out.len().max(round.priority.len()).max(rows);
        let cap = (0..robots)
            .map(|r| round.capacity.get(r).copied().unwrap_or(1).min(victims))
            .collect();
        let prio: Vec<i64> = (0..victims)
            .map(|v| round.priority.get(v).copied().unwrap_or(0))
            .collect();
        let mut values = prio.clone();
        values.sort_unstable();
        values.dedup();
        let class = prio
            .iter()
            .map(|p| values.binary_search(p).unwrap_or(0))
            .collect();
        Inst {
            round,
            robots,
            victims,
            cap,
            prio,
            class,
            classes: values.len(),
        }
    }

    /// Units of the one-victim trip `[v]` for robot `r`, if feasible.
    fn direct(&self, r: usize, v: usize) -> Option<i64> {
        if self.cap[r] == 0 {
            return None;
        }
        cost_units(trip_cost(self.round, r, &[v]))
    }

    /// Victims assigned per priority value, highest priority first.
    fn profile(&self, victims: impl Iterator<Item = usize>) -> Vec<usize> {
        let mut counts = vec![0; self.classes];
        for v in victims {
            counts[self.classes - 1 - self.class[v]] += 1;
        }
        counts
    }
}

/// Builds the [`Assignment`] of `trips`: objectives and unreachable victims.
fn finish(inst: &Inst<'_, '_>, trips: Vec<Vec<usize>>) -> Assignment {
    let unreachable = (0..inst.victims)
        .filter(|&v| (0..inst.robots).all(|r| inst.direct(r, v).is_none()))
        .collect();
    let mut makespan = 0.0_f64;
    let mut sum_of_times = 0.0;
    for (r, trip) in trips.iter().enumerate().filter(|(_, t)| !t.is_empty()) {
        let cost = trip_cost(inst.round, r, trip);
        makespan = makespan.max(cost);
        sum_of_times += trip.len() as f64 * cost;
    }
    Assignment {
        trips,
        unreachable,
        makespan,
        sum_of_times,
    }
}

// ---------------------------------------------------------------- greedy

/// The greedy rule (see [`Rule::Greedy`]).
fn greedy(inst: &Inst<'_, '_>) -> Vec<Vec<usize>> {
    let mut trips = vec![Vec::new(); inst.robots];
    let mut path = vec![0.0_f64; inst.robots];
    let mut taken = vec![false; inst.victims];
    while let Some((r, v, step)) = greedy_pick(inst, &trips, &path, &taken, true)
        .or_else(|| greedy_pick(inst, &trips, &path, &taken, false))
    {
        trips[r].push(v);
        path[r] += step;
        taken[v] = true;
    }
    trips
}

/// Best greedy pair `(robot, victim, step cost)`; only empty robots when
/// `empty_only`.
fn greedy_pick(
    inst: &Inst<'_, '_>,
    trips: &[Vec<usize>],
    path: &[f64],
    taken: &[bool],
    empty_only: bool,
) -> Option<(usize, usize, f64)> {
    let mut best: Option<(usize, usize, f64)> = None;
    for r in 0..inst.robots {
        let trip = &trips[r];
        if trip.len() >= inst.cap[r] || (empty_only && !trip.is_empty()) {
            continue;
        }
        for v in (0..inst.victims).filter(|&v| !taken[v]) {
            let step = match trip.last() {
                None => entry(inst.round.to_victim, r, v),
                Some(&last) => entry(inst.round.between, last, v),
            };
            if !(path[r] + step + out_cost(inst.round, v)).is_finite() {
                continue;
            }
            let better =
                best.is_none_or(|(_, bv, bs)| (inst.prio[v], -step) > (inst.prio[bv], -bs));
            if better {
                best = Some((r, v, step));
            }
        }
    }
    best
}

// ---------------------------------------------------------------- optimal

/// Dispatches [`Rule::Optimal`] to the exact or slot-based solver.
fn optimal(inst: &Inst<'_, '_>, objective: Objective) -> Vec<Vec<usize>> {
    let solved = if inst.cap.iter().all(|&c| c <= 1) {
        matching_round(inst, objective, false)
    } else if exact_fits(inst) {
        Some(exact_round(inst, objective))
    } else {
        matching_round(inst, objective, true)
    };
    solved.unwrap_or_else(|| greedy(inst))
}

// ------------------------------------------------ Kuhn–Munkres (slots)

/// A matching row: one capacity slot of a robot.
#[derive(Debug, Clone, Copy)]
struct Slot {
    robot: usize,
    first: bool,
}

/// Big-M offsets of the matching: class step `g` and one-each bonus `f`.
struct Offsets {
    g: i128,
    f: i128,
}

/// Rounds by matching slots to victims (one slot per robot when `slots` is
/// false); `None` on offset overflow.
fn matching_round(
    inst: &Inst<'_, '_>,
    objective: Objective,
    slots: bool,
) -> Option<Vec<Vec<usize>>> {
    let rows = make_slots(inst, slots);
    let pairs = match objective {
        Objective::SumOfTimes => km_solve(inst, &rows, None)?,
        Objective::Makespan => bottleneck(inst, &rows)?,
    };
    let mut trips = vec![Vec::new(); inst.robots];
    let mut sorted = pairs;
    sorted.sort_by_key(|&(s, v)| {
        (
            rows[s].robot,
            !rows[s].first,
            inst.direct(rows[s].robot, v),
            v,
        )
    });
    for (s, v) in sorted {
        trips[rows[s].robot].push(v);
    }
    if slots {
        for (r, trip) in trips.iter_mut().enumerate() {
            order_trip(inst, r, trip);
        }
    }
    Some(trips)
}

/// The matching rows: robots, or every capacity slot of every robot.
fn make_slots(inst: &Inst<'_, '_>, slots: bool) -> Vec<Slot> {
    (0..inst.robots)
        .flat_map(|r| {
            let n = if slots {
                inst.cap[r]
            } else {
                inst.cap[r].min(1)
            };
            (0..n).map(move |k| Slot {
                robot: r,
                first: k == 0,
            })
        })
        .collect()
}

/// Offsets making one-each ≻ priority profile ≻ cost; `None` on overflow.
fn offsets(inst: &Inst<'_, '_>, rows: usize) -> Option<Offsets> {
    let m = rows.min(inst.victims) as i128;
    let cbound = m.checked_mul(MAX_COST_UNITS as i128)?;
    let g = cbound.checked_add(1)?;
    let f = m
        .checked_mul(inst.classes as i128)?
        .checked_add(1)?
        .checked_mul(g)?;
    // Largest total magnitude: m × (f + classes × g + cbound).
    let per = f
        .checked_add((inst.classes as i128).checked_mul(g)?)?
        .checked_add(cbound)?;
    m.checked_mul(per)?;
    Some(Offsets { g, f })
}

/// Rule weight of pairing slot `s` with victim `v` (bonus + class weight).
fn rule_weight(inst: &Inst<'_, '_>, off: &Offsets, s: Slot, v: usize) -> i128 {
    let bonus = if s.first { off.f } else { 0 };
    bonus + (inst.class[v] as i128 + 1) * off.g
}

/// Score of pairs under rules 1–3 (higher is better).
fn rule_score(inst: &Inst<'_, '_>, off: &Offsets, rows: &[Slot], pairs: &[(usize, usize)]) -> i128 {
    pairs
        .iter()
        .map(|&(s, v)| rule_weight(inst, off, rows[s], v))
        .sum()
}

/// Min-cost matching of `rows` to victims with rules 1–3 first, pairs
/// costing more than `limit` excluded; `None` on overflow.
fn km_solve(inst: &Inst<'_, '_>, rows: &[Slot], limit: Option<i64>) -> Option<Vec<(usize, usize)>> {
    if rows.is_empty() || inst.victims == 0 {
        return Some(Vec::new());
    }
    let off = offsets(inst, rows.len())?;
    let cost = |s: usize, v: usize| -> i128 {
        match inst.direct(rows[s].robot, v) {
            Some(c) if limit.is_none_or(|l| c <= l) => {
                c as i128 - rule_weight(inst, &off, rows[s], v)
            }
            _ => 0,
        }
    };
    let transposed = rows.len() > inst.victims;
    let (nr, nc) = if transposed {
        (inst.victims, rows.len())
    } else {
        (rows.len(), inst.victims)
    };
    let matrix = Matrix::from_fn(
        nr,
        nc,
        |(i, j)| if transposed { cost(j, i) } else { cost(i, j) },
    );
    let (_, cols) = kuhn_munkres_min(&matrix);
    let pairs = cols
        .iter()
        .enumerate()
        .map(|(i, &j)| if transposed { (j, i) } else { (i, j) })
        .filter(|&(s, v)| cost(s, v) < 0)
        .collect();
    Some(pairs)
}

/// Bottleneck matching: smallest threshold keeping the rule score, then min
/// sum at it; `None` on overflow.
fn bottleneck(inst: &Inst<'_, '_>, rows: &[Slot]) -> Option<Vec<(usize, usize)>> {
    let base = km_solve(inst, rows, None)?;
    let off = match offsets(inst, rows.len()) {
        Some(off) if !base.is_empty() => off,
        _ => return Some(base),
    };
    let target = rule_score(inst, &off, rows, &base);
    let mut levels: Vec<i64> = rows
        .iter()
        .flat_map(|s| (0..inst.victims).filter_map(move |v| inst.direct(s.robot, v)))
        .collect();
    levels.sort_unstable();
    levels.dedup();
    let mut best = base;
    let (mut lo, mut hi) = (0, levels.len());
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        let pairs = km_solve(inst, rows, Some(levels[mid]))?;
        if rule_score(inst, &off, rows, &pairs) == target {
            best = pairs;
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Some(best)
}

/// Puts a slot-matched trip in its cheapest order; cuts it to its cheapest
/// single victim when no order is feasible.
fn order_trip(inst: &Inst<'_, '_>, r: usize, trip: &mut Vec<usize>) {
    if trip.len() > 1 && trip.len() <= ORDER_MAX {
        let plans = held_karp(inst, r, trip);
        if let Some(Some(plan)) = plans.last() {
            *trip = plan.order.clone();
        }
    }
    if trip.len() > 1 && cost_units(trip_cost(inst.round, r, trip)).is_none() {
        trip.truncate(1);
    }
}

// ------------------------------------------------ exact (capacity > 1)

/// A robot's best trip over a victim subset.
#[derive(Debug, Clone)]
struct Plan {
    units: i64,
    order: Vec<usize>,
}

/// Whether the exact subset programme is within its limits.
fn exact_fits(inst: &Inst<'_, '_>) -> bool {
    if inst.victims > EXACT_MAX_VICTIMS || inst.robots > EXACT_MAX_ROBOTS {
        return false;
    }
    let work = (inst.robots as u64)
        * 3u64.pow(inst.victims as u32)
        * (inst.robots.min(inst.victims) as u64 + 1);
    work <= EXACT_BUDGET
}

/// Best order per subset of `pool` (index = bit mask over `pool`) for robot
/// `r`, subsets up to the robot's capacity; `None` = infeasible.
fn held_karp(inst: &Inst<'_, '_>, r: usize, pool: &[usize]) -> Vec<Option<Plan>> {
    let n = pool.len();
    let full = 1usize << n;
    let cap = inst.cap[r].min(n);
    let mut h = vec![f64::INFINITY; full * n.max(1)];
    let mut parent = vec![usize::MAX; full * n.max(1)];
    for (i, &v) in pool.iter().enumerate() {
        if cap > 0 {
            h[(1 << i) * n + i] = entry(inst.round.to_victim, r, v);
        }
    }
    for mask in 1..full {
        if mask.count_ones() as usize >= cap {
            continue;
        }
        for last in (0..n).filter(|&l| mask & (1 << l) != 0) {
            let here = h[mask * n + last];
            if !here.is_finite() {
                continue;
            }
            for next in (0..n).filter(|&u| mask & (1 << u) == 0) {
                let cand = here + entry(inst.round.between, pool[last], pool[next]);
                let idx = (mask | (1 << next)) * n + next;
                if cand < h[idx] {
                    h[idx] = cand;
                    parent[idx] = last;
                }
            }
        }
    }
    (0..full)
        .map(|mask| close_plan(inst, pool, &h, &parent, mask))
        .collect()
}

/// Best closed trip (exit added) over subset `mask`, rebuilt from parents.
fn close_plan(
    inst: &Inst<'_, '_>,
    pool: &[usize],
    h: &[f64],
    parent: &[usize],
    mask: usize,
) -> Option<Plan> {
    let n = pool.len();
    let mut best: Option<(f64, usize)> = None;
    for last in (0..n).filter(|&l| mask & (1 << l) != 0) {
        let cost = h[mask * n + last] + out_cost(inst.round, pool[last]);
        if cost.is_finite() && best.is_none_or(|(b, _)| cost < b) {
            best = Some((cost, last));
        }
    }
    let (cost, mut last) = best?;
    let mut order = Vec::new();
    let mut m = mask;
    while last != usize::MAX {
        order.push(pool[last]);
        let prev = parent[m * n + last];
        m &= !(1 << last);
        last = prev;
    }
    order.reverse();
    Some(Plan {
        units: cost_units(cost)?,
        order,
    })
}

/// Subset-programme state value: sum of times and the choice that led here.
#[derive(Debug, Clone, Copy)]
struct Cell {
    sum: i64,
    chosen: usize,
}

/// Exact round for capacity > 1 on a small instance.
fn exact_round(inst: &Inst<'_, '_>, objective: Objective) -> Vec<Vec<usize>> {
    let pool: Vec<usize> = (0..inst.victims).collect();
    let plans: Vec<Vec<Option<Plan>>> = (0..inst.robots)
        .map(|r| held_karp(inst, r, &pool))
        .collect();
    let table = subset_dp(inst, &plans, None);
    let Some((busy, target, mut end)) = best_end(inst, &table, None) else {
        return vec![Vec::new(); inst.robots];
    };
    let mut chosen = table;
    if objective == Objective::Makespan {
        let mut levels: Vec<i64> = plans.iter().flatten().flatten().map(|p| p.units).collect();
        levels.sort_unstable();
        levels.dedup();
        let (mut lo, mut hi) = (0, levels.len());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let t = subset_dp(inst, &plans, Some(levels[mid]));
            match best_end(inst, &t, Some(busy)) {
                Some((_, key, e)) if key == target => {
                    chosen = t;
                    end = e;
                    hi = mid;
                }
                _ => lo = mid + 1,
            }
        }
    }
    rebuild(inst, &plans, &chosen, end)
}

/// Layered table `[robot][mask][busy]` of the subset programme, trips
/// costing more than `limit` excluded.
fn subset_dp(
    inst: &Inst<'_, '_>,
    plans: &[Vec<Option<Plan>>],
    limit: Option<i64>,
) -> Vec<Vec<Option<Cell>>> {
    let full = 1usize << inst.victims;
    let bmax = inst.robots.min(inst.victims) + 1;
    let mut layers = vec![vec![None; full * bmax]; inst.robots + 1];
    layers[0][0] = Some(Cell { sum: 0, chosen: 0 });
    for r in 0..inst.robots {
        let (done, rest) = layers.split_at_mut(r + 1);
        let (cur, next) = (&done[r], &mut rest[0]);
        for mask in 0..full {
            for busy in 0..bmax {
                let Some(cell) = cur[mask * bmax + busy] else {
                    continue;
                };
                relax(&mut next[mask * bmax + busy], cell.sum, 0);
                if busy + 1 >= bmax {
                    continue;
                }
                let free = (full - 1) & !mask;
                let mut sub = free;
                while sub != 0 {
                    if let Some(plan) = &plans[r][sub] {
                        if limit.is_none_or(|l| plan.units <= l) {
                            let sum = cell.sum + plan.units * sub.count_ones() as i64;
                            relax(&mut next[(mask | sub) * bmax + busy + 1], sum, sub);
                        }
                    }
                    sub = (sub - 1) & free;
                }
            }
        }
    }
    layers
}

/// Keeps the smaller sum in `slot` (first one on ties).
fn relax(slot: &mut Option<Cell>, sum: i64, chosen: usize) {
    if slot.is_none_or(|c| sum < c.sum) {
        *slot = Some(Cell { sum, chosen });
    }
}

/// Rule key of an end state: (count, profile).
type RuleKey = (u32, Vec<usize>);

/// Best end state `(busy, rule key, state index)` under rules 1–3 then min
/// sum; `need_busy` fixes the busy count (else the largest reachable).
fn best_end(
    inst: &Inst<'_, '_>,
    table: &[Vec<Option<Cell>>],
    need_busy: Option<usize>,
) -> Option<(usize, RuleKey, usize)> {
    let last = table.last()?;
    let bmax = inst.robots.min(inst.victims) + 1;
    let busy = need_busy.or_else(|| {
        (0..bmax)
            .rev()
            .find(|&b| last.iter().skip(b).step_by(bmax).any(Option::is_some))
    })?;
    let mut best: Option<(RuleKey, i64, usize)> = None;
    for mask in 0..(1usize << inst.victims) {
        let idx = mask * bmax + busy;
        let Some(cell) = last[idx] else { continue };
        let key = (
            mask.count_ones(),
            inst.profile((0..inst.victims).filter(|v| mask & (1 << v) != 0)),
        );
        let better = match &best {
            None => true,
            Some((bk, bs, _)) => key > *bk || (key == *bk && cell.sum < *bs),
        };
        if better {
            best = Some((key, cell.sum, idx));
        }
    }
    best.map(|(key, _, idx)| (busy, key, idx))
}

/// Trips of the end state `end`, walking the table back.
fn rebuild(
    inst: &Inst<'_, '_>,
    plans: &[Vec<Option<Plan>>],
    table: &[Vec<Option<Cell>>],
    end: usize,
) -> Vec<Vec<usize>> {
    let bmax = inst.robots.min(inst.victims) + 1;
    let mut trips = vec![Vec::new(); inst.robots];
    let (mut mask, mut busy) = (end / bmax, end % bmax);
    for r in (0..inst.robots).rev() {
        let Some(cell) = table[r + 1][mask * bmax + busy] else {
            break;
        };
        if cell.chosen != 0 {
            if let Some(plan) = &plans[r][cell.chosen] {
                trips[r] = plan.order.clone();
            }
            mask &= !cell.chosen;
            busy = busy.saturating_sub(1);
        }
    }
    trips
}
