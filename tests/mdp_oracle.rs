//! Value iteration against an exact oracle: on small random grids, the fixed policy's Bellman
//! equation is built independently from `GridMdp::outcomes` and `paper_payoff` and solved
//! exactly by LU decomposition with partial pivoting (written here, below); policy iteration on the same equations gives the exact optimum.
//! Also: the stopping rules stop at exactly the first sweep below their threshold, the sweep
//! cap is an error, and greedy ties go to the first action in `Action::ALL` order.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rescue_sim::mdp::{
    Action, ActionSet, GridMdp, Model, PlanError, Policy, SolverOptions, StopRule, Sweep,
    ValueIteration,
};

// ---------------------------------------------------------------------------------------------
// Independent model code (only `outcomes`, `paper_payoff` and the public accessors are used).

/// Whether `a` may be taken in `i`: straight moves always, a diagonal only when both cells it
/// passes (its two slip moves) are on the map and free. Written here, not taken from the crate.
fn allowed(m: &GridMdp, i: usize, a: Action) -> bool {
    if !a.is_diagonal() {
        return true;
    }
    let (w, h) = (m.width() as i64, m.height() as i64);
    let (c, r) = ((i as i64) % w, (i as i64) / w);
    a.slips().iter().all(|s| {
        let (dc, dr) = s.delta();
        let (nc, nr) = (c + dc as i64, r + dr as i64);
        nc >= 0 && nr >= 0 && nc < w && nr < h && !m.is_blocked((nr * w + nc) as usize)
    })
}

fn crash_cost(m: &GridMdp) -> f64 {
    match m.model() {
        Model::Shortest { crash_cost, .. } => crash_cost,
        Model::Paper { .. } => 0.0,
    }
}

/// Cells whose value is fixed: the goal, and in the shortest model the blocked cells (never a
/// state: entering one is an absorbing crash).
fn fixed(m: &GridMdp, i: usize) -> bool {
    i == m.goal() || (matches!(m.model(), Model::Shortest { .. }) && m.is_blocked(i))
}

/// The new value of `i` under action `a` with values `v` (the paper's `gamma * [r + sum p V']`,
/// or the shortest model's `sum p (next - length)`, next = -crash_cost into a blocked cell).
fn backup(m: &GridMdp, v: &[f64], i: usize, a: Action) -> f64 {
    let g = m.gamma();
    match m.model() {
        Model::Paper { .. } => {
            let ev: f64 = m.outcomes(i, a).iter().map(|o| o.p * v[o.to]).sum();
            g * (m.paper_payoff(i, a) + ev)
        }
        Model::Shortest { crash_cost, .. } => m
            .outcomes(i, a)
            .iter()
            .map(|o| {
                let next = if m.is_blocked(o.to) {
                    -crash_cost
                } else {
                    g * v[o.to]
                };
                o.p * (next - o.length)
            })
            .sum(),
    }
}

/// One exact Bellman lookahead: `(T v)(i)` and the first maximising action.
fn best(m: &GridMdp, v: &[f64], i: usize) -> (f64, Action) {
    let mut out = (f64::NEG_INFINITY, Action::Up);
    for &a in m.action_set().actions() {
        if allowed(m, i, a) {
            let q = backup(m, v, i, a);
            if q > out.0 {
                out = (q, a);
            }
        }
    }
    out
}

/// The linear system of policy `pi` (one action per non-fixed cell): `A v = b`. With
/// `steps = true` the right-hand side counts (discounted) moves until the goal or a crash
/// instead of payoffs, giving the expected number of moves before termination.
fn policy_system(m: &GridMdp, pi: &[Action], steps: bool) -> (Dense, Vec<f64>) {
    let n = m.num_states();
    let g = m.gamma();
    let mut a = Dense::zeros(n);
    let mut b = vec![0.0; n];
    for i in 0..n {
        a[(i, i)] = 1.0;
        if fixed(m, i) {
            b[i] = if steps {
                0.0
            } else if i == m.goal() {
                match m.model() {
                    Model::Paper { goal_reward } => goal_reward,
                    Model::Shortest { .. } => 0.0,
                }
            } else {
                -crash_cost(m)
            };
            continue;
        }
        let act = pi[i];
        match m.model() {
            Model::Paper { .. } => {
                b[i] = if steps {
                    1.0
                } else {
                    g * m.paper_payoff(i, act)
                };
                for o in m.outcomes(i, act) {
                    a[(i, o.to)] -= g * o.p;
                }
            }
            Model::Shortest { crash_cost, .. } => {
                for o in m.outcomes(i, act) {
                    if steps {
                        b[i] += o.p;
                    } else {
                        b[i] -= o.p * o.length;
                    }
                    if m.is_blocked(o.to) {
                        if !steps {
                            b[i] -= o.p * crash_cost;
                        }
                    } else {
                        a[(i, o.to)] -= g * o.p;
                    }
                }
            }
        }
    }
    (a, b)
}

