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
                target: None,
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
    /// Where it goes and stays instead of leaving by its exit (an exploring robot's frontier
    /// target, after its trip: `docs/exploration.md`).
    pub target: Option<[f64; 2]>,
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

/// Most neighbourhoods the search on a joint plan tries when the plan sends robots to frontier
/// targets: such rounds come every few seconds, their targets change as the map grows, and
/// 200 neighbourhoods a round cost five times the rest of an exploring mission's work for no
/// shorter mission (measured on `generate rooms --seed 21 --robots 16 --explore`: 34 s of wall
/// time against 6 s without the search, 242 s simulated against 232 s).
pub const EXPLORE_REFINE: u32 = 20;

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
        .flat_map(|st| {
            let exit = st.target.is_none().then_some(nv + st.exit);
            st.trip.iter().copied().chain(exit)
        })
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
    // Each exploring robot's target is a goal of its own, its tie-break cost the straight-line
    // distance to it (no MDP: a frontier target needs only the graph's hop field).
    let grid = floor.grid;
    let targets: Vec<(usize, [f64; 2])> = states
        .iter()
        .enumerate()
        .filter(|(_, st)| st.position.is_some())
        .filter_map(|(k, st)| st.target.map(|t| (k, t)))
        .collect();
    let target_costs: Vec<Vec<f64>> = targets
        .iter()
        .map(|&(_, t)| {
            (0..grid.len())
                .map(|i| crate::geom::dist(grid.cell_center(grid.cell_of(i)), t))
                .collect()
        })
        .collect();
    let target_names: Vec<String> = targets
        .iter()
        .map(|&(k, t)| {
            format!(
                "{}'s frontier target [{:.1}, {:.1}]",
                scn.robots[k].name, t[0], t[1]
            )
        })
        .collect();
    let goals: Vec<GoalInput<'_>> =
        used.iter()
            .zip(&costs)
            .map(|(&g, c)| GoalInput {
                name: &all[g].name,
                position: all[g].position,
                cost: c,
            })
            .chain(targets.iter().zip(&target_costs).zip(&target_names).map(
                |((&(_, t), c), name)| GoalInput {
                    name,
                    position: t,
                    cost: c,
                },
            ))
            .collect();
    let target_slot = |k: usize| {
        targets
            .iter()
            .position(|&(j, _)| j == k)
            .map(|i| used.len() + i)
    };
    let robots: Vec<RobotInput> = scn
        .robots
        .iter()
        .zip(states)
        .enumerate()
        .map(|(k, (r, st))| RobotInput {
            name: r.name.clone(),
            position: st.position,
            radius: r.radius,
            victims: if st.position.is_some() {
                st.trip.iter().map(|&v| slot(v)).collect()
            } else {
                Vec::new()
            },
            exit: match (st.position, target_slot(k)) {
                (Some(_), Some(t)) => t,
                (Some(_), None) => slot(nv + st.exit),
                (None, _) => 0,
            },
            parks: st.position.is_some() && st.target.is_some(),
            rank: scn
                .sim
                .priority
                .iter()
                .position(|n| n == &r.name)
                .unwrap_or(usize::MAX),
        })
        .collect();
    // The walls the robots keep clear of: only on an inflated map has the plan a clearance.
    let walls = floor.inflate.then_some(crate::coord::WallClearance {
        clearance: floor.inflated.radius + floor.inflated.margin,
        unknown_is_free: floor.unknown_is_free,
    });
    use crate::scenario::CoordGraphKind;
    let lanes = walls.filter(|_| scn.sim.coord_graph != CoordGraphKind::Centres);
    let shortcuts = walls.filter(|_| scn.sim.shortcuts);
    let cfg = crate::coord::CoordConfig {
        margin: scn.sim.coord_margin,
        memory_budget,
        lanes,
        centres_fallback: scn.sim.coord_graph == CoordGraphKind::Auto,
        shortcuts,
        ties: match scn.sim.coord_ties {
            crate::scenario::CoordTies::Line => crate::coord::lacam::Ties::Line,
            crate::scenario::CoordTies::Policy => crate::coord::lacam::Ties::Policy,
        },
        refine: crate::coord::lns::Refine {
            iterations: if states.iter().any(|st| st.target.is_some()) {
                scn.sim.coord_refine.min(EXPLORE_REFINE)
            } else {
                scn.sim.coord_refine
            },
            objective: match scn.tasks.objective {
                crate::scenario::Objective::Makespan => crate::coord::lns::Objective::Makespan,
                crate::scenario::Objective::SumOfTimes => crate::coord::lns::Objective::SumOfTimes,
            },
            straighten: shortcuts.is_some(),
            ..crate::coord::lns::Refine::OFF
        },
    };
    Coordination::plan(floor.grid, &admissible, &goals, &robots, cfg)
}
