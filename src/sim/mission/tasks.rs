//! What the robots go for: phase 2 of a tick (pick-ups and drops along each robot's trip) and
//! the rounds that give robots new trips ([`Targets`], [`TaskRounds`]), with the rules around
//! a round: reachability (trapped robots, unreachable victims), trips pruned to what a robot
//! can still reach, and the trips taken into the robots.
//!
//! How the team moves to its targets is coordination's business (`planned.rs`); this module
//! only says where each robot is to go. Exploration plugs in as another [`Targets`].
//!
//! **Reachability**, at every round: a robot that can reach no exit is *trapped*: it holds
//! still where it is, its victims with it (unreachable meanwhile), and drives on to an exit at
//! the first round after a change that opens a way (if a joint plan takes it); a victim whose
//! cell is no longer admissible, from which no exit can be reached, or that no working robot
//! can reach is *unreachable* (and waiting again if a later change opens a way).

use super::coordinator::Coordinator;
use super::joint::PlanState;
use super::robot::{Leg, RobotState};
use super::state::{MissionState, VictimStatus};
use crate::scenario::AssignmentRule;
use crate::sim::controller::dist;
use crate::sim::recorder::Recorder;
use crate::sim::EventKind;
use crate::tasks::FreeRobot;

/// Phase 2 of a tick: each robot picks up the next victim of its trip when within the pick-up
/// radius of it, or leaves through its exit when within the exit radius; carried victims move
/// with their robots.
pub(crate) fn advance_trips(
    st: &mut MissionState<'_>,
    coord: &mut dyn Coordinator,
    rec: &mut dyn Recorder,
) {
    for k in 0..st.robots.len() {
        match st.robots[k].state {
            RobotState::Driving {
                leg: Leg::ToVictim, ..
            } => pick_up(st, coord, rec, k),
            RobotState::Driving {
                leg: Leg::ToExit, ..
            } => drop_off(st, rec, k),
            _ => {}
        }
    }
    let (robots, victims) = (&st.robots, &mut st.victims);
    for r in robots.iter() {
        for &v in &r.carrying {
            victims[v].pos = r.pos;
        }
    }
}

/// Robot `k` picks up the next victim of its trip when within the pick-up radius of it; with
/// its trip done it heads for its exit.
fn pick_up(
    st: &mut MissionState<'_>,
    coord: &mut dyn Coordinator,
    rec: &mut dyn Recorder,
    k: usize,
) {
    let Some(&v) = st.robots[k].trip.first() else {
        st.robots[k].head_out();
        return;
    };
    // Within the pick-up radius of its plan's goal: the victim itself, or for a victim found
    // beside a wall the admissible point within the pick-up radius that stands for it.
    if dist(st.robots[k].pos, st.plans.victims[v].position) > st.scn.sim.pickup_radius {
        return;
    }
    let time = st.time();
    let (robots, victims) = (&mut st.robots, &st.victims);
    robots[k].pick_up(v, &victims[v].spec.name, time);
    st.victims[v].status = VictimStatus::Carried(k);
    st.last_progress = time;
    coord.picked_up(k);
    st.emit(
        rec,
        EventKind::PickedUp {
            robot: k,
            victim: v,
        },
    );
}

/// Robot `k` leaves the building when within the exit radius of its exit, with the victims it
/// carries: they are out. A round of assignment follows while victims wait.
fn drop_off(st: &mut MissionState<'_>, rec: &mut dyn Recorder, k: usize) {
    let e = st.robots[k].exit;
    // An exploring robot passing its exit stays in.
    if st.robots[k].explore_target.is_some()
        || dist(st.robots[k].pos, st.scn.exits[e].position) > st.scn.sim.exit_radius
    {
        return;
    }
    let time = st.time();
    let (robots, scn) = (&mut st.robots, &st.scn);
    let carried = robots[k].leave(&scn.exits[e].name, time);
    st.last_progress = time;
    st.world
        .physics
        .remove_body_with_colliders(st.robots[k].body, true);
    st.emit(rec, EventKind::Exited { robot: k, exit: e });
    for v in carried {
        st.victims[v].status = VictimStatus::Rescued(k, time);
        let name = st.victims[v].spec.name.clone();
        let r = &mut st.robots[k];
        r.report.rescued = true;
        r.report.victims.push(name);
        st.emit(
            rec,
            EventKind::Rescued {
                victim: v,
                robot: k,
            },
        );
    }
    // A round when a victim waits that no robot is on its way to.
    let waiting_alone = (0..st.victims.len()).any(|v| {
        st.victims[v].status == VictimStatus::Waiting
            && !st.robots.iter().any(|r| r.trip.contains(&v))
    });
    // Under [knowledge], while the search goes on, a round sends it back in to explore.
    if waiting_alone || st.explore.as_ref().is_some_and(|x| !x.over) {
        st.round_due = true;
    }
}

