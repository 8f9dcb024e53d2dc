//! Phase 1 of a tick, the building: scenario events that are due (collapse, clear, a victim
//! found, a robot failure), collapse cells that waited for robots to leave, and victims whose
//! report delay is over.
//!
//! The rules (see `docs/tasks.md`):
//! - **Collapse.** The cells of the event become blocked at once, except those within reach of
//!   a robot in the building (its radius plus the inflation distance plus one and a half cells
//!   and 0.5 m, so that no robot, nor the stop it stands at, ends up inside rubble or the
//!   inflated zone): those close together, in one batch, once no robot is within that reach of
//!   any of them. Every change re-solves the plans (warm-started, [`crate::plans::Plans::resolve`]),
//!   rebuilds the Rapier walls and calls a round of assignment and a new joint plan.
//! - **Clear.** The cells become free at once (and leave any batch still waiting to close).
//! - **Victim.** The robots are told `report_delay` seconds later; its plan is solved then.
//! - **Robot failure.** The robot stops for good where it is: its disc becomes rubble (the
//!   cells it covers, under the collapse rule), the victims it carries are set down at the
//!   nearest cell where another robot's centre may stand, and they and the rest of its trip go
//!   back to the pool.

use super::state::{MissionState, Victim, VictimStatus};
use crate::plans::GoalPlan;
use crate::scenario::{EventSpec, GoalSpec};
use crate::sim::controller::dist;
use crate::sim::recorder::Recorder;
use crate::sim::EventKind;

/// Applies the events that are due (phase 1 of a tick).
pub(crate) fn apply(st: &mut MissionState<'_>, rec: &mut dyn Recorder) {
    st.apply_events(rec);
}

