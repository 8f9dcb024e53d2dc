//! The mission loop: control ticks (policy, yielding, noise) over fixed physics steps.

mod changes;
mod planned;

use std::borrow::Cow;
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

use parry2d::query;
use parry2d::shape::Ball;
use rapier2d::prelude::*;

use super::controller::{dist, dist_to_path, Navigator};
use super::noise::Noise;
use super::safety::{self, Obstacle};
use super::world::World;
use super::{Event, EventKind, Frame, MissionReport, Phase, RobotReport, RobotView, YieldStatus};
use crate::coord::Coordination;
use crate::scenario::{CoordinationMode, GoalPlan, NoiseConfig, Plans, Scenario, ScenarioEvent};
use crate::tasks::Trip;

use super::recorder::{Recorder, Scene};
pub use planned::{
    plan_coordination, plan_coordination_with, plan_from, RobotState, CLEAR_GAP, REPLAN_AFTER,
    REPLAN_MEMORY, REPLAN_WAIT,
};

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

/// Options that are not part of the scenario.
#[derive(Debug, Clone, Default)]
pub struct MissionOptions {
    /// Override of the seed.
    pub seed: Option<u64>,
    /// Override of the noise model.
    pub noise: Option<NoiseConfig>,
    /// Override of the time limit, seconds.
    pub time_limit: Option<f64>,
    /// Pace the run: simulated seconds per wall-clock second (`None`: as fast as it goes).
    pub speed: Option<f64>,
    /// Set from outside (for example by Ctrl-C) to end the run early, as a failure.
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// What depends only on the scenario and its plans, built once for many runs of it (a
    /// batch): `None` builds it in [`Mission::new`].
    pub prepared: Option<Arc<Prepared>>,
}

/// Runs one mission per seed in parallel (rayon), headless, all sharing `prepared`, with the
/// noise model `noise` (`None`: the scenario's); reports in seed order.
pub fn run_seeds(
    scn: &Scenario,
    plans: &Plans,
    prepared: &Arc<Prepared>,
    seeds: impl rayon::iter::IntoParallelIterator<Item = u64>,
    noise: Option<NoiseConfig>,
) -> Vec<MissionReport> {
    use rayon::prelude::*;
    seeds
        .into_par_iter()
        .map(|seed| {
            Mission::new(
                scn,
                plans,
                MissionOptions {
                    seed: Some(seed),
                    noise,
                    prepared: Some(prepared.clone()),
                    ..Default::default()
                },
            )
            .run(&mut super::recorder::NoopRecorder)
        })
        .collect()
}

/// The parts of a mission that depend only on the scenario and its plans, not on the seed: the
/// wall rectangles, the navigator (its flood fill to admissible cells) and, under planned
/// coordination, the joint plan or why there is none. Build it once per batch.
pub struct Prepared {
    walls: Vec<super::world::Rect>,
    nav: Navigator,
    coordination: Option<Result<Arc<Coordination>, String>>,
    /// Each robot's first trip ([`crate::tasks::initial_trips`]).
    trips: Vec<Option<Trip>>,
    /// The first trips admitted no joint plan and every robot goes out first (see
    /// [`Prepared::new`]).
    everyone_out_first: bool,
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
        let mut trips = crate::tasks::initial_trips(scn, plans);
        let mut everyone_out_first = false;
        let coordination = match scn.sim.coordination {
            CoordinationMode::Reactive => None,
            CoordinationMode::Planned => {
                let manual = scn.tasks.assignment == crate::scenario::AssignmentRule::Manual;
                let planned = plan_coordination_with(scn, plans, &trips).or_else(|e| {
                    if manual {
                        return Err(e);
                    }
                    let out = vec![None; trips.len()];
                    let c = plan_coordination_with(scn, plans, &out).map_err(|_| e)?;
                    trips = out;
                    everyone_out_first = true;
                    Ok(c)
                });
                Some(match planned {
                    Ok(c) => Ok(Arc::new(c)),
                    Err(e @ crate::coord::CoordError::Infeasible { .. }) => Err(e.to_string()),
                    Err(e) => Err(format!("coordination: {e}")),
                })
            }
        };
        let mut prep = Self::map_only(scn);
        prep.coordination = coordination;
        prep.trips = trips;
        prep.everyone_out_first = everyone_out_first;
        prep
    }

    /// The walls and the navigator of the scenario's map as it is now, without a plan (after
    /// a map change during a mission).
    fn map_only(scn: &Scenario) -> Self {
        let blocked = scn.grid.blocked_mask(scn.unknown_is_free);
        Self {
            walls: super::world::wall_rects(&scn.grid, &blocked),
            nav: Navigator::new(&scn.grid, scn.admissible_mask()),
            coordination: None,
            trips: Vec::new(),
            everyone_out_first: false,
        }
    }

    /// Each robot's first trip.
    pub fn trips(&self) -> &[Option<Trip>] {
        &self.trips
    }

    /// The joint plan, if one was made.
    pub fn coordination(&self) -> Option<&Arc<Coordination>> {
        self.coordination.as_ref().and_then(|c| c.as_ref().ok())
    }

    /// Why no joint plan could be made, if so.
    pub fn coordination_error(&self) -> Option<&str> {
        self.coordination
            .as_ref()
            .and_then(|c| c.as_ref().err())
            .map(|s| s.as_str())
    }
}

