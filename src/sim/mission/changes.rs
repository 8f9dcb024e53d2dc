//! What changes during a mission: scenario events (collapse, clear, a victim found, a robot
//! failure), rounds of assignment, reachability, and the mission's end.
//!
//! The rules (see `docs/tasks.md`):
//! - **Collapse.** The cells of the event become blocked at once, except those within reach of
//!   a robot in the building (its radius plus the inflation distance plus one and a half cells
//!   and 0.5 m, so that no robot, nor the stop it stands at, ends up inside rubble or the
//!   inflated zone): those close together, in one batch, once no robot is within that reach of
//!   any of them. Every change re-solves the plans (warm-started, [`crate::scenario::Plans::resolve`]),
//!   rebuilds the Rapier walls and calls a round of assignment and a new joint plan.
//! - **Clear.** The cells become free at once (and leave any batch still waiting to close).
//! - **Victim.** The robots are told `report_delay` seconds later; its plan is solved then.
//! - **Robot failure.** The robot stops for good where it is: its disc becomes rubble (the
//!   cells it covers, under the collapse rule), the victims it carries are set down at the
//!   nearest cell where another robot's centre may stand, and they and the rest of its trip go
//!   back to the pool.
//! - **Reachability**, at every round: a robot that can reach no exit is *trapped*: it holds
//!   still where it is, its victims with it (unreachable meanwhile), and drives on to an exit
//!   at the first round after a change that opens a way (if a joint plan takes it); a victim
//!   whose cell is no longer admissible, from which no exit can be reached, or that no working
//!   robot can reach is *unreachable* (and waiting again if a later change opens a way).

use super::planned::RobotState;
use super::{Mission, Victim, VictimStatus};
use crate::scenario::{EventSpec, GoalSpec};
use crate::sim::controller::dist;
use crate::sim::recorder::Recorder;
use crate::sim::{EventKind, Phase, YieldStatus};
use crate::tasks::FreeRobot;