impl MissionState<'_> {
    /// Applies the scenario events that are due, closes the collapse cells the robots have left,
    /// and tells the robots of the victims whose report delay is over.
    fn apply_events(&mut self, rec: &mut dyn Recorder) {
        let mut changed: Vec<usize> = Vec::new();
        let mut set_down: Vec<(usize, [f64; 2])> = Vec::new();
        while self
            .agenda
            .pending
            .front()
            .is_some_and(|e| e.time <= self.clock.time + 1e-9)
        {
            let Some(e) = self.agenda.pending.pop_front() else {
                break;
            };
            let line = self.apply_event(rec, e.time, e.kind, &mut changed, &mut set_down);
            self.event_log.push(format!("{:.2} s: {line}", e.time));
        }
        self.close_deferred(rec, &mut changed);
        if !changed.is_empty() {
            changed.sort_unstable();
            changed.dedup();
            self.after_map_change(rec, &changed);
        }
        for (v, at) in set_down {
            self.set_down(v, at);
        }
        self.report_victims(rec);
        if !self.robots.iter().any(|r| r.active()) {
            // Nobody inside is stuck: the team waits outside for what comes.
            self.last_progress = self.clock.time;
        }
    }

    /// One scenario event of time `time`: cells changed go into `changed`, victims a failed
    /// robot carried into `set_down`; returns the line of the report's event log.
    fn apply_event(
        &mut self,
        rec: &mut dyn Recorder,
        time: f64,
        kind: EventSpec,
        changed: &mut Vec<usize>,
        set_down: &mut Vec<(usize, [f64; 2])>,
    ) -> String {
        match kind {
            EventSpec::Collapse { cells } => {
                let (now, later) = self.collapse(&cells, changed);
                self.emit(
                    rec,
                    EventKind::Collapse {
                        cells: now,
                        deferred: later,
                    },
                );
                format!(
                    "collapse of {} cells ({later} after robots left)",
                    cells.len()
                )
            }
            EventSpec::Clear { cells } => {
                for batch in &mut self.agenda.deferred {
                    batch.retain(|c| !cells.contains(c));
                }
                self.agenda.deferred.retain(|b| !b.is_empty());
                changed.extend(self.change_cells(&cells, false));
                self.emit(rec, EventKind::Clear { cells: cells.len() });
                format!("clear of {} cells", cells.len())
            }
            EventSpec::Victim {
                victim,
                report_delay,
            } => {
                let line = format!(
                    "victim {} found at [{:.1}, {:.1}], reported after {report_delay} s",
                    victim.name, victim.position[0], victim.position[1]
                );
                self.agenda.unreported.push((time + report_delay, victim));
                line
            }
            EventSpec::RobotFailure { robot } => {
                let name = self.robots[robot].name.clone();
                set_down.extend(self.fail_robot(rec, robot, changed));
                format!("robot {name} failed")
            }
        }
    }

    /// Blocks (or frees) cells of the building. Under `[knowledge]` the true building changes
    /// (Rapier's walls at once; the team learns of it only by sensing) and no planning cell
    /// does; else the building the team plans on, returning the cells whose mask changed.
    fn change_cells(&mut self, cells: &[usize], blocked: bool) -> Vec<usize> {
        let Some(truth) = &mut self.truth else {
            return self.building.set_cells(cells, blocked);
        };
        let g = truth.to_mut();
        let value = if blocked {
            crate::map::Cell::Occupied
        } else {
            crate::map::Cell::Free
        };
        for &i in cells {
            let c = g.cell_of(i);
            g.set(c, value);
        }
        let unknown_is_free = self.true_unknown_is_free();
        let g = self.true_grid();
        let walls = crate::sim::world::wall_rects(g, &g.blocked_mask(unknown_is_free));
        self.world.set_walls(walls);
        Vec::new()
    }

    /// The robots are told of the victims whose report delay is over (this runs every tick:
    /// nothing moves when none is).
    fn report_victims(&mut self, rec: &mut dyn Recorder) {
        let now = self.clock.time;
        if self.agenda.unreported.iter().any(|(t, _)| *t <= now + 1e-9) {
            let (due, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.agenda.unreported)
                .into_iter()
                .partition(|(t, _)| *t <= now + 1e-9);
            self.agenda.unreported = later;
            for (_, g) in due {
                self.add_victim(rec, g);
            }
        }
    }

    /// Distance from a robot's centre within which a collapsing cell waits for it to leave.
    fn collapse_reach(&self, k: usize) -> f64 {
        let inflate = self.scn.inflated.radius + self.scn.inflated.margin;
        self.robots[k].radius + inflate + 1.5 * self.scn.grid.resolution() + 0.5
    }

    /// Whether a cell is within the collapse reach of a robot in the building (driving, or
    /// trapped: a trapped robot keeps its disc where it stands).
    fn near_robot(&self, cell: usize) -> bool {
        let g = self.building.grid();
        let c = g.cell_center(g.cell_of(cell));
        self.robots
            .iter()
            .enumerate()
            .any(|(k, r)| r.inside() && dist(c, r.pos) < self.collapse_reach(k))
    }

    /// Blocks the cells no robot is near, defers the others; returns both counts.
    fn collapse(&mut self, cells: &[usize], changed: &mut Vec<usize>) -> (usize, usize) {
        let (later, now): (Vec<usize>, Vec<usize>) =
            cells.iter().copied().partition(|&c| self.near_robot(c));
        if !now.is_empty() {
            changed.extend(self.change_cells(&now, true));
        }
        let counts = (now.len(), later.len());
        if !later.is_empty() {
            self.agenda.deferred.push(later);
        }
        counts
    }

    /// Closes every waiting batch of collapse cells that no robot is near any more.
    fn close_deferred(&mut self, rec: &mut dyn Recorder, changed: &mut Vec<usize>) {
        let mut k = 0;
        while k < self.agenda.deferred.len() {
            if self.agenda.deferred[k].iter().any(|&c| self.near_robot(c)) {
                k += 1;
                continue;
            }
            let batch = self.agenda.deferred.remove(k);
            changed.extend(self.change_cells(&batch, true));
            self.emit(rec, EventKind::CellsClosed { cells: batch.len() });
            self.event_log.push(format!(
                "{:.2} s: {} collapse cells closed after the robots left them",
                self.clock.time,
                batch.len()
            ));
        }
    }

    /// After the planning mask changed at `changed`: the plans solved again, the Rapier walls
    /// and the navigator rebuilt, the recorder shown the new map, a round called.
    pub(crate) fn after_map_change(&mut self, rec: &mut dyn Recorder, changed: &[usize]) {
        match self
            .plans
            .resolve_on(&self.building.floor(), &self.scn.planner, changed)
        {
            Ok(stats) => {
                let goals = self.plans.victims.len() + self.plans.exits.len();
                self.emit(
                    rec,
                    EventKind::Resolved {
                        goals,
                        millis: stats.seconds * 1e3,
                    },
                );
            }
            Err(e) => self.abort = Some(format!("the plans could not be solved again: {e}")),
        }
        let mut prep = super::prepared::Prepared::map_only(&self.building.floor());
        if self.truth.is_some() {
            // The team's belief changed; the true walls stay as they are.
            prep.true_walls = self.prep.true_walls.clone();
        } else {
            self.world.set_walls(prep.walls.clone());
        }
        self.prep = std::sync::Arc::new(prep);
        self.plan_victims_found_in_rubble();
        rec.map_changed(&crate::sim::recorder::MapChange {
            scenario: self.scn,
            floor: self.building.floor(),
            walls: &self.world.walls,
            time: self.clock.time,
            step: self.clock.step,
        });
        self.round_due = true;
    }

    /// Robot `k` stops for good (a `robot_failure` event; a robot cut off from every exit is
    /// trapped instead, see `tasks::trap_robot`). Its disc, in the building, becomes
    /// rubble; returns the victims it carried with where to set them down (after the map
    /// change).
    fn fail_robot(
        &mut self,
        rec: &mut dyn Recorder,
        k: usize,
        changed: &mut Vec<usize>,
    ) -> Vec<(usize, [f64; 2])> {
        let time = self.clock.time;
        let r = &mut self.robots[k];
        if r.state == super::robot::RobotState::Failed {
            return Vec::new();
        }
        let inside = r.inside();
        let carried = r.fail(time);
        let (pos, radius, body) = (r.pos, r.radius, r.body);
        self.emit(
            rec,
            EventKind::RobotFailed {
                robot: k,
                why: "failure".to_string(),
            },
        );
        self.round_due = true;
        if !inside {
            return Vec::new();
        }
        self.world.physics.remove_body_with_colliders(body, true);
        // Every cell the disc overlaps (within its bounding box).
        let scn = self.scn;
        let g = &scn.grid;
        let res = g.resolution();
        let [ox, oy] = g.origin();
        let span = |lo: f64, o: f64, n: usize| {
            let a = ((lo - radius - o) / res).floor().max(0.0) as usize;
            let b = (((lo + radius - o) / res).ceil().max(0.0) as usize).min(n);
            a..b
        };
        let half = 0.5 * res;
        let mut cells = Vec::new();
        for row in span(pos[1], oy, g.height()) {
            for col in span(pos[0], ox, g.width()) {
                let i = row * g.width() + col;
                let c = g.cell_center(g.cell_of(i));
                let dx = ((c[0] - pos[0]).abs() - half).max(0.0);
                let dy = ((c[1] - pos[1]).abs() - half).max(0.0);
                if dx * dx + dy * dy < radius * radius {
                    cells.push(i);
                }
            }
        }
        self.collapse(&cells, changed);
        carried.into_iter().map(|v| (v, pos)).collect()
    }

    /// A victim a failed robot carried, set down at the admissible cell centre nearest to
    /// `at`, its plan solved there; unreachable when the map has no such cell.
    fn set_down(&mut self, v: usize, at: [f64; 2]) {
        let floor = self.building.floor();
        let admissible = floor.admissible_mask();
        let Some((p, _)) = crate::scenario::nearest_admissible(floor.grid, &admissible, at) else {
            self.victims[v].status = VictimStatus::Unreachable;
            return;
        };
        self.victims[v].pos = p;
        self.victims[v].status = VictimStatus::Waiting;
        let name = self.victim_name(v).to_string();
        match crate::plans::plan_goal_on(&floor, &self.scn.planner, &name, p, |_, _| {}) {
            Ok(plan) => {
                self.victims[v].spec.position = p;
                self.plans.victims[v] = std::sync::Arc::new(plan);
            }
            Err(_) => self.victims[v].status = VictimStatus::Unreachable,
        }
    }

    /// The plan of a victim found at `g`: at its position, or at the nearest admissible point
    /// within the pick-up radius; `None` when there is none (it lies in rubble).
    fn plan_found_victim(&self, g: &GoalSpec) -> Option<GoalPlan> {
        let floor = self.building.floor();
        let admissible = floor.admissible_mask();
        let goal = match floor.admissible_cell(g.position) {
            Ok(_) => Some(g.position),
            Err(_) => crate::scenario::nearest_admissible(floor.grid, &admissible, g.position)
                .filter(|(_, d)| *d <= self.scn.sim.pickup_radius)
                .map(|(p, _)| p),
        };
        goal.and_then(|p| {
            crate::plans::plan_goal_on(&floor, &self.scn.planner, &g.name, p, |_, _| {}).ok()
        })
    }

    /// After a change of map: the victims found in rubble, planned now if the change freed a
    /// place to pick them up (they wait again; a round follows the change). Before this, such
    /// a victim kept its placeholder plan for good and a `clear` that freed it was ignored.
    fn plan_victims_found_in_rubble(&mut self) {
        for v in 0..self.victims.len() {
            if self.victims[v].planned {
                continue;
            }
            let Some(plan) = self.plan_found_victim(&self.victims[v].spec) else {
                continue;
            };
            self.plans.victims[v] = std::sync::Arc::new(plan);
            self.victims[v].planned = true;
            if self.victims[v].status == VictimStatus::Unreachable {
                self.victims[v].status = VictimStatus::Waiting;
            }
            let name = self.victim_name(v).to_string();
            self.event_log.push(format!(
                "{:.2} s: victim {name} can be reached now",
                self.clock.time
            ));
        }
    }

    /// The robots are told of victim `g`: its plan is solved (at its position, or the nearest
    /// admissible cell centre within the pick-up radius), and a round follows.
    pub(crate) fn add_victim(&mut self, rec: &mut dyn Recorder, g: GoalSpec) {
        let plan = self.plan_found_victim(&g);
        let planned = plan.is_some();
        let status = if plan.is_some() {
            VictimStatus::Waiting
        } else {
            VictimStatus::Unreachable
        };
        // Without a plan (no admissible cell near it) the victim keeps a copy of an exit's plan
        // with no reachable cell, which no round or route uses.
        let plan = plan.unwrap_or_else(|| {
            let mut p = (*self.plans.exits[0]).clone();
            p.name = g.name.clone();
            p.position = g.position;
            p.distances.iter_mut().for_each(|d| *d = f32::INFINITY);
            p
        });
        let v = self.victims.len();
        self.plans.victims.push(std::sync::Arc::new(plan));
        self.victims.push(Victim {
            spec: g.clone(),
            pos: g.position,
            status,
            found_at: self.clock.time,
            found_by: None,
            planned,
        });
        self.emit(
            rec,
            EventKind::VictimFound {
                victim: v,
                name: g.name.clone(),
                position: g.position,
            },
        );
        if status == VictimStatus::Unreachable {
            self.emit(rec, EventKind::VictimUnreachable { victim: v });
        }
        self.round_due = true;
    }
}
