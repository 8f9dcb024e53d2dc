//! Value iteration: Jacobi (parallel over rows; temporally blocked for the paper model, see
//! `blocked`), Gauss-Seidel with alternating sweep orders, or ordered Gauss-Seidel (compact and
//! on two threads for the shortest model, see `ordered`).

use std::time::Instant;

use rayon::prelude::*;

use super::problem::{Action, ActionSet, GridMdp, Model};
use super::PlanError;

/// When value iteration stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopRule {
    /// MDPtoolbox's `mdp_value_iteration` rule, which the paper's wording follows:
    /// `span(V_k - V_{k-1}) < epsilon (1 - gamma) / gamma`.
    Span,
    /// The paper read literally: `span(V_k - V_{k-1}) < epsilon`.
    Literal,
    /// `max |V_k - V_{k-1}| < epsilon` (the shortest model, which is not discounted).
    MaxChange,
}

/// How a sweep updates the values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sweep {
    /// Every cell from the previous sweep's values (two arrays); parallel over rows.
    Jacobi,
    /// In place, alternating the four sweep orders of fast-sweeping methods
    /// (rows up / down times columns left / right).
    GaussSeidel,
    /// In place, every sweep in order of increasing shortest-path distance to the goal (a
    /// breadth-first or Dijkstra order over unblocked cells), so that one sweep carries the
    /// goal's value along every path however often it turns, and the remaining sweeps only
    /// settle the slips; cells that cannot reach the goal follow, ordered by their distance to a
    /// blocked cell. The default of the shortest model.
    Ordered,
}

/// Options of [`ValueIteration`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Threshold of the stopping rule.
    pub epsilon: f64,
    /// The stopping rule.
    pub stop: StopRule,
    /// Jacobi or Gauss-Seidel.
    pub sweep: Sweep,
    /// Cap on sweeps: reaching it is an error, never a silently returned policy.
    pub max_sweeps: usize,
    /// Use both cores: Jacobi sweeps, and the shortest model's ordered sweeps with 4 actions
    /// and bumping slips on large grids (the values do not depend on it).
    pub parallel: bool,
    /// Use the specialised kernels where they apply (the temporally blocked row kernel of the
    /// paper model with 4 actions and Jacobi, AVX-512 where the CPU has it; the compact,
    /// branch-free update of the shortest model with 4 actions and bumping slips in ordered
    /// sweeps, AVX2 where the CPU has it); they give bit-identical values (off for comparison
    /// only).
    pub fast: bool,
    /// Sweeps per pass of the paper model's temporally blocked Jacobi kernel (0: chosen from
    /// the row length so that a pass stays in cache); the values do not depend on it (tests and
    /// benchmarks vary it).
    pub tile_sweeps: usize,
}

impl SolverOptions {
    /// The paper's settings: epsilon 0.01, span rule, Jacobi.
    pub fn paper() -> Self {
        Self {
            epsilon: 0.01,
            stop: StopRule::Span,
            sweep: Sweep::Jacobi,
            max_sweeps: 100_000,
            parallel: true,
            fast: true,
            tile_sweeps: 0,
        }
    }
    /// Shortest-model settings: max change below 1e-6 m, ordered Gauss-Seidel.
    pub fn shortest() -> Self {
        Self {
            epsilon: 1e-6,
            stop: StopRule::MaxChange,
            sweep: Sweep::Ordered,
            max_sweeps: 100_000,
            parallel: true,
            fast: true,
            tile_sweeps: 0,
        }
    }
    /// The threshold the residual must fall below, for discount `gamma`.
    pub fn threshold(&self, gamma: f64) -> f64 {
        match self.stop {
            StopRule::Span if gamma < 1.0 => self.epsilon * (1.0 - gamma) / gamma,
            _ => self.epsilon,
        }
    }
}

/// The converged values of a problem.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Value of every cell.
    pub values: Vec<f64>,
    /// Sweeps done.
    pub sweeps: usize,
    /// Residual of the last sweep (span or max change).
    pub residual: f64,
    /// Wall-clock seconds of the solve.
    pub seconds: f64,
}

/// Updated cells from which the ordered sweep of the shortest model runs on two threads.
const PARALLEL_ORDERED_MIN: usize = 40_000;

