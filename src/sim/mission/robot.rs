//! A robot of the team: its one state ([`RobotState`]), its task (trip, load, exit) and its
//! measures. Every change of state is a method here, so the transitions are in one place:
//!
//! ```text
//!            pick_up (last victim)              leave
//!  ToVictim ───────────────────────► ToExit ──────────► Exited ──reenter──► ToVictim/ToExit
//!     │  ▲ assign                      │  ▲                                      
//!     │  └─────────────────────────────┘  │ free (a change opened a way out)
//!     ├──────────── trap (cut off from every exit) ──► Trapped ──┘
//!     └──────────── fail (robot_failure, from any state) ──► Failed
//! ```

use rapier2d::prelude::{ColliderHandle, RigidBodyHandle};

use crate::sim::{Phase, RobotReport, TripReport, YieldStatus};

/// Where a robot in the building is heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Leg {
    /// To the next victim of its trip.
    ToVictim,
    /// To its exit.
    ToExit,
}

/// What a robot is: one value, its data with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum RobotState {
    /// In the building, under control: its leg, and what it does about the other robots.
    Driving {
        /// Where it heads.
        leg: Leg,
        /// Driving, waiting for a robot, or clearing the way for one.
        status: YieldStatus,
    },
    /// Outside, through its exit (it may go back in).
    Exited,
    /// Stopped for good (a `robot_failure` event).
    Failed,
    /// Cut off from every exit: it holds still with what it carries. `at` is the stop it was
    /// planned from when it was trapped, where a joint plan takes it from once it is freed.
    Trapped {
        /// The stop, if it stood at one.
        at: Option<[f64; 2]>,
    },
}

/// One robot of the mission.
pub(crate) struct Robot {
    pub name: String,
    pub radius: f64,
    /// Position in the scenario's priority list (`usize::MAX` when not listed).
    pub rank: usize,
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    pub state: RobotState,
    /// Victims still to pick up on its trip, in order.
    pub trip: Vec<usize>,
    /// Victims it carries.
    pub carrying: Vec<usize>,
    /// The exit it heads for, or left by.
    pub exit: usize,
    /// Victims it carries at once.
    pub capacity: usize,
    pub pos: [f64; 2],
    pub vel: [f64; 2],
    /// What its policy wants this tick (noise-free).
    pub desired: [f64; 2],
    /// The cell it was in at the last control tick (a new cell draws a new slip).
    pub last_cell: usize,
    /// The slip in force: -1 or +1 (the command turned 90 degrees), or 0.
    pub slip_turn: i8,
    /// Shortest remaining path to its goal seen so far (for the watchdog).
    pub best_remaining: f64,
    pub wall_clearance: f64,
    pub report: RobotReport,
    /// Driven from outside the mission ([`crate::sim::MissionOptions::external`]): its command
    /// comes from its caller, the joint plans and the rounds leave it out, and the others see
    /// it only as a disc (their collision monitor keeps them off it).
    pub external: bool,
    /// Under `[knowledge]`: the frontier target it drives to and stays at, instead of leaving
    /// by its exit (`None`: it is on a trip, or heads out).
    pub explore_target: Option<[f64; 2]>,
}

impl Robot {
    /// Under control in the building.
    pub fn active(&self) -> bool {
        matches!(self.state, RobotState::Driving { .. })
    }

    /// Under the team's coordination: in the building under control, not driven from outside.
    pub fn coordinated(&self) -> bool {
        self.active() && !self.external
    }

    /// In the building with its disc: driving or trapped (a failed robot's disc is rubble).
    pub fn inside(&self) -> bool {
        matches!(
            self.state,
            RobotState::Driving { .. } | RobotState::Trapped { .. }
        )
    }

    /// The phase of the view types ([`crate::sim::Frame`], the report).
    pub fn phase(&self) -> Phase {
        match self.state {
            RobotState::Driving {
                leg: Leg::ToVictim, ..
            } => Phase::ToVictim,
            RobotState::Driving {
                leg: Leg::ToExit, ..
            } => Phase::ToExit,
            RobotState::Exited => Phase::Exited,
            RobotState::Failed => Phase::Failed,
            RobotState::Trapped { .. } => Phase::Trapped,
        }
    }

    /// Whether it heads for a victim.
    pub fn to_victim(&self) -> bool {
        matches!(
            self.state,
            RobotState::Driving {
                leg: Leg::ToVictim,
                ..
            }
        )
    }