/// A dense row-major `n x n` matrix, indexed `a[(row, col)]`.
struct Dense {
    n: usize,
    v: Vec<f64>,
}

impl Dense {
    fn zeros(n: usize) -> Self {
        Self {
            n,
            v: vec![0.0; n * n],
        }
    }
}

impl std::ops::Index<(usize, usize)> for Dense {
    type Output = f64;
    fn index(&self, (r, c): (usize, usize)) -> &f64 {
        &self.v[r * self.n + c]
    }
}

impl std::ops::IndexMut<(usize, usize)> for Dense {
    fn index_mut(&mut self, (r, c): (usize, usize)) -> &mut f64 {
        &mut self.v[r * self.n + c]
    }
}

/// Solves `a x = b` by Gaussian elimination (LU) with partial pivoting. The systems here are
/// `I - gamma P` for a policy's transition matrix `P`, at most a few hundred unknowns; a pivot
/// below 1e-12 means the policy's system is singular, which fails the test.
fn solve_exact(mut a: Dense, mut b: Vec<f64>) -> Vec<f64> {
    let n = a.n;
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[(i, k)].abs().total_cmp(&a[(j, k)].abs()))
            .unwrap();
        assert!(
            a[(p, k)].abs() > 1e-12,
            "the policy's system is singular (column {k})"
        );
        if p != k {
            for c in 0..n {
                a.v.swap(k * n + c, p * n + c);
            }
            b.swap(k, p);
        }
        let pivot = a[(k, k)];
        for i in k + 1..n {
            let f = a[(i, k)] / pivot;
            if f != 0.0 {
                a[(i, k)] = 0.0;
                for c in k + 1..n {
                    let akc = a[(k, c)];
                    a[(i, c)] -= f * akc;
                }
                b[i] -= f * b[k];
            }
        }
    }
    let mut x = vec![0.0; n];
    for k in (0..n).rev() {
        let mut s = b[k];
        for c in k + 1..n {
            s -= a[(k, c)] * x[c];
        }
        x[k] = s / a[(k, k)];
    }
    x
}

fn policy_value(m: &GridMdp, pi: &[Action]) -> Vec<f64> {
    let (a, b) = policy_system(m, pi, false);
    solve_exact(a, b)
}

fn policy_steps(m: &GridMdp, pi: &[Action]) -> Vec<f64> {
    let (a, b) = policy_system(m, pi, true);
    solve_exact(a, b)
}

/// Exact optimum by policy iteration from `pi` (which must be proper in the shortest model:
/// every policy evaluated has a finite value). Switches only on a clear improvement.
fn policy_iteration(m: &GridMdp, mut pi: Vec<Action>) -> (Vec<f64>, Vec<Action>) {
    for _ in 0..200 {
        let v = policy_value(m, &pi);
        let mut changed = false;
        for i in 0..m.num_states() {
            if fixed(m, i) {
                continue;
            }
            let cur = backup(m, &v, i, pi[i]);
            let (q, a) = best(m, &v, i);
            if q > cur + 1e-9 * (1.0 + cur.abs()) {
                pi[i] = a;
                changed = true;
            }
        }
        if !changed {
            return (v, pi);
        }
    }
    panic!("policy iteration did not settle in 200 iterations");
}

fn greedy(m: &GridMdp, values: &[f64]) -> Vec<Action> {
    ValueIteration::greedy_actions(m, values)
        .iter()
        .map(|&a| Action::from_index(a).unwrap_or(Action::Up))
        .collect()
}

