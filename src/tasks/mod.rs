//! Tasks: which robot rescues which victim, in sequential rounds.
//!
//! A *round* gives every free robot (one that carries no victim: still at its start, driving
//! to a victim, or outside after a drop) a *trip*: up to its capacity of victims picked up in
//! order, then the exit of lowest expected cost from the last of them. The costs are the
//! planner's expected costs ([`GoalPlan::cost_from`]): the shortest model's values, not
//! straight-line distances. A round is solved by [`assign`] (exact for one round with
//! capacity 1, see there) and solved again whenever a robot drops its victims at an exit or the
//! building or the team changes, so a robot goes back in for the next victim. Rounds are
//! myopic: each is optimal for the robots and victims it sees, the mission as a whole is not
//! (that is a vehicle-routing problem). `docs/tasks.md` has the rules and their limits.

pub mod assign;

use std::sync::Arc;

use crate::plans::{GoalPlan, Plans};
use crate::scenario::{AssignmentRule, Objective, Scenario, TaskConfig};

/// One robot's trip.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Trip {
    /// Victims (indices into the mission's victims) to pick up, in order.
    pub victims: Vec<usize>,
    /// Exit (index into the scenario's exits) to leave by after the last of them.
    pub exit: usize,
}

/// A robot that takes part in a round.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeRobot {
    /// Index of the robot.
    pub robot: usize,
    /// The flat cell it sets out from.
    pub cell: usize,
    /// Victims it can carry on this trip.
    pub capacity: usize,
    /// A robot outside: the cells it may go in at (the exits), each with the cost of getting
    /// there outside the building; it sets out from the one that makes its first victim
    /// cheapest. Empty: it sets out from `cell`.
    pub entries: Vec<(usize, f64)>,
}

impl FreeRobot {
    /// A robot in the building at `cell`.
    pub fn at(robot: usize, cell: usize, capacity: usize) -> Self {
        Self {
            robot,
            cell,
            capacity,
            entries: Vec::new(),
        }
    }

