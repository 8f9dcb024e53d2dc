//! The mission: the world state ([`state`]) and the tick, a short pipeline of phases, each in
//! its own file, run in this order by [`Mission::tick`]:
//!
//! | # | phase | file |
//! |---|---|---|
//! | 1 | the building: events due, collapse cells closing, victims reported | `events.rs` |
//! | 2 | trips: pick-ups and drops | `tasks.rs` |
//! | 3 | intent: slips, progress, the policy's command | `intent.rs` |
//! | 4 | coordination: who waits for whom ([`coordinator`]: `reactive.rs`, `planned.rs`) | |
//! | 5 | actuation: noise, the collision monitor, the bodies | `actuation.rs` |
//! | 6 | recording: the frame to the recorder; the lidars' scans due (`[sensing]`) | `frame.rs`, `sense.rs` |
//! | 7 | the end: outcome, time limit, watchdog | `outcome.rs` |
//! | 8 | physics: Rapier's steps, then contacts, clearances, separations | `measure.rs` |
//!
//! What a robot goes for (rounds of tasks, [`tasks::Targets`]) is kept apart from how the team
//! moves there (the [`coordinator::Coordinator`]).

mod actuation;
mod building;
mod comm;
mod coordinator;
mod events;
mod explore;
mod frame;
mod intent;
mod joint;
mod measure;
mod outcome;
mod planned;
mod prepared;
mod reactive;
mod robot;
mod sense;
mod state;
mod tasks;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use self::coordinator::Coordinator;
use self::state::MissionState;
use super::recorder::{Recorder, Scene};
use super::{EventKind, Frame, MissionReport};
use crate::plans::Plans;
use crate::scenario::{NoiseConfig, Scenario};

pub use joint::{plan_coordination, plan_coordination_with, plan_from, PlanState};
pub use outcome::End;
pub use planned::{CLEAR_GAP, REPLAN_AFTER, REPLAN_MEMORY, REPLAN_WAIT};
pub use prepared::{Prepared, Start};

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
    pub cancel: Option<Arc<AtomicBool>>,
    /// What depends only on the scenario and its plans, built once for many runs of it (a
    /// batch): `None` builds it in [`Mission::new`] (and so does a mission with `external`
    /// robots, whose joint plan leaves them out).
    pub prepared: Option<Arc<Prepared>>,
    /// Robots (indices) driven from outside, by [`Mission::set_command`] (a learning
    /// environment's agents): the joint plans and the rounds leave them out, the others'
    /// collision monitor keeps off their discs, and their trips, pick-ups, exits, noise,
    /// contacts and reports are as any robot's.
    pub external: Vec<usize>,
}

/// A robot as a learning environment observes it ([`Mission::robot_now`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotNow {
    /// Position, world metres.
    pub position: [f64; 2],
    /// Velocity, m/s.
    pub velocity: [f64; 2],
    /// Where it is going: its next victim, or its exit; `None` once outside, failed or trapped.
    pub goal: Option<[f64; 2]>,
    /// Victims it carries.
    pub carried: usize,
    /// In the building with its disc.
    pub inside: bool,
    /// Out through an exit.
    pub exited: bool,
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

/// Told when the tick calls into Rapier and when it is back ([`Mission::tick_probed`]): its
/// steps, and its body writes (a benchmark counts allocations in and out of Rapier with it).
pub trait Probe {
    /// `true` just before a call into Rapier, `false` just after it.
    fn rapier(&mut self, starting: bool);
}

impl Probe for () {
    fn rapier(&mut self, _: bool) {}
}

/// Buffers the tick reuses (no allocation per tick in steady state).
#[derive(Default)]
struct Buffers {
    commands: Vec<[f64; 2]>,
    actuation: actuation::Actuation,
    broad: measure::BroadPhase,
    frame: Frame,
}