fn max_abs_diff(a: &[f64], b: &[f64], skip: impl Fn(usize) -> bool) -> f64 {
    (0..a.len())
        .filter(|&i| !skip(i))
        .map(|i| (a[i] - b[i]).abs())
        .fold(0.0, f64::max)
}

fn span_of_diff(a: &[f64], b: &[f64], skip: impl Fn(usize) -> bool) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in (0..a.len()).filter(|&i| !skip(i)) {
        let d = a[i] - b[i];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    if lo > hi {
        0.0
    } else {
        hi - lo
    }
}

// ---------------------------------------------------------------------------------------------
// Random problems.

struct Case {
    mdp: GridMdp,
    label: String,
}

fn random_case(seed: u64, paper: bool) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let w = rng.random_range(4..=8usize);
    let h = rng.random_range(4..=8usize);
    let density = rng.random_range(0.05..0.25);
    let mut blocked: Vec<bool> = (0..w * h).map(|_| rng.random_bool(density)).collect();
    let goal = rng.random_range(0..w * h);
    blocked[goal] = false;
    let actions = if rng.random_bool(0.5) {
        ActionSet::Four
    } else {
        ActionSet::Eight
    };
    let slip = [0.0, 0.05, 0.1, 0.2][rng.random_range(0..4usize)];
    let (model, gamma) = if paper {
        let gamma = [0.8, 0.9, 0.95][rng.random_range(0..3usize)];
        (
            Model::Paper {
                goal_reward: 1000.0 / (1.0 - gamma),
            },
            gamma,
        )
    } else {
        let gamma = [1.0, 1.0, 0.95][rng.random_range(0..3usize)];
        (
            Model::Shortest {
                crash_cost: [50.0, 1000.0][rng.random_range(0..2usize)],
                slip_crash: rng.random_bool(0.3),
            },
            gamma,
        )
    };
    let res = [1.0, 0.5][rng.random_range(0..2usize)];
    let label = format!(
        "seed {seed}: {w}x{h}, {} blocked, goal {goal}, {actions:?}, slip {slip}, {model:?}, gamma {gamma}, res {res}",
        blocked.iter().filter(|&&b| b).count()
    );
    let mdp = GridMdp::new(
        w,
        h,
        res,
        blocked,
        (goal % w, goal / w),
        actions,
        slip,
        model,
        gamma,
    )
    .unwrap();
    Case { mdp, label }
}

fn opts(epsilon: f64, stop: StopRule, sweep: Sweep) -> SolverOptions {
    SolverOptions {
        epsilon,
        stop,
        sweep,
        max_sweeps: 1_000_000,
        parallel: false,
        fast: true,
        tile_sweeps: 0,
    }
}

// ---------------------------------------------------------------------------------------------
// Paper model.