    /// What it does about the other robots (driving when not under control).
    pub fn status(&self) -> YieldStatus {
        match self.state {
            RobotState::Driving { status, .. } => status,
            _ => YieldStatus::Driving,
        }
    }

    /// Sets what it does about the other robots (no effect when not under control).
    pub fn set_status(&mut self, s: YieldStatus) {
        if let RobotState::Driving { status, .. } = &mut self.state {
            *status = s;
        }
    }

    /// The leg its trip calls for.
    fn leg_of(trip: &[usize]) -> Leg {
        if trip.is_empty() {
            Leg::ToExit
        } else {
            Leg::ToVictim
        }
    }

    /// Heads for its exit (its trip is done), keeping what it does about the others.
    pub fn head_out(&mut self) {
        if let RobotState::Driving { leg, .. } = &mut self.state {
            *leg = Leg::ToExit;
        }
    }

    /// Picks up victim `v` (named `name`), the next of its trip, at `time`.
    pub fn pick_up(&mut self, v: usize, name: &str, time: f64) {
        self.trip.remove(0);
        self.carrying.push(v);
        self.report.pickup_time_s.get_or_insert(time);
        if let Some(t) = self.report.trips.last_mut() {
            t.victims.push(name.to_string());
            t.pickup_times_s.push(time);
        }
        self.best_remaining = f64::INFINITY;
        if self.trip.is_empty() {
            self.head_out();
        }
    }

    /// Leaves the building through its exit (named `exit`) at `time`; returns the victims it
    /// brought out.
    pub fn leave(&mut self, exit: &str, time: f64) -> Vec<usize> {
        self.state = RobotState::Exited;
        self.trip.clear();
        self.report.exit_time_s = Some(time);
        if let Some(t) = self.report.trips.last_mut() {
            t.exit = Some(exit.to_string());
            t.exit_time_s = Some(time);
        }
        std::mem::take(&mut self.carrying)
    }

    /// Stops for good at `time`; returns the victims it carried.
    pub fn fail(&mut self, time: f64) -> Vec<usize> {
        self.state = RobotState::Failed;
        self.trip.clear();
        self.report.failed_at_s = Some(time);
        std::mem::take(&mut self.carrying)
    }

    /// Cut off from every exit at `time`: holds still with what it carries; `at` is the stop it
    /// was planned from, where a joint plan takes it from once it is freed.
    pub fn trap(&mut self, time: f64, at: Option<[f64; 2]>) {
        self.state = RobotState::Trapped { at };
        self.trip.clear();
        self.vel = [0.0, 0.0];
        self.report.failed_at_s = Some(time);
    }

    /// The stop a trapped robot was planned from when it was trapped.
    pub fn trapped_at(&self) -> Option<[f64; 2]> {
        match self.state {
            RobotState::Trapped { at } => at,
            _ => None,
        }
    }

    /// A trapped robot drives on to exit `exit` (a joint plan takes it).
    pub fn free(&mut self, exit: usize) {
        self.state = RobotState::Driving {
            leg: Leg::ToExit,
            status: YieldStatus::Driving,
        };
        self.exit = exit;
        self.best_remaining = f64::INFINITY;
        self.report.failed_at_s = None;
    }

    /// Goes back in at `p` (a new body and collider) for another trip.
    pub fn reenter(&mut self, p: [f64; 2], body: RigidBodyHandle, collider: ColliderHandle) {
        self.body = body;
        self.collider = collider;
        self.pos = p;
        self.vel = [0.0, 0.0];
        self.last_cell = usize::MAX;
        self.state = RobotState::Driving {
            leg: Leg::ToVictim,
            status: YieldStatus::Driving,
        };
        self.begin_trip();
    }

    /// Takes trip `trip` and exit `exit` (a round, or a plan made again); returns whether they
    /// changed.
    pub fn assign(&mut self, trip: &[usize], exit: usize) -> bool {
        let changed = self.trip != trip || self.exit != exit;
        self.trip.clear();
        self.trip.extend_from_slice(trip);
        self.exit = exit;
        if let RobotState::Driving { leg, .. } = &mut self.state {
            *leg = Self::leg_of(trip);
        }
        if changed {
            self.best_remaining = f64::INFINITY;
        }
        changed
    }

    /// A trip of the report begins (at the start, or going back in).
    pub fn begin_trip(&mut self) {
        self.report.trips.push(TripReport::default());
    }
}