/// A rescue mission in a Rapier world.
///
/// [`Mission::run`] runs it to its end. A caller that steps it itself (a viewer, a learning
/// environment, a benchmark) calls [`Mission::start`], then [`Mission::tick`] until it returns
/// an [`End`], then [`Mission::finish`]:
///
/// ```
/// use rescue_sim::plans::Plans;
/// use rescue_sim::scenario::Scenario;
/// use rescue_sim::sim::{End, Mission, MissionOptions, NoopRecorder};
///
/// let scn = Scenario::paper().unwrap();
/// let plans = Plans::solve(&scn).unwrap();
/// let mut mission = Mission::new(&scn, &plans, MissionOptions::default());
/// let mut rec = NoopRecorder;
/// mission.start(&mut rec);
/// let mut ticks = 0;
/// while mission.tick(&mut rec).is_none() {
///     ticks += 1; // one control tick (0.1 s): read the state, change nothing
/// }
/// assert_eq!(mission.end(), Some(&End::Success));
/// let report = mission.finish(&mut rec);
/// assert!(report.success && ticks > 1000);
/// ```
pub struct Mission<'a> {
    st: MissionState<'a>,
    coord: Box<dyn Coordinator + 'a>,
    /// Why no joint plan could be made (the run fails at once with it).
    unplannable: Option<String>,
    speed: Option<f64>,
    cancel: Option<Arc<AtomicBool>>,
    buf: Buffers,
    /// The robots driven from outside, and their commands.
    external: Vec<usize>,
    external_commands: Vec<[f64; 2]>,
    /// The lidars, when the scenario has `[sensing]`.
    sensing: Option<sense::Sensing>,
    wall_start: Instant,
    started: bool,
    end: Option<End>,
}

impl<'a> Mission<'a> {
    /// Builds the world: walls from the scenario's raw map, one disc per robot at its start.
    pub fn new(scn: &'a Scenario, plans: &'a Plans, opts: MissionOptions) -> Self {
        let mut external = opts.external.clone();
        external.retain(|&k| k < scn.robots.len());
        external.sort_unstable();
        external.dedup();
        let prep = match (&opts.prepared, external.is_empty()) {
            (Some(p), true) => p.clone(),
            (_, true) => Arc::new(Prepared::new(scn, plans)),
            (_, false) => Arc::new(Prepared::without(scn, plans, &external)),
        };
        let (coord, unplannable): (Box<dyn Coordinator>, _) = match prep.start() {
            Start::Reactive => (Box::new(reactive::Reactive::new(scn.robots.len())), None),
            Start::Planned { coordination, .. } if scn.knowledge.is_some() => (
                Box::new(planned::Planned::new(
                    coordination.clone(),
                    explore::ExploreRounds::default(),
                )),
                None,
            ),
            Start::Planned { coordination, .. } => (
                Box::new(planned::Planned::new(
                    coordination.clone(),
                    tasks::TaskRounds,
                )),
                None,
            ),
            Start::Fails(why) => (Box::new(coordinator::NoPlan), Some(why.to_string())),
        };
        let st_seed = opts.seed.unwrap_or(scn.sim.seed);
        let mut st = MissionState::new(
            scn,
            plans,
            prep,
            st_seed,
            opts.noise.unwrap_or(scn.sim.noise),
            opts.time_limit.unwrap_or(scn.sim.time_limit),
        );
        for &k in &external {
            st.robots[k].external = true;
        }
        Self {
            external_commands: vec![[0.0, 0.0]; scn.robots.len()],
            external,
            st,
            coord,
            unplannable,
            speed: opts.speed.filter(|s| s.is_finite() && *s > 0.0),
            cancel: opts.cancel,
            buf: Buffers::default(),
            sensing: scn.sensing.map(|c| sense::Sensing::new(c, scn, st_seed)),
            wall_start: Instant::now(),
            started: false,
            end: None,
        }
    }

    /// The last lidar scan of every robot, by robot index (`[sensing]`; empty without it, and
    /// a robot's scan is empty until its first).
    pub fn scans(&self) -> &[crate::sensing::Scan] {
        self.sensing.as_ref().map_or(&[], |s| s.scans())
    }