/// The paper model under the span rule.
///
/// Bounds checked (Puterman, *Markov Decision Processes*, Thm 6.6.6 and the MacQueen bounds,
/// Sec. 6.6.3), for a discounted MDP with stochastic transitions and `d = V_k - V_{k-1}`:
/// * `V_k + gamma/(1-gamma) min d <= V* <= V_k + gamma/(1-gamma) max d`, so
///   `span(V* - V_k) <= gamma/(1-gamma) span(d) < epsilon` when the rule
///   `span(d) < epsilon (1-gamma)/gamma` has stopped the iteration;
/// * the greedy policy of `V_k` is epsilon-optimal: `max |V_greedy - V*| < epsilon`.
///
/// The span rule bounds the iterate only up to a constant: its absolute error is not bounded
/// by epsilon. For the absolute values the certified bound `|V* - V_k| <= |T V_k - V_k| /
/// (1 - gamma)` (T is a gamma-contraction in the max norm) is checked with one exact lookahead
/// computed here.
#[test]
fn paper_model_matches_exact_policy_values() {
    let mut worst_policy = 0.0f64;
    let mut worst_span = 0.0f64;
    for seed in 0..40u64 {
        let Case { mdp, label } = random_case(seed, true);
        let n = mdp.num_states();
        let g = mdp.gamma();
        for &epsilon in &[0.01, 1e-6] {
            let sol = ValueIteration::new(opts(epsilon, StopRule::Span, Sweep::Jacobi))
                .solve(&mdp, |_, _| {})
                .unwrap_or_else(|e| panic!("{label}: {e}"));
            let v = &sol.values;
            let pi = greedy(&mdp, v);
            let v_pi = policy_value(&mdp, &pi);
            let (v_star, _) = policy_iteration(&mdp, pi.clone());
            let none = |_: usize| false;
            // epsilon-optimal greedy policy.
            let pol_err = max_abs_diff(&v_pi, &v_star, none);
            let fp = 1e-9 * v_star.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            assert!(
                pol_err < epsilon + fp,
                "{label}, eps {epsilon}: greedy policy is {pol_err:.3e} from optimal (> eps)"
            );
            assert!(v_pi.iter().zip(&v_star).all(|(a, b)| *a <= b + fp));
            // MacQueen: the iterate is right up to a constant.
            let sp = span_of_diff(&v_star, v, none);
            assert!(
                sp < epsilon + fp,
                "{label}, eps {epsilon}: span(V* - V_k) = {sp:.3e} >= eps"
            );
            // Certified absolute bound from one exact lookahead.
            let tv: Vec<f64> = (0..n)
                .map(|i| {
                    if fixed(&mdp, i) {
                        v[i]
                    } else {
                        best(&mdp, v, i).0
                    }
                })
                .collect();
            let lookahead = max_abs_diff(&tv, v, none);
            let abs_err = max_abs_diff(&v_star, v, none);
            assert!(
                abs_err <= lookahead / (1.0 - g) + fp,
                "{label}: |V* - V_k| = {abs_err:.3e} > |TV-V|/(1-g) = {:.3e}",
                lookahead / (1.0 - g)
            );
            // Tight tolerance: the greedy policy is optimal and the values agree closely.
            if epsilon < 1e-3 {
                assert!(
                    max_abs_diff(&v_pi, v, none) < 1e-4,
                    "{label}: tight VI differs from its policy's exact value by {:.3e}",
                    max_abs_diff(&v_pi, v, none)
                );
            }
            worst_policy = worst_policy.max(pol_err / epsilon);
            worst_span = worst_span.max(sp / epsilon);
        }
    }
    println!(
        "paper model: worst greedy-policy loss {worst_policy:.3} eps, worst span(V*-V_k) {worst_span:.3} eps"
    );
}

// ---------------------------------------------------------------------------------------------
// Shortest model.

/// The shortest model under the max-change rule, Jacobi, Gauss-Seidel and ordered.
///
/// Bound: a sweep (Jacobi or Gauss-Seidel: the backup is non-expansive in the max norm, and a
/// Gauss-Seidel backup reads values at most one sweep's change from `V_k`) that changes no value
/// by `delta` or more leaves `|T V_k - V_k| <= delta < epsilon`. For proper policies
/// `mu*` (optimal) and `mu` (greedy of `V_k`), with `N_pi` the expected (discounted) number of
/// moves before the goal or a crash:
/// `T_mu* V_k <= V_k + eps  =>  V* - V_k <= eps N_mu*`, and
/// `T_mu V_k = T V_k >= V_k - eps  =>  V_k - V_mu <= eps N_mu`;
/// with `V_mu <= V*` that bounds both `|V_k - V_mu|` and `|V_k - V*|` by
/// `eps max(N_mu, N_mu*)` per cell.
#[test]
fn shortest_model_matches_exact_policy_values() {
    let epsilon = 1e-9;
    let mut worst = 0.0f64;
    for seed in 100..150u64 {
        let Case { mdp, label } = random_case(seed, false);
        // Every sweep kind, with the specialised kernels (the compact ordered sweep with 4
        // actions and bumping slips) and without.
        for (sweep, fast) in [
            (Sweep::Jacobi, true),
            (Sweep::GaussSeidel, true),
            (Sweep::Ordered, true),
            (Sweep::Ordered, false),
        ] {
            let sol = ValueIteration::new(SolverOptions {
                fast,
                ..opts(epsilon, StopRule::MaxChange, sweep)
            })
            .solve(&mdp, |_, _| {})
            .unwrap_or_else(|e| panic!("{label}: {e}"));
            let v = &sol.values;
            let pi = greedy(&mdp, v);
            let v_pi = policy_value(&mdp, &pi);
            let n_pi = policy_steps(&mdp, &pi);
            let (v_star, pi_star) = policy_iteration(&mdp, pi.clone());
            let n_star = policy_steps(&mdp, &pi_star);
            for i in 0..mdp.num_states() {
                if fixed(&mdp, i) {
                    continue;
                }
                assert!(
                    v_pi[i].is_finite() && n_pi[i].is_finite() && n_pi[i] >= 0.0,
                    "{label}: greedy policy is not proper at {i}"
                );
                let fp = 1e-10 * (1.0 + v_star[i].abs());
                let bound = epsilon * n_pi[i].max(n_star[i]) + fp;
                assert!(
                    v_pi[i] <= v_star[i] + fp,
                    "{label} {sweep:?}: cell {i} policy value {} above optimum {}",
                    v_pi[i],
                    v_star[i]
                );
                assert!(
                    (v[i] - v_pi[i]).abs() <= bound && (v[i] - v_star[i]).abs() <= bound,
                    "{label} {sweep:?}: cell {i}: VI {} exact policy {} optimum {} bound {bound:.3e}",
                    v[i],
                    v_pi[i],
                    v_star[i]
                );
                worst = worst.max((v[i] - v_star[i]).abs());
            }
            // The solver's residual claim checked with one exact lookahead.
            let look = (0..mdp.num_states())
                .filter(|&i| !fixed(&mdp, i))
                .map(|i| (best(&mdp, v, i).0 - v[i]).abs())
                .fold(0.0, f64::max);
            assert!(
                look <= epsilon * 1.0001 + 1e-12,
                "{label} {sweep:?}: |T V - V| = {look:.3e} after stopping at eps {epsilon}"
            );
        }
    }
    println!("shortest model: worst |V_k - V*| = {worst:.3e} at eps {epsilon}");
}

