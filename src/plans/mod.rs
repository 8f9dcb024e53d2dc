//! Planning every goal of a scenario: one MDP per victim and per exit, solved by value
//! iteration ([`Plans`]), re-solved after a change of map ([`Plans::resolve_on`]), saved and
//! loaded with a fingerprint of each goal's MDP (`io.rs`).

mod io;

pub use io::{fingerprint, PlansFileError};

use std::sync::Arc;

use rayon::prelude::*;

use crate::map::OccupancyGrid;
use crate::mdp::{GridMdp, Mask, Model, Policy, Solution, SolverOptions, ValueIteration};
use crate::scenario::{planning_mask, Floor, ModelKind, PlannerConfig, Scenario, ScenarioError};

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
    /// Shortest path length in metres from every cell to the goal over unblocked cells with
    /// the problem's moves (Dijkstra; infinite where the goal cannot be reached): computed once
    /// here, for path ratios, progress of robots and figures. Read it with
    /// [`GoalPlan::distance`].
    ///
    /// Stored as `f32` (4 bytes a cell, half of `f64`, to keep the plan within 24 bytes per
    /// admissible state): each is `analysis::shortest_lengths` rounded once to nearest
    /// ([`crate::mdp::analysis::shortest_lengths_f32`]), so its relative error is at most
    /// 2^-24 (6e-8): 6e-5 m at 1 km, against cells of 0.05 m or more. That is enough for
    /// every use: the watchdog's progress compares lengths that differ by whole cells, path
    /// ratios and figures are printed to a few digits, and the paper model's assignment costs
    /// are compared between goals whose routes differ by far more than that (a tie within
    /// 1e-4 m is a tie either way). The rounding is monotone, so a cell farther than another in
    /// `f64` is never nearer here; where exactness against an oracle matters, tests compare
    /// the `f64` computation itself.
    pub distances: Vec<f32>,
}

impl GoalPlan {
    /// Shortest path length in metres from flat cell `i` to the goal (infinite where the goal
    /// cannot be reached); see [`GoalPlan::distances`].
    pub fn distance(&self, i: usize) -> f64 {
        self.distances[i] as f64
    }

    /// Expected cost in metres of reaching the goal from flat cell `i` under the plan: the
    /// shortest model's value (its expected path length with slips and crashes), the paper
    /// model's shortest-path length (its values are payoffs, not costs); infinite where the
    /// goal cannot be reached.
    pub fn cost_from(&self, i: usize) -> f64 {
        let d = self.distance(i);
        if !d.is_finite() {
            return f64::INFINITY;
        }
        match self.mdp.model() {
            crate::mdp::Model::Shortest { .. } => -self.solution.values[i],
            crate::mdp::Model::Paper { .. } => d,
        }
    }
}

/// Plans of all goals of a scenario.
///
/// Each goal's plan is shared (`Arc`): a clone of `Plans` (one per mission of a batch) copies
/// pointers, and a mission whose building changes replaces only the plans the change moves
/// ([`Plans::resolve`] copies a shared plan before it re-solves it), an overlay on the plans it
/// was given.
#[derive(Debug, Clone)]
pub struct Plans {
    /// One per victim, in scenario order.
    pub victims: Vec<Arc<GoalPlan>>,
    /// One per exit, in scenario order.
    pub exits: Vec<Arc<GoalPlan>>,
}

impl Plans {
    /// Solves every goal of the scenario (in parallel).
    ///
    /// The goals share the planning mask, computed once; with several goals they are spread
    /// over the threads and each is solved on one (the results are bit for bit those of
    /// [`plan_goal`]: the parallel and sequential sweeps give the same values).
    pub fn solve(scn: &Scenario) -> Result<Self, ScenarioError> {
        let goals: Vec<_> = scn.goals().collect();
        let cfg = &scn.planner;
        let floor = scn.floor();
        let blocked: Mask =
            planning_mask(&scn.grid, &scn.inflated, scn.unknown_is_free, cfg.inflate).into();
        let options = SolverOptions {
            parallel: goals.len() < 2,
            ..solver_options(cfg)
        };
        let mut plans: Vec<Arc<GoalPlan>> = goals
            .par_iter()
            .map(|g| {
                plan_goal_with(
                    &floor,
                    cfg,
                    blocked.clone(),
                    options,
                    &g.name,
                    g.position,
                    |_, _| {},
                )
                .map(Arc::new)
            })
            .collect::<Result<_, _>>()?;
        let exits = plans.split_off(scn.victims.len());
        Ok(Self {
            victims: plans,
            exits,
        })
    }
}

