//! Planning is deterministic: the same goal solved twice gives bit-identical values and
//! policies, Jacobi sweeps give the same bits in parallel and sequentially, and Jacobi and
//! Gauss-Seidel agree on the greedy policy of the paper map (shortest model).

use rescue_sim::mdp::{Policy, SolverOptions, Sweep, ValueIteration};
use rescue_sim::plans::{build_mdp, plan_goal, solver_options};
use rescue_sim::scenario::{planning_mask, ModelKind, PlannerConfig, Scenario};

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn configs(scn: &Scenario) -> Vec<PlannerConfig> {
    let paper = scn.planner.clone();
    assert_eq!(paper.model, ModelKind::Paper);
    vec![paper.clone(), paper.with_model(ModelKind::Shortest)]
}

#[test]
fn same_goal_twice_is_bit_identical() {
    let scn = Scenario::paper().unwrap();
    for cfg in configs(&scn) {
        for g in scn.goals() {
            let a = plan_goal(&scn, &cfg, &g.name, g.position, |_, _| {}).unwrap();
            let b = plan_goal(&scn, &cfg, &g.name, g.position, |_, _| {}).unwrap();
            assert_eq!(a.solution.sweeps, b.solution.sweeps);
            assert_eq!(a.solution.residual.to_bits(), b.solution.residual.to_bits());
            assert_eq!(
                bits(&a.solution.values),
                bits(&b.solution.values),
                "{:?} goal {}",
                cfg.model,
                g.name
            );
            assert_eq!(a.policy.raw(), b.policy.raw());
        }
    }
}

#[test]
fn jacobi_parallel_fast_equals_sequential_generic() {
    let scn = Scenario::paper().unwrap();
    for cfg in configs(&scn) {
        for g in scn.goals() {
            let blocked = planning_mask(&scn.grid, &scn.inflated, scn.unknown_is_free, true);
            let cell = scn.grid.world_to_cell(g.position).unwrap();
            let mdp = build_mdp(&scn.grid, blocked, (cell.col, cell.row), &cfg).unwrap();
            let base = SolverOptions {
                sweep: Sweep::Jacobi,
                ..solver_options(&cfg)
            };
            let mut res_par = Vec::new();
            let mut res_seq = Vec::new();
            let par = ValueIteration::new(SolverOptions {
                parallel: true,
                fast: true,
                ..base
            })
            .solve(&mdp, |_, r| res_par.push(r.to_bits()))
            .unwrap();
            let seq = ValueIteration::new(SolverOptions {
                parallel: false,
                fast: false,
                ..base
            })
            .solve(&mdp, |_, r| res_seq.push(r.to_bits()))
            .unwrap();
            // Parallel with the branch-free row kernel against sequential with the generic
            // backup: the same residuals and values, bit for bit.
            assert_eq!(res_par, res_seq, "{:?} goal {}", cfg.model, g.name);
            assert_eq!(bits(&par.values), bits(&seq.values));
            assert_eq!(
                Policy::greedy(&mdp, &par).raw(),
                Policy::greedy(&mdp, &seq).raw()
            );
        }
    }
}

/// Gauss-Seidel and Jacobi converge to the same fixed point up to the tolerance (1e-6 m max
/// change); their greedy policies may differ only where two moves are tied within that
/// tolerance. The number of differing cells is printed (0 measured means identical policies).
#[test]
fn gauss_seidel_and_jacobi_agree_on_the_paper_map() {
    let scn = Scenario::paper().unwrap();
    let cfg = scn.planner.with_model(ModelKind::Shortest);
    for g in scn.goals() {
        let blocked = planning_mask(&scn.grid, &scn.inflated, scn.unknown_is_free, true);
        let cell = scn.grid.world_to_cell(g.position).unwrap();
        let mdp = build_mdp(&scn.grid, blocked, (cell.col, cell.row), &cfg).unwrap();
        let solve = |sweep| {
            ValueIteration::new(SolverOptions {
                sweep,
                ..solver_options(&cfg)
            })
            .solve(&mdp, |_, _| {})
            .unwrap()
        };
        let gs = solve(Sweep::GaussSeidel);
        let ja = solve(Sweep::Jacobi);
        let max_dv = gs
            .values
            .iter()
            .zip(&ja.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let pg = Policy::greedy(&mdp, &gs);
        let pj = Policy::greedy(&mdp, &ja);
        let diff: Vec<usize> = (0..mdp.num_states())
            .filter(|&i| pg.raw()[i] != pj.raw()[i])
            .collect();
        println!(
            "goal {}: Gauss-Seidel {} sweeps, Jacobi {} sweeps, max |dV| {max_dv:.2e}, {} cells \
             with different greedy actions",
            g.name,
            gs.sweeps,
            ja.sweeps,
            diff.len()
        );
        assert!(max_dv < 1e-3, "goal {}: values differ by {max_dv}", g.name);
        for &i in &diff {
            let (a, b) = (pg.action(i).unwrap(), pj.action(i).unwrap());
            let qa = mdp.q_value(&ja.values, i, a).unwrap();
            let qb = mdp.q_value(&ja.values, i, b).unwrap();
            assert!(
                (qa - qb).abs() < 1e-4,
                "goal {}: cell {i}: GS picks {a:?}, Jacobi {b:?}, not a near-tie ({qa} vs {qb})",
                g.name
            );
        }
        // Two iterates within the tolerance of the same fixed point may break an exact tie
        // (or a tie within 1e-4 m) differently; anything else would fail above.
        assert!(
            diff.len() <= 3,
            "goal {}: {} cells differ (all near-ties): {:?}",
            g.name,
            diff.len(),
            &diff[..diff.len().min(10)]
        );
    }
}

#[test]
fn ordered_sweep_unrolled_kernel_equals_generic() {
    // The shortest model's unrolled 4-action update gives the same values, bit for bit, as the
    // generic one, on every goal of the paper map.
    let scn = Scenario::paper().unwrap();
    let cfg = scn.planner.with_model(ModelKind::Shortest);
    for g in scn.goals() {
        let blocked = planning_mask(&scn.grid, &scn.inflated, scn.unknown_is_free, true);
        let cell = scn.grid.world_to_cell(g.position).unwrap();
        let mdp = build_mdp(&scn.grid, blocked, (cell.col, cell.row), &cfg).unwrap();
        let solve = |fast| {
            ValueIteration::new(SolverOptions {
                sweep: Sweep::Ordered,
                fast,
                ..solver_options(&cfg)
            })
            .solve(&mdp, |_, _| {})
            .unwrap()
        };
        let (a, b) = (solve(true), solve(false));
        assert_eq!(a.sweeps, b.sweeps, "goal {}", g.name);
        assert_eq!(bits(&a.values), bits(&b.values), "goal {}", g.name);
    }
}