/// The source of the team's targets: given where every robot stands for planning, it sets the
/// trips of the robots free to take one. Task rounds today ([`TaskRounds`]); frontier
/// exploration is another.
pub(crate) trait Targets {
    /// A round into `states`; `in_play[k]` says whether robot `k` counts as in the building
    /// (driving, or trapped and being freed by this round). Returns the robots that go back in,
    /// with the exit each goes in by.
    fn round(
        &mut self,
        st: &mut MissionState<'_>,
        states: &mut [PlanState],
        in_play: &[bool],
        margin: f64,
    ) -> Vec<(usize, usize)>;

    /// The round's targets admitted no joint plan, even with every other explorer waiting
    /// where it stands: `tried` holds the sets of targets tried that admitted none, smallest
    /// first, each within the next (a hook for targets that can be given up:
    /// exploration blacklists them).
    fn failed(&mut self, _st: &mut MissionState<'_>, _tried: &[Vec<PlanState>]) {}

    /// Some of the round's targets in `states` were held back so that a joint plan came out:
    /// the round is to be tried again soon.
    fn deferred(&mut self, _st: &mut MissionState<'_>) {}

    /// The round's targets admitted a joint plan as they were given.
    fn planned(&mut self, _st: &mut MissionState<'_>) {}
}

/// Rounds of assignment over the victims waiting ([`crate::tasks::plan_round`], the rule of
/// `[tasks]`).
#[derive(Debug, Default)]
pub(crate) struct TaskRounds;

impl Targets for TaskRounds {
    /// Free robots (in the building and carrying nothing, or outside) get trips over the waiting
    /// victims; free robots in the building with none leave by their best exit. A robot outside
    /// may go in through any usable exit whose standing point is clear of every robot's stop and
    /// of the others going in (the way between exits outside costs its straight-line length).
    fn round(
        &mut self,
        st: &mut MissionState<'_>,
        states: &mut [PlanState],
        in_play: &[bool],
        margin: f64,
    ) -> Vec<(usize, usize)> {
        let st = &*st;
        let free = free_robots(st, states, in_play, margin);
        let pool: Vec<usize> = (0..st.victims.len())
            .filter(|&v| st.victims[v].status == VictimStatus::Waiting)
            .filter(|&v| {
                // Victims on the trip of a robot that takes no part stay on it.
                !(0..st.robots.len())
                    .any(|k| states[k].trip.contains(&v) && !free.iter().any(|f| f.robot == k))
            })
            .collect();
        let ne = st.plans.exits.len();
        let usable: Vec<bool> = (0..ne).map(|e| st.exit_usable(e)).collect();
        let victim_cells: Vec<usize> = st.plans.victims.iter().map(|p| p.mdp.goal()).collect();
        let priority: Vec<i64> = st.victims.iter().map(|v| v.spec.priority).collect();
        let plan = crate::tasks::plan_round(
            &st.plans.victims,
            &st.plans.exits,
            &usable,
            &victim_cells,
            &priority,
            &free,
            &pool,
            crate::tasks::rule(&st.scn.tasks),
        );
        let mut reenter: Vec<(usize, usize)> = Vec::new();
        let mut going_in: Vec<(usize, [f64; 2])> = Vec::new();
        for ((f, trip), entry) in free.iter().zip(plan.trips).zip(plan.entries) {
            let k = f.robot;
            match trip {
                Some(t) if st.robots[k].state == RobotState::Exited => {
                    if let Some((e, p)) = entry_for(st, states, f, &t, entry, &going_in, margin) {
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
                None if in_play[k] => {
                    states[k].trip.clear();
                    if let Some(e) = st.best_exit_from(f.cell) {
                        states[k].exit = e;
                    }
                }
                None => {}
            }
        }
        reroute_kept_trips(st, states, in_play, &free);
        reenter
    }
}

/// Whether a disc of robot `k` at `p` is clear of every robot's stop in `stops` and of the
/// robots `others` going in.
pub(crate) fn clear_at(
    st: &MissionState<'_>,
    stops: &[PlanState],
    margin: f64,
    k: usize,
    p: [f64; 2],
    others: &[(usize, [f64; 2])],
) -> bool {
    let need = |j: usize| st.robots[k].radius + st.robots[j].radius + margin;
    (0..stops.len()).all(|j| j == k || stops[j].position.is_none_or(|q| dist(q, p) >= need(j)))
        && others.iter().all(|&(j, q)| dist(q, p) >= need(j))
}

/// The robots free for a round: in play and carrying nothing (under manual assignment, with no
/// trip left), or outside with an exit to go in by.
fn free_robots(
    st: &MissionState<'_>,
    states: &[PlanState],
    in_play: &[bool],
    margin: f64,
) -> Vec<FreeRobot> {
    let n = st.robots.len();
    let mut free: Vec<FreeRobot> = Vec::new();
    // Under manual assignment a robot keeps the victim it was given.
    let manual = st.scn.tasks.assignment == AssignmentRule::Manual;
    for k in 0..n {
        let r = &st.robots[k];
        if in_play[k] && r.carrying.is_empty() && (!manual || r.trip.is_empty()) {
            let at = states[k].position.unwrap_or(r.pos);
            free.push(FreeRobot::at(k, st.nav().cell_at(at), r.capacity));
        }
    }
    let ne = st.plans.exits.len();
    for k in 0..n {
        let r = &st.robots[k];
        // A robot driven from outside is never sent back in by a round.
        if r.state != RobotState::Exited || r.external {
            continue;
        }
        let from = st.scn.exits[r.exit].position;
        let entries: Vec<(usize, f64)> = (0..ne)
            .filter(|&e| {
                st.exit_usable(e) && clear_at(st, states, margin, k, st.scn.exits[e].position, &[])
            })
            .map(|e| {
                (
                    st.plans.exits[e].mdp.goal(),
                    dist(from, st.scn.exits[e].position),
                )
            })
            .collect();
        if !entries.is_empty() {
            free.push(FreeRobot {
                robot: k,
                cell: st.plans.exits[r.exit].mdp.goal(),
                capacity: r.capacity,
                entries,
            });
        }
    }
    free
}

/// The exit a robot outside goes in by for trip `t`: its best entry, or the next best clear of
/// the robots going in before it, from which its first victim can be reached.
fn entry_for(
    st: &MissionState<'_>,
    states: &[PlanState],
    f: &FreeRobot,
    t: &crate::tasks::Trip,
    entry: Option<usize>,
    going_in: &[(usize, [f64; 2])],
    margin: f64,
) -> Option<(usize, [f64; 2])> {
    let ne = st.plans.exits.len();
    let exit_of_cell = |c: usize| (0..ne).find(|&e| st.plans.exits[e].mdp.goal() == c);
    let mut order: Vec<usize> = (0..f.entries.len()).collect();
    let first = &st.plans.victims[t.victims[0]];
    order.sort_by(|&a, &b| {
        let c = |i: usize| f.entries[i].1 + first.cost_from(f.entries[i].0);
        (Some(b) == entry)
            .cmp(&(Some(a) == entry))
            .then(c(a).total_cmp(&c(b)))
    });
    order.into_iter().find_map(|i| {
        // Only an entry from which its first victim can be reached.
        if !first.cost_from(f.entries[i].0).is_finite() {
            return None;
        }
        let e = exit_of_cell(f.entries[i].0)?;
        let p = st.scn.exits[e].position;
        clear_at(st, states, margin, f.robot, p, going_in).then_some((e, p))
    })
}

/// A robot that keeps its trip (it carries, or manual assignment) leaves by another exit when a
/// change cut its own off.
fn reroute_kept_trips(
    st: &MissionState<'_>,
    states: &mut [PlanState],
    in_play: &[bool],
    free: &[FreeRobot],
) {
    for k in 0..st.robots.len() {
        if !in_play[k] || free.iter().any(|f| f.robot == k) {
            continue;
        }
        let end = match states[k].trip.last() {
            Some(&v) => st.plans.victims[v].mdp.goal(),
            None => st
                .nav()
                .cell_at(states[k].position.unwrap_or(st.robots[k].pos)),
        };
        let e = states[k].exit;
        if !(st.exit_usable(e) && st.plans.exits[e].cost_from(end).is_finite()) {
            if let Some(best) = st.best_exit_from(end) {
                states[k].exit = best;
            }
        }
    }
}

/// The trapped robots that can reach a usable exit again from where they stand, with that exit:
/// a round may free them ([`free_robots_trapped`] once a joint plan takes them).
///
/// Where a robot stands is judged as [`check_reachability`] judged it when it trapped the
/// robot: from the stop it was planned from (an admissible cell), its centre only when it
/// stood at none. (Judged from its centre, a robot that stood 0.03 m off a stop of a lane
/// 0.2 m from a wall, in the inflated zone, was never freed once a clear opened its way out;
/// the plans of the others, which leave a trapped robot out, drove them into its disc:
/// rooms-s1082-n4, `tests/data/regressions`.)
pub(crate) fn freeable(st: &MissionState<'_>) -> Vec<(usize, usize)> {
    (0..st.robots.len())
        .filter(|&k| matches!(st.robots[k].state, RobotState::Trapped { .. }))
        .filter_map(|k| {
            let r = &st.robots[k];
            let cell = st.nav().cell_at(r.trapped_at().unwrap_or(r.pos));
            st.best_exit_from(cell).map(|e| (k, e))
        })
        .collect()
}

/// Robot `k`, cut off from every exit, holds still where it is with the victims it carries
/// (unreachable while it is trapped), until a round frees it ([`freeable`]).
fn trap_robot(st: &mut MissionState<'_>, rec: &mut dyn Recorder, k: usize, at: Option<[f64; 2]>) {
    let time = st.time();
    let r = &mut st.robots[k];
    r.trap(time, at);
    let (body, carried) = (r.body, r.carrying.clone());
    if let Some(b) = st.world.physics.bodies.get_mut(body) {
        b.set_linvel(rapier2d::prelude::Vector::ZERO, true);
    }
    st.emit(
        rec,
        EventKind::RobotFailed {
            robot: k,
            why: "trapped".to_string(),
        },
    );
    for v in carried {
        st.victims[v].status = VictimStatus::Unreachable;
        st.emit(rec, EventKind::VictimUnreachable { victim: v });
    }
    st.round_due = true;
}

/// The robots `freeing` (robot, exit) drive on with a joint plan: each to its exit, its victims
/// its own again.
pub(crate) fn free_robots_trapped(st: &mut MissionState<'_>, freeing: &[(usize, usize)]) {
    for &(k, e) in freeing {
        st.robots[k].free(e);
    }
}

/// After the trips of a round are taken: the robots freed are announced.
pub(crate) fn announce_freed(
    st: &mut MissionState<'_>,
    rec: &mut dyn Recorder,
    freeing: &[(usize, usize)],
) {
    for &(k, _) in freeing {
        for v in st.robots[k].carrying.clone() {
            st.victims[v].status = VictimStatus::Carried(k);
        }
        st.last_progress = st.time();
        st.emit(rec, EventKind::RobotFreed { robot: k });
        let name = st.scn.robots[k].name.clone();
        st.log(format_args!("{name} can reach an exit again"));
    }
}

/// Trapped robots stop; victims become unreachable, or waiting again. A robot in the building
/// is judged from where it stands for planning (`states`: its stop, an admissible cell, where
/// noise may have pushed its centre into the inflated zone). A robot being freed that turns
/// out cut off after all stays trapped (it leaves `freeing`).
pub(crate) fn check_reachability(
    st: &mut MissionState<'_>,
    rec: &mut dyn Recorder,
    states: &[PlanState],
    in_play: &mut [bool],
    freeing: &mut Vec<(usize, usize)>,
) {
    for k in 0..st.robots.len() {
        if !in_play[k] {
            continue;
        }
        let cell = st
            .nav()
            .cell_at(states[k].position.unwrap_or(st.robots[k].pos));
        if st.best_exit_from(cell).is_some() {
            continue;
        }
        in_play[k] = false;
        if st.robots[k].coordinated() {
            trap_robot(st, rec, k, states[k].position);
        } else {
            freeing.retain(|f| f.0 != k);
        }
    }
    // Every working robot can reach a usable exit (else it is trapped, above), leave there and
    // go in again by any usable exit: a victim is reachable while it stands on an admissible
    // cell connected to a usable exit and some robot still works.
    let working =
        (0..st.robots.len()).any(|k| in_play[k] || st.robots[k].state == RobotState::Exited);
    if working {
        for v in 0..st.victims.len() {
            judge_victim(st, rec, v);
        }
    }
    // Trips keep only waiting victims.
    let (robots, victims) = (&mut st.robots, &st.victims);
    for r in robots.iter_mut() {
        r.trip
            .retain(|&v| victims[v].status == VictimStatus::Waiting);
    }
}

/// Victim `v`, waiting or unreachable, judged again: unreachable while it stands on no
/// admissible cell, no exit can be reached from it, or it has no plan of its own yet.
fn judge_victim(st: &mut MissionState<'_>, rec: &mut dyn Recorder, v: usize) {
    let old = st.victims[v].status;
    if !matches!(old, VictimStatus::Waiting | VictimStatus::Unreachable) {
        return;
    }
    let plan = &st.plans.victims[v];
    let goal = plan.mdp.goal();
    // A victim found in rubble has a placeholder plan (an exit's) until a change lets it be
    // planned (`events.rs`): it stays unreachable.
    let ok = st.victims[v].planned
        && st.nav().admissible(goal)
        && plan.distance(goal).is_finite()
        && st.best_exit_from(goal).is_some();
    let new = if ok {
        VictimStatus::Waiting
    } else {
        VictimStatus::Unreachable
    };
    if new == old {
        return;
    }
    st.victims[v].status = new;
    if new == VictimStatus::Unreachable {
        st.emit(rec, EventKind::VictimUnreachable { victim: v });
        let name = st.victim_name(v).to_string();
        st.log(format_args!("victim {name} cannot be reached"));
    }
}

/// Drops from each robot's trip in `states` the victims that are no longer waiting or that it
/// can no longer reach from where it stands for planning (in trip order, each from the last
/// victim kept), and gives it the best usable exit it can reach when its own is gone or cut
/// off. A change since the trip was given (a collapse, a failed robot's rubble) can cut a robot
/// off from a victim that another robot, or this one after leaving and going in by another
/// exit, still reaches: the victims dropped go back to the pool of the round that follows.
/// Without this, a robot carrying victims (it takes no part in rounds) kept a trip no joint
/// plan could serve, every replan failed and backed off, and the mission stalled until the
/// watchdog called a deadlock (found on generated corridor floors with events).
pub(crate) fn prune_trips(st: &MissionState<'_>, states: &mut [PlanState], in_play: &[bool]) {
    for (k, ps) in states.iter_mut().enumerate() {
        if !in_play[k] {
            continue;
        }
        let Some(p) = ps.position else { continue };
        let mut cell = st.nav().cell_at(p);
        let mut kept = Vec::with_capacity(ps.trip.len());
        for &v in &ps.trip {
            let plan = &st.plans.victims[v];
            if st.victims[v].status == VictimStatus::Waiting && plan.cost_from(cell).is_finite() {
                kept.push(v);
                cell = plan.mdp.goal();
            }
        }
        ps.trip = kept;
        let exit_ok =
            st.exit_usable(ps.exit) && st.plans.exits[ps.exit].cost_from(cell).is_finite();
        if !exit_ok {
            if let Some(e) = st.best_exit_from(cell) {
                ps.exit = e;
            }
        }
    }
}

/// Takes the trips of a round (or of a plan made again) into the robots; robots outside with a
/// trip go back in, each by its exit in `reenter`.
pub(crate) fn commit_trips(
    st: &mut MissionState<'_>,
    rec: &mut dyn Recorder,
    states: &[PlanState],
    reenter: &[(usize, usize)],
) {
    for (k, ps) in states.iter().enumerate() {
        if st.robots[k].state == RobotState::Failed {
            continue;
        }
        if let Some(&(_, from)) = reenter.iter().find(|x| x.0 == k) {
            let Some(p) = ps.position else { continue };
            let (body, collider) = st.world.add_robot(p, st.robots[k].radius);
            st.robots[k].reenter(p, body, collider);
            st.emit(
                rec,
                EventKind::Reentered {
                    robot: k,
                    exit: from,
                },
            );
        }
        if !st.robots[k].coordinated() {
            continue;
        }
        st.robots[k].explore_target = ps.target;
        if st.robots[k].assign(&ps.trip, ps.exit) && !ps.trip.is_empty() {
            st.emit(
                rec,
                EventKind::Assigned {
                    robot: k,
                    victims: ps.trip.clone(),
                    exit: ps.exit,
                },
            );
        }
    }
}