/// Value iteration over a [`GridMdp`].
#[derive(Debug, Clone, Copy)]
pub struct ValueIteration {
    /// The options.
    pub options: SolverOptions,
}

/// A backup kernel: the best bracket value at cell `i` reading values from `v`.
pub(super) struct Kernel<'a> {
    mdp: &'a GridMdp,
    w: usize,
    h: usize,
    actions: &'static [Action],
    p_main: f64,
    p_slip: f64,
    crash: f64,
    gamma: f64,
    paper: bool,
    slip_crash: bool,
    /// Paper model: [`GridMdp::closer_payoffs`], for the duration of the solve.
    closer: Vec<f32>,
}

impl<'a> Kernel<'a> {
    pub(super) fn new(mdp: &'a GridMdp) -> Self {
        Self::with_payoffs(mdp, true)
    }

    /// The kernel; without `payoffs` its paper-model backups may not be used (the blocked
    /// Jacobi kernel computes its payoffs row by row and needs no array of them).
    fn with_payoffs(mdp: &'a GridMdp, payoffs: bool) -> Self {
        let (paper, crash, slip_crash) = match mdp.model() {
            Model::Paper { .. } => (true, 0.0, true),
            Model::Shortest {
                crash_cost,
                slip_crash,
            } => (false, crash_cost, slip_crash),
        };
        Self {
            mdp,
            w: mdp.width(),
            h: mdp.height(),
            actions: mdp.action_set().actions(),
            p_main: 1.0 - 2.0 * mdp.slip(),
            p_slip: mdp.slip(),
            crash,
            gamma: mdp.gamma(),
            paper,
            slip_crash,
            closer: if payoffs {
                mdp.closer_payoffs()
            } else {
                Vec::new()
            },
        }
    }

    /// The paper's payoff for intended next cell `t` from cell `i` (as
    /// `GridMdp::paper_payoff_to`, from the payoff array).
    #[inline(always)]
    fn paper_payoff_to(&self, i: usize, t: usize) -> f64 {
        if self.mdp.is_blocked(t) {
            super::problem::PAPER_OBSTACLE_PAYOFF
        } else if self.mdp.goal_sq(t) < self.mdp.goal_sq(i) {
            self.closer[t] as f64
        } else {
            super::problem::PAPER_STEP_PAYOFF
        }
    }

    #[inline(always)]
    fn nb(&self, c: usize, r: usize, a: Action) -> Option<usize> {
        let (dc, dr) = a.delta();
        let nc = c as isize + dc as isize;
        let nr = r as isize + dr as isize;
        if nc < 0 || nr < 0 || nc >= self.w as isize || nr >= self.h as isize {
            None
        } else {
            Some(nr as usize * self.w + nc as usize)
        }
    }

    /// Value of landing in `j` by the intended move (shortest model: a crash if blocked).
    #[inline(always)]
    fn land(&self, v: &[f64], j: usize) -> f64 {
        if self.paper {
            v[j]
        } else if self.mdp.is_blocked(j) {
            -self.crash
        } else {
            self.gamma * v[j]
        }
    }

    /// Value of slipping from `i` into `j` (shortest model without slip crashes: a slip into a
    /// blocked cell bumps and stays in `i`).
    #[inline(always)]
    fn land_slip(&self, v: &[f64], i: usize, j: usize) -> f64 {
        if !self.paper && !self.slip_crash && self.mdp.is_blocked(j) {
            self.gamma * v[i]
        } else {
            self.land(v, j)
        }
    }

    /// The bracket value of action `a` at cell `i` (`None` for a diagonal that is not available).
    #[inline(always)]
    fn q(&self, v: &[f64], i: usize, a: Action) -> Option<f64> {
        if a.is_diagonal() && !self.mdp.available(i, a) {
            return None;
        }
        let (c, r) = (i % self.w, i / self.w);
        let t = self.nb(c, r, a).unwrap_or(i);
        let [s1, s2] = a.slips();
        let l1 = self.nb(c, r, s1).unwrap_or(i);
        let l2 = self.nb(c, r, s2).unwrap_or(i);
        let ev = self.p_main * self.land(v, t)
            + self.p_slip * (self.land_slip(v, i, l1) + self.land_slip(v, i, l2));
        Some(if self.paper {
            self.paper_payoff_to(i, t) + ev
        } else {
            let len_main = self.mdp.move_length(a);
            let len_slip = self.mdp.move_length(s1);
            ev - (self.p_main * len_main + 2.0 * self.p_slip * len_slip)
        })
    }

