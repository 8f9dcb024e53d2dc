//! The paper's reactive rule ([`Reactive`], a [`Coordinator`]): each tick a robot of lower
//! priority stops while it converges within `sim.yield_distance` of a higher one, clears the
//! way when it stands on the other's predicted path, and swaps priority with it when it has no
//! room; and no robot drives into another (the safety stop). Everything only this rule needs
//! (swapped pairs, ways out, release timers, its scratch memory) lives here.

use super::coordinator::Coordinator;
use super::state::MissionState;
use crate::sim::controller::{dist, dist_to_path};
use crate::sim::geom_unit as unit;
use crate::sim::recorder::Recorder;
use crate::sim::{EventKind, YieldStatus};

/// Extra distance beyond `yield_distance` before a yielding robot may drive on, metres.
pub const YIELD_HYSTERESIS: f64 = 0.5;
/// Closing speed (m/s) above which two robots within the yield distance are converging.
pub const CONVERGING_SPEED: f64 = 0.1;
/// Closing speed below which a yielding robot counts the other as passed.
pub const PASSED_SPEED: f64 = 0.02;
/// Seconds the "passed" condition must hold before a yielding robot drives on.
pub const RESUME_DELAY: f64 = 0.5;
/// Clearance kept between a robot that makes way and the other robot's path, metres.
pub const CLEAR_MARGIN: f64 = 0.5;
/// Surface distance at which a robot stops rather than drive into another, metres.
pub const SAFETY_STOP: f64 = 0.3;
/// How far ahead a robot's path is predicted for "in the way" checks, metres.
pub const LOOKAHEAD_M: f64 = 20.0;
/// How far ahead a robot's path must stay clear when another robot makes way for it, metres.
pub const CLEAR_AHEAD_M: f64 = 60.0;
/// Seconds after which a robot making way plans its way out again.
pub const REPLAN_CLEARING: f64 = 2.0;

/// What the rule remembers of a robot between ticks.
#[derive(Debug, Clone, Default)]
struct Yielder {
    /// Its way out of another robot's path, while it clears the way.
    clear_path: Vec<[f64; 2]>,
    /// When that way was planned.
    clear_planned_at: f64,
    /// Since when no conflict has held, while it yields.
    release_since: Option<f64>,
}

/// A conflict of robot `b` with a robot of higher priority.
#[derive(Debug, Clone, Copy)]
struct Conflict {
    robot: usize,
    distance: f64,
    /// `b` stands in its way.
    in_way: bool,
}

/// The paper's rule, with its memory and its scratch buffers (reused every tick).
#[derive(Debug, Default)]
pub(crate) struct Reactive {
    /// Pairs `(a, b)` where `b` outranks `a` for now although `a` has the higher priority:
    /// `b` found no room to clear `a`'s way.
    inverted: Vec<(usize, usize)>,
    yielders: Vec<Yielder>,
    order: Vec<usize>,
    paths: Vec<Vec<[f64; 2]>>,
    higher: Vec<usize>,
    conflicts: Vec<Conflict>,
    before: Vec<[f64; 2]>,
}

impl Reactive {
    /// The rule for `n` robots.
    pub fn new(n: usize) -> Self {
        // Every buffer sized for the whole team, so that no tick allocates (a first conflict
        // included).
        Self {
            yielders: vec![Yielder::default(); n],
            paths: vec![Vec::new(); n],
            order: Vec::with_capacity(n),
            higher: Vec::with_capacity(n),
            conflicts: Vec::with_capacity(n),
            before: Vec::with_capacity(n),
            inverted: Vec::new(),
        }
    }
}

impl Coordinator for Reactive {
    fn uses_policy(&self) -> bool {
        true
    }