/// The paper model under every sweep kind and kernel (the blocked Jacobi kernel, one and two
/// threads; the generic Jacobi backup; Gauss-Seidel; ordered), against the exact optimum, with
/// the certificates that hold for any iterate `V` of a gamma-contraction `T`:
/// `|V* - V| <= |T V - V| / (1 - gamma)` and, for the greedy policy `mu` of `V`,
/// `|V* - V_mu| <= 2 gamma |T V - V| / (1 - gamma)` (Puterman, Thm 6.3.1 and Prop. 6.6.5's
/// argument); `|T V - V|` is one exact lookahead computed here.
#[test]
fn paper_model_every_sweep_kind_certified() {
    let mut worst = 0.0f64;
    for seed in 500..530u64 {
        let Case { mdp, label } = random_case(seed, true);
        let g = mdp.gamma();
        let n = mdp.num_states();
        let (v_star, _) = policy_iteration(&mdp, vec![Action::Up; n]);
        for (sweep, fast, parallel) in [
            (Sweep::Jacobi, true, false),
            (Sweep::Jacobi, true, true),
            (Sweep::Jacobi, false, false),
            (Sweep::GaussSeidel, true, false),
            (Sweep::Ordered, true, false),
        ] {
            for stop in [StopRule::Span, StopRule::MaxChange] {
                let o = SolverOptions {
                    fast,
                    parallel,
                    ..opts(1e-7, stop, sweep)
                };
                let sol = ValueIteration::new(o)
                    .solve(&mdp, |_, _| {})
                    .unwrap_or_else(|e| panic!("{label}: {e}"));
                let v = &sol.values;
                let look = (0..n)
                    .filter(|&i| !fixed(&mdp, i))
                    .map(|i| (best(&mdp, v, i).0 - v[i]).abs())
                    .fold(0.0, f64::max);
                let fp = 1e-9 * v_star.iter().fold(1.0f64, |m, x| m.max(x.abs()));
                let none = |_: usize| false;
                let err = max_abs_diff(&v_star, v, none);
                let label = format!("{label} {sweep:?} fast {fast} parallel {parallel} {stop:?}");
                if stop == StopRule::MaxChange {
                    assert!(
                        err <= look / (1.0 - g) + fp,
                        "{label}: |V* - V| = {err:.3e} > |TV - V| / (1 - g) = {:.3e}",
                        look / (1.0 - g)
                    );
                }
                let pi = greedy(&mdp, v);
                let v_pi = policy_value(&mdp, &pi);
                let loss = max_abs_diff(&v_star, &v_pi, none);
                // The span rule bounds V only up to a constant, which the greedy policy ignores:
                // under Jacobi its loss is below epsilon (MacQueen, as in the test above); for
                // the in-place sweeps that is no theorem, only checked here.
                let bound = if stop == StopRule::MaxChange {
                    2.0 * g * look / (1.0 - g)
                } else {
                    1e-7
                };
                assert!(
                    loss <= bound + fp,
                    "{label}: greedy policy loses {loss:.3e} > bound {bound:.3e}"
                );
                worst = worst.max(err);
            }
        }
    }
    println!("paper model, every sweep kind: worst |V* - V| = {worst:.3e}");
}