struct Robot {
    name: String,
    radius: f64,
    rank: usize,
    body: RigidBodyHandle,
    collider: ColliderHandle,
    phase: Phase,
    /// Victims still to pick up on its trip, in order.
    trip: Vec<usize>,
    /// Victims it carries.
    carrying: Vec<usize>,
    /// The exit it heads for, or left by.
    exit: usize,
    /// Victims it carries at once.
    capacity: usize,
    pos: [f64; 2],
    vel: [f64; 2],
    desired: [f64; 2],
    last_cell: usize,
    slip_turn: i8,
    status: YieldStatus,
    clear_path: Vec<[f64; 2]>,
    clear_planned_at: f64,
    release_since: Option<f64>,
    best_remaining: f64,
    wall_clearance: f64,
    /// While trapped: the stop it was planned from when it was trapped, where a joint plan
    /// takes it from once it is freed (the stops of a plan form a valid configuration; its
    /// disc stands still within a move of it).
    trapped_at: Option<[f64; 2]>,
    report: RobotReport,
}

/// What became of a victim.
#[derive(Debug, Clone, Copy, PartialEq)]
enum VictimStatus {
    /// Waiting for a robot (or on a robot's trip).
    Waiting,
    /// Carried by this robot.
    Carried(usize),
    /// Out, by this robot, at this time.
    Rescued(usize, f64),
    /// No working robot can reach it (or no exit can be reached from it).
    Unreachable,
}

/// A victim of the mission.
#[derive(Debug, Clone)]
struct Victim {
    /// Where it is (where it was put down, or its carrier's position).
    pos: [f64; 2],
    status: VictimStatus,
    /// When the robots were told of it.
    found_at: f64,
    /// Whether its plan is its own: false for a victim found where no admissible cell is within
    /// the pick-up radius (inside rubble), which keeps a placeholder until a change of map lets
    /// it be planned.
    planned: bool,
}

/// A rescue mission in a Rapier world.
pub struct Mission<'a> {
    /// The scenario; copied on the first change of map or victims (events).
    scn: Cow<'a, Scenario>,
    /// The plans; copied on the first change.
    plans: Cow<'a, Plans>,
    world: World,
    prep: Arc<Prepared>,
    noise: Noise,
    robots: Vec<Robot>,
    victims: Vec<Victim>,
    time: f64,
    step: u64,
    steps_per_control: usize,
    seed: u64,
    time_limit: f64,
    robot_contacts: u32,
    min_separation: Option<f64>,
    last_progress: f64,
    speed: Option<f64>,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Separation of every pair of robots after the last physics step (`n * n`, symmetric).
    separations: Vec<Option<f64>>,
    /// Pairs `(a, b)` where `b` outranks `a` for now although `a` has the higher priority:
    /// `b` found no room to clear `a`'s way.
    inverted: Vec<(usize, usize)>,
    /// Planned coordination: the plan's execution.
    execution: Option<planned::Execution>,
    /// Planned coordination: why no plan could be made (the run fails at once with it).
    unplannable: Option<String>,
    /// Pairs measured in the last physics step (the broad phase's survivors).
    measured: Vec<(usize, usize)>,
    /// Scenario events still to come, in time order.
    pending: VecDeque<ScenarioEvent>,
    /// Victims found and not yet reported to the robots: (time they are told, victim).
    unreported: Vec<(f64, crate::scenario::GoalSpec)>,
    /// Cells of collapses that wait for the robots near them to leave (one batch each).
    deferred: Vec<Vec<usize>>,
    /// A round of assignment is due (a robot dropped its victims, or something changed).
    round_due: bool,
    /// Description of each scenario event as it happened.
    event_log: Vec<String>,
    /// Why the mission cannot go on (the plans could not be solved again after a change).
    abort: Option<String>,
}

