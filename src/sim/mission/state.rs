//! What the mission *is*, apart from how a tick changes it (as Rapier keeps its sets apart from
//! its pipeline): the Rapier world, the building as it is now, the plans in force, the team,
//! the victims, the clock, the events still to come and the measures so far.

use std::collections::VecDeque;
use std::sync::Arc;

use super::building::Building;
use super::prepared::Prepared;
use super::robot::{Leg, Robot, RobotState};
use crate::plans::{GoalPlan, Plans};
use crate::scenario::{GoalSpec, NoiseConfig, Scenario, ScenarioEvent};
use crate::sim::controller::Navigator;
use crate::sim::noise::Noise;
use crate::sim::recorder::Recorder;
use crate::sim::world::World;
use crate::sim::{Event, EventKind, RobotReport, YieldStatus};

/// What became of a victim.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum VictimStatus {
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
pub(crate) struct Victim {
    /// Its name, where it was found (or set down) and its priority.
    pub spec: GoalSpec,
    /// Where it is (where it was put down, or its carrier's position).
    pub pos: [f64; 2],
    pub status: VictimStatus,
    /// When the robots were told of it.
    pub found_at: f64,
    /// The robot that saw it (`[knowledge]`), if one did.
    pub found_by: Option<usize>,
    /// Whether its plan is its own: false for a victim found where no admissible cell is within
    /// the pick-up radius (inside rubble), which keeps a placeholder until a change of map lets
    /// it be planned.
    pub planned: bool,
}

/// The simulated clock.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Clock {
    /// Simulated seconds.
    pub time: f64,
    /// Control ticks done.
    pub step: u64,
    /// Physics steps a control tick.
    pub steps_per_control: usize,
}

/// What the building's changes still hold for the mission.
#[derive(Debug, Default)]
pub(crate) struct Agenda {
    /// Scenario events still to come, in time order.
    pub pending: VecDeque<ScenarioEvent>,
    /// Victims found and not yet reported to the robots: (time they are told, victim).
    pub unreported: Vec<(f64, GoalSpec)>,
    /// Cells of collapses that wait for the robots near them to leave (one batch each).
    pub deferred: Vec<Vec<usize>>,
}

/// The measures of the run so far.
#[derive(Debug, Default)]
pub(crate) struct Measures {
    pub robot_contacts: u32,
    pub min_separation: Option<f64>,
    /// Separation of every pair of robots after the last physics step (`n * n`, symmetric).
    pub separations: Vec<Option<f64>>,
    /// Pairs measured in the last physics step (the broad phase's survivors), sorted.
    pub measured: Vec<(usize, usize)>,
}

/// The mission's world state.
pub(crate) struct MissionState<'a> {
    /// The scenario, an input.
    pub scn: &'a Scenario,
    /// The building as it is now.
    pub building: Building<'a>,
    /// The plans in force: the plans given, each goal's replaced once a change moves it.
    pub plans: Plans,
    pub world: World,
    /// Walls and navigator of the building as it is now.
    pub prep: Arc<Prepared>,
    pub noise: Noise,
    pub robots: Vec<Robot>,
    pub victims: Vec<Victim>,
    pub clock: Clock,
    pub seed: u64,
    pub time_limit: f64,
    pub measures: Measures,
    /// Last time a robot made progress (the watchdog).
    pub last_progress: f64,
    pub agenda: Agenda,
    /// A round of assignment is due (a robot dropped its victims, or something changed).
    pub round_due: bool,
    /// Description of each scenario event as it happened.
    pub event_log: Vec<String>,
    /// Why the mission cannot go on (the plans could not be solved again after a change).
    pub abort: Option<String>,
    /// Under `[knowledge]`: the true building as it is now (the scenario's `knowledge.truth`
    /// until an event changes it; `building` is then what the team believes), and the
    /// exploration's state.
    pub truth: Option<std::borrow::Cow<'a, crate::map::OccupancyGrid>>,
    pub explore: Option<super::explore::Exploration>,
}

impl<'a> MissionState<'a> {
    /// The world at the start: one disc per robot at its start, on its first trip.
    pub fn new(
        scn: &'a Scenario,
        plans: &'a Plans,
        prep: Arc<Prepared>,
        seed: u64,
        noise: NoiseConfig,
        time_limit: f64,
    ) -> Self {
        let mut world = World::with_walls(prep.world_walls().to_vec(), scn.sim.dt);
        let robots = (0..scn.robots.len())
            .map(|k| first_robot(scn, plans, &prep, &mut world, k))
            .collect();
        let n = scn.robots.len();
        let steps_per_control =
            ((1.0 / scn.sim.control_rate) / scn.sim.dt).round().max(1.0) as usize;
        let mut st = Self {
            noise: Noise::new(noise, seed),
            world,
            robots,
            victims: scn
                .victims
                .iter()
                .map(|v| Victim {
                    spec: v.clone(),
                    pos: v.position,
                    status: VictimStatus::Waiting,
                    found_at: 0.0,
                    found_by: None,
                    planned: true,
                })
                .collect(),
            clock: Clock {
                time: 0.0,
                step: 0,
                steps_per_control,
            },
            seed,
            time_limit,
            measures: Measures {
                separations: vec![None; n * n],
                ..Default::default()
            },
            last_progress: 0.0,
            agenda: Agenda {
                pending: scn.events.iter().cloned().collect(),
                // Under [knowledge] the reported victims are told at time 0, as found ones.
                unreported: scn
                    .knowledge
                    .iter()
                    .flat_map(|k| k.victims.iter().filter(|v| v.1).map(|v| (0.0, v.0.clone())))
                    .collect(),
                ..Default::default()
            },
            // Under [knowledge] the first round sends the robots exploring.
            round_due: scn.knowledge.is_some(),
            event_log: if prep.everyone_out_first {
                vec![
                    "0.00 s: the first trips admit no joint plan: every robot goes out first"
                        .into(),
                ]
            } else {
                Vec::new()
            },
            abort: None,
            truth: scn
                .knowledge
                .as_ref()
                .map(|k| std::borrow::Cow::Borrowed(&k.truth)),
            explore: scn
                .knowledge
                .as_ref()
                .map(|k| super::explore::Exploration::new(scn, k)),
            scn,
            building: Building::new(scn),
            plans: plans.clone(),
            prep,
        };
        if st.explore.is_some() {
            super::explore::monitor_sensed_walls(&mut st);
        }
        st
    }