// ---------------------------------------------------------------------------------------------
// Stopping rules.

/// A plain Jacobi value iteration written here (with the independent `best`), returning the
/// residual of every sweep (span of the change over the updated cells).
fn reference_residuals(m: &GridMdp, stop: StopRule, threshold: f64, cap: usize) -> Vec<f64> {
    let n = m.num_states();
    let mut v = ValueIteration::initial_values(m);
    let mut out = Vec::new();
    while out.len() < cap {
        let next: Vec<f64> = (0..n)
            .map(|i| if fixed(m, i) { v[i] } else { best(m, &v, i).0 })
            .collect();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in (0..n).filter(|&i| !fixed(m, i)) {
            lo = lo.min(next[i] - v[i]);
            hi = hi.max(next[i] - v[i]);
        }
        let r = match stop {
            StopRule::MaxChange => lo.abs().max(hi.abs()),
            _ => hi - lo,
        };
        out.push(r);
        v = next;
        if r < threshold {
            break;
        }
    }
    out
}

#[test]
fn span_rule_stops_at_the_first_sweep_below_threshold() {
    for seed in 200..212u64 {
        let Case { mdp, label } = random_case(seed, true);
        let g = mdp.gamma();
        let epsilon = 0.01;
        let threshold = epsilon * (1.0 - g) / g;
        let o = opts(epsilon, StopRule::Span, Sweep::Jacobi);
        assert!((o.threshold(g) - threshold).abs() < 1e-15);
        let mut trace: Vec<(usize, f64)> = Vec::new();
        let sol = ValueIteration::new(o)
            .solve(&mdp, |k, r| trace.push((k, r)))
            .unwrap();
        let k = sol.sweeps;
        assert_eq!(trace.len(), k, "{label}: one progress call per sweep");
        for (j, &(s, r)) in trace.iter().enumerate() {
            assert_eq!(s, j + 1, "{label}: sweeps are numbered from 1");
            if j + 1 < k {
                assert!(
                    r >= threshold,
                    "{label}: sweep {s} had span {r} < {threshold} but went on"
                );
            }
        }
        assert!(trace[k - 1].1 < threshold && sol.residual == trace[k - 1].1);
        // The same residuals from the reference iteration written here.
        let reference = reference_residuals(&mdp, StopRule::Span, threshold, k + 5);
        assert_eq!(
            reference.len(),
            k,
            "{label}: reference stops at another sweep"
        );
        for (j, (&(_, r), &q)) in trace.iter().zip(&reference).enumerate() {
            assert!(
                (r - q).abs() <= 1e-9 * (1.0 + q.abs()),
                "{label}: sweep {}: solver span {r}, reference {q}",
                j + 1
            );
        }
        // k - 1 sweeps is an error, k succeed.
        let cap = |m: usize| {
            ValueIteration::new(SolverOptions { max_sweeps: m, ..o }).solve(&mdp, |_, _| {})
        };
        match cap(k - 1) {
            Err(PlanError::NotConverged {
                sweeps,
                residual,
                threshold: t,
            }) => {
                assert_eq!(sweeps, k - 1);
                assert_eq!(residual, trace[k - 2].1);
                assert!(residual >= t && (t - threshold).abs() < 1e-15);
            }
            other => panic!("{label}: max_sweeps = k - 1 gave {other:?}"),
        }
        let ok = cap(k).unwrap();
        assert_eq!(ok.sweeps, k);
        assert_eq!(ok.values, sol.values);
    }
}