    /// The paper's rule for every robot, lowest priority last, and the safety stop.
    fn steer(
        &mut self,
        st: &mut MissionState<'_>,
        commands: &mut [[f64; 2]],
        rec: &mut dyn Recorder,
    ) {
        self.predict_paths(st);
        self.order.clear();
        self.order
            .extend((0..st.robots.len()).filter(|&k| st.robots[k].active()));
        self.order.sort_by_key(|&k| st.robots[k].rank);
        for x in 0..self.order.len() {
            let b = self.order[x];
            self.higher.clear();
            for y in 0..self.order.len() {
                let a = self.order[y];
                if a != b && self.outranks(st, a, b) {
                    self.higher.push(a);
                }
            }
            self.yielding(st, rec, b, commands);
        }
        self.safety_stop(st, commands);
    }
}

impl Reactive {
    /// Each robot's predicted path for the next [`LOOKAHEAD_M`] (empty when not under control).
    fn predict_paths(&mut self, st: &MissionState<'_>) {
        let cells = (LOOKAHEAD_M / st.scn.grid.resolution()).ceil() as usize;
        for k in 0..st.robots.len() {
            let path = &mut self.paths[k];
            path.clear();
            if st.robots[k].active() {
                st.nav()
                    .predicted_path_into(st.robots[k].pos, st.plan_of(k), cells, path);
            }
        }
    }

    /// The safety stop: never drive into another robot (pairs closer than the safety stop are
    /// among the broad phase's measured pairs).
    fn safety_stop(&mut self, st: &MissionState<'_>, commands: &mut [[f64; 2]]) {
        self.before.clear();
        self.before.extend_from_slice(commands);
        for &(a, b) in &st.measures.measured {
            for (k, j) in [(a, b), (b, a)] {
                if !st.robots[k].active() || !st.robots[j].active() {
                    continue;
                }
                if let Some(d) = st.separation(k, j) {
                    let cu = unit(self.before[k]);
                    let u = unit([
                        st.robots[j].pos[0] - st.robots[k].pos[0],
                        st.robots[j].pos[1] - st.robots[k].pos[1],
                    ]);
                    if d < SAFETY_STOP && cu[0] * u[0] + cu[1] * u[1] > 0.2 {
                        commands[k] = [0.0, 0.0];
                    }
                }
            }
        }
    }

    /// Whether robot `a` goes before robot `b`: by priority, unless the pair is inverted.
    fn outranks(&self, st: &MissionState<'_>, a: usize, b: usize) -> bool {
        if self.inverted.contains(&(a, b)) {
            false
        } else if self.inverted.contains(&(b, a)) {
            true
        } else {
            st.robots[a].rank < st.robots[b].rank
        }
    }

    /// Robot `b`'s conflicts with the robots `self.higher`, into `self.conflicts`.
    ///
    /// Robot `b` is in conflict with a higher robot `a` when their surfaces are within the
    /// yield distance and either they are converging (closing speed of their intended
    /// velocities above [`CONVERGING_SPEED`]) or `b` stands within a disc's width of `a`'s
    /// predicted path (in its way). While `b` yields to `a`, the distance limit is raised by
    /// [`YIELD_HYSTERESIS`] and the converging threshold lowered to [`PASSED_SPEED`].
    fn find_conflicts(&mut self, st: &MissionState<'_>, b: usize) {
        let yd = st.scn.sim.yield_distance;
        let status = st.robots[b].status();
        let yielding_to = |x: usize| matches!(status, YieldStatus::Waiting(y) | YieldStatus::Clearing(y) if y == x);
        self.conflicts.clear();
        for &a in &self.higher {
            let Some(d) = st.separation(a, b) else {
                continue;
            };
            let current = yielding_to(a) || matches!(status, YieldStatus::Clearing(_));
            if d >= if current { yd + YIELD_HYSTERESIS } else { yd } {
                continue;
            }
            let (ra, rb) = (&st.robots[a], &st.robots[b]);
            let u = unit([rb.pos[0] - ra.pos[0], rb.pos[1] - ra.pos[1]]);
            let rel = [rb.desired[0] - ra.desired[0], rb.desired[1] - ra.desired[1]];
            let closing = -(u[0] * rel[0] + u[1] * rel[1]);
            let in_way =
                dist_to_path(rb.pos, &self.paths[a]) < ra.radius + rb.radius + CLEAR_MARGIN;
            let limit = if current {
                PASSED_SPEED
            } else {
                CONVERGING_SPEED
            };
            if closing > limit || in_way {
                self.conflicts.push(Conflict {
                    robot: a,
                    distance: d,
                    in_way,
                });
            }
        }
    }

