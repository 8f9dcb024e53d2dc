//! Planning every goal of a scenario: one MDP per victim and per exit.

use rayon::prelude::*;

use super::{ModelKind, PlannerConfig, Scenario, ScenarioError};
use crate::map::{InflatedMap, OccupancyGrid};
use crate::mdp::{GridMdp, Model, Policy, Solution, SolverOptions, ValueIteration};

/// The solved MDP of one goal.
#[derive(Debug, Clone)]
pub struct GoalPlan {
    /// Goal name.
    pub name: String,
    /// Goal position, world metres.
    pub position: [f64; 2],
    /// The problem.
    pub mdp: GridMdp,
    /// Its values.
    pub solution: Solution,
    /// Its greedy policy.
    pub policy: Policy,
}

/// Plans of all goals of a scenario.
#[derive(Debug, Clone)]
pub struct Plans {
    /// One per victim, in scenario order.
    pub victims: Vec<GoalPlan>,
    /// One per exit, in scenario order.
    pub exits: Vec<GoalPlan>,
}

impl Plans {
    /// Solves every goal of the scenario (in parallel).
    pub fn solve(scn: &Scenario) -> Result<Self, ScenarioError> {
        let goals: Vec<_> = scn.goals().collect();
        let mut plans: Vec<GoalPlan> = goals
            .par_iter()
            .map(|g| plan_goal(scn, &scn.planner, &g.name, g.position, |_, _| {}))
            .collect::<Result<_, _>>()?;
        let exits = plans.split_off(scn.victims.len());
        Ok(Self { victims: plans, exits })
    }
}

/// The blocked mask the planner uses: the inflated map, or the raw map with `inflate = false`.
pub fn planning_mask(grid: &OccupancyGrid, inflated: &InflatedMap, unknown_is_free: bool, inflate: bool) -> Vec<bool> {
    if inflate {
        inflated.admissible.iter().map(|a| !a).collect()
    } else {
        grid.blocked_mask(unknown_is_free)
    }
}

/// Builds and solves the MDP of one goal with planner settings `cfg`.
pub fn plan_goal(
    scn: &Scenario,
    cfg: &PlannerConfig,
    name: &str,
    position: [f64; 2],
    progress: impl FnMut(usize, f64),
) -> Result<GoalPlan, ScenarioError> {
    let blocked = planning_mask(&scn.grid, &scn.inflated, scn.unknown_is_free, cfg.inflate);
    let cell = scn.grid.world_to_cell(position)?;
    let err = |source| ScenarioError::Plan { source_name: scn.source.to_string(), goal: name.to_string(), source };
    let mdp = build_mdp(&scn.grid, blocked, (cell.col, cell.row), cfg).map_err(|e| match e {
        crate::mdp::PlanError::GoalBlocked { col, row, why, .. } => {
            err(crate::mdp::PlanError::GoalBlocked { goal: name.to_string(), col, row, why })
        }
        e => err(e),
    })?;
    let solution = ValueIteration::new(solver_options(cfg)).solve(&mdp, progress).map_err(err)?;
    let policy = Policy::greedy(&mdp, &solution);
    Ok(GoalPlan { name: name.to_string(), position, mdp, solution, policy })
}

/// The MDP for a goal cell under planner settings `cfg`.
pub fn build_mdp(
    grid: &OccupancyGrid,
    blocked: Vec<bool>,
    goal: (usize, usize),
    cfg: &PlannerConfig,
) -> Result<GridMdp, crate::mdp::PlanError> {
    let model = match cfg.model {
        ModelKind::Paper => Model::Paper { goal_reward: cfg.goal_reward },
        ModelKind::Shortest => Model::Shortest { crash_cost: cfg.crash_cost },
    };
    GridMdp::new(grid.width(), grid.height(), grid.resolution(), blocked, goal, cfg.actions, cfg.slip, model, cfg.gamma)
}

/// Solver options of planner settings `cfg`.
pub fn solver_options(cfg: &PlannerConfig) -> SolverOptions {
    SolverOptions { epsilon: cfg.epsilon, stop: cfg.stop, sweep: cfg.sweep, max_sweeps: cfg.max_sweeps, parallel: true }
}