#[test]
fn literal_rule_stops_at_span_below_epsilon() {
    for seed in 300..308u64 {
        let Case { mdp, label } = random_case(seed, true);
        let g = mdp.gamma();
        let epsilon = 0.01;
        let o = opts(epsilon, StopRule::Literal, Sweep::Jacobi);
        assert_eq!(o.threshold(g), epsilon);
        let mut trace = Vec::new();
        let lit = ValueIteration::new(o)
            .solve(&mdp, |_, r| trace.push(r))
            .unwrap();
        let first_below = trace.iter().position(|&r| r < epsilon).unwrap() + 1;
        assert_eq!(lit.sweeps, first_below, "{label}");
        let span = ValueIteration::new(opts(epsilon, StopRule::Span, Sweep::Jacobi))
            .solve(&mdp, |_, _| {})
            .unwrap();
        assert!(
            lit.sweeps <= span.sweeps,
            "{label}: literal {} sweeps > span {} sweeps",
            lit.sweeps,
            span.sweeps
        );
        let reference = reference_residuals(&mdp, StopRule::Literal, epsilon, lit.sweeps + 5);
        assert_eq!(reference.len(), lit.sweeps, "{label}");
    }
}

#[test]
fn max_change_rule_stops_at_first_sweep_below_epsilon() {
    for seed in 400..410u64 {
        let Case { mdp, label } = random_case(seed, false);
        let epsilon = 1e-6;
        let mut trace = Vec::new();
        let sol = ValueIteration::new(opts(epsilon, StopRule::MaxChange, Sweep::Jacobi))
            .solve(&mdp, |_, r| trace.push(r))
            .unwrap();
        assert_eq!(
            trace.iter().position(|&r| r < epsilon).unwrap() + 1,
            sol.sweeps,
            "{label}"
        );
        let reference = reference_residuals(&mdp, StopRule::MaxChange, epsilon, sol.sweeps + 5);
        assert_eq!(reference.len(), sol.sweeps, "{label}");
    }
}

