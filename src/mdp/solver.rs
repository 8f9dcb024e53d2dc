//! Value iteration: Jacobi (parallel over rows) or Gauss-Seidel with alternating sweep orders.

use std::time::Instant;

use rayon::prelude::*;

use super::problem::{Action, GridMdp, Model};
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
        }
    }
    /// Shortest-model settings: max change below 1e-6 m, Gauss-Seidel.
    pub fn shortest() -> Self {
        Self {
            epsilon: 1e-6,
            stop: StopRule::MaxChange,
            sweep: Sweep::GaussSeidel,
            max_sweeps: 100_000,
            parallel: true,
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
}

impl ValueIteration {
    /// A solver with these options.
    pub fn new(options: SolverOptions) -> Self {
        Self { options }
    }

    /// The initial values: the minimum payoff (the paper's step 1) with the goal at its fixed
    /// value; for the shortest model a lower bound, so values rise monotonically.
    pub fn initial_values(mdp: &GridMdp) -> Vec<f64> {
        let n = mdp.num_states();
        match mdp.model() {
            Model::Paper { goal_reward } => {
                let mut v = vec![super::problem::PAPER_OBSTACLE_PAYOFF; n];
                v[mdp.goal()] = goal_reward;
                v
            }
            Model::Shortest { crash_cost, .. } => {
                // Any finite lower bound works; this one is below every reachable value.
                let low = -(crash_cost + 1.0) - 4.0 * n as f64 * mdp.resolution();
                let mut v: Vec<f64> = (0..n)
                    .map(|i| if mdp.is_blocked(i) { -crash_cost } else { low })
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
                while sweeps < o.max_sweeps {
                    let row = |(r, out): (usize, &mut [f64])| -> (f64, f64) {
                        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                        for (c, slot) in out.iter_mut().enumerate() {
                            let i = r * w + c;
                            if skip(i) {
                                continue;
                            }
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
                        next.par_chunks_mut(w)
                            .enumerate()
                            .map(row)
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
                            let nv = k.backup(&v, i).0;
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
