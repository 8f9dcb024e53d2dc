//! Value iteration: Jacobi (parallel over rows) or Gauss-Seidel with alternating sweep orders.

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
    /// Use rayon for Jacobi sweeps.
    pub parallel: bool,
    /// Use the specialised kernels where they apply (the branch-free row kernel of the paper
    /// model with 4 actions and Jacobi; the unrolled update of the shortest model with 4 actions
    /// in ordered sweeps); they give bit-identical values (off for comparison only).
    pub fast: bool,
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

/// Value iteration over a [`GridMdp`].
#[derive(Debug, Clone, Copy)]
pub struct ValueIteration {
    /// The options.
    pub options: SolverOptions,
}

/// A backup kernel: the best bracket value at cell `i` reading values from `v`.
struct Kernel<'a> {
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
}

impl<'a> Kernel<'a> {
    fn new(mdp: &'a GridMdp) -> Self {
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

    /// New value of cell `i` and the best action index (first maximum in action order).
    #[inline(always)]
    fn backup(&self, v: &[f64], i: usize) -> (f64, u8) {
        let (c, r) = (i % self.w, i / self.w);
        let mut best = f64::NEG_INFINITY;
        let mut best_a = u8::MAX;
        for &a in self.actions {
            if a.is_diagonal() && !self.mdp.available(i, a) {
                continue;
            }
            let t = self.nb(c, r, a).unwrap_or(i);
            let [s1, s2] = a.slips();
            let l1 = self.nb(c, r, s1).unwrap_or(i);
            let l2 = self.nb(c, r, s2).unwrap_or(i);
            let ev = self.p_main * self.land(v, t)
                + self.p_slip * (self.land_slip(v, i, l1) + self.land_slip(v, i, l2));
            let q = if self.paper {
                self.mdp.paper_payoff_to(i, t) + ev
            } else {
                let len_main = self.mdp.move_length(a);
                let len_slip = self.mdp.move_length(s1);
                ev - (self.p_main * len_main + 2.0 * self.p_slip * len_slip)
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

    /// [`Kernel::update`] for 4 actions and the shortest model with bumping slips, unrolled:
    /// each neighbour is read once, the boundary tests need only the column `c` (no division),
    /// and the sums are formed in the same order as in `update`, so the values are the same.
    #[inline(always)]
    fn update4(&self, v: &[f64], i: usize, c: usize) -> f64 {
        let (w, n) = (self.w, v.len());
        let (pm, ps, g) = (self.p_main, self.p_slip, self.gamma);
        let res = self.mdp.resolution();
        // Per direction (north, south, west, east): the neighbour, if on the map.
        let nb = [
            (i + w < n).then(|| i + w),
            (i >= w).then(|| i - w),
            (c > 0).then(|| i - 1),
            (c + 1 < w).then(|| i + 1),
        ];
        // Intended move: (contribution to the sum, probability of staying); slip: the same.
        let mut main = [(0.0f64, 0.0f64); 4];
        let mut slip = [(0.0f64, 0.0f64); 4];
        for d in 0..4 {
            match nb[d] {
                None => {
                    main[d] = (0.0, pm);
                    slip[d] = (0.0, ps);
                }
                Some(j) if self.mdp.is_blocked(j) => {
                    main[d] = (pm * -self.crash, 0.0);
                    slip[d] = (0.0, ps);
                }
                Some(j) => {
                    let x = g * v[j];
                    main[d] = (pm * x, 0.0);
                    slip[d] = (ps * x, 0.0);
                }
            }
        }
        let cost = pm * res + 2.0 * ps * res;
        let mut best = f64::NEG_INFINITY;
        // Up, down, left, right: intended direction, then its two slips.
        for (m, s1, s2) in [(0, 2, 3), (1, 2, 3), (2, 0, 1), (3, 0, 1)] {
            let acc = 0.0 + main[m].0 + slip[s1].0 + slip[s2].0;
            let p_self = 0.0 + main[m].1 + slip[s1].1 + slip[s2].1;
            let stay = 1.0 - g * p_self;
            if stay <= 1e-12 {
                continue;
            }
            let q = (acc - cost) / stay;
            if q > best {
                best = q;
            }
        }
        best
    }

    /// The value update of the in-place sweeps (Gauss-Seidel, ordered). The paper model:
    /// [`Kernel::backup`]. The shortest model
    /// eliminates each action's self-loop (a bump or a move off the map that leaves the robot
    /// where it is): `Q = (-cost + sum_{x' != x} p V(x')) / (1 - gamma p_self)`, the value of
    /// repeating the action until it moves. The fixed point is the same (at `V*` the optimal
    /// action attains `V*` in both forms and no action exceeds it in either), but a chain of
    /// cells with self-loops, such as a one-lane passage, settles in one sweep instead of many.
    #[inline(always)]
    fn update(&self, v: &[f64], i: usize) -> f64 {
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
        let n = mdp.num_states();
        match mdp.model() {
            Model::Paper { goal_reward } => {
                let mut v = vec![super::problem::PAPER_OBSTACLE_PAYOFF; n];
                v[mdp.goal()] = goal_reward;
                v
            }
            Model::Shortest { crash_cost, .. } => {
                let d = if mdp.action_set() == ActionSet::Four {
                    let steps = bfs_steps(mdp);
                    steps
                        .into_iter()
                        .map(|s| {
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
                let slip = mdp.slip();
                let f = if slip < 0.2 {
                    1.0 / (1.0 - 4.0 * slip)
                } else {
                    4.0 * n as f64
                };
                let far = crash_cost + f * n as f64 * mdp.resolution() * std::f64::consts::SQRT_2;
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
        mut progress: impl FnMut(usize, f64),
    ) -> Result<Solution, PlanError> {
        let o = self.options;
        if !(o.epsilon.is_finite() && o.epsilon > 0.0) {
            return Err(PlanError::BadParameter(format!(
                "epsilon must be a positive number, got {}",
                o.epsilon
            )));
        }
        let start = Instant::now();
        let threshold = o.threshold(mdp.gamma());
        let k = Kernel::new(mdp);
        let goal = mdp.goal();
        let skip = |i: usize| i == goal || (!k.paper && mdp.is_blocked(i));
        let mut v = Self::initial_values(mdp);
        let (w, h) = (mdp.width(), mdp.height());
        let mut residual = f64::INFINITY;
        let mut sweeps = 0;
        match o.sweep {
            Sweep::Jacobi => {
                let mut next = v.clone();
                let fast =
                    o.fast && k.paper && mdp.action_set() == ActionSet::Four && w >= 3 && h >= 3;
                let closer = mdp.closer_payoffs();
                let goal_cr = (goal % w, goal / w);
                while sweeps < o.max_sweeps {
                    let row = |(r, out): (usize, &mut [f64])| -> (f64, f64) {
                        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                        let interior = fast && r > 0 && r + 1 < h;
                        if interior {
                            let row = fast::Row {
                                v: &v,
                                closer,
                                w,
                                r,
                                goal: goal_cr,
                                p_main: k.p_main,
                                p_slip: k.p_slip,
                                gamma: k.gamma,
                            };
                            (lo, hi) = fast::sweep_row(&row, out);
                        }
                        for (c, slot) in out.iter_mut().enumerate() {
                            if interior && c > 0 && c + 1 < w {
                                continue;
                            }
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
                let order = distance_order(mdp);
                let four =
                    o.fast && !k.paper && !k.slip_crash && mdp.action_set() == ActionSet::Four;
                let cols: Vec<u32> = if four {
                    order.iter().map(|&i| (i as usize % w) as u32).collect()
                } else {
                    Vec::new()
                };
                while sweeps < o.max_sweeps {
                    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                    for (kk, &i) in order.iter().enumerate() {
                        let i = i as usize;
                        if skip(i) {
                            continue;
                        }
                        let nv = if four {
                            k.update4(&v, i, cols[kk] as usize)
                        } else {
                            k.update(&v, i)
                        };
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

fn residual_of(stop: StopRule, lo: f64, hi: f64) -> f64 {
    if lo > hi {
        return 0.0; // nothing was updated
    }
    match stop {
        StopRule::Span | StopRule::Literal => hi - lo,
        StopRule::MaxChange => hi.abs().max(lo.abs()),
    }
}

/// The paper model's Jacobi sweep over the interior cells of one row, with 4 actions: the same
/// arithmetic, in the same order, as [`Kernel::backup`], so values are bit-identical, but with
/// the neighbour indices, payoffs and "closer" tests resolved per row segment (moving up brings
/// the robot closer iff its row is below the goal's, and so on), so that the loop has no
/// branches and vectorises.
mod fast {
    /// Inputs of a row sweep.
    pub(super) struct Row<'a> {
        pub v: &'a [f64],
        pub closer: &'a [f32],
        pub w: usize,
        pub r: usize,
        pub goal: (usize, usize),
        pub p_main: f64,
        pub p_slip: f64,
        pub gamma: f64,
    }

    #[inline(always)]
    fn far(x: f32) -> f64 {
        // A move that does not bring the robot closer pays 3, or -1000 into a blocked cell; the
        // closer payoffs are above 3 except the blocked -1000, so the minimum picks exactly
        // that (written without a branch so the loop vectorises).
        (x as f64).min(3.0)
    }

    #[inline(always)]
    fn segment<const UP: bool, const DOWN: bool, const LEFT: bool, const RIGHT: bool>(
        row: &Row<'_>,
        out: &mut [f64],
        c0: usize,
        c1: usize,
        lo: &mut f64,
        hi: &mut f64,
    ) {
        if c1 <= c0 {
            return;
        }
        let (v, cl, w) = (row.v, row.closer, row.w);
        let (pm, ps, g) = (row.p_main, row.p_slip, row.gamma);
        let n = c1 - c0;
        let i0 = row.r * w + c0;
        // Equal-length slices, so the loop runs without bounds checks and vectorises.
        let (vc, vn, vs) = (
            &v[i0..i0 + n],
            &v[i0 + w..i0 + w + n],
            &v[i0 - w..i0 - w + n],
        );
        let (vw, ve) = (&v[i0 - 1..i0 - 1 + n], &v[i0 + 1..i0 + 1 + n]);
        let (cn, cs) = (&cl[i0 + w..i0 + w + n], &cl[i0 - w..i0 - w + n]);
        let (cw, ce) = (&cl[i0 - 1..i0 - 1 + n], &cl[i0 + 1..i0 + 1 + n]);
        let out = &mut out[c0..c1];
        // Four lanes of min / max accumulators, so the loop vectorises (a single running
        // min would be a sequential floating-point reduction).
        const L: usize = 4;
        let mut l = [f64::INFINITY; L];
        let mut h = [f64::NEG_INFINITY; L];
        macro_rules! cell {
            ($k:expr) => {{
                let k = $k;
                let rn = if UP { cn[k] as f64 } else { far(cn[k]) };
                let rs = if DOWN { cs[k] as f64 } else { far(cs[k]) };
                let rw = if LEFT { cw[k] as f64 } else { far(cw[k]) };
                let re = if RIGHT { ce[k] as f64 } else { far(ce[k]) };
                let qn = rn + (pm * vn[k] + ps * (vw[k] + ve[k]));
                let qs = rs + (pm * vs[k] + ps * (vw[k] + ve[k]));
                let qw = rw + (pm * vw[k] + ps * (vn[k] + vs[k]));
                let qe = re + (pm * ve[k] + ps * (vn[k] + vs[k]));
                g * qn.max(qs).max(qw).max(qe)
            }};
        }
        let full = n - n % L;
        let mut k = 0;
        while k < full {
            for j in 0..L {
                let nv = cell!(k + j);
                let d = nv - vc[k + j];
                l[j] = l[j].min(d);
                h[j] = h[j].max(d);
                out[k + j] = nv;
            }
            k += L;
        }
        while k < n {
            let nv = cell!(k);
            let d = nv - vc[k];
            l[0] = l[0].min(d);
            h[0] = h[0].max(d);
            out[k] = nv;
            k += 1;
        }
        for j in 0..L {
            *lo = lo.min(l[j]);
            *hi = hi.max(h[j]);
        }
    }

    /// Sweeps columns 1..w-1 of a row with segment function `$seg`, split where the column
    /// passes the goal's: right is closer left of it, left is closer right of it, neither in
    /// the goal's column (skipped in the goal's row: the goal is fixed).
    macro_rules! sweep_segments {
        ($seg:ident, $row:expr, $out:expr, $lo:expr, $hi:expr) => {{
            let row = $row;
            let (gc, gr) = row.goal;
            let w = row.w;
            let (up, down) = (row.r < gr, row.r > gr);
            let a = gc.clamp(1, w - 1);
            let b = (gc + 1).clamp(1, w - 1);
            macro_rules! seg {
                ($l:expr, $r:expr, $c0:expr, $c1:expr) => {
                    match (up, down) {
                        (true, _) => $seg::<true, false, $l, $r>(row, $out, $c0, $c1, $lo, $hi),
                        (_, true) => $seg::<false, true, $l, $r>(row, $out, $c0, $c1, $lo, $hi),
                        _ => $seg::<false, false, $l, $r>(row, $out, $c0, $c1, $lo, $hi),
                    }
                };
            }
            seg!(false, true, 1, a);
            if row.r != gr {
                seg!(false, false, a, b);
            }
            seg!(true, false, b, w - 1);
        }};
    }

    #[inline(always)]
    fn row_body(row: &Row<'_>, out: &mut [f64], lo: &mut f64, hi: &mut f64) {
        sweep_segments!(segment, row, out, lo, hi)
    }

    /// The same segment with AVX2 intrinsics, four cells at a time; the operations are the
    /// scalar ones in the same order (no fused multiply-add), so the values are bit-identical.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn segment_avx2<
        const UP: bool,
        const DOWN: bool,
        const LEFT: bool,
        const RIGHT: bool,
    >(
        row: &Row<'_>,
        out: &mut [f64],
        c0: usize,
        c1: usize,
        lo: &mut f64,
        hi: &mut f64,
    ) {
        use std::arch::x86_64::*;
        if c1 <= c0 {
            return;
        }
        let (v, cl, w) = (row.v, row.closer, row.w);
        let n = c1 - c0;
        let i0 = row.r * w + c0;
        // Bounds: rows r-1 and r+1 and columns c0-1..c1+1 exist (interior segment).
        assert!(i0 >= w + 1 && i0 + w + n < v.len() && v.len() == cl.len() && out.len() >= c1);
        let full = n - n % 4;
        let (pm, ps, g) = (
            _mm256_set1_pd(row.p_main),
            _mm256_set1_pd(row.p_slip),
            _mm256_set1_pd(row.gamma),
        );
        let three = _mm256_set1_pd(3.0);
        let mut l = _mm256_set1_pd(f64::INFINITY);
        let mut h = _mm256_set1_pd(f64::NEG_INFINITY);
        let vp = v.as_ptr();
        let cp = cl.as_ptr();
        let op = out.as_mut_ptr().add(c0);
        let mut k = 0;
        while k < full {
            let i = i0 + k;
            // SAFETY: i-w-1 .. i+w+4 lie inside `v` and `cl` (asserted above, k + 4 <= n).
            let ld = |off: usize| _mm256_loadu_pd(vp.add(off));
            let lc = |off: usize| _mm256_cvtps_pd(_mm_loadu_ps(cp.add(off)));
            let (vn, vs, vw, ve, vc) = (ld(i + w), ld(i - w), ld(i - 1), ld(i + 1), ld(i));
            let rn = if UP {
                lc(i + w)
            } else {
                _mm256_min_pd(lc(i + w), three)
            };
            let rs = if DOWN {
                lc(i - w)
            } else {
                _mm256_min_pd(lc(i - w), three)
            };
            let rw = if LEFT {
                lc(i - 1)
            } else {
                _mm256_min_pd(lc(i - 1), three)
            };
            let re = if RIGHT {
                lc(i + 1)
            } else {
                _mm256_min_pd(lc(i + 1), three)
            };
            let we = _mm256_mul_pd(ps, _mm256_add_pd(vw, ve));
            let ns = _mm256_mul_pd(ps, _mm256_add_pd(vn, vs));
            let qn = _mm256_add_pd(rn, _mm256_add_pd(_mm256_mul_pd(pm, vn), we));
            let qs = _mm256_add_pd(rs, _mm256_add_pd(_mm256_mul_pd(pm, vs), we));
            let qw = _mm256_add_pd(rw, _mm256_add_pd(_mm256_mul_pd(pm, vw), ns));
            let qe = _mm256_add_pd(re, _mm256_add_pd(_mm256_mul_pd(pm, ve), ns));
            let q = _mm256_max_pd(_mm256_max_pd(_mm256_max_pd(qn, qs), qw), qe);
            let nv = _mm256_mul_pd(g, q);
            let d = _mm256_sub_pd(nv, vc);
            l = _mm256_min_pd(l, d);
            h = _mm256_max_pd(h, d);
            _mm256_storeu_pd(op.add(k), nv);
            k += 4;
        }
        let mut la = [0.0f64; 4];
        let mut ha = [0.0f64; 4];
        _mm256_storeu_pd(la.as_mut_ptr(), l);
        _mm256_storeu_pd(ha.as_mut_ptr(), h);
        for j in 0..4 {
            *lo = lo.min(la[j]);
            *hi = hi.max(ha[j]);
        }
        if full < n {
            segment::<UP, DOWN, LEFT, RIGHT>(row, out, c0 + full, c1, lo, hi);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn row_avx2(row: &Row<'_>, out: &mut [f64], lo: &mut f64, hi: &mut f64) {
        sweep_segments!(segment_avx2, row, out, lo, hi)
    }

    /// Sweeps the interior of a row (columns 1..w-1) into `out` (the row's slice), skipping
    /// the goal; returns the min and max of the update.
    pub(super) fn sweep_row(row: &Row<'_>, out: &mut [f64]) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                unsafe { row_avx2(row, out, &mut lo, &mut hi) };
                return (lo, hi);
            }
        }
        row_body(row, out, &mut lo, &mut hi);
        (lo, hi)
    }
}

/// Moves from every cell to the goal over unblocked cells with 4 actions (`u32::MAX`:
/// unreachable), by breadth-first search from the goal.
fn bfs_steps(mdp: &GridMdp) -> Vec<u32> {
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
fn distance_order(mdp: &GridMdp) -> Vec<u32> {
    use std::collections::VecDeque;
    let n = mdp.num_states();
    let mut seen = vec![false; n];
    let mut order: Vec<u32>;
    let acts = mdp.action_set().actions();
    if mdp.action_set() == ActionSet::Four {
        // Counting sort of the breadth-first move counts: levels in order, index order within.
        let steps = bfs_steps(mdp);
        let max = steps
            .iter()
            .filter(|&&d| d != u32::MAX)
            .max()
            .copied()
            .unwrap_or(0) as usize;
        let mut start = vec![0usize; max + 2];
        for &d in &steps {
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
