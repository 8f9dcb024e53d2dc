//! The simulation: a rescue mission in a Rapier world of disc robots.
//!
//! A [`Mission`] is a world state (its building, plans, team, victims, clock) and a tick of
//! phases run in order (`mission/mod.rs` lists them): building events, pick-ups and drops, each
//! robot's intent from its plan, coordination (planned by default: LaCAM joint plans executed
//! through a temporal plan graph, replanned after rounds; or the paper's reactive rule, with
//! parry's distance queries deciding who yields), actuation (seeded noise, the collision
//! monitor), then Rapier's steps and the measures (contacts, clearances, separations).
//!
//! The simulation never calls a viewer: [`Mission::run`] hands [`Frame`]s and [`Event`]s to a
//! [`Recorder`] (its own trait, [`recorder`]), which may stream them to Rerun (`crate::viz`), keep
//! them in memory, or drop them. Each event has one text, [`Event::display`] with the
//! scenario's [`Names`], which the event log, Rerun's text log and the demo print.

mod controller;
mod event_text;
mod mission;
pub mod noise;
pub mod recorder;
mod report;
pub mod safety;
pub mod world;

pub use controller::{dist, dist_to_path, Navigator};
pub use event_text::{EventText, Names};
pub use mission::{
    plan_coordination, plan_coordination_with, plan_from, run_seeds, End, Mission, MissionOptions,
    PlanState, Prepared, Probe, RobotNow, Start, CLEAR_GAP, REPLAN_AFTER, REPLAN_MEMORY,
    REPLAN_WAIT,
};
pub use recorder::{MemoryRecorder, NoopRecorder, Recorder, Scene};
pub use report::{
    f64_or_infinity, BatchReport, MissionReport, RobotReport, TableStyle, TripReport, VictimReport,
    ROBOT_COLUMNS,
};

/// The unit vector of `v` (zero for a vector shorter than 1e-12).
pub(crate) fn geom_unit(v: [f64; 2]) -> [f64; 2] {
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if n < 1e-12 {
        [0.0, 0.0]
    } else {
        [v[0] / n, v[1] / n]
    }
}

/// A robot's phase in the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Driving to the next victim of its trip.
    ToVictim,
    /// Driving to its exit (carrying its victims, or with nothing left to do).
    ToExit,
    /// Outside the building (it may go back in for another trip).
    Exited,
    /// Stopped for good inside the building (a `robot_failure` event).
    Failed,
    /// Cut off from every exit by a change of map: it holds still where it is, with what it
    /// carries, until a later change (a `clear`) opens a way to an exit again.
    Trapped,
}

impl Phase {
    /// snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::ToVictim => "to_victim",
            Phase::ToExit => "to_exit",
            Phase::Exited => "exited",
            Phase::Failed => "failed",
            Phase::Trapped => "trapped",
        }
    }

    /// Driving in the building under control (to a victim or to an exit).
    pub fn active(self) -> bool {
        matches!(self, Phase::ToVictim | Phase::ToExit)
    }
}

/// What a robot is doing about the other robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum YieldStatus {
    /// Driving its policy.
    Driving,
    /// Stopped for a robot of higher priority (its index).
    Waiting(usize),
    /// Moving out of the way of a robot of higher priority (its index).
    Clearing(usize),
}

impl YieldStatus {
    /// snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            YieldStatus::Driving => "driving",
            YieldStatus::Waiting(_) => "waiting",
            YieldStatus::Clearing(_) => "clearing",
        }
    }
}

/// One robot's state in a [`Frame`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobotView {
    /// Index in the scenario.
    pub index: usize,
    /// Position, world metres.
    pub position: [f64; 2],
    /// Velocity, m/s.
    pub velocity: [f64; 2],
    /// Phase.
    pub phase: Phase,
    /// Yielding status.
    pub status: YieldStatus,
    /// Distance from the disc's surface to the nearest wall, metres.
    pub wall_clearance: f64,
}

/// The state of the mission at one control tick.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// Control tick number.
    pub step: u64,
    /// Simulated time, seconds.
    pub time: f64,
    /// Robots in the building, failed ones included (robots outside are left out).
    pub robots: Vec<RobotView>,
    /// Victim positions (carried victims move with their robot); `None` once rescued. Victims
    /// found during the mission are appended when the robots are told of them.
    pub victims: Vec<Option<[f64; 2]>>,
    /// Surface-to-surface distance of every pair of robots in the building: (i, j, metres).
    pub separations: Vec<(usize, usize, f64)>,
}