    /// Sets the command of robot `robot`, driven from outside ([`MissionOptions::external`]):
    /// a world-frame velocity, m/s, scaled down to `sim.max_speed` when faster (a NaN counts
    /// as 0), used from the next tick until set again. Ignored for any other robot.
    pub fn set_command(&mut self, robot: usize, v: [f64; 2]) {
        if !self.external.contains(&robot) {
            return;
        }
        let v = [
            if v[0].is_finite() { v[0] } else { 0.0 },
            if v[1].is_finite() { v[1] } else { 0.0 },
        ];
        let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
        let max = self.st.scn.sim.max_speed;
        self.external_commands[robot] = if speed > max {
            [v[0] * max / speed, v[1] * max / speed]
        } else {
            v
        };
    }

    /// What robot `k` is doing now, as a learning environment observes it.
    pub fn robot_now(&self, k: usize) -> RobotNow {
        let r = &self.st.robots[k];
        let goal = r.active().then(|| self.st.plan_of(k).position);
        RobotNow {
            position: r.pos,
            velocity: r.vel,
            goal,
            carried: r.carrying.len(),
            inside: r.inside(),
            exited: r.state == robot::RobotState::Exited,
        }
    }

    /// The mission's time limit, seconds.
    pub fn time_limit(&self) -> f64 {
        self.st.time_limit
    }

    /// The team's belief map (`[sensing]`), built from every scan so far.
    pub fn belief(&self) -> Option<&crate::sensing::BeliefMap> {
        self.sensing.as_ref().map(|s| s.belief())
    }

    /// With `knowledge.comm = "range"`, robot `k`'s own map (its scans and what it merged from
    /// robots in range); `None` otherwise.
    pub fn robot_map(&self, k: usize) -> Option<&crate::sensing::BeliefMap> {
        self.st
            .explore
            .as_ref()
            .and_then(|x| x.own.as_ref())
            .and_then(|o| o.maps.get(k))
    }

    /// The wall rectangles of the world.
    pub fn walls(&self) -> &[super::world::Rect] {
        &self.st.world.walls
    }

    /// Distance from `p` to the nearest true wall, and to the nearest wall the collision
    /// monitor sees (under `[knowledge]` the walls the team has sensed; else the same), metres,
    /// infinite beyond [`super::world::WALL_QUERY_RANGE`].
    pub fn wall_distances(&self, p: [f64; 2]) -> (f64, f64) {
        (
            self.st.world.wall_distance(p),
            self.st.world.monitor_wall_distance(p),
        )
    }

    /// Surface distance up to which robot pairs are measured (see `measure.rs`).
    pub fn measure_range(&self) -> f64 {
        self.st.measure_range()
    }

    /// Simulated seconds.
    pub fn time(&self) -> f64 {
        self.st.time()
    }

    /// How the mission ended, once it has.
    pub fn end(&self) -> Option<&End> {
        self.end.as_ref()
    }

    /// Runs the mission to success, failure, deadlock or the time limit.
    pub fn run(mut self, rec: &mut dyn Recorder) -> MissionReport {
        self.start(rec);
        while self.tick(rec).is_none() {}
        self.finish(rec)
    }

    /// Hands the scene to the recorder and measures the start; a mission without a joint plan
    /// ends here.
    pub fn start(&mut self, rec: &mut dyn Recorder) {
        if self.started {
            return;
        }
        self.started = true;
        self.wall_start = Instant::now();
        rec.scene(&Scene {
            scenario: self.st.scn,
            plans: &self.st.plans,
            walls: &self.st.world.walls,
            coordination: self.coord.joint_plan(),
        });
        self.buf.broad.measure(&mut self.st);
        if let Some(why) = self.unplannable.clone() {
            self.conclude(rec, End::failure(why));
        }
    }

    /// One control tick, the phases in order (see the module's table); returns how the mission
    /// ended, once it has.
    pub fn tick(&mut self, rec: &mut dyn Recorder) -> Option<&End> {
        self.tick_probed(rec, &mut ())
    }