/// What [`Plans::resolve`] did.
#[derive(Debug, Clone, Default)]
pub struct ResolveStats {
    /// Names of goals whose own cell is no longer admissible (their old plan is left as it was;
    /// the caller treats them as unreachable).
    pub buried: Vec<String>,
    /// Names of the goals re-solved, victims then exits (the order of the two lists below).
    pub resolved: Vec<String>,
    /// Per goal re-solved: cells whose value changed (the affected region; every cell for the
    /// paper model, whose Jacobi sweeps update all).
    pub region_cells: Vec<usize>,
    /// Per goal re-solved: sweeps (the shortest model's sweeps visit only the dirty cells).
    pub sweeps: Vec<usize>,
    /// Per goal re-solved: cell updates in all (shortest model; the paper model: sweeps times
    /// cells).
    pub updates: Vec<usize>,
    /// Names of the goals solved whole (the cold solver, started from the warm values) because
    /// the change reached more than a quarter of their free cells (see
    /// [`crate::mdp::FALLBACK_SHARE`]); also in `resolved`.
    pub cold: Vec<String>,
    /// Wall-clock seconds of the whole resolve.
    pub seconds: f64,
}

impl Plans {
    /// Re-solves every goal after the planning mask changed at `changed` (`scn` already updated
    /// by [`Scenario::set_cells`]), warm-started from the current plans; in parallel over goals
    /// like [`Plans::solve`].
    ///
    /// Each goal's MDP mask is compared with the scenario's (one linear pass), so a goal that an
    /// earlier change buried and left stale is brought up to date as well once its cell is free
    /// again; `changed` empty means nothing to do. The shortest model is re-solved by
    /// [`crate::mdp::resolve_shortest`] (only the cells whose backups the change can reach are
    /// swept; see its module and `docs/replanning.md`); the paper model, discounted and stopped
    /// on the span of a whole Jacobi sweep, by its normal solve started from the old values.
    /// Afterwards every goal that is not buried has the new map's MDP, values (within the
    /// stopping tolerance of a cold solve), greedy policy and distances (exactly).
    pub fn resolve(
        &mut self,
        scn: &Scenario,
        changed: &[usize],
    ) -> Result<ResolveStats, ScenarioError> {
        self.resolve_on(&scn.floor(), &scn.planner, changed)
    }