impl<'a> Mission<'a> {
    /// Builds the world: walls from the scenario's raw map, one disc per robot at its start.
    pub fn new(scn: &'a Scenario, plans: &'a Plans, opts: MissionOptions) -> Self {
        let prep = opts
            .prepared
            .clone()
            .unwrap_or_else(|| Arc::new(Prepared::new(scn, plans)));
        let out_first = prep.everyone_out_first;
        let mut world = World::with_walls(prep.walls.clone(), scn.sim.dt);
        let seed = opts.seed.unwrap_or(scn.sim.seed);
        let noise = Noise::new(opts.noise.unwrap_or(scn.sim.noise), seed);
        let robots = scn
            .robots
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let (body, collider) = world.add_robot(r.start, r.radius);
                let rank = scn
                    .sim
                    .priority
                    .iter()
                    .position(|n| n == &r.name)
                    .unwrap_or(usize::MAX);
                let (trip, exit) = crate::tasks::first_trip(scn, plans, &prep.trips, k);
                Robot {
                    name: r.name.clone(),
                    radius: r.radius,
                    rank,
                    body,
                    collider,
                    phase: if trip.is_empty() {
                        Phase::ToExit
                    } else {
                        Phase::ToVictim
                    },
                    trip,
                    carrying: Vec::new(),
                    exit,
                    capacity: r.capacity,
                    pos: r.start,
                    vel: [0.0, 0.0],
                    desired: [0.0, 0.0],
                    last_cell: usize::MAX,
                    slip_turn: 0,
                    status: YieldStatus::Driving,
                    clear_path: Vec::new(),
                    clear_planned_at: 0.0,
                    release_since: None,
                    best_remaining: f64::INFINITY,
                    trapped_at: None,
                    wall_clearance: f64::INFINITY,
                    report: RobotReport {
                        name: r.name.clone(),
                        rescued: false,
                        pickup_time_s: None,
                        exit_time_s: None,
                        path_length_m: 0.0,
                        wall_contacts: 0,
                        min_wall_clearance_m: f64::INFINITY,
                        yield_events: 0,
                        yield_time_s: 0.0,
                        victims: Vec::new(),
                        failed_at_s: None,
                    },
                }
            })
            .collect();
        let steps_per_control =
            ((1.0 / scn.sim.control_rate) / scn.sim.dt).round().max(1.0) as usize;
        let execution = prep.coordination().cloned().map(planned::Execution::new);
        let unplannable = prep.coordination_error().map(str::to_string);
        Self {
            scn: Cow::Borrowed(scn),
            plans: Cow::Borrowed(plans),
            world,
            prep,
            noise,
            robots,
            victims: scn
                .victims
                .iter()
                .map(|v| Victim {
                    pos: v.position,
                    status: VictimStatus::Waiting,
                    found_at: 0.0,
                    planned: true,
                })
                .collect(),
            time: 0.0,
            step: 0,
            steps_per_control,
            seed,
            time_limit: opts.time_limit.unwrap_or(scn.sim.time_limit),
            robot_contacts: 0,
            min_separation: None,
            last_progress: 0.0,
            speed: opts.speed.filter(|s| s.is_finite() && *s > 0.0),
            cancel: opts.cancel.clone(),
            separations: vec![None; scn.robots.len() * scn.robots.len()],
            inverted: Vec::new(),
            execution,
            unplannable,
            measured: Vec::new(),
            pending: scn.events.iter().cloned().collect(),
            unreported: Vec::new(),
            deferred: Vec::new(),
            round_due: false,
            event_log: if out_first {
                vec![
                    "0.00 s: the first trips admit no joint plan: every robot goes out first"
                        .into(),
                ]
            } else {
                Vec::new()
            },
            abort: None,
        }
    }

    /// The wall rectangles of the world.
    pub fn walls(&self) -> &[super::world::Rect] {
        &self.world.walls
    }

    fn plan_of(&self, r: &Robot) -> &GoalPlan {
        match (r.phase, r.trip.first()) {
            (Phase::ToVictim, Some(&v)) => &self.plans.victims[v],
            _ => &self.plans.exits[r.exit],
        }
    }

    /// Shortest remaining path length to the robot's current goal (for the watchdog).
    fn remaining_of(&self, r: &Robot) -> f64 {
        self.plan_of(r).distance(self.prep.nav.cell_at(r.pos))
    }

    fn emit(&mut self, rec: &mut dyn Recorder, kind: EventKind) {
        let e = Event {
            time: self.time,
            step: self.step,
            kind,
        };
        rec.event(&e);
    }

    /// Runs the mission to success, failure, deadlock or the time limit.
    pub fn run(mut self, rec: &mut dyn Recorder) -> MissionReport {
        let wall_start = Instant::now();
        rec.scene(&Scene {
            scenario: &self.scn,
            plans: &self.plans,
            walls: &self.world.walls,
            coordination: self.execution.as_ref().map(|e| &*e.coord),
        });
        let dt = self.scn.sim.dt;
        let mut failure: Option<String> = None;
        let mut deadlock = false;
        self.measure();
        if let Some(why) = self.unplannable.clone() {
            failure = Some(why.clone());
            self.emit(rec, EventKind::Failure { reason: why });
        }
        while failure.is_none() {
            self.apply_events(rec);
            self.control(rec);
            let frame = self.frame();
            rec.frame(&frame);
            match self.outcome() {
                Some(Ok(())) => {
                    self.emit(rec, EventKind::Success);
                    break;
                }
                Some(Err(why)) => {
                    failure = Some(why.clone());
                    self.emit(rec, EventKind::Failure { reason: why });
                    break;
                }
                None => {}
            }
            if self
                .cancel
                .as_ref()
                .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
            {
                let why = format!("interrupted at {:.1} s", self.time);
                failure = Some(why.clone());
                self.emit(rec, EventKind::Failure { reason: why });
                break;
            }
            if let Some(speed) = self.speed {
                let due = std::time::Duration::from_secs_f64(self.time / speed);
                if let Some(wait) = due.checked_sub(wall_start.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            if self.time >= self.time_limit - 1e-9 {
                let why = format!(
                    "time limit of {:.0} s reached with {} victim(s) not out",
                    self.time_limit,
                    self.victims
                        .iter()
                        .filter(|v| !matches!(v.status, VictimStatus::Rescued(..)))
                        .count()
                        + self.unreported.len()
                );
                failure = Some(why.clone());
                self.emit(rec, EventKind::Failure { reason: why });
                break;
            }
            if self.time - self.last_progress > self.scn.sim.watchdog {
                let states: Vec<String> = self
                    .robots
                    .iter()
                    .filter(|r| r.phase.active())
                    .map(|r| {
                        format!(
                            "{} {} {} at [{:.1}, {:.1}]",
                            r.name,
                            r.phase.name(),
                            r.status.name(),
                            r.pos[0],
                            r.pos[1]
                        )
                    })
                    .collect();
                let why = format!(
                    "deadlock: no robot made progress for {:.0} s ({})",
                    self.scn.sim.watchdog,
                    states.join("; ")
                );
                deadlock = true;
                failure = Some(why.clone());
                self.emit(rec, EventKind::Failure { reason: why });
                break;
            }
            for _ in 0..self.steps_per_control {
                let started = self.world.step();
                self.time += dt;
                self.contacts(rec, &started);
                self.measure();
            }
            self.step += 1;
        }
        let success = failure.is_none();
        let robots = self.robots.iter().map(|r| r.report.clone()).collect();
        let victims = self.victim_reports();
        let rescued: Vec<f64> = victims.iter().filter_map(|v| v.rescue_time_s).collect();
        let all_out = victims.iter().all(|v| v.rescued) && self.unreported.is_empty();
        let report = MissionReport {
            makespan_s: if all_out {
                rescued.iter().copied().reduce(f64::max)
            } else {
                None
            },
            sum_of_times_s: rescued.iter().sum(),
            victims,
            events: std::mem::take(&mut self.event_log),
            scenario: self.scn.name.clone(),
            seed: self.seed,
            success,
            sim_time_s: self.time,
            wall_time_s: wall_start.elapsed().as_secs_f64(),
            robot_contacts: self.robot_contacts,
            min_separation_m: self.min_separation,
            deadlock,
            failure,
            robots,
        };
        rec.finish(&report);
        report
    }

    fn contacts(&mut self, rec: &mut dyn Recorder, started: &[(ColliderHandle, ColliderHandle)]) {
        for &(a, b) in started {
            let ia = self
                .robots
                .iter()
                .position(|r| r.collider == a && r.phase.active());
            let ib = self
                .robots
                .iter()
                .position(|r| r.collider == b && r.phase.active());
            match (ia, ib) {
                (Some(i), Some(j)) => {
                    self.robot_contacts += 1;
                    self.emit(
                        rec,
                        EventKind::RobotContact {
                            a: i.min(j),
                            b: i.max(j),
                        },
                    );
                }
                (Some(i), None) | (None, Some(i)) => {
                    self.robots[i].report.wall_contacts += 1;
                    self.emit(rec, EventKind::WallContact { robot: i });
                }
                (None, None) => {}
            }
        }
    }

    /// Reads positions and updates the per-step measures.
    fn measure(&mut self) {
        for k in 0..self.robots.len() {
            if !self.robots[k].phase.active() {
                continue;
            }
            let body = &self.world.physics.bodies[self.robots[k].body];
            let t = body.translation();
            let v = body.linvel();
            let p = [t.x as f64, t.y as f64];
            let r = &mut self.robots[k];
            r.report.path_length_m += dist(p, r.pos);
            r.pos = p;
            r.vel = [v.x as f64, v.y as f64];
            let c = self.world.wall_distance(p) - r.radius;
            r.wall_clearance = c;
            r.report.min_wall_clearance_m = r.report.min_wall_clearance_m.min(c);
        }
        let n = self.robots.len();
        for (i, j) in std::mem::take(&mut self.measured) {
            self.separations[i * n + j] = None;
            self.separations[j * n + i] = None;
        }
        let pairs = self.near_pairs();
        for &(i, j) in &pairs {
            let d = self.compute_separation(i, j);
            self.separations[i * n + j] = d;
            self.separations[j * n + i] = d;
            if let Some(d) = d {
                self.min_separation = Some(self.min_separation.map_or(d, |m: f64| m.min(d)));
            }
        }
        self.measured = pairs;
    }

    /// Surface distance up to which robot pairs are measured: beyond it no rule of the
    /// mission looks at a pair (yielding with its hysteresis, the safety stop, the collision
    /// monitor, the plan's clearance test).
    pub fn measure_range(&self) -> f64 {
        self.scn.sim.yield_distance + YIELD_HYSTERESIS + 1.0
    }

    /// The broad phase: pairs of robots in the building whose centres lie within the measuring
    /// range plus both radii, found through buckets of that size (no all-pairs work).
    fn near_pairs(&self) -> Vec<(usize, usize)> {
        let rmax = self.robots.iter().map(|r| r.radius).fold(0.0, f64::max);
        let reach = self.measure_range() + 2.0 * rmax;
        let mut cells: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        for (k, r) in self.robots.iter().enumerate() {
            if r.phase.active() {
                let key = (
                    (r.pos[0] / reach).floor() as i64,
                    (r.pos[1] / reach).floor() as i64,
                );
                cells.entry(key).or_default().push(k);
            }
        }
        let mut out = Vec::new();
        for (&(cx, cy), members) in &cells {
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let Some(others) = cells.get(&(cx + dx, cy + dy)) else {
                        continue;
                    };
                    for &i in members {
                        for &j in others {
                            if i < j && dist(self.robots[i].pos, self.robots[j].pos) < reach {
                                out.push((i, j));
                            }
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// Surface-to-surface distance of two robots in the building, as measured after the last
    /// physics step (robots only move in physics steps).
    fn separation(&self, i: usize, j: usize) -> Option<f64> {
        if !self.robots[i].phase.active() || !self.robots[j].phase.active() {
            return None;
        }
        self.separations[i * self.robots.len() + j]
    }

    /// Surface-to-surface distance of two robots in the building (parry's distance query).
    fn compute_separation(&self, i: usize, j: usize) -> Option<f64> {
        let (a, b) = (&self.robots[i], &self.robots[j]);
        if !a.phase.active() || !b.phase.active() {
            return None;
        }
        let pa = parry2d::math::Pose::from_translation(parry2d::math::Vector::new(
            a.pos[0] as f32,
            a.pos[1] as f32,
        ));
        let pb = parry2d::math::Pose::from_translation(parry2d::math::Vector::new(
            b.pos[0] as f32,
            b.pos[1] as f32,
        ));
        query::distance(
            &pa,
            &Ball::new(a.radius as f32),
            &pb,
            &Ball::new(b.radius as f32),
        )
        .ok()
        .map(|d| d.distance as f64)
    }

    fn frame(&self) -> Frame {
        let separations = self
            .measured
            .iter()
            .filter_map(|&(i, j)| self.separation(i, j).map(|d| (i, j, d)))
            .collect();
        Frame {
            step: self.step,
            time: self.time,
            robots: self
                .robots
                .iter()
                .enumerate()
                .filter(|(_, r)| {
                    r.phase.active() || matches!(r.phase, Phase::Failed | Phase::Trapped)
                })
                .map(|(i, r)| RobotView {
                    index: i,
                    position: r.pos,
                    velocity: r.vel,
                    phase: r.phase,
                    status: r.status,
                    wall_clearance: r.wall_clearance,
                })
                .collect(),
            victims: self
                .victims
                .iter()
                .map(|v| match v.status {
                    VictimStatus::Rescued(..) => None,
                    _ => Some(v.pos),
                })
                .collect(),
            separations,
        }
    }

    /// Robot `k` picks up the next victim of its trip when within the pick-up radius of it;
    /// with its trip done it heads for its exit.
    fn pick_up(&mut self, rec: &mut dyn Recorder, k: usize) {
        let Some(&v) = self.robots[k].trip.first() else {
            self.robots[k].phase = Phase::ToExit;
            return;
        };
        // Within the pick-up radius of its plan's goal: the victim itself, or for a victim found
        // beside a wall the admissible point within the pick-up radius that stands for it.
        if dist(self.robots[k].pos, self.plans.victims[v].position) > self.scn.sim.pickup_radius {
            return;
        }
        let r = &mut self.robots[k];
        r.trip.remove(0);
        r.carrying.push(v);
        r.report.pickup_time_s.get_or_insert(self.time);
        r.best_remaining = f64::INFINITY;
        if r.trip.is_empty() {
            r.phase = Phase::ToExit;
        }
        self.victims[v].status = VictimStatus::Carried(k);
        self.last_progress = self.time;
        if let Some(ex) = self.execution.as_mut() {
            ex.picked_up(k);
        }
        self.emit(
            rec,
            EventKind::PickedUp {
                robot: k,
                victim: v,
            },
        );
    }

    /// Robot `k` leaves the building when within the exit radius of its exit, with the victims
    /// it carries: they are out. A round of assignment follows while victims wait.
    fn drop_off(&mut self, rec: &mut dyn Recorder, k: usize) {
        let r = &self.robots[k];
        if dist(r.pos, self.scn.exits[r.exit].position) > self.scn.sim.exit_radius {
            return;
        }
        let (e, body) = (r.exit, r.body);
        let carried = std::mem::take(&mut self.robots[k].carrying);
        let r = &mut self.robots[k];
        r.phase = Phase::Exited;
        r.status = YieldStatus::Driving;
        r.trip.clear();
        r.report.exit_time_s = Some(self.time);
        self.last_progress = self.time;
        self.world.physics.remove_body_with_colliders(body, true);
        self.emit(rec, EventKind::Exited { robot: k, exit: e });
        for v in carried {
            self.victims[v].status = VictimStatus::Rescued(k, self.time);
            let name = self.scn.victims[v].name.clone();
            let r = &mut self.robots[k];
            r.report.rescued = true;
            r.report.victims.push(name);
            self.emit(
                rec,
                EventKind::Rescued {
                    victim: v,
                    robot: k,
                },
            );
        }
        // A round when a victim waits that no robot is on its way to.
        let on_trips: Vec<usize> = self.robots.iter().flat_map(|r| r.trip.clone()).collect();
        if (0..self.victims.len())
            .any(|v| self.victims[v].status == VictimStatus::Waiting && !on_trips.contains(&v))
        {
            self.round_due = true;
        }
    }

    /// One control tick.
    fn control(&mut self, rec: &mut dyn Recorder) {
        let n = self.robots.len();
        // 1. Mission phases: pick-ups and drops.
        for k in 0..n {
            match self.robots[k].phase {
                Phase::ToVictim => self.pick_up(rec, k),
                Phase::ToExit => self.drop_off(rec, k),
                Phase::Exited | Phase::Failed | Phase::Trapped => {}
            }
        }
        for r in &self.robots {
            for &v in &r.carrying {
                self.victims[v].pos = r.pos;
            }
        }
        // 2. What each robot's policy wants (noise-free), and progress for the watchdog.
        let speed = self.scn.sim.max_speed;
        for k in 0..n {
            if !self.robots[k].phase.active() {
                continue;
            }
            let plan = self.plan_of(&self.robots[k]);
            let rem = self.remaining_of(&self.robots[k]);
            let r = &self.robots[k];
            let target = self.prep.nav.target(r.pos, plan);
            let cell = self.prep.nav.cell_at(r.pos);
            let mut dir = unit([target[0] - r.pos[0], target[1] - r.pos[1]]);
            let new_cell = cell != r.last_cell;
            let turn = if new_cell {
                Some(self.noise.decide_slip())
            } else {
                None
            };
            let r = &mut self.robots[k];
            if let Some(t) = turn {
                r.slip_turn = t;
                r.last_cell = cell;
            }
            if r.slip_turn != 0 {
                let s = r.slip_turn as f64;
                dir = [-s * dir[1], s * dir[0]];
            }
            r.desired = [dir[0] * speed, dir[1] * speed];
            if rem < r.best_remaining - 0.5 * self.scn.grid.resolution() {
                if r.best_remaining.is_finite() {
                    self.last_progress = self.time;
                }
                r.best_remaining = rem;
            }
        }
        let mut commands: Vec<[f64; 2]> = self.robots.iter().map(|r| r.desired).collect();
        if self.execution.is_some() {
            self.execute_plan(rec, &mut commands);
        } else {
            self.yield_reactive(rec, &mut commands);
        }
        self.actuate(commands);
    }

    /// The paper's rule for every robot, lowest priority last, and today's safety stop.
    fn yield_reactive(&mut self, rec: &mut dyn Recorder, commands: &mut [[f64; 2]]) {
        let n = self.robots.len();
        let mut order: Vec<usize> = (0..n).filter(|&k| self.robots[k].phase.active()).collect();
        order.sort_by_key(|&k| self.robots[k].rank);
        let paths: Vec<Vec<[f64; 2]>> = (0..n)
            .map(|k| {
                let r = &self.robots[k];
                if !r.phase.active() {
                    Vec::new()
                } else {
                    let cells = (LOOKAHEAD_M / self.scn.grid.resolution()).ceil() as usize;
                    self.prep.nav.predicted_path(r.pos, self.plan_of(r), cells)
                }
            })
            .collect();
        for &b in &order {
            let higher: Vec<usize> = order
                .iter()
                .copied()
                .filter(|&a| a != b && self.outranks(a, b))
                .collect();
            self.yielding(rec, b, &higher, &paths, commands);
        }
        // The safety stop of the reactive rule: never drive into another robot (pairs closer
        // than the safety stop are among the broad phase's measured pairs).
        let before: Vec<[f64; 2]> = commands.to_vec();
        for &(a, b) in &self.measured {
            for (k, j) in [(a, b), (b, a)] {
                if !self.robots[k].phase.active() || !self.robots[j].phase.active() {
                    continue;
                }
                if let Some(d) = self.separation(k, j) {
                    let cu = unit(before[k]);
                    let u = unit([
                        self.robots[j].pos[0] - self.robots[k].pos[0],
                        self.robots[j].pos[1] - self.robots[k].pos[1],
                    ]);
                    if d < SAFETY_STOP && cu[0] * u[0] + cu[1] * u[1] > 0.2 {
                        commands[k] = [0.0, 0.0];
                    }
                }
            }
        }
    }

    /// Noise, the collision monitor, and the commands into the bodies.
    fn actuate(&mut self, commands: Vec<[f64; 2]>) {
        let n = self.robots.len();
        let tick = self.steps_per_control as f64 * self.scn.sim.dt;
        let mut noisy: Vec<[f64; 2]> = vec![[0.0, 0.0]; n];
        for k in 0..n {
            if self.robots[k].phase.active() {
                noisy[k] = self.noise.perturb(commands[k]);
            }
        }
        if self.scn.sim.safety {
            let mut near: Vec<Vec<usize>> = vec![Vec::new(); n];
            for &(i, j) in &self.measured {
                near[i].push(j);
                near[j].push(i);
            }
            for k in 0..n {
                if !self.robots[k].phase.active() {
                    continue;
                }
                let others: Vec<Obstacle> = near[k]
                    .iter()
                    .filter(|&&j| self.robots[j].phase.active())
                    .map(|&j| {
                        let v = noisy[j];
                        Obstacle {
                            centre: self.robots[j].pos,
                            radius: self.robots[j].radius
                                + (v[0] * v[0] + v[1] * v[1]).sqrt() * tick,
                        }
                    })
                    .collect();
                let r = &self.robots[k];
                let limited = safety::limit(&self.world, r.pos, r.radius, noisy[k], tick, &others);
                // A slip lasts until the robot enters a new cell; held by the monitor it never
                // would, so the slip ends when the monitor stops it.
                let (a, b) = (limited[0].hypot(limited[1]), noisy[k][0].hypot(noisy[k][1]));
                if self.robots[k].slip_turn != 0 && a < 0.5 * b {
                    self.robots[k].slip_turn = 0;
                }
                noisy[k] = limited;
            }
        }
        for k in 0..n {
            if !self.robots[k].phase.active() {
                continue;
            }
            let v = noisy[k];
            if let Some(body) = self.world.physics.bodies.get_mut(self.robots[k].body) {
                body.set_linvel(Vector::new(v[0] as Real, v[1] as Real), true);
            }
            let dt_c = self.steps_per_control as f64 * self.scn.sim.dt;
            if self.robots[k].status != YieldStatus::Driving {
                self.robots[k].report.yield_time_s += dt_c;
            }
        }
    }

    /// Whether robot `a` goes before robot `b`: by priority, unless the pair is inverted.
    fn outranks(&self, a: usize, b: usize) -> bool {
        if self.inverted.contains(&(a, b)) {
            false
        } else if self.inverted.contains(&(b, a)) {
            true
        } else {
            self.robots[a].rank < self.robots[b].rank
        }
    }

    /// Decides whether robot `b` yields to the robots `higher` (higher priority).
    ///
    /// Robot `b` is in conflict with a higher robot `a` when their surfaces are within the
    /// yield distance and either they are converging (closing speed of their intended
    /// velocities above [`CONVERGING_SPEED`]) or `b` stands within a disc's width of `a`'s
    /// predicted path (in its way). `b` waits while it is only converging; when it is in the
    /// way it clears it, driving to the nearest cell off the paths of every robot it is in the
    /// way of. `a` has *passed* once no conflict has held for [`RESUME_DELAY`] seconds, with
    /// the distance limit raised by [`YIELD_HYSTERESIS`] and the converging threshold lowered
    /// to [`PASSED_SPEED`] while `b` yields to it.
    fn yielding(
        &mut self,
        rec: &mut dyn Recorder,
        b: usize,
        higher: &[usize],
        paths: &[Vec<[f64; 2]>],
        commands: &mut [[f64; 2]],
    ) {
        let yd = self.scn.sim.yield_distance;
        let status = self.robots[b].status;
        let yielding_to = |x: usize| matches!(status, YieldStatus::Waiting(y) | YieldStatus::Clearing(y) if y == x);
        let mut conflicts: Vec<(usize, f64, bool)> = Vec::new(); // (robot, distance, b in its way)
        for &a in higher {
            let Some(d) = self.separation(a, b) else {
                continue;
            };
            let current = yielding_to(a) || matches!(status, YieldStatus::Clearing(_));
            if d >= if current { yd + YIELD_HYSTERESIS } else { yd } {
                continue;
            }
            let (ra, rb) = (&self.robots[a], &self.robots[b]);
            let u = unit([rb.pos[0] - ra.pos[0], rb.pos[1] - ra.pos[1]]);
            let rel = [rb.desired[0] - ra.desired[0], rb.desired[1] - ra.desired[1]];
            let closing = -(u[0] * rel[0] + u[1] * rel[1]);
            let in_way = dist_to_path(rb.pos, &paths[a]) < ra.radius + rb.radius + CLEAR_MARGIN;
            if closing
                > if current {
                    PASSED_SPEED
                } else {
                    CONVERGING_SPEED
                }
                || in_way
            {
                conflicts.push((a, d, in_way));
            }
        }
        if conflicts.is_empty() {
            if status != YieldStatus::Driving {
                let since = *self.robots[b].release_since.get_or_insert(self.time);
                if self.time - since >= RESUME_DELAY {
                    let r = &mut self.robots[b];
                    r.status = YieldStatus::Driving;
                    r.release_since = None;
                    r.clear_path.clear();
                    self.emit(rec, EventKind::Resume { robot: b });
                    return;
                }
                self.hold(b, commands);
            }
            return;
        }
        self.robots[b].release_since = None;
        let blocking: Vec<usize> = conflicts.iter().filter(|c| c.2).map(|c| c.0).collect();
        if let Some(&a) = blocking.first() {
            let clearing = matches!(status, YieldStatus::Clearing(_));
            let stale = self.time - self.robots[b].clear_planned_at >= REPLAN_CLEARING;
            if !clearing || stale || self.robots[b].clear_path.is_empty() {
                let path = match self.refuge(b, &blocking) {
                    Some(p) => p,
                    // No room to make way, while `a` outranks `b` by priority: swap them, so
                    // that `a` waits or makes way instead.
                    None if !self.inverted.contains(&(b, a)) => {
                        self.inverted.push((a, b));
                        let r = &mut self.robots[b];
                        r.status = YieldStatus::Driving;
                        r.clear_path.clear();
                        self.emit(rec, EventKind::GoFirst { robot: b, other: a });
                        return;
                    }
                    // Already swapped and still no room: back off, as far from `a` as it can.
                    None => self.back_off(b, a),
                };
                if status == YieldStatus::Driving {
                    self.robots[b].report.yield_events += 1;
                }
                if !clearing {
                    self.emit(rec, EventKind::ClearWay { robot: b, other: a });
                }
                let r = &mut self.robots[b];
                r.status = YieldStatus::Clearing(a);
                r.clear_path = path;
                r.clear_planned_at = self.time;
            }
        } else {
            let (a, d, _) = conflicts[0];
            if status == YieldStatus::Driving {
                let r = &mut self.robots[b];
                r.report.yield_events += 1;
                self.emit(
                    rec,
                    EventKind::Yield {
                        robot: b,
                        other: a,
                        distance: d,
                    },
                );
            }
            if !matches!(status, YieldStatus::Clearing(_)) {
                self.robots[b].status = YieldStatus::Waiting(a);
            }
        }
        self.hold(b, commands);
    }

    /// The command of a yielding robot: stopped, or following its way out (pure pursuit of
    /// the first waypoint at least half a metre ahead; waypoints passed are dropped).
    fn hold(&mut self, b: usize, commands: &mut [[f64; 2]]) {
        let speed = self.scn.sim.max_speed;
        let reach = (0.5 * self.scn.grid.resolution()).max(0.5);
        let r = &mut self.robots[b];
        while r.clear_path.len() > 1 && dist(r.clear_path[0], r.pos) < reach {
            r.clear_path.remove(0);
        }
        commands[b] = match r.clear_path.first() {
            Some(&p) if dist(p, r.pos) > 0.05 => {
                let u = unit([p[0] - r.pos[0], p[1] - r.pos[1]]);
                let s = speed.min(dist(p, r.pos) * 2.0);
                [u[0] * s, u[1] * s]
            }
            _ => [0.0, 0.0],
        };
    }

    /// A way for robot `b` to back off from robot `a`: to the cell within [`CLEAR_AHEAD_M`] of
    /// `b`, reached without passing through a robot, that is farthest from `a`.
    fn back_off(&self, b: usize, a: usize) -> Vec<[f64; 2]> {
        let rb = &self.robots[b];
        let pa = self.robots[a].pos;
        let res = self.scn.grid.resolution();
        let mut impassable = vec![false; self.scn.grid.len()];
        for (k, r) in self.robots.iter().enumerate() {
            if k != b && r.phase.active() {
                self.prep
                    .nav
                    .stamp(&mut impassable, &[r.pos], r.radius + rb.radius + 0.1);
            }
        }
        let max_cells = (CLEAR_AHEAD_M * CLEAR_AHEAD_M / (res * res)) as usize;
        let best = std::cell::Cell::new((dist(rb.pos, pa), usize::MAX));
        let _ = self.prep.nav.search(
            rb.pos,
            |i| !impassable[i],
            |i| {
                let d = dist(self.prep.nav.center(i), pa);
                if d > best.get().0 {
                    best.set((d, i));
                }
                false
            },
            max_cells,
        );
        match best.get().1 {
            usize::MAX => Vec::new(),
            goal => self
                .prep
                .nav
                .search(rb.pos, |i| !impassable[i], |i| i == goal, max_cells)
                .unwrap_or_default(),
        }
    }

    /// A way for robot `b` out of the paths of the robots `blocking`: the nearest admissible
    /// cell (by breadth-first search) whose centre keeps `b`'s disc clear of their predicted
    /// paths (up to [`CLEAR_AHEAD_M`] ahead) by [`CLEAR_MARGIN`], and of every other robot,
    /// reached without passing through another robot; `None` when there is none.
    fn refuge(&self, b: usize, blocking: &[usize]) -> Option<Vec<[f64; 2]>> {
        let rb = &self.robots[b];
        let res = self.scn.grid.resolution();
        let n = self.scn.grid.len();
        let ahead = (CLEAR_AHEAD_M / res).ceil() as usize;
        let mut forbidden = vec![false; n];
        let mut impassable = vec![false; n];
        for &a in blocking {
            let ra = &self.robots[a];
            let full = self
                .prep
                .nav
                .predicted_path(ra.pos, self.plan_of(ra), ahead);
            self.prep
                .nav
                .stamp(&mut forbidden, &full, ra.radius + rb.radius + CLEAR_MARGIN);
        }
        for (k, r) in self.robots.iter().enumerate() {
            if k == b || !r.phase.active() {
                continue;
            }
            self.prep
                .nav
                .stamp(&mut impassable, &[r.pos], r.radius + rb.radius + 0.1);
            self.prep.nav.stamp(
                &mut forbidden,
                &[r.pos],
                r.radius + rb.radius + CLEAR_MARGIN,
            );
        }
        let max_cells = (4.0 * CLEAR_AHEAD_M * CLEAR_AHEAD_M / (res * res)) as usize;
        self.prep
            .nav
            .search(rb.pos, |i| !impassable[i], |i| !forbidden[i], max_cells)
    }
}

fn unit(v: [f64; 2]) -> [f64; 2] {
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if n < 1e-12 {
        [0.0, 0.0]
    } else {
        [v[0] / n, v[1] / n]
    }
}
