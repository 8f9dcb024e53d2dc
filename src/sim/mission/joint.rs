//! Joint plans of the team: where each robot stands for planning, and the call into
//! [`crate::coord`] that plans them together.

use crate::coord::{CoordError, Coordination, GoalInput, RobotInput};
use crate::plans::Plans;
use crate::scenario::{Floor, ModelKind, Scenario};
use crate::tasks::Trip;

/// Plans the scenario's robots together from their starts on their first trips
/// ([`crate::tasks::initial_trips`]; see [`Coordination::plan`]).
pub fn plan_coordination(scn: &Scenario, plans: &Plans) -> Result<Coordination, CoordError> {
    plan_coordination_with(scn, plans, &crate::tasks::initial_trips(scn, plans))
}

/// Plans the scenario's robots together from their starts on the trips `trips`; a robot
/// without a trip drives to the exit of lowest cost.
pub fn plan_coordination_with(
    scn: &Scenario,
    plans: &Plans,
    trips: &[Option<Trip>],
) -> Result<Coordination, CoordError> {
    plan_coordination_without(scn, plans, trips, &[])
}

/// [`plan_coordination_with`] leaving out the robots `external` names (driven from outside:
/// planned as if they were outside the building).
pub fn plan_coordination_without(
    scn: &Scenario,
    plans: &Plans,
    trips: &[Option<Trip>],
    external: &[usize],
) -> Result<Coordination, CoordError> {
    let states: Vec<PlanState> = scn
        .robots
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let (trip, exit) = crate::tasks::first_trip(scn, plans, trips, k);
            PlanState {
                position: (!external.contains(&k)).then_some(r.start),
                exit,
                trip,
            }
        })
        .collect();
    plan_from(scn, plans, &states, crate::coord::DEFAULT_MEMORY_BUDGET)
}

/// Where a robot stands for planning (`None`: it is outside), the victims it is still to pick
/// up and the exit it leaves by.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanState {
    /// Position, world metres.
    pub position: Option<[f64; 2]>,
    /// Victims (indices into the plans' victims) to pick up, in order.
    pub trip: Vec<usize>,
    /// Exit index.
    pub exit: usize,
}

/// Plans the scenario's robots together from `states` (one per robot, in scenario order).
pub fn plan_from(
    scn: &Scenario,
    plans: &Plans,
    states: &[PlanState],
    memory_budget: usize,
) -> Result<Coordination, CoordError> {
    plan_from_on(&scn.floor(), scn, plans, states, memory_budget)
}

/// [`plan_from`] on the floor `floor` (the building as a mission has changed it).
pub fn plan_from_on(
    floor: &Floor<'_>,
    scn: &Scenario,
    plans: &Plans,
    states: &[PlanState],
    memory_budget: usize,
) -> Result<Coordination, CoordError> {
    let admissible = floor.admissible_mask();
    let sign = match scn.planner.model {
        ModelKind::Paper => -1.0,
        ModelKind::Shortest => 1.0,
    };
    // Only the goals of robots in the building are anchors of the graph (a rescued or buried
    // victim, or an exit a collapse closed, may stand on no admissible cell).
    let nv = plans.victims.len();
    let mut used: Vec<usize> = states
        .iter()
        .filter(|st| st.position.is_some())
        .flat_map(|st| st.trip.iter().copied().chain(std::iter::once(nv + st.exit)))
        .collect();
    used.sort_unstable();
    used.dedup();
    let slot = |g: usize| {
        used.binary_search(&g)
            .expect("every goal of a trip is listed")
    };
    let all: Vec<&crate::plans::GoalPlan> = plans
        .victims
        .iter()
        .chain(plans.exits.iter())
        .map(|p| &**p)
        .collect();
    let costs: Vec<Vec<f64>> = used
        .iter()
        .map(|&g| all[g].solution.values.iter().map(|v| sign * v).collect())
        .collect();
    let goals: Vec<GoalInput<'_>> = used
        .iter()
        .zip(&costs)
        .map(|(&g, c)| GoalInput {
            name: &all[g].name,
            position: all[g].position,
            cost: c,
        })
        .collect();
    let robots: Vec<RobotInput> = scn
        .robots
        .iter()
        .zip(states)
        .map(|(r, st)| RobotInput {
            name: r.name.clone(),
            position: st.position,
            radius: r.radius,
            victims: if st.position.is_some() {
                st.trip.iter().map(|&v| slot(v)).collect()
            } else {
                Vec::new()
            },
            exit: if st.position.is_some() {
                slot(nv + st.exit)
            } else {
                0
            },
            rank: scn
                .sim
                .priority
                .iter()
                .position(|n| n == &r.name)
                .unwrap_or(usize::MAX),
        })
        .collect();
    let cfg = crate::coord::CoordConfig {
        margin: scn.sim.coord_margin,
        memory_budget,
    };
    Coordination::plan(floor.grid, &admissible, &goals, &robots, cfg)
}