    /// [`Plans::resolve`] on the floor `floor` (the building as a mission has changed it) with
    /// planner settings `cfg`.
    pub fn resolve_on(
        &mut self,
        floor: &Floor<'_>,
        cfg: &PlannerConfig,
        changed: &[usize],
    ) -> Result<ResolveStats, ScenarioError> {
        let start = std::time::Instant::now();
        let mut stats = ResolveStats::default();
        if changed.is_empty() {
            stats.seconds = start.elapsed().as_secs_f64();
            return Ok(stats);
        }
        let blocked = planning_mask(
            floor.grid,
            floor.inflated,
            floor.unknown_is_free,
            cfg.inflate,
        );
        let n_goals = self.victims.len() + self.exits.len();
        let options = SolverOptions {
            parallel: n_goals < 2,
            ..solver_options(cfg)
        };
        let mut outcomes: Vec<Outcome> = self
            .victims
            .par_iter_mut()
            .chain(self.exits.par_iter_mut())
            .map(|plan| resolve_goal(floor, cfg, &blocked, options, plan))
            .collect::<Result<_, _>>()?;
        // The goals the change reaches everywhere: the whole problem with the cold solver (its
        // compact sweep on its own two threads, as `plan_goal`), started from the warm start.
        let mut cold: Vec<String> = Vec::new();
        for (plan, o) in self
            .victims
            .iter_mut()
            .chain(self.exits.iter_mut())
            .zip(outcomes.iter_mut())
        {
            if let Outcome::Cold(mdp, start, distances) = o {
                let plan = Arc::make_mut(plan);
                cold.push(plan.name.clone());
                let t = std::time::Instant::now();
                let err = |source| ScenarioError::Plan {
                    source_name: floor.source.to_string(),
                    goal: plan.name.clone(),
                    source,
                };
                let solution = ValueIteration::new(solver_options(cfg))
                    .solve_from(mdp, Some(std::mem::take(start)), |_, _| {})
                    .map_err(err)?;
                let goal = mdp.goal();
                let free = (0..blocked.len())
                    .filter(|&i| !blocked[i] && i != goal)
                    .count();
                let sweeps = solution.sweeps;
                plan.policy = Policy::greedy(mdp, &solution);
                plan.solution = Solution {
                    seconds: t.elapsed().as_secs_f64(),
                    ..solution
                };
                plan.distances = std::mem::take(distances);
                plan.mdp = mdp.clone();
                *o = Outcome::Done(free, sweeps, sweeps * free);
            }
        }
        for (plan, o) in self.victims.iter().chain(&self.exits).zip(outcomes) {
            if cold.contains(&plan.name) {
                stats.cold.push(plan.name.clone());
            }
            match o {
                Outcome::Buried | Outcome::Cold(..) => stats.buried.push(plan.name.clone()),
                Outcome::Done(cells, sweeps, updates) => {
                    stats.resolved.push(plan.name.clone());
                    stats.region_cells.push(cells);
                    stats.sweeps.push(sweeps);
                    stats.updates.push(updates);
                }
            }
        }
        stats.seconds = start.elapsed().as_secs_f64();
        Ok(stats)
    }
}

/// What became of one goal in [`Plans::resolve`].
enum Outcome {
    /// Its cell is blocked: the plan is left.
    Buried,
    /// The change reaches most of its cells: the new problem, to be solved whole from the warm
    /// start, and its distances.
    Cold(GridMdp, Vec<f64>, Vec<f32>),
    /// Re-solved: the region's cells, the sweeps and the cell updates.
    Done(usize, usize, usize),
}