    /// [`Mission::tick`], telling `probe` when the tick calls into Rapier (its steps, its body
    /// writes) and when it is back.
    pub fn tick_probed(&mut self, rec: &mut dyn Recorder, probe: &mut dyn Probe) -> Option<&End> {
        self.start(rec);
        if self.end.is_none() {
            let st = &mut self.st;
            events::apply(st, rec);
            tasks::advance_trips(st, &mut *self.coord, rec);
            intent::intend(st, self.coord.uses_policy(), &mut self.buf.commands);
            self.coord.steer(st, &mut self.buf.commands, rec);
            for &k in &self.external {
                self.buf.commands[k] = self.external_commands[k];
            }
            self.buf.actuation.actuate(st, &self.buf.commands, probe);
            rec.frame(frame::fill(&mut self.buf.frame, st));
            if let Some(s) = &mut self.sensing {
                let scanned = s.sense(st, &self.buf.frame, rec);
                explore::after_scans(st, s, scanned, rec);
            }
            match self.judge() {
                Some(end) => self.conclude(rec, end),
                None => {
                    self.pace();
                    self.physics(rec, probe);
                }
            }
        }
        self.end.as_ref()
    }

    /// Phase 7: the mission's own end, an interruption, the time limit, the watchdog.
    fn judge(&self) -> Option<End> {
        let interrupted = self
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed));
        outcome::outcome(&self.st)
            .or_else(|| {
                interrupted.then(|| End::failure(format!("interrupted at {:.1} s", self.st.time())))
            })
            .or_else(|| outcome::time_limit(&self.st))
            .or_else(|| outcome::watchdog(&self.st))
    }

    /// Phase 8: the physics steps of one control tick, each measured (the last one whole, for
    /// the coordinators and the frame; the others for the smallest clearances and separations).
    fn physics(&mut self, rec: &mut dyn Recorder, probe: &mut dyn Probe) {
        let dt = self.st.scn.sim.dt;
        let steps = self.st.clock.steps_per_control;
        for k in 0..steps {
            probe.rapier(true);
            let started = self.st.world.step();
            probe.rapier(false);
            self.st.clock.time += dt;
            measure::contacts(&mut self.st, rec, &started);
            if k + 1 == steps {
                self.buf.broad.measure(&mut self.st);
            } else {
                self.buf.broad.measure_inner(&mut self.st);
            }
        }
        self.st.clock.step += 1;
    }

    /// Sleeps until the wall clock catches up with `speed` times simulated time.
    fn pace(&self) {
        if let Some(speed) = self.speed {
            let due = std::time::Duration::from_secs_f64(self.st.time() / speed);
            if let Some(wait) = due.checked_sub(self.wall_start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
    }

    fn conclude(&mut self, rec: &mut dyn Recorder, end: End) {
        let kind = match &end {
            End::Success => EventKind::Success,
            End::Failure { reason, .. } => EventKind::Failure {
                reason: reason.clone(),
            },
        };
        self.st.emit(rec, kind);
        self.end = Some(end);
    }

    /// The report of the mission (ended, or as far as it went), handed to the recorder too.
    pub fn finish(mut self, rec: &mut dyn Recorder) -> MissionReport {
        let end = self
            .end
            .clone()
            .unwrap_or_else(|| End::failure(format!("stopped at {:.1} s", self.st.time())));
        let mut report =
            outcome::report(&mut self.st, &end, self.wall_start.elapsed().as_secs_f64());
        self.coord.fill_report(&self.st, &mut report);
        if let Some(s) = &self.sensing {
            let x = s.report();
            report.explored = Some(x.explored);
            (report.t50_s, report.t90_s, report.t99_s) = (x.t50_s, x.t90_s, x.t99_s);
            for (r, idle) in report.robots.iter_mut().zip(x.idle_scans) {
                r.idle_scans = idle;
            }
        }
        rec.finish(&report);
        report
    }
}
