//! What a mission needs that depends only on the scenario and its plans, not on the seed: the
//! wall rectangles, the navigator and, under planned coordination, the first joint plan or why
//! there is none. Built once for a batch.

use std::sync::Arc;

use super::joint::plan_coordination_without;
use crate::coord::{CoordError, Coordination};
use crate::plans::Plans;
use crate::scenario::{AssignmentRule, CoordinationMode, Floor, Scenario};
use crate::sim::controller::Navigator;
use crate::sim::world::{wall_rects, Rect};
use crate::tasks::Trip;

/// The parts of a mission that depend only on the scenario and its plans, not on the seed: the
/// wall rectangles, the navigator (its flood fill to admissible cells) and, under planned
/// coordination, the joint plan or why there is none. Build it once per batch.
pub struct Prepared {
    pub(crate) walls: Vec<Rect>,
    /// Under `[knowledge]`: the true building's walls (Rapier's colliders), where `walls` are
    /// those the team believes in.
    pub(crate) true_walls: Option<Vec<Rect>>,
    pub(crate) nav: Navigator,
    coordination: Option<Result<Arc<Coordination>, String>>,
    /// Each robot's first trip ([`crate::tasks::initial_trips`]).
    pub(crate) trips: Vec<Option<Trip>>,
    /// The first trips admitted no joint plan and every robot goes out first (see
    /// [`Prepared::new`]).
    pub(crate) everyone_out_first: bool,
}

impl std::fmt::Debug for Prepared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prepared")
            .field("walls", &self.walls.len())
            .field(
                "coordination",
                &self
                    .coordination
                    .as_ref()
                    .map(|c| c.as_ref().map(|p| p.plan.makespan)),
            )
            .finish()
    }
}

impl Prepared {
    /// Builds the walls and the navigator, and plans the robots together under planned
    /// coordination.
    ///
    /// When the first trips of a round rule (`optimal` or `greedy`) admit no joint plan, every
    /// robot goes out first, by its best exit, and the rounds after the exits send robots back
    /// in, as a round whose trips admit no plan does during the mission
    /// (`docs/tasks.md`). Manual trips are the user's: their failure is reported.
    pub fn new(scn: &Scenario, plans: &Plans) -> Self {
        Self::without(scn, plans, &[])
    }

    /// [`Prepared::new`] for a mission whose robots `external` are driven from outside: the
    /// joint plan leaves them out.
    pub fn without(scn: &Scenario, plans: &Plans, external: &[usize]) -> Self {
        let mut trips = crate::tasks::initial_trips(scn, plans);
        let mut everyone_out_first = false;
        let coordination = match scn.sim.coordination {
            CoordinationMode::Reactive => None,
            CoordinationMode::Planned => {
                let manual = scn.tasks.assignment == AssignmentRule::Manual;
                let planned =
                    plan_coordination_without(scn, plans, &trips, external).or_else(|e| {
                        if manual {
                            return Err(e);
                        }
                        let out = vec![None; trips.len()];
                        let c =
                            plan_coordination_without(scn, plans, &out, external).map_err(|_| e)?;
                        trips = out;
                        everyone_out_first = true;
                        Ok(c)
                    });
                Some(match planned {
                    Ok(c) => Ok(Arc::new(c)),
                    Err(e @ CoordError::Infeasible { .. }) => Err(e.to_string()),
                    Err(e) => Err(format!("coordination: {e}")),
                })
            }
        };
        let mut prep = Self::map_only(&scn.floor());
        prep.true_walls = scn
            .knowledge
            .as_ref()
            .map(|k| wall_rects(&k.truth, &k.truth.blocked_mask(k.truth_unknown_is_free)));
        prep.coordination = coordination;
        prep.trips = trips;
        prep.everyone_out_first = everyone_out_first;
        prep
    }

    /// The walls and the navigator of the scenario's map as it is now, without a plan (after
    /// a map change during a mission).
    pub(crate) fn map_only(floor: &Floor<'_>) -> Self {
        let blocked = floor.grid.blocked_mask(floor.unknown_is_free);
        Self {
            walls: wall_rects(floor.grid, &blocked),
            true_walls: None,
            nav: Navigator::new(floor.grid, floor.admissible_mask()),
            coordination: None,
            trips: Vec::new(),
            everyone_out_first: false,
        }
    }

    /// The walls of Rapier's world: the true building's.
    pub(crate) fn world_walls(&self) -> &[Rect] {
        self.true_walls.as_deref().unwrap_or(&self.walls)
    }

    /// Each robot's first trip.
    pub fn trips(&self) -> &[Option<Trip>] {
        &self.trips
    }

    /// Whether the first trips admitted no joint plan, so that every robot goes out first.
    pub fn everyone_out_first(&self) -> bool {
        self.everyone_out_first
    }

    /// The joint plan, if one was made.
    pub fn coordination(&self) -> Option<&Arc<Coordination>> {
        self.coordination.as_ref().and_then(|c| c.as_ref().ok())
    }

    /// Why no joint plan could be made, if so: a mission of this scenario ends at time 0
    /// with this failure (`check` says the same).
    pub fn coordination_error(&self) -> Option<&str> {
        self.coordination
            .as_ref()
            .and_then(|c| c.as_ref().err())
            .map(|s| s.as_str())
    }

    /// What a mission of this scenario does at time 0: the one answer [`super::Mission`]
    /// starts from and `rescue-sim check` reports.
    pub fn start(&self) -> Start<'_> {
        match &self.coordination {
            None => Start::Reactive,
            Some(Ok(c)) => Start::Planned {
                coordination: c,
                everyone_out_first: self.everyone_out_first,
            },
            Some(Err(why)) => Start::Fails(why),
        }
    }
}

/// What a mission does at time 0 ([`Prepared::start`]).
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// The paper's reactive rule: the robots set off on their first trips, no joint plan.
    Reactive,
    /// Planned coordination: the robots set off on this joint plan.
    Planned {
        /// The joint plan of the first trips, or of every robot going out.
        coordination: &'a Arc<Coordination>,
        /// The first trips admitted no joint plan, so every robot goes out first.
        everyone_out_first: bool,
    },
    /// No joint plan: the mission ends at time 0 with this failure (`infeasible: ...`).
    Fails(&'a str),
}