    /// The true building as it is now: the map (with the events so far); under `[knowledge]`
    /// not what the team plans on.
    pub fn true_grid(&self) -> &crate::map::OccupancyGrid {
        match &self.truth {
            Some(t) => t,
            None => self.building.grid(),
        }
    }

    /// Whether the true building's unknown cells are free.
    pub fn true_unknown_is_free(&self) -> bool {
        match &self.scn.knowledge {
            Some(k) => k.truth_unknown_is_free,
            None => self.scn.unknown_is_free,
        }
    }

    /// The navigator of the building as it is now.
    pub fn nav(&self) -> &Navigator {
        &self.prep.nav
    }

    /// Simulated seconds.
    pub fn time(&self) -> f64 {
        self.clock.time
    }

    /// Seconds of one control tick.
    pub fn tick_seconds(&self) -> f64 {
        self.clock.steps_per_control as f64 * self.scn.sim.dt
    }

    /// Sends `kind` to the recorder, at the current time.
    pub fn emit(&self, rec: &mut dyn Recorder, kind: EventKind) {
        rec.event(&Event {
            time: self.clock.time,
            step: self.clock.step,
            kind,
        });
    }

    /// Adds a line to the report's event log, at the current time.
    pub fn log(&mut self, line: std::fmt::Arguments<'_>) {
        self.event_log
            .push(format!("{:.2} s: {line}", self.clock.time));
    }

    /// The plan robot `k` follows now: its next victim's, or its exit's.
    pub fn plan_of(&self, k: usize) -> &GoalPlan {
        let r = &self.robots[k];
        match (r.to_victim(), r.trip.first()) {
            (true, Some(&v)) => &self.plans.victims[v],
            _ => &self.plans.exits[r.exit],
        }
    }

    /// Shortest remaining path length to robot `k`'s current goal (for the watchdog).
    pub fn remaining_of(&self, k: usize) -> f64 {
        self.plan_of(k)
            .distance(self.nav().cell_at(self.robots[k].pos))
    }

    /// Surface-to-surface distance of two robots under control, as measured after the last
    /// physics step (robots only move in physics steps).
    pub fn separation(&self, i: usize, j: usize) -> Option<f64> {
        if !self.robots[i].active() || !self.robots[j].active() {
            return None;
        }
        self.measures.separations[i * self.robots.len() + j]
    }

    /// Surface distance up to which robot pairs are measured: beyond it no rule of the
    /// mission looks at a pair (yielding with its hysteresis, the safety stop, the collision
    /// monitor, the plan's clearance test).
    pub fn measure_range(&self) -> f64 {
        self.scn.sim.yield_distance + super::reactive::YIELD_HYSTERESIS + 1.0
    }

    /// Whether exit `e` still stands on an admissible cell.
    pub fn exit_usable(&self, e: usize) -> bool {
        self.nav().admissible(self.plans.exits[e].mdp.goal())
    }

    /// The usable exit of lowest expected cost from flat cell `cell`.
    pub fn best_exit_from(&self, cell: usize) -> Option<usize> {
        let usable: Vec<bool> = (0..self.plans.exits.len())
            .map(|e| self.exit_usable(e))
            .collect();
        crate::tasks::best_exit(&self.plans.exits, &usable, cell).map(|e| e.0)
    }

    /// Names of victims `v` (the scenario's, then those found).
    pub fn victim_name(&self, v: usize) -> &str {
        &self.victims[v].spec.name
    }
}

/// Robot `k` at its start, on its first trip.
fn first_robot(
    scn: &Scenario,
    plans: &Plans,
    prep: &Prepared,
    world: &mut World,
    k: usize,
) -> Robot {
    let r = &scn.robots[k];
    let (body, collider) = world.add_robot(r.start, r.radius);
    let rank = scn
        .sim
        .priority
        .iter()
        .position(|n| n == &r.name)
        .unwrap_or(usize::MAX);
    let (trip, exit) = crate::tasks::first_trip(scn, plans, &prep.trips, k);
    let leg = if trip.is_empty() {
        Leg::ToExit
    } else {
        Leg::ToVictim
    };
    let mut robot = Robot {
        name: r.name.clone(),
        radius: r.radius,
        rank,
        body,
        collider,
        state: RobotState::Driving {
            leg,
            status: YieldStatus::Driving,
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
        best_remaining: f64::INFINITY,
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
            trips: Vec::new(),
            idle_scans: None,
            wait_s: None,
        },
        external: false,
        explore_target: None,
    };
    robot.begin_trip();
    robot
}