    /// New value of cell `i` and the best action index (first maximum in action order).
    #[inline(always)]
    pub(super) fn backup(&self, v: &[f64], i: usize) -> (f64, u8) {
        let mut best = f64::NEG_INFINITY;
        let mut best_a = u8::MAX;
        for &a in self.actions {
            let Some(q) = self.q(v, i, a) else {
                continue;
            };
            if q > best {
                best = q;
                best_a = a as u8;
            }
        }
        if self.paper {
            (self.gamma * best, best_a)
        } else {
            (best, best_a)
        }
    }

    /// The value update of the in-place sweeps (Gauss-Seidel, ordered). The paper model:
    /// [`Kernel::backup`]. The shortest model
    /// eliminates each action's self-loop (a bump or a move off the map that leaves the robot
    /// where it is): `Q = (-cost + sum_{x' != x} p V(x')) / (1 - gamma p_self)`, the value of
    /// repeating the action until it moves. The fixed point is the same (at `V*` the optimal
    /// action attains `V*` in both forms and no action exceeds it in either), but a chain of
    /// cells with self-loops, such as a one-lane passage, settles in one sweep instead of many.
    #[inline(always)]
    pub(super) fn update(&self, v: &[f64], i: usize) -> f64 {
        if self.paper {
            return self.backup(v, i).0;
        }
        let (c, r) = (i % self.w, i / self.w);
        let mut best = f64::NEG_INFINITY;
        for &a in self.actions {
            if a.is_diagonal() && !self.mdp.available(i, a) {
                continue;
            }
            let [s1, s2] = a.slips();
            let mut ev = 0.0;
            let mut p_self = 0.0;
            match self.nb(c, r, a) {
                None => p_self += self.p_main,
                Some(t) if self.mdp.is_blocked(t) => ev += self.p_main * -self.crash,
                Some(t) => ev += self.p_main * (self.gamma * v[t]),
            }
            for s in [s1, s2] {
                match self.nb(c, r, s) {
                    None => p_self += self.p_slip,
                    Some(l) if self.mdp.is_blocked(l) && !self.slip_crash => p_self += self.p_slip,
                    Some(l) if self.mdp.is_blocked(l) => ev += self.p_slip * -self.crash,
                    Some(l) => ev += self.p_slip * (self.gamma * v[l]),
                }
            }
            let cost = self.p_main * self.mdp.move_length(a)
                + 2.0 * self.p_slip * self.mdp.move_length(s1);
            let stay = 1.0 - self.gamma * p_self;
            if stay <= 1e-12 {
                continue; // the action never moves: it costs forever
            }
            let q = (ev - cost) / stay;
            if q > best {
                best = q;
            }
        }
        best
    }
}

impl ValueIteration {
    /// A solver with these options.
    pub fn new(options: SolverOptions) -> Self {
        Self { options }
    }

    /// The initial values: the minimum payoff (the paper's step 1) with the goal at its fixed
    /// value. For the shortest model, a lower bound near the solution: the deterministic
    /// shortest-path length to the goal scaled by `1 / (1 - 4 slip)` (see the comment inside),
    /// and below every value where the goal cannot be reached.
    pub fn initial_values(mdp: &GridMdp) -> Vec<f64> {
        Self::initial_values_from(mdp, None)
    }