#[test]
fn hitting_max_sweeps_is_an_error_for_every_rule_and_sweep() {
    // Slip keeps any sweep order from converging exactly within 3 sweeps (a tiny grid without
    // slip can reach its fixed point, residual 0, in 3 Gauss-Seidel sweeps).
    let open = |model, gamma| {
        GridMdp::new(
            8,
            8,
            1.0,
            vec![false; 64],
            (6, 5),
            ActionSet::Four,
            0.1,
            model,
            gamma,
        )
        .unwrap()
    };
    let mdp = open(
        Model::Paper {
            goal_reward: 10000.0,
        },
        0.9,
    );
    let sp = open(
        Model::Shortest {
            crash_cost: 1000.0,
            slip_crash: false,
        },
        1.0,
    );
    for (m, stop) in [
        (&mdp, StopRule::Span),
        (&mdp, StopRule::Literal),
        (&sp, StopRule::MaxChange),
    ] {
        for sweep in [Sweep::Jacobi, Sweep::GaussSeidel] {
            for parallel in [false, true] {
                let r = ValueIteration::new(SolverOptions {
                    epsilon: 1e-12,
                    stop,
                    sweep,
                    max_sweeps: 3,
                    parallel,
                    fast: parallel,
                    tile_sweeps: 0,
                })
                .solve(m, |_, _| {});
                match r {
                    Err(e @ PlanError::NotConverged { .. }) => {
                        let PlanError::NotConverged {
                            sweeps,
                            residual,
                            threshold,
                        } = e
                        else {
                            unreachable!()
                        };
                        assert_eq!(sweeps, 3);
                        assert!(residual >= threshold);
                        let msg = e.to_string();
                        assert!(msg.contains("did not converge in 3 sweeps"), "{msg}");
                    }
                    other => panic!("{stop:?} {sweep:?}: expected NotConverged, got {other:?}"),
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Tie-break order.

/// 3 x 3 open grid, goal in the centre, no slip, 4 actions, Jacobi: every corner has two
/// exactly equal best moves (by the diagonal mirror symmetry the values are bit-identical).
/// The documented order up, down, left, right picks: bottom-left (0,0) up (not right),
/// bottom-right (2,0) up (not left), top-left (0,2) down (not right), top-right (2,2) down
/// (not left).
#[test]
fn greedy_ties_follow_action_order() {
    for model in [
        Model::Shortest {
            crash_cost: 1000.0,
            slip_crash: false,
        },
        Model::Paper {
            goal_reward: 10000.0,
        },
    ] {
        let gamma = if matches!(model, Model::Paper { .. }) {
            0.9
        } else {
            1.0
        };
        let mdp = GridMdp::new(
            3,
            3,
            1.0,
            vec![false; 9],
            (1, 1),
            ActionSet::Four,
            0.0,
            model,
            gamma,
        )
        .unwrap();
        let stop = if gamma < 1.0 {
            StopRule::Span
        } else {
            StopRule::MaxChange
        };
        let sol = ValueIteration::new(opts(1e-9, stop, Sweep::Jacobi))
            .solve(&mdp, |_, _| {})
            .unwrap();
        let v = &sol.values;
        // The tie is real: both moves' lookaheads are bit-identical.
        for (cell, a, b) in [
            (0usize, Action::Up, Action::Right),
            (2, Action::Up, Action::Left),
            (6, Action::Down, Action::Right),
            (8, Action::Down, Action::Left),
        ] {
            assert_eq!(
                backup(&mdp, v, cell, a).to_bits(),
                backup(&mdp, v, cell, b).to_bits(),
                "{model:?}: no exact tie at cell {cell}"
            );
            let pol = Policy::greedy(&mdp, &sol);
            assert_eq!(
                pol.action(cell),
                Some(a),
                "{model:?}: cell {cell}: tie between {a:?} and {b:?} should go to {a:?}"
            );
        }
        // Edge midpoints have a unique best move, toward the goal.
        let pol = Policy::greedy(&mdp, &sol);
        assert_eq!(pol.action(1), Some(Action::Up));
        assert_eq!(pol.action(3), Some(Action::Right));
        assert_eq!(pol.action(5), Some(Action::Left));
        assert_eq!(pol.action(7), Some(Action::Down));
        assert_eq!(pol.action(4), None, "no action at the goal");
    }
}

/// With 8 actions a diagonal is taken when it is shorter (3 x 2 grid, goal top middle: the
/// bottom corners go up-right / up-left), never across a blocked corner (3 x 3 grid with the
/// centre blocked, goal top-right: from (0,0) the diagonal would enter the block, the detours
/// up-first and right-first tie at 4 m and up comes first).
#[test]
fn eight_actions_prefer_diagonals_only_when_shorter() {
    let m = Model::Shortest {
        crash_cost: 1000.0,
        slip_crash: false,
    };
    let mdp = GridMdp::new(
        3,
        2,
        1.0,
        vec![false; 6],
        (1, 1),
        ActionSet::Eight,
        0.0,
        m,
        1.0,
    )
    .unwrap();
    let sol = ValueIteration::new(opts(1e-9, StopRule::MaxChange, Sweep::Jacobi))
        .solve(&mdp, |_, _| {})
        .unwrap();
    let pol = Policy::greedy(&mdp, &sol);
    assert_eq!(pol.action(1), Some(Action::Up));
    assert_eq!(pol.action(0), Some(Action::UpRight));
    assert_eq!(pol.action(2), Some(Action::UpLeft));
    assert_eq!(pol.action(3), Some(Action::Right));
    assert_eq!(pol.action(5), Some(Action::Left));
    let mut blocked = vec![false; 9];
    blocked[4] = true; // centre of a 3 x 3
    let mdp = GridMdp::new(3, 3, 1.0, blocked, (2, 2), ActionSet::Eight, 0.0, m, 1.0).unwrap();
    let sol = ValueIteration::new(opts(1e-9, StopRule::MaxChange, Sweep::Jacobi))
        .solve(&mdp, |_, _| {})
        .unwrap();
    let pol = Policy::greedy(&mdp, &sol);
    // From (2,1) the goal is straight up; from (1,2) straight right; from (0,0) the path goes
    // around the block: up or right first tie (4 moves both ways), and up comes first.
    assert_eq!(pol.action(5), Some(Action::Up));
    assert_eq!(pol.action(7), Some(Action::Right));
    assert_eq!(pol.action(0), Some(Action::Up));
    assert!((sol.values[0] + 4.0).abs() < 1e-9, "{}", sol.values[0]);
}