/// Re-solves one goal on the mask `blocked`.
fn resolve_goal(
    floor: &Floor<'_>,
    cfg: &PlannerConfig,
    blocked: &[bool],
    options: SolverOptions,
    shared: &mut Arc<GoalPlan>,
) -> Result<Outcome, ScenarioError> {
    let goal = shared.mdp.goal();
    if blocked[goal] {
        return Ok(Outcome::Buried);
    }
    let diff: Vec<usize> = (0..blocked.len())
        .filter(|&i| blocked[i] != shared.mdp.is_blocked(i))
        .collect();
    if diff.is_empty() {
        return Ok(Outcome::Done(0, 0, 0));
    }
    // The change moves this plan: a copy of its own (the others stay shared).
    let plan = Arc::make_mut(shared);
    let err = |source| ScenarioError::Plan {
        source_name: floor.source.to_string(),
        goal: plan.name.clone(),
        source,
    };
    let w = plan.mdp.width();
    let mdp = build_mdp(floor.grid, blocked, (goal % w, goal / w), cfg).map_err(err)?;
    let t = std::time::Instant::now();
    match mdp.model() {
        Model::Shortest { .. } => {
            let r = crate::mdp::resolve_shortest(
                &plan.mdp,
                &mdp,
                &plan.solution.values,
                plan.policy.raw(),
                &plan.distances,
                &diff,
                &options,
            )
            .map_err(err)?;
            let r = match r {
                crate::mdp::Resolve::Warm(r) => r,
                crate::mdp::Resolve::Cold { start, distances } => {
                    return Ok(Outcome::Cold(mdp, start, distances));
                }
            };
            plan.policy = Policy::from_actions(mdp.width(), mdp.height(), goal, r.actions);
            plan.solution = Solution {
                values: r.values,
                sweeps: r.sweeps,
                residual: r.residual,
                seconds: t.elapsed().as_secs_f64(),
            };
            plan.distances = r.distances;
            plan.mdp = mdp;
            Ok(Outcome::Done(r.region_cells, r.sweeps, r.updates))
        }
        Model::Paper { .. } => {
            let init = std::mem::take(&mut plan.solution.values);
            let solution = ValueIteration::new(options)
                .solve_from(&mdp, Some(init), |_, _| {})
                .map_err(err)?;
            plan.policy = Policy::greedy(&mdp, &solution);
            plan.distances = crate::mdp::analysis::shortest_lengths_f32(&mdp);
            let sweeps = solution.sweeps;
            plan.solution = solution;
            let cells = mdp.num_states();
            plan.mdp = mdp;
            Ok(Outcome::Done(cells, sweeps, sweeps * cells))
        }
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
    plan_goal_on(&scn.floor(), cfg, name, position, progress)
}

/// [`plan_goal`] on the floor `floor` (the building as a mission has changed it).
pub fn plan_goal_on(
    floor: &Floor<'_>,
    cfg: &PlannerConfig,
    name: &str,
    position: [f64; 2],
    progress: impl FnMut(usize, f64),
) -> Result<GoalPlan, ScenarioError> {
    let blocked = planning_mask(
        floor.grid,
        floor.inflated,
        floor.unknown_is_free,
        cfg.inflate,
    );
    plan_goal_with(
        floor,
        cfg,
        blocked.into(),
        solver_options(cfg),
        name,
        position,
        progress,
    )
}

/// [`plan_goal`] with a given planning mask and solver options.
fn plan_goal_with(
    floor: &Floor<'_>,
    cfg: &PlannerConfig,
    blocked: Mask,
    options: SolverOptions,
    name: &str,
    position: [f64; 2],
    progress: impl FnMut(usize, f64),
) -> Result<GoalPlan, ScenarioError> {
    let cell = floor.grid.world_to_cell(position)?;
    let err = |source| ScenarioError::Plan {
        source_name: floor.source.to_string(),
        goal: name.to_string(),
        source,
    };
    let mdp = build_mdp(floor.grid, blocked, (cell.col, cell.row), cfg).map_err(|e| match e {
        crate::mdp::PlanError::GoalBlocked { col, row, why, .. } => {
            err(crate::mdp::PlanError::GoalBlocked {
                goal: name.to_string(),
                col,
                row,
                why,
            })
        }
        e => err(e),
    })?;
    let solution = ValueIteration::new(options)
        .solve(&mdp, progress)
        .map_err(err)?;
    let policy = Policy::greedy(&mdp, &solution);
    let distances = crate::mdp::analysis::shortest_lengths_f32(&mdp);
    Ok(GoalPlan {
        name: name.to_string(),
        position,
        mdp,
        solution,
        policy,
        distances,
    })
}

/// The MDP for a goal cell under planner settings `cfg`, on the planning mask `blocked`
/// (a `Vec<bool>`, a `&[bool]` or a [`Mask`]).
pub fn build_mdp(
    grid: &OccupancyGrid,
    blocked: impl Into<Mask>,
    goal: (usize, usize),
    cfg: &PlannerConfig,
) -> Result<GridMdp, crate::mdp::PlanError> {
    let model = match cfg.model {
        ModelKind::Paper => Model::Paper {
            goal_reward: cfg.goal_reward,
        },
        ModelKind::Shortest => Model::Shortest {
            crash_cost: cfg.crash_cost,
            slip_crash: cfg.slip_crash,
        },
    };
    GridMdp::new(
        grid.width(),
        grid.height(),
        grid.resolution(),
        blocked,
        goal,
        cfg.actions,
        cfg.slip,
        model,
        cfg.gamma,
    )
}

/// Solver options of planner settings `cfg`.
pub fn solver_options(cfg: &PlannerConfig) -> SolverOptions {
    SolverOptions {
        epsilon: cfg.epsilon,
        stop: cfg.stop,
        sweep: cfg.sweep,
        max_sweeps: cfg.max_sweeps,
        parallel: true,
        fast: true,
        tile_sweeps: 0,
    }
}

/// One start point's outcome under a plan.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StartReport {
    /// Robot, victim or `from-K` name.
    pub name: String,
    /// World metres.
    pub position: [f64; 2],
    /// The greedy deterministic rollout reaches the goal.
    pub reached: bool,
    /// Moves of that rollout (when reached).
    pub steps: Option<u32>,
    /// Its length in metres (when reached).
    pub path_length_m: Option<f64>,
    /// The true shortest path length with the same moves, metres.
    pub shortest_m: Option<f64>,
    /// Probability of reaching the goal before entering a blocked cell under the slip model.
    pub success_probability: f64,
    /// Where the rollout ends when it does not reach the goal: "loop", "blocked" or "dead-end".
    pub stuck: Option<String>,
}