    /// [`ValueIteration::initial_values`], reusing the breadth-first move counts when given.
    fn initial_values_from(mdp: &GridMdp, steps: Option<&[u32]>) -> Vec<f64> {
        let n = mdp.num_states();
        match mdp.model() {
            Model::Paper { goal_reward } => {
                let mut v = vec![super::problem::PAPER_OBSTACLE_PAYOFF; n];
                v[mdp.goal()] = goal_reward;
                v
            }
            Model::Shortest { crash_cost, .. } => {
                let d: Vec<f64> = if mdp.action_set() == ActionSet::Four {
                    let own;
                    let steps = match steps {
                        Some(s) => s,
                        None => {
                            own = bfs_steps(mdp);
                            &own
                        }
                    };
                    steps
                        .iter()
                        .map(|&s| {
                            if s == u32::MAX {
                                f64::INFINITY
                            } else {
                                s as f64 * mdp.resolution()
                            }
                        })
                        .collect()
                } else {
                    super::analysis::shortest_lengths(mdp)
                };
                // Following the shortest path, a step brings the robot one cell closer with
                // probability 1 - 2 slip and at worst one cell farther with 2 slip, so the
                // expected cost is at most d / (1 - 4 slip): start from that lower bound, so
                // that no action looks better than it is (an optimistic start makes pairs of
                // cells point at each other and fall by two moves a sweep).
                let (f, far) = bound_factors(mdp, crash_cost);
                let mut v: Vec<f64> = d
                    .into_iter()
                    .map(|d| if d.is_finite() { -f * d } else { -far })
                    .collect();
                v[mdp.goal()] = 0.0;
                v
            }
        }
    }

    /// Solves `mdp`; `progress(sweep, residual)` is called after every sweep.
    pub fn solve(
        &self,
        mdp: &GridMdp,
        progress: impl FnMut(usize, f64),
    ) -> Result<Solution, PlanError> {
        self.solve_from(mdp, None, progress)
    }