impl Mission<'_> {
    /// Applies the scenario events that are due, closes the collapse cells the robots have left,
    /// and tells the robots of the victims whose report delay is over.
    pub(super) fn apply_events(&mut self, rec: &mut dyn Recorder) {
        let mut changed: Vec<usize> = Vec::new();
        let mut set_down: Vec<(usize, [f64; 2])> = Vec::new();
        while self
            .pending
            .front()
            .is_some_and(|e| e.time <= self.time + 1e-9)
        {
            let Some(e) = self.pending.pop_front() else {
                break;
            };
            let line = match e.kind {
                EventSpec::Collapse { cells } => {
                    let (now, later) = self.collapse(&cells, &mut changed);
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
                    for batch in &mut self.deferred {
                        batch.retain(|c| !cells.contains(c));
                    }
                    self.deferred.retain(|b| !b.is_empty());
                    changed.extend(self.scn.to_mut().set_cells(&cells, false));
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
                    self.unreported.push((e.time + report_delay, victim));
                    line
                }
                EventSpec::RobotFailure { robot } => {
                    let name = self.robots[robot].name.clone();
                    set_down.extend(self.fail_robot(rec, robot, &mut changed));
                    format!("robot {name} failed")
                }
            };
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
        // Victims whose report delay is over (this runs every tick: nothing moves when none is).
        if self.unreported.iter().any(|(t, _)| *t <= self.time + 1e-9) {
            let (due, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.unreported)
                .into_iter()
                .partition(|(t, _)| *t <= self.time + 1e-9);
            self.unreported = later;
            for (_, g) in due {
                self.add_victim(rec, g);
            }
        }
        if !self.robots.iter().any(|r| r.phase.active()) {
            // Nobody inside is stuck: the team waits outside for what comes.
            self.last_progress = self.time;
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
        let g = &self.scn.grid;
        let c = g.cell_center(g.cell_of(cell));
        self.robots.iter().enumerate().any(|(k, r)| {
            (r.phase.active() || r.phase == Phase::Trapped)
                && dist(c, r.pos) < self.collapse_reach(k)
        })
    }

    /// Blocks the cells no robot is near, defers the others; returns both counts.
    fn collapse(&mut self, cells: &[usize], changed: &mut Vec<usize>) -> (usize, usize) {
        let (later, now): (Vec<usize>, Vec<usize>) =
            cells.iter().copied().partition(|&c| self.near_robot(c));
        if !now.is_empty() {
            changed.extend(self.scn.to_mut().set_cells(&now, true));
        }
        let counts = (now.len(), later.len());
        if !later.is_empty() {
            self.deferred.push(later);
        }
        counts
    }

    /// Closes every waiting batch of collapse cells that no robot is near any more.
    fn close_deferred(&mut self, rec: &mut dyn Recorder, changed: &mut Vec<usize>) {
        let mut k = 0;
        while k < self.deferred.len() {
            if self.deferred[k].iter().any(|&c| self.near_robot(c)) {
                k += 1;
                continue;
            }
            let batch = self.deferred.remove(k);
            changed.extend(self.scn.to_mut().set_cells(&batch, true));
            self.emit(rec, EventKind::CellsClosed { cells: batch.len() });
            self.event_log.push(format!(
                "{:.2} s: {} collapse cells closed after the robots left them",
                self.time,
                batch.len()
            ));
        }
    }

    /// After the planning mask changed at `changed`: the plans solved again, the Rapier walls
    /// and the navigator rebuilt, the recorder shown the new map, a round called.
    fn after_map_change(&mut self, rec: &mut dyn Recorder, changed: &[usize]) {
        match self.plans.to_mut().resolve(&self.scn, changed) {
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
        let prep = super::Prepared::map_only(&self.scn);
        self.world.set_walls(prep.walls.clone());
        self.prep = std::sync::Arc::new(prep);
        self.plan_victims_found_in_rubble();
        rec.map_changed(&self.scn, &self.world.walls, self.time, self.step);
        self.round_due = true;
    }

    /// Robot `k` stops for good (a `robot_failure` event; a robot cut off from every exit is
    /// trapped instead, see [`Mission::trap_robot`]). Its disc, in the building, becomes
    /// rubble; returns the victims it carried with where to set them down (after the map
    /// change).
    fn fail_robot(
        &mut self,
        rec: &mut dyn Recorder,
        k: usize,
        changed: &mut Vec<usize>,
    ) -> Vec<(usize, [f64; 2])> {
        let r = &mut self.robots[k];
        if r.phase == Phase::Failed {
            return Vec::new();
        }
        let inside = r.phase.active() || r.phase == Phase::Trapped;
        r.phase = Phase::Failed;
        r.status = YieldStatus::Driving;
        r.trip.clear();
        r.report.failed_at_s = Some(self.time);
        let carried = std::mem::take(&mut r.carrying);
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
        let g = &self.scn.grid;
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

    /// Robot `k`, cut off from every exit, holds still where it is with the victims it carries
    /// (unreachable while it is trapped), until [`Mission::revive_trapped`] finds a way out.
    fn trap_robot(&mut self, rec: &mut dyn Recorder, k: usize) {
        let r = &mut self.robots[k];
        r.phase = Phase::Trapped;
        r.status = YieldStatus::Driving;
        r.trip.clear();
        r.vel = [0.0, 0.0];
        r.report.failed_at_s = Some(self.time);
        let (body, carried) = (r.body, r.carrying.clone());
        if let Some(b) = self.world.physics.bodies.get_mut(body) {
            b.set_linvel(rapier2d::prelude::Vector::ZERO, true);
        }
        self.emit(
            rec,
            EventKind::RobotFailed {
                robot: k,
                why: "trapped".to_string(),
            },
        );
        for v in carried {
            self.victims[v].status = VictimStatus::Unreachable;
            self.emit(rec, EventKind::VictimUnreachable { victim: v });
        }
        self.round_due = true;
    }

    /// The trapped robots that can reach a usable exit again, made to drive to it (for the
    /// round being planned; [`Mission::confirm_revived`] or [`Mission::undo_revived`] follows).
    pub(super) fn revive_trapped(&mut self) -> Vec<usize> {
        let mut revived = Vec::new();
        for k in 0..self.robots.len() {
            if self.robots[k].phase != Phase::Trapped {
                continue;
            }
            let cell = self.prep.nav.cell_at(self.robots[k].pos);
            if let Some(e) = self.best_exit_from(cell) {
                let r = &mut self.robots[k];
                r.phase = Phase::ToExit;
                r.exit = e;
                r.best_remaining = f64::INFINITY;
                revived.push(k);
            }
        }
        revived
    }

    /// The robots `revived` drive on with a joint plan: their victims are theirs again.
    pub(super) fn confirm_revived(&mut self, rec: &mut dyn Recorder, revived: &[usize]) {
        for &k in revived {
            self.robots[k].report.failed_at_s = None;
            self.robots[k].trapped_at = None;
            for v in self.robots[k].carrying.clone() {
                self.victims[v].status = VictimStatus::Carried(k);
            }
            self.last_progress = self.time;
            self.emit(rec, EventKind::RobotFreed { robot: k });
            let name = self.scn.robots[k].name.clone();
            self.event_log.push(format!(
                "{:.2} s: {name} can reach an exit again",
                self.time
            ));
        }
    }

    /// No joint plan took the robots `revived`: they stay trapped (and still).
    pub(super) fn undo_revived(&mut self, revived: &[usize]) {
        for &k in revived {
            self.robots[k].phase = Phase::Trapped;
        }
    }

    /// A victim a failed robot carried, set down at the admissible cell centre nearest to
    /// `at`, its plan solved there; unreachable when the map has no such cell.
    fn set_down(&mut self, v: usize, at: [f64; 2]) {
        let admissible = self.scn.admissible_mask();
        let Some((p, _)) = crate::scenario::nearest_admissible(&self.scn.grid, &admissible, at)
        else {
            self.victims[v].status = VictimStatus::Unreachable;
            return;
        };
        self.victims[v].pos = p;
        self.victims[v].status = VictimStatus::Waiting;
        let name = self.scn.victims[v].name.clone();
        match crate::scenario::plan_goal(&self.scn, &self.scn.planner, &name, p, |_, _| {}) {
            Ok(plan) => {
                self.scn.to_mut().victims[v].position = p;
                self.plans.to_mut().victims[v] = plan;
            }
            Err(_) => self.victims[v].status = VictimStatus::Unreachable,
        }
    }

    /// The robots are told of victim `g`: its plan is solved (at its position, or the nearest
    /// admissible cell centre within the pick-up radius), and a round follows.
    /// The plan of a victim found at `g`: at its position, or at the nearest admissible point
    /// within the pick-up radius; `None` when there is none (it lies in rubble).
    fn plan_found_victim(&self, g: &GoalSpec) -> Option<crate::scenario::GoalPlan> {
        let admissible = self.scn.admissible_mask();
        let goal = match self.scn.admissible_cell(g.position) {
            Ok(_) => Some(g.position),
            Err(_) => crate::scenario::nearest_admissible(&self.scn.grid, &admissible, g.position)
                .filter(|(_, d)| *d <= self.scn.sim.pickup_radius)
                .map(|(p, _)| p),
        };
        goal.and_then(|p| {
            crate::scenario::plan_goal(&self.scn, &self.scn.planner, &g.name, p, |_, _| {}).ok()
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
            let Some(plan) = self.plan_found_victim(&self.scn.victims[v]) else {
                continue;
            };
            self.plans.to_mut().victims[v] = plan;
            self.victims[v].planned = true;
            if self.victims[v].status == VictimStatus::Unreachable {
                self.victims[v].status = VictimStatus::Waiting;
            }
            let name = self.scn.victims[v].name.clone();
            self.event_log.push(format!(
                "{:.2} s: victim {name} can be reached now",
                self.time
            ));
        }
    }

    fn add_victim(&mut self, rec: &mut dyn Recorder, g: GoalSpec) {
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
            let mut p = self.plans.exits[0].clone();
            p.name = g.name.clone();
            p.position = g.position;
            p.distances.iter_mut().for_each(|d| *d = f32::INFINITY);
            p
        });
        let v = self.victims.len();
        self.plans.to_mut().victims.push(plan);
        self.victims.push(Victim {
            pos: g.position,
            status,
            found_at: self.time,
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
        self.scn.to_mut().victims.push(g);
        self.round_due = true;
    }

    /// Whether exit `e` still stands on an admissible cell.
    fn exit_usable(&self, e: usize) -> bool {
        self.prep.nav.admissible(self.plans.exits[e].mdp.goal())
    }

    /// The usable exit of lowest expected cost from flat cell `cell`.
    pub(super) fn best_exit_from(&self, cell: usize) -> Option<usize> {
        let usable: Vec<bool> = (0..self.plans.exits.len())
            .map(|e| self.exit_usable(e))
            .collect();
        crate::tasks::best_exit(&self.plans.exits, &usable, cell).map(|e| e.0)
    }

    /// Trapped robots stop; victims become unreachable, or waiting again. A robot in the
    /// building is judged from where it stands for planning (`states`: its stop, an admissible
    /// cell, where noise may have pushed its centre into the inflated zone).
    pub(super) fn check_reachability(&mut self, rec: &mut dyn Recorder, states: &[RobotState]) {
        let cell_of = |k: usize, me: &Self| {
            me.prep
                .nav
                .cell_at(states[k].position.unwrap_or(me.robots[k].pos))
        };
        for k in 0..self.robots.len() {
            if self.robots[k].phase.active() && self.best_exit_from(cell_of(k, self)).is_none() {
                self.trap_robot(rec, k);
                self.robots[k].trapped_at = states[k].position;
            }
        }
        // Every working robot can reach a usable exit (else it is trapped, above), leave there
        // and go in again by any usable exit: a victim is reachable while it stands on an
        // admissible cell connected to a usable exit and some robot still works.
        let working = self
            .robots
            .iter()
            .any(|r| r.phase.active() || r.phase == Phase::Exited);
        for v in 0..self.victims.len() {
            let st = self.victims[v].status;
            if !matches!(st, VictimStatus::Waiting | VictimStatus::Unreachable) {
                continue;
            }
            let plan = &self.plans.victims[v];
            let goal = plan.mdp.goal();
            if !working {
                // No robot left to judge by: the end names them as left for no robot.
                break;
            }
            // A victim found in rubble has a placeholder plan (an exit's) until a change lets
            // it be planned ([`Mission::plan_victims_found_in_rubble`]): it stays unreachable.
            let ok = self.victims[v].planned
                && self.prep.nav.admissible(goal)
                && plan.distance(goal).is_finite()
                && self.best_exit_from(goal).is_some();
            let new = if ok {
                VictimStatus::Waiting
            } else {
                VictimStatus::Unreachable
            };
            if new != st {
                self.victims[v].status = new;
                if new == VictimStatus::Unreachable {
                    self.emit(rec, EventKind::VictimUnreachable { victim: v });
                    let name = self.scn.victims[v].name.clone();
                    self.event_log.push(format!(
                        "{:.2} s: victim {name} cannot be reached",
                        self.time
                    ));
                }
            }
        }
        // Trips keep only waiting victims.
        let waiting: Vec<bool> = self
            .victims
            .iter()
            .map(|v| v.status == VictimStatus::Waiting)
            .collect();
        for r in &mut self.robots {
            r.trip.retain(|&v| waiting[v]);
        }
    }

    /// Drops from each robot's trip in `states` the victims that are no longer waiting or that
    /// it can no longer reach from where it stands for planning (in trip order, each from the
    /// last victim kept), and gives it the best usable exit it can reach when its own is gone or
    /// cut off. A change since the trip was given (a collapse, a failed robot's rubble) can cut
    /// a robot off from a victim that another robot, or this one after leaving and going in by
    /// another exit, still reaches: the victims dropped go back to the pool of the round that
    /// follows. Without this, a robot carrying victims (it takes no part in rounds) kept a trip
    /// no joint plan could serve, every replan failed and backed off, and the mission stalled
    /// until the watchdog called a deadlock (found on generated corridor floors with events).
    pub(super) fn prune_trips(&self, states: &mut [RobotState]) {
        for (k, st) in states.iter_mut().enumerate() {
            if !self.robots[k].phase.active() {
                continue;
            }
            let Some(p) = st.position else { continue };
            let mut cell = self.prep.nav.cell_at(p);
            let mut kept = Vec::with_capacity(st.trip.len());
            for &v in &st.trip {
                let plan = &self.plans.victims[v];
                if self.victims[v].status == VictimStatus::Waiting
                    && plan.cost_from(cell).is_finite()
                {
                    kept.push(v);
                    cell = plan.mdp.goal();
                }
            }
            st.trip = kept;
            let exit_ok =
                self.exit_usable(st.exit) && self.plans.exits[st.exit].cost_from(cell).is_finite();
            if !exit_ok {
                if let Some(e) = self.best_exit_from(cell) {
                    st.exit = e;
                }
            }
        }
    }

    /// A round of assignment into `states`: free robots (in the building and carrying nothing,
    /// or outside) get trips over the waiting victims; free robots in the building with none
    /// leave by their best exit. A robot outside may go in through any usable exit whose
    /// standing point is clear of every robot's stop and of the others going in (the way
    /// between exits outside costs its straight-line length). Returns the robots that go back
    /// in, with the exit each goes in by.
    pub(super) fn round(&mut self, states: &mut [RobotState], margin: f64) -> Vec<(usize, usize)> {
        let n = self.robots.len();
        let mut free: Vec<FreeRobot> = Vec::new();
        // Under manual assignment a robot keeps the victim it was given.
        let manual = self.scn.tasks.assignment == crate::scenario::AssignmentRule::Manual;
        for k in 0..n {
            let r = &self.robots[k];
            if r.phase.active() && r.carrying.is_empty() && (!manual || r.trip.is_empty()) {
                let at = states[k].position.unwrap_or(r.pos);
                free.push(FreeRobot::at(k, self.prep.nav.cell_at(at), r.capacity));
            }
        }
        let ne = self.plans.exits.len();
        let stops: Vec<Option<[f64; 2]>> = states.iter().map(|s| s.position).collect();
        let clear_at = |k: usize, p: [f64; 2], others: &[(usize, [f64; 2])]| {
            let need = |j: usize| self.robots[k].radius + self.robots[j].radius + margin;
            (0..n).all(|j| j == k || stops[j].is_none_or(|q| dist(q, p) >= need(j)))
                && others.iter().all(|&(j, q)| dist(q, p) >= need(j))
        };
        for k in 0..n {
            let r = &self.robots[k];
            if r.phase != Phase::Exited {
                continue;
            }
            let from = self.scn.exits[r.exit].position;
            let entries: Vec<(usize, f64)> = (0..ne)
                .filter(|&e| self.exit_usable(e) && clear_at(k, self.scn.exits[e].position, &[]))
                .map(|e| {
                    (
                        self.plans.exits[e].mdp.goal(),
                        dist(from, self.scn.exits[e].position),
                    )
                })
                .collect();
            if !entries.is_empty() {
                free.push(FreeRobot {
                    robot: k,
                    cell: self.plans.exits[r.exit].mdp.goal(),
                    capacity: r.capacity,
                    entries,
                });
            }
        }
        let pool: Vec<usize> = (0..self.victims.len())
            .filter(|&v| self.victims[v].status == VictimStatus::Waiting)
            .filter(|&v| {
                // Victims on the trip of a robot that takes no part stay on it.
                !(0..n).any(|k| states[k].trip.contains(&v) && !free.iter().any(|f| f.robot == k))
            })
            .collect();
        let usable: Vec<bool> = (0..ne).map(|e| self.exit_usable(e)).collect();
        let victim_cells: Vec<usize> = self.plans.victims.iter().map(|p| p.mdp.goal()).collect();
        let priority: Vec<i64> = self.scn.victims.iter().map(|v| v.priority).collect();
        let plan = crate::tasks::plan_round(
            &self.plans.victims,
            &self.plans.exits,
            &usable,
            &victim_cells,
            &priority,
            &free,
            &pool,
            crate::tasks::rule(&self.scn.tasks),
        );
        let exit_of_cell = |c: usize| (0..ne).find(|&e| self.plans.exits[e].mdp.goal() == c);
        let mut reenter: Vec<(usize, usize)> = Vec::new();
        let mut going_in: Vec<(usize, [f64; 2])> = Vec::new();
        for ((f, trip), entry) in free.iter().zip(plan.trips).zip(plan.entries) {
            let k = f.robot;
            match trip {
                Some(t) if self.robots[k].phase == Phase::Exited => {
                    // Its best entry, or the next best clear of the robots going in before it.
                    let mut order: Vec<usize> = (0..f.entries.len()).collect();
                    let first = &self.plans.victims[t.victims[0]];
                    order.sort_by(|&a, &b| {
                        let c = |i: usize| f.entries[i].1 + first.cost_from(f.entries[i].0);
                        (Some(b) == entry)
                            .cmp(&(Some(a) == entry))
                            .then(c(a).total_cmp(&c(b)))
                    });
                    let pick = order.into_iter().find_map(|i| {
                        // Only an entry from which its first victim can be reached.
                        if !first.cost_from(f.entries[i].0).is_finite() {
                            return None;
                        }
                        let e = exit_of_cell(f.entries[i].0)?;
                        let p = self.scn.exits[e].position;
                        clear_at(k, p, &going_in).then_some((e, p))
                    });
                    if let Some((e, p)) = pick {
                        states[k].position = Some(p);
                        states[k].trip = t.victims;
                        states[k].exit = t.exit;
                        going_in.push((k, p));
                        reenter.push((k, e));
                    }
                }
                Some(t) => {
                    states[k].trip = t.victims;
                    states[k].exit = t.exit;
                }
                None if self.robots[k].phase.active() => {
                    states[k].trip.clear();
                    if let Some(e) = self.best_exit_from(f.cell) {
                        states[k].exit = e;
                    }
                }
                None => {}
            }
        }
        // A robot that keeps its trip (it carries, or manual assignment) leaves by another
        // exit when a change cut its own off.
        for k in 0..n {
            if !self.robots[k].phase.active() || free.iter().any(|f| f.robot == k) {
                continue;
            }
            let end = match states[k].trip.last() {
                Some(&v) => self.plans.victims[v].mdp.goal(),
                None => self
                    .prep
                    .nav
                    .cell_at(states[k].position.unwrap_or(self.robots[k].pos)),
            };
            let e = states[k].exit;
            if !(self.exit_usable(e) && self.plans.exits[e].cost_from(end).is_finite()) {
                if let Some(best) = self.best_exit_from(end) {
                    states[k].exit = best;
                }
            }
        }
        reenter
    }

    /// Takes the trips of a round (or of a plan made again) into the robots; robots outside
    /// with a trip go back in, each by its exit in `reenter`.
    pub(super) fn commit_trips(
        &mut self,
        rec: &mut dyn Recorder,
        states: &[RobotState],
        reenter: &[(usize, usize)],
    ) {
        for (k, st) in states.iter().enumerate() {
            if self.robots[k].phase == Phase::Failed {
                continue;
            }
            if let Some(&(_, from)) = reenter.iter().find(|x| x.0 == k) {
                let Some(p) = st.position else { continue };
                let radius = self.robots[k].radius;
                let (body, collider) = self.world.add_robot(p, radius);
                let r = &mut self.robots[k];
                r.body = body;
                r.collider = collider;
                r.pos = p;
                r.vel = [0.0, 0.0];
                r.last_cell = usize::MAX;
                r.phase = Phase::ToVictim;
                self.emit(
                    rec,
                    EventKind::Reentered {
                        robot: k,
                        exit: from,
                    },
                );
            }
            if !self.robots[k].phase.active() {
                continue;
            }
            let r = &mut self.robots[k];
            let changed = r.trip != st.trip || r.exit != st.exit;
            r.trip = st.trip.clone();
            r.exit = st.exit;
            r.phase = if r.trip.is_empty() {
                Phase::ToExit
            } else {
                Phase::ToVictim
            };
            if changed {
                r.best_remaining = f64::INFINITY;
                if !st.trip.is_empty() {
                    self.emit(
                        rec,
                        EventKind::Assigned {
                            robot: k,
                            victims: st.trip.clone(),
                            exit: st.exit,
                        },
                    );
                }
            }
        }
    }

    /// The end of the mission, if it has come: success once every victim is out and every
    /// working robot outside, with no victim still to be found; failure when victims are left
    /// that no robot can reach (and no `clear` event is still to come), or no working robot is
    /// left, or the plans could not be solved again.
    pub(super) fn outcome(&self) -> Option<Result<(), String>> {
        if let Some(why) = &self.abort {
            return Some(Err(why.clone()));
        }
        if self.robots.iter().any(|r| r.phase.active()) {
            return None;
        }
        let clear_to_come = self
            .pending
            .iter()
            .any(|e| matches!(e.kind, EventSpec::Clear { .. }));
        if clear_to_come && self.robots.iter().any(|r| r.phase == Phase::Trapped) {
            // A clear may free the trapped robots.
            return None;
        }
        let more_victims = !self.unreported.is_empty()
            || self
                .pending
                .iter()
                .any(|e| matches!(e.kind, EventSpec::Victim { .. }));
        let name = |v: usize| self.scn.victims[v].name.clone();
        let left: Vec<usize> = (0..self.victims.len())
            .filter(|&v| matches!(self.victims[v].status, VictimStatus::Waiting))
            .collect();
        let unreachable: Vec<usize> = (0..self.victims.len())
            .filter(|&v| self.victims[v].status == VictimStatus::Unreachable)
            .collect();
        let working = self.robots.iter().any(|r| r.phase == Phase::Exited);
        if !working && (!left.is_empty() || !unreachable.is_empty() || more_victims) {
            let names: Vec<String> = left.into_iter().chain(unreachable).map(name).collect();
            return Some(Err(format!(
                "no working robot left for {}",
                if names.is_empty() {
                    "the victims still to be found".to_string()
                } else {
                    names.join(", ")
                }
            )));
        }
        if left.is_empty() && !more_victims {
            if unreachable.is_empty() {
                return Some(Ok(()));
            }
            if clear_to_come && working {
                return None;
            }
            let names: Vec<String> = unreachable.into_iter().map(name).collect();
            return Some(Err(format!(
                "unreachable: {} (no working robot can reach them, or no exit from them); every other victim is out",
                names.join(", ")
            )));
        }
        // Victims wait (or are still to be found) and robots outside work: a round sends them.
        None
    }

    /// Each victim's outcome, for the report.
    pub(super) fn victim_reports(&self) -> Vec<crate::sim::VictimReport> {
        self.victims
            .iter()
            .enumerate()
            .map(|(v, x)| {
                let (rescued, by, at, status) = match x.status {
                    VictimStatus::Rescued(r, t) => {
                        (true, Some(self.robots[r].name.clone()), Some(t), "rescued")
                    }
                    VictimStatus::Unreachable => (false, None, None, "unreachable"),
                    _ => (false, None, None, "not_rescued"),
                };
                crate::sim::VictimReport {
                    name: self.scn.victims[v].name.clone(),
                    rescued,
                    rescued_by: by,
                    rescue_time_s: at,
                    status: status.to_string(),
                    found_at_s: x.found_at,
                }
            })
            .collect()
    }
}