    /// Decides whether robot `b` yields to the robots `self.higher` (higher priority): it waits
    /// while it is only converging; when it is in the way it clears it, driving to the nearest
    /// cell off the paths of every robot it is in the way of. `a` has *passed* once no conflict
    /// has held for [`RESUME_DELAY`] seconds.
    fn yielding(
        &mut self,
        st: &mut MissionState<'_>,
        rec: &mut dyn Recorder,
        b: usize,
        commands: &mut [[f64; 2]],
    ) {
        self.find_conflicts(st, b);
        let status = st.robots[b].status();
        if self.conflicts.is_empty() {
            if status != YieldStatus::Driving {
                let now = st.time();
                let since = *self.yielders[b].release_since.get_or_insert(now);
                if now - since >= RESUME_DELAY {
                    st.robots[b].set_status(YieldStatus::Driving);
                    let y = &mut self.yielders[b];
                    y.release_since = None;
                    y.clear_path.clear();
                    st.emit(rec, EventKind::Resume { robot: b });
                    return;
                }
                self.hold(st, b, commands);
            }
            return;
        }
        self.yielders[b].release_since = None;
        match self.conflicts.iter().find(|c| c.in_way).map(|c| c.robot) {
            Some(a) => {
                if !self.clear_way(st, rec, b, a, status) {
                    return;
                }
            }
            None => {
                let c = self.conflicts[0];
                if status == YieldStatus::Driving {
                    st.robots[b].report.yield_events += 1;
                    st.emit(
                        rec,
                        EventKind::Yield {
                            robot: b,
                            other: c.robot,
                            distance: c.distance,
                        },
                    );
                }
                if !matches!(status, YieldStatus::Clearing(_)) {
                    st.robots[b].set_status(YieldStatus::Waiting(c.robot));
                }
            }
        }
        self.hold(st, b, commands);
    }

    /// Robot `b`, in the way of `a` (the first robot it blocks), clears the way: it plans a
    /// way out (again when the last is stale or used up), or swaps priority with `a` when it
    /// has no room. Returns whether `b` holds to its way out (false: it goes first).
    fn clear_way(
        &mut self,
        st: &mut MissionState<'_>,
        rec: &mut dyn Recorder,
        b: usize,
        a: usize,
        status: YieldStatus,
    ) -> bool {
        let clearing = matches!(status, YieldStatus::Clearing(_));
        let stale = st.time() - self.yielders[b].clear_planned_at >= REPLAN_CLEARING;
        if clearing && !stale && !self.yielders[b].clear_path.is_empty() {
            return true;
        }
        let blocking: Vec<usize> = self
            .conflicts
            .iter()
            .filter(|c| c.in_way)
            .map(|c| c.robot)
            .collect();
        let path = match self.refuge(st, b, &blocking) {
            Some(p) => p,
            // No room to make way, while `a` outranks `b` by priority: swap them, so that `a`
            // waits or makes way instead.
            None if !self.inverted.contains(&(b, a)) => {
                self.inverted.push((a, b));
                st.robots[b].set_status(YieldStatus::Driving);
                self.yielders[b].clear_path.clear();
                st.emit(rec, EventKind::GoFirst { robot: b, other: a });
                return false;
            }
            // Already swapped and still no room: back off, as far from `a` as it can.
            None => back_off(st, b, a),
        };
        if status == YieldStatus::Driving {
            st.robots[b].report.yield_events += 1;
        }
        if !clearing {
            st.emit(rec, EventKind::ClearWay { robot: b, other: a });
        }
        st.robots[b].set_status(YieldStatus::Clearing(a));
        let y = &mut self.yielders[b];
        y.clear_path = path;
        y.clear_planned_at = st.time();
        true
    }