    /// [`ValueIteration::solve`] starting from the values `init` instead of
    /// [`ValueIteration::initial_values`] (a warm start: value iteration converges from any start;
    /// the goal keeps the value it has in `init`). `init` must have one value per cell.
    pub fn solve_from(
        &self,
        mdp: &GridMdp,
        init: Option<Vec<f64>>,
        mut progress: impl FnMut(usize, f64),
    ) -> Result<Solution, PlanError> {
        if let Some(v) = &init {
            if v.len() != mdp.num_states() {
                return Err(PlanError::BadParameter(format!(
                    "warm start of {} values for {} cells",
                    v.len(),
                    mdp.num_states()
                )));
            }
        }
        let o = self.options;
        if !(o.epsilon.is_finite() && o.epsilon > 0.0) {
            return Err(PlanError::BadParameter(format!(
                "epsilon must be a positive number, got {}",
                o.epsilon
            )));
        }
        let start = Instant::now();
        let threshold = o.threshold(mdp.gamma());
        let (w, h) = (mdp.width(), mdp.height());
        let blocked_jacobi = o.sweep == Sweep::Jacobi
            && o.fast
            && matches!(mdp.model(), Model::Paper { .. })
            && mdp.action_set() == ActionSet::Four
            && w >= 3
            && h >= 3;
        let k = Kernel::with_payoffs(mdp, !blocked_jacobi);
        let goal = mdp.goal();
        let skip = |i: usize| i == goal || (!k.paper && mdp.is_blocked(i));
        let four_ordered =
            o.sweep == Sweep::Ordered && !k.paper && mdp.action_set() == ActionSet::Four;
        let steps = four_ordered.then(|| bfs_steps(mdp));
        let mut v = match init {
            Some(v) => v,
            None => Self::initial_values_from(mdp, steps.as_deref()),
        };
        let mut residual = f64::INFINITY;
        let mut sweeps = 0;
        match o.sweep {
            Sweep::Jacobi if blocked_jacobi => {
                let tiles = o.tile_sweeps;
                let t_max = if tiles > 0 {
                    tiles
                } else {
                    // Three rows per intermediate sweep in about 384 KiB of cache.
                    (384 * 1024 / (24 * w)).clamp(1, 12)
                };
                let ctx = super::blocked::Ctx {
                    blocked: mdp.blocked(),
                    resolution: mdp.resolution(),
                    w,
                    h,
                    goal: (goal % w, goal / w),
                    p_main: k.p_main,
                    p_slip: k.p_slip,
                    gamma: k.gamma,
                };
                let simd = super::blocked::Simd::detect();
                let threads = if o.parallel && w * h >= 16_384 && rayon::current_num_threads() >= 2
                {
                    2
                } else {
                    1
                };
                let mut rings = vec![Vec::new(); threads];
                let mut next = v.clone();
                let mut t_next = t_max;
                let mut last2 = (f64::INFINITY, f64::INFINITY);
                while sweeps < o.max_sweeps {
                    let t = t_next.min(o.max_sweeps - sweeps).max(1);
                    let mut spans = super::blocked::pass(&ctx, simd, &v, &mut next, t, &mut rings);
                    let res: Vec<f64> = spans
                        .iter()
                        .map(|&(lo, hi)| residual_of(o.stop, lo, hi))
                        .collect();
                    let stop_at = res.iter().position(|&r| r < threshold).map(|j| j + 1);
                    if let Some(j) = stop_at.filter(|&j| j < t) {
                        // The rule held inside the pass: redo it from its input, stopping there.
                        spans = super::blocked::pass(&ctx, simd, &v, &mut next, j, &mut rings);
                        debug_assert_eq!(spans.len(), j);
                    }
                    let done = stop_at.unwrap_or(t);
                    for &r in &res[..done] {
                        sweeps += 1;
                        residual = r;
                        progress(sweeps, r);
                    }
                    std::mem::swap(&mut v, &mut next);
                    if stop_at.is_some() {
                        break;
                    }
                    // Sweeps of the next pass: as many as the recent rate of decrease says are
                    // left (so that the last pass seldom overshoots), at most `t_max`.
                    let n_res = res.len();
                    last2 = if n_res >= 2 {
                        (res[n_res - 2], res[n_res - 1])
                    } else {
                        (last2.1, res[n_res - 1])
                    };
                    let rate = last2.1 / last2.0;
                    t_next = if rate.is_finite() && rate > 0.0 && rate < 1.0 && last2.1 > threshold
                    {
                        let left = (threshold / last2.1).ln() / rate.ln();
                        (left.ceil() as usize).clamp(1, t_max)
                    } else {
                        t_max
                    };
                }
            }
            Sweep::Jacobi => {
                let mut next = v.clone();
                while sweeps < o.max_sweeps {
                    let row = |(r, out): (usize, &mut [f64])| -> (f64, f64) {
                        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                        for (c, slot) in out.iter_mut().enumerate() {
                            let i = r * w + c;
                            if skip(i) {
                                continue;
                            }
                            // Jacobi is the textbook iteration: the plain backup.
                            let nv = k.backup(&v, i).0;
                            let d = nv - v[i];
                            lo = lo.min(d);
                            hi = hi.max(d);
                            *slot = nv;
                        }
                        (lo, hi)
                    };
                    let fold = |a: (f64, f64), b: (f64, f64)| (a.0.min(b.0), a.1.max(b.1));
                    let init = (f64::INFINITY, f64::NEG_INFINITY);
                    let (lo, hi) = if o.parallel {
                        // Blocks of rows per task, so that scheduling stays small next to the
                        // work (a task per row costs more than a 1024-cell row takes).
                        let rows = (16_384 / w).clamp(1, 64);
                        next.par_chunks_mut(w * rows)
                            .enumerate()
                            .map(|(b, block)| {
                                block
                                    .chunks_mut(w)
                                    .enumerate()
                                    .map(|(k, out)| row((b * rows + k, out)))
                                    .fold(init, fold)
                            })
                            .reduce(|| init, fold)
                    } else {
                        next.chunks_mut(w).enumerate().map(row).fold(init, fold)
                    };
                    std::mem::swap(&mut v, &mut next);
                    sweeps += 1;
                    residual = residual_of(o.stop, lo, hi);
                    progress(sweeps, residual);
                    if residual < threshold {
                        break;
                    }
                }
            }
            Sweep::Ordered => {
                let four = o.fast && four_ordered && !k.slip_crash;
                if four {
                    // The compact, two-thread sweep (bit-identical to the loop below).
                    let plan = super::ordered::OrderedPlan::new(
                        &super::ordered::Params {
                            w,
                            h,
                            p_main: k.p_main,
                            p_slip: k.p_slip,
                            gamma: k.gamma,
                            crash: k.crash,
                            resolution: mdp.resolution(),
                        },
                        mdp.blocked(),
                        goal,
                        steps
                            .as_deref()
                            .expect("four-action ordered sweeps have steps"),
                    );
                    drop(steps);
                    let mut last = f64::INFINITY;
                    // Two threads that wait for each other by spinning: not from inside a
                    // rayon task, whose pool may have work of its own for the other core.
                    let parallel = o.parallel
                        && plan.len() >= PARALLEL_ORDERED_MIN
                        && rayon::current_num_threads() >= 2
                        && rayon::current_thread_index().is_none();
                    let mut stop = |s: usize, lo: f64, hi: f64| {
                        last = residual_of(o.stop, lo, hi);
                        progress(s, last);
                        last < threshold
                    };
                    if parallel {
                        sweeps = plan.solve_parallel(&mut v, o.max_sweeps, &mut stop);
                    } else {
                        while sweeps < o.max_sweeps {
                            let (lo, hi) = plan.sweep(&mut v);
                            sweeps += 1;
                            if stop(sweeps, lo, hi) {
                                break;
                            }
                        }
                    }
                    residual = last;
                } else {
                    let order = distance_order(mdp, steps.as_deref());
                    drop(steps);
                    while sweeps < o.max_sweeps {
                        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                        for &i in order.iter() {
                            let i = i as usize;
                            if skip(i) {
                                continue;
                            }
                            let nv = k.update(&v, i);
                            let d = nv - v[i];
                            lo = lo.min(d);
                            hi = hi.max(d);
                            v[i] = nv;
                        }
                        sweeps += 1;
                        residual = residual_of(o.stop, lo, hi);
                        progress(sweeps, residual);
                        if residual < threshold {
                            break;
                        }
                    }
                }
            }
            Sweep::GaussSeidel => {
                while sweeps < o.max_sweeps {
                    let (rows_up, cols_right) = match sweeps % 4 {
                        0 => (true, true),
                        1 => (false, false),
                        2 => (true, false),
                        _ => (false, true),
                    };
                    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                    for rr in 0..h {
                        let r = if rows_up { rr } else { h - 1 - rr };
                        for cc in 0..w {
                            let c = if cols_right { cc } else { w - 1 - cc };
                            let i = r * w + c;
                            if skip(i) {
                                continue;
                            }
                            let nv = k.update(&v, i);
                            let d = nv - v[i];
                            lo = lo.min(d);
                            hi = hi.max(d);
                            v[i] = nv;
                        }
                    }
                    sweeps += 1;
                    residual = residual_of(o.stop, lo, hi);
                    progress(sweeps, residual);
                    if residual < threshold {
                        break;
                    }
                }
            }
        }
        if !(residual < threshold) {
            return Err(PlanError::NotConverged {
                sweeps,
                residual,
                threshold,
            });
        }
        Ok(Solution {
            values: v,
            sweeps,
            residual,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// The backup's bracket value of every available action at cell `i` for values `v` (the
    /// quantity whose first maximum [`ValueIteration::greedy_actions`] picks; before the paper
    /// model's discount), for checking near-ties.
    pub fn action_values(mdp: &GridMdp, v: &[f64], i: usize) -> Vec<(Action, f64)> {
        let k = Kernel::new(mdp);
        mdp.action_set()
            .actions()
            .iter()
            .filter_map(|&a| k.q(v, i, a).map(|q| (a, q)))
            .collect()
    }

    /// The greedy action of every cell for values `v` (first maximum in [`Action::ALL`] order;
    /// `u8::MAX` at the goal, and at blocked cells of the shortest model).
    pub fn greedy_actions(mdp: &GridMdp, v: &[f64]) -> Vec<u8> {
        let k = Kernel::new(mdp);
        let goal = mdp.goal();
        (0..mdp.num_states())
            .into_par_iter()
            .map(|i| {
                if i == goal || (!k.paper && mdp.is_blocked(i)) {
                    u8::MAX
                } else {
                    k.backup(v, i).1
                }
            })
            .collect()
    }
}

/// The shortest model's lower bound of [`ValueIteration::initial_values`]: the factor `f` of
/// `-f d` where the goal is reachable, and `far` of `-far` where it is not (and at blocked cells).
pub(super) fn bound_factors(mdp: &GridMdp, crash_cost: f64) -> (f64, f64) {
    let n = mdp.num_states();
    let slip = mdp.slip();
    let f = if slip < 0.2 {
        1.0 / (1.0 - 4.0 * slip)
    } else {
        4.0 * n as f64
    };
    let far = crash_cost + f * n as f64 * mdp.resolution() * std::f64::consts::SQRT_2;
    (f, far)
}

fn residual_of(stop: StopRule, lo: f64, hi: f64) -> f64 {
    if lo > hi {
        return 0.0; // nothing was updated
    }
    match stop {
        StopRule::Span | StopRule::Literal => hi - lo,
        StopRule::MaxChange => hi.abs().max(lo.abs()),
    }
}

/// Moves from every cell to the goal over unblocked cells with 4 actions (`u32::MAX`:
/// unreachable), by breadth-first search from the goal.
pub(super) fn bfs_steps(mdp: &GridMdp) -> Vec<u32> {
    let n = mdp.num_states();
    let mut d = vec![u32::MAX; n];
    let mut q = std::collections::VecDeque::new();
    d[mdp.goal()] = 0;
    q.push_back(mdp.goal());
    while let Some(x) = q.pop_front() {
        for &a in ActionSet::Four.actions() {
            if let Some(y) = mdp.neighbor(x, a) {
                if d[y] == u32::MAX && !mdp.is_blocked(y) {
                    d[y] = d[x] + 1;
                    q.push_back(y);
                }
            }
        }
    }
    d
}

/// The order of [`Sweep::Ordered`]: unblocked cells by increasing move count (4 actions) or
/// path length (8 actions) to the goal; then unblocked cells that cannot reach it, by
/// increasing move count to a cell next to a blocked one; then the rest. Cells at the same move
/// count go in index order, which keeps the sweep's memory accesses close together.
fn distance_order(mdp: &GridMdp, steps: Option<&[u32]>) -> Vec<u32> {
    use std::collections::VecDeque;
    let n = mdp.num_states();
    let mut seen = vec![false; n];
    let mut order: Vec<u32>;
    let acts = mdp.action_set().actions();
    if mdp.action_set() == ActionSet::Four {
        // Counting sort of the breadth-first move counts: levels in order, index order within.
        let own;
        let steps = match steps {
            Some(s) => s,
            None => {
                own = bfs_steps(mdp);
                &own
            }
        };
        let max = steps
            .iter()
            .filter(|&&d| d != u32::MAX)
            .max()
            .copied()
            .unwrap_or(0) as usize;
        let mut start = vec![0usize; max + 2];
        for &d in steps.iter() {
            if d != u32::MAX {
                start[d as usize + 1] += 1;
            }
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let total = start[max + 1];
        order = vec![0; total];
        for (i, &d) in steps.iter().enumerate() {
            if d != u32::MAX {
                order[start[d as usize]] = i as u32;
                start[d as usize] += 1;
                seen[i] = true;
            }
        }
    } else {
        let d = super::analysis::shortest_lengths(mdp);
        let mut reach: Vec<u32> = (0..n as u32)
            .filter(|&i| d[i as usize].is_finite())
            .collect();
        reach.sort_by(|&a, &b| d[a as usize].total_cmp(&d[b as usize]).then(a.cmp(&b)));
        for &i in &reach {
            seen[i as usize] = true;
        }
        order = reach;
    }
    // Cells cut off from the goal: breadth first from those next to a blocked cell.
    let mut q = VecDeque::new();
    for x in 0..n {
        if !seen[x]
            && !mdp.is_blocked(x)
            && acts
                .iter()
                .any(|&a| mdp.neighbor(x, a).is_some_and(|y| mdp.is_blocked(y)))
        {
            seen[x] = true;
            q.push_back(x);
        }
    }
    while let Some(x) = q.pop_front() {
        order.push(x as u32);
        for &a in acts {
            if let Some(y) = mdp.neighbor(x, a) {
                if !seen[y] && !mdp.is_blocked(y) {
                    seen[y] = true;
                    q.push_back(y);
                }
            }
        }
    }
    order.extend((0..n as u32).filter(|&i| !seen[i as usize]));
    order
}