/// Something that happened.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    /// A robot picked up its victim.
    PickedUp {
        /// Robot index.
        robot: usize,
        /// Victim index.
        victim: usize,
    },
    /// A robot stopped for a robot of higher priority.
    Yield {
        /// The robot that stops.
        robot: usize,
        /// The robot it stops for.
        other: usize,
        /// Surface distance, metres.
        distance: f64,
    },
    /// A robot moves out of the way of a robot of higher priority.
    ClearWay {
        /// The robot that moves away.
        robot: usize,
        /// The robot it makes way for.
        other: usize,
    },
    /// A robot in the way of a robot of higher priority found no room to clear it, so the two
    /// swap priority until they are apart.
    GoFirst {
        /// The robot that now goes first.
        robot: usize,
        /// The robot that now yields to it.
        other: usize,
    },
    /// Planned coordination: a robot holds at its stop until another robot, planned through
    /// the next stop's neighbourhood before it, has moved on.
    Hold {
        /// The robot that holds.
        robot: usize,
        /// The robot it holds for.
        other: usize,
        /// Where it holds, world metres.
        at: [f64; 2],
    },
    /// Planned coordination: the robots were planned again because a robot left its route.
    Replanned {
        /// The robot that left its route.
        robot: usize,
    },
    /// A robot that was yielding drives on.
    Resume {
        /// Robot index.
        robot: usize,
    },
    /// A robot touched a wall.
    WallContact {
        /// Robot index.
        robot: usize,
    },
    /// Two robots touched.
    RobotContact {
        /// One robot.
        a: usize,
        /// The other.
        b: usize,
    },
    /// A victim is out: its robot left through an exit with it.
    Rescued {
        /// Victim index.
        victim: usize,
        /// Robot index.
        robot: usize,
    },
    /// A round of assignment gave a robot a new trip.
    Assigned {
        /// Robot index.
        robot: usize,
        /// Victims to pick up, in order.
        victims: Vec<usize>,
        /// Exit after them.
        exit: usize,
    },
    /// A robot outside went back in through an exit for another trip.
    Reentered {
        /// Robot index.
        robot: usize,
        /// Exit index.
        exit: usize,
    },
    /// A `collapse` event: cells became blocked (those a robot stood near close later).
    Collapse {
        /// Cells blocked now.
        cells: usize,
        /// Cells that close once the robots near them have left.
        deferred: usize,
    },
    /// Cells of a collapse that waited for robots to leave them became blocked.
    CellsClosed {
        /// Cells.
        cells: usize,
    },
    /// A `clear` event: cells became free.
    Clear {
        /// Cells.
        cells: usize,
    },
    /// The robots were told of a victim found during the mission.
    VictimFound {
        /// Victim index.
        victim: usize,
        /// Its name.
        name: String,
        /// Where, world metres.
        position: [f64; 2],
    },
    /// A robot stopped for good (`robot_failure`) or was cut off from every exit (`trapped`:
    /// it waits where it is, see [`EventKind::RobotFreed`]).
    RobotFailed {
        /// Robot index.
        robot: usize,
        /// "failure" or "trapped".
        why: String,
    },
    /// A trapped robot can reach an exit again (a change of map opened a way) and drives on.
    RobotFreed {
        /// Robot index.
        robot: usize,
    },
    /// No working robot can reach a victim, or no exit can be reached from it.
    VictimUnreachable {
        /// Victim index.
        victim: usize,
    },
    /// The plans were solved again after a map change.
    Resolved {
        /// Goals solved again.
        goals: usize,
        /// Wall-clock milliseconds it took.
        millis: f64,
    },
    /// A robot left through its exit with its victim.
    Exited {
        /// Robot index.
        robot: usize,
        /// Exit index.
        exit: usize,
    },
    /// Every victim is out.
    Success,
    /// The mission failed.
    Failure {
        /// Why.
        reason: String,
    },
}

/// An event with its time.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Event {
    /// Simulated time, seconds.
    pub time: f64,
    /// Control tick.
    pub step: u64,
    /// What happened.
    #[serde(flatten)]
    pub kind: EventKind,
}

impl Event {
    /// The name of the victim this event reports found, if it is a [`EventKind::VictimFound`].
    pub fn found_victim(&self) -> Option<&str> {
        match &self.kind {
            EventKind::VictimFound { name, .. } => Some(name),
            _ => None,
        }
    }
}