    /// Its cost to `plan`'s goal and the entry it uses (`None`: from `cell`).
    pub fn cost_to(&self, plan: &GoalPlan) -> (f64, Option<usize>) {
        if self.entries.is_empty() {
            return (plan.cost_from(self.cell), None);
        }
        self.entries
            .iter()
            .enumerate()
            .map(|(k, &(c, extra))| (extra + plan.cost_from(c), Some(k)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((f64::INFINITY, None))
    }
}

/// The outcome of a round.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundPlan {
    /// Per free robot (same order as given), its trip; `None` when it got no victim.
    pub trips: Vec<Option<Trip>>,
    /// Per free robot, the entry (index into its `entries`) its trip starts from.
    pub entries: Vec<Option<usize>>,
    /// The round's objective values (expected metres): its makespan and sum of times.
    pub makespan_m: f64,
    /// See `makespan_m`.
    pub sum_of_times_m: f64,
}

/// The exit of lowest expected cost from flat cell `cell` among the `usable` ones (all when
/// empty), and that cost (ties to the first exit); `None` when no exit can be reached.
pub fn best_exit(exits: &[Arc<GoalPlan>], usable: &[bool], cell: usize) -> Option<(usize, f64)> {
    exits
        .iter()
        .enumerate()
        .filter(|(e, _)| usable.get(*e).copied().unwrap_or(true))
        .map(|(e, p)| (e, p.cost_from(cell)))
        .filter(|(_, c)| c.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
}

/// The rule of a round under the scenario's task settings (manual assignment gives only the
/// first trips; later rounds use the optimal rule).
pub fn rule(tasks: &TaskConfig) -> assign::Rule {
    let objective = match tasks.objective {
        Objective::Makespan => assign::Objective::Makespan,
        Objective::SumOfTimes => assign::Objective::SumOfTimes,
    };
    match tasks.assignment {
        AssignmentRule::Greedy => assign::Rule::Greedy,
        AssignmentRule::Optimal | AssignmentRule::Manual => assign::Rule::Optimal(objective),
    }
}

/// A round: `free` robots and the victims of `pool` (indices into `victim_plans`, whose
/// cells are given in `victim_cells`), with victim priorities `priority`, leaving by the
/// `usable` exits (all when empty).
#[allow(clippy::too_many_arguments)]
pub fn plan_round(
    victim_plans: &[Arc<GoalPlan>],
    exit_plans: &[Arc<GoalPlan>],
    usable: &[bool],
    victim_cells: &[usize],
    priority: &[i64],
    free: &[FreeRobot],
    pool: &[usize],
    rule: assign::Rule,
) -> RoundPlan {
    let to_victim: Vec<Vec<f64>> = free
        .iter()
        .map(|f| {
            pool.iter()
                .map(|&v| f.cost_to(&victim_plans[v]).0)
                .collect()
        })
        .collect();
    let needs_between = free.iter().any(|f| f.capacity > 1);
    let between: Vec<Vec<f64>> = if needs_between {
        pool.iter()
            .map(|&a| {
                pool.iter()
                    .map(|&b| victim_plans[b].cost_from(victim_cells[a]))
                    .collect()
            })
            .collect()
    } else {
        Vec::new()
    };
    let exits: Vec<Option<(usize, f64)>> = pool
        .iter()
        .map(|&v| best_exit(exit_plans, usable, victim_cells[v]))
        .collect();
    let out: Vec<f64> = exits
        .iter()
        .map(|e| e.map_or(f64::INFINITY, |(_, c)| c))
        .collect();
    let capacity: Vec<usize> = free.iter().map(|f| f.capacity).collect();
    let prio: Vec<i64> = pool.iter().map(|&v| priority[v]).collect();
    let round = assign::Round {
        to_victim: &to_victim,
        between: &between,
        out: &out,
        capacity: &capacity,
        priority: &prio,
    };
    let a = assign::assign(&round, rule);
    let entries = free
        .iter()
        .zip(&a.trips)
        .map(|(f, t)| f.cost_to(&victim_plans[pool[*t.first()?]]).1)
        .collect();
    let trips = a
        .trips
        .iter()
        .map(|t| {
            let last = *t.last()?;
            let (exit, _) = exits[last]?;
            Some(Trip {
                victims: t.iter().map(|&k| pool[k]).collect(),
                exit,
            })
        })
        .collect();
    RoundPlan {
        trips,
        entries,
        makespan_m: a.makespan,
        sum_of_times_m: a.sum_of_times,
    }
}

/// The trips at the start of the mission: the robots' own victims under manual assignment
/// (with their exit, or the exit of lowest cost from the victim), else a round over every
/// robot at its start and every victim. Robots without a trip get `None`.
pub fn initial_trips(scn: &Scenario, plans: &Plans) -> Vec<Option<Trip>> {
    let victim_cells: Vec<usize> = scn
        .victims
        .iter()
        .map(|v| cell_of(scn, v.position))
        .collect();
    if scn.tasks.assignment == AssignmentRule::Manual {
        return scn
            .robots
            .iter()
            .map(|r| {
                let v = r.victim?;
                let exit = r
                    .exit
                    .or_else(|| best_exit(&plans.exits, &[], victim_cells[v]).map(|e| e.0))?;
                Some(Trip {
                    victims: vec![v],
                    exit,
                })
            })
            .collect();
    }
    let free: Vec<FreeRobot> = scn
        .robots
        .iter()
        .enumerate()
        .map(|(k, r)| FreeRobot::at(k, cell_of(scn, r.start), r.capacity))
        .collect();
    let priority: Vec<i64> = scn.victims.iter().map(|v| v.priority).collect();
    let pool: Vec<usize> = (0..scn.victims.len()).collect();
    plan_round(
        &plans.victims,
        &plans.exits,
        &[],
        &victim_cells,
        &priority,
        &free,
        &pool,
        rule(&scn.tasks),
    )
    .trips
}

/// Robot `k`'s first trip as (victims, exit): its trip in `trips`, or no victim and the exit of
/// lowest expected cost from its start.
pub fn first_trip(
    scn: &Scenario,
    plans: &Plans,
    trips: &[Option<Trip>],
    k: usize,
) -> (Vec<usize>, usize) {
    match trips.get(k).cloned().flatten() {
        Some(t) => (t.victims, t.exit),
        None => {
            let cell = cell_of(scn, scn.robots[k].start);
            (
                Vec::new(),
                best_exit(&plans.exits, &[], cell).map_or(0, |e| e.0),
            )
        }
    }
}

/// The flat cell of a point of the scenario's map (points are validated to lie on it; a point
/// off the map maps to cell 0, which no caller passes).
pub fn cell_of(scn: &Scenario, p: [f64; 2]) -> usize {
    scn.grid
        .world_to_cell(p)
        .map(|c| scn.grid.index(c))
        .unwrap_or(0)
}