    /// The command of a yielding robot: stopped, or following its way out (pure pursuit of
    /// the first waypoint at least half a metre ahead; waypoints passed are dropped).
    fn hold(&mut self, st: &MissionState<'_>, b: usize, commands: &mut [[f64; 2]]) {
        let speed = st.scn.sim.max_speed;
        let reach = (0.5 * st.scn.grid.resolution()).max(0.5);
        let pos = st.robots[b].pos;
        let path = &mut self.yielders[b].clear_path;
        while path.len() > 1 && dist(path[0], pos) < reach {
            path.remove(0);
        }
        commands[b] = match path.first() {
            Some(&p) if dist(p, pos) > 0.05 => {
                let u = unit([p[0] - pos[0], p[1] - pos[1]]);
                let s = speed.min(dist(p, pos) * 2.0);
                [u[0] * s, u[1] * s]
            }
            _ => [0.0, 0.0],
        };
    }

    /// A way for robot `b` out of the paths of the robots `blocking`: the nearest admissible
    /// cell (by breadth-first search) whose centre keeps `b`'s disc clear of their predicted
    /// paths (up to [`CLEAR_AHEAD_M`] ahead) by [`CLEAR_MARGIN`], and of every other robot,
    /// reached without passing through another robot; `None` when there is none.
    fn refuge(&self, st: &MissionState<'_>, b: usize, blocking: &[usize]) -> Option<Vec<[f64; 2]>> {
        let rb = &st.robots[b];
        let nav = st.nav();
        let res = st.scn.grid.resolution();
        let n = st.scn.grid.len();
        let ahead = (CLEAR_AHEAD_M / res).ceil() as usize;
        let mut forbidden = vec![false; n];
        let mut impassable = vec![false; n];
        for &a in blocking {
            let ra = &st.robots[a];
            let full = nav.predicted_path(ra.pos, st.plan_of(a), ahead);
            nav.stamp(&mut forbidden, &full, ra.radius + rb.radius + CLEAR_MARGIN);
        }
        for (k, r) in st.robots.iter().enumerate() {
            if k == b || !r.active() {
                continue;
            }
            nav.stamp(&mut impassable, &[r.pos], r.radius + rb.radius + 0.1);
            nav.stamp(
                &mut forbidden,
                &[r.pos],
                r.radius + rb.radius + CLEAR_MARGIN,
            );
        }
        let max_cells = (4.0 * CLEAR_AHEAD_M * CLEAR_AHEAD_M / (res * res)) as usize;
        nav.search(rb.pos, |i| !impassable[i], |i| !forbidden[i], max_cells)
    }
}

/// A way for robot `b` to back off from robot `a`: to the cell within [`CLEAR_AHEAD_M`] of `b`,
/// reached without passing through a robot, that is farthest from `a`.
fn back_off(st: &MissionState<'_>, b: usize, a: usize) -> Vec<[f64; 2]> {
    let rb = &st.robots[b];
    let pa = st.robots[a].pos;
    let nav = st.nav();
    let res = st.scn.grid.resolution();
    let mut impassable = vec![false; st.scn.grid.len()];
    for (k, r) in st.robots.iter().enumerate() {
        if k != b && r.active() {
            nav.stamp(&mut impassable, &[r.pos], r.radius + rb.radius + 0.1);
        }
    }
    let max_cells = (CLEAR_AHEAD_M * CLEAR_AHEAD_M / (res * res)) as usize;
    let best = std::cell::Cell::new((dist(rb.pos, pa), usize::MAX));
    let _ = nav.search(
        rb.pos,
        |i| !impassable[i],
        |i| {
            let d = dist(nav.center(i), pa);
            if d > best.get().0 {
                best.set((d, i));
            }
            false
        },
        max_cells,
    );
    match best.get().1 {
        usize::MAX => Vec::new(),
        goal => nav
            .search(rb.pos, |i| !impassable[i], |i| i == goal, max_cells)
            .unwrap_or_default(),
    }
}