/// What `rescue-sim plan` reports for one goal.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlanSummary {
    /// Goal name.
    pub goal: String,
    /// "paper" or "shortest".
    pub model: String,
    /// Number of states (cells).
    pub states: usize,
    /// Sweeps of value iteration.
    pub sweeps: usize,
    /// Seconds of the solve.
    pub solve_seconds: f64,
    /// Share of admissible cells connected to the goal whose greedy rollout reaches it.
    pub coverage: f64,
    /// Admissible cells connected to the goal.
    pub connected_cells: usize,
    /// Mean greedy / shortest path length over covered cells.
    pub mean_path_ratio: f64,
    /// Max of the same.
    pub max_path_ratio: f64,
    /// Where the other rollouts get stuck, most common first.
    pub traps: Vec<crate::mdp::analysis::Trap>,
    /// Per start.
    pub starts: Vec<StartReport>,
}

/// Measures a plan: coverage, path ratios, and each start's rollout and success probability.
pub fn summarize(
    grid: &OccupancyGrid,
    plan: &GoalPlan,
    starts: &[(String, [f64; 2])],
) -> PlanSummary {
    use crate::mdp::analysis::{success_probability, Quality, RolloutEnd, Rollouts};
    let mdp = &plan.mdp;
    let rollouts = Rollouts::compute(mdp, &plan.policy);
    // The `f64` lengths (the plan keeps them rounded to `f32`): a path ratio of an optimal
    // route is then exactly 1.
    let shortest = &crate::mdp::analysis::shortest_lengths(mdp);
    let quality = Quality::measure(mdp, &rollouts, shortest);
    let (prob, _) = success_probability(mdp, &plan.policy, 1e-10, 200_000);
    let starts = starts
        .iter()
        .map(|(name, p)| {
            let i = grid.world_to_cell(*p).map(|c| grid.index(c)).ok();
            let (reached, steps, len, short, sp, stuck) = match i {
                Some(i) => {
                    let end = rollouts.end[i];
                    let reached = end == RolloutEnd::Goal;
                    let stuck = match end {
                        RolloutEnd::Goal => None,
                        RolloutEnd::Loop(_) => Some("loop".to_string()),
                        RolloutEnd::Blocked(_) => Some("blocked".to_string()),
                        RolloutEnd::Dead(_) => Some("dead-end".to_string()),
                    };
                    (
                        reached,
                        reached.then_some(rollouts.steps[i]),
                        reached.then_some(rollouts.length_m[i]),
                        shortest[i].is_finite().then_some(shortest[i]),
                        if mdp.is_blocked(i) { 0.0 } else { prob[i] },
                        stuck,
                    )
                }
                None => (false, None, None, None, 0.0, Some("off-map".to_string())),
            };
            StartReport {
                name: name.clone(),
                position: *p,
                reached,
                steps,
                path_length_m: len,
                shortest_m: short,
                success_probability: sp,
                stuck,
            }
        })
        .collect();
    PlanSummary {
        goal: plan.name.clone(),
        model: mdp.model().name().to_string(),
        states: mdp.num_states(),
        sweeps: plan.solution.sweeps,
        solve_seconds: plan.solution.seconds,
        coverage: quality.coverage,
        connected_cells: quality.connected,
        mean_path_ratio: quality.mean_path_ratio,
        max_path_ratio: quality.max_path_ratio,
        traps: quality.traps,
        starts,
    }
}
