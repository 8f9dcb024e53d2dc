//! What a mission reports, and to whom: the [`Recorder`] trait the simulation calls (as Rapier
//! owns its `EventHandler`), the static [`Scene`] it hands over first, and two recorders that
//! need no viewer. `crate::viz` implements it for Rerun and figures; the simulation never
//! imports a viewer.

use super::world::Rect;
use super::{Event, Frame, MissionReport};
use crate::coord::Coordination;
use crate::plans::Plans;
use crate::scenario::{Floor, Scenario};

/// The static scene of a mission, handed to [`Recorder::scene`] once.
pub struct Scene<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The solved plans of every goal.
    pub plans: &'a Plans,
    /// The wall colliders, world metres.
    pub walls: &'a [Rect],
    /// The joint plan, under planned coordination.
    pub coordination: Option<&'a Coordination>,
}

/// The building after a change, handed to [`Recorder::map_changed`].
pub struct MapChange<'a> {
    /// The scenario (as given: it does not change).
    pub scenario: &'a Scenario,
    /// The new grid and inflation.
    pub floor: Floor<'a>,
    /// The new wall colliders, world metres.
    pub walls: &'a [Rect],
    /// Simulated time of the change, seconds.
    pub time: f64,
    /// Its control tick.
    pub step: u64,
}

/// Receives what a mission produces. The simulation calls these; it never calls a viewer.
pub trait Recorder {
    /// The static scene, before the first frame.
    fn scene(&mut self, _scene: &Scene<'_>) {}
    /// One control tick.
    fn frame(&mut self, _frame: &Frame) {}
    /// Something happened.
    fn event(&mut self, _event: &Event) {}
    /// The robots were planned again (planned coordination): the new joint plan, at the time
    /// of the [`super::EventKind::Replanned`] event just sent.
    fn plan(&mut self, _coordination: &Coordination) {}
    /// The map changed (a collapse, a clear, a failed robot's rubble).
    fn map_changed(&mut self, _change: &MapChange<'_>) {}
    /// A robot's lidar scan (`[sensing]`), after the frame of its tick.
    fn scan(&mut self, _scan: &crate::sensing::Scan) {}
    /// The team's belief (`[sensing]`), once a simulated second, at `time`.
    fn belief(&mut self, _belief: &crate::sensing::BeliefMap, _time: f64) {}
    /// `[knowledge]`: the frontier (its cells' centres) and where each exploring robot goes
    /// (robot, standing point), after a round that sent robots exploring.
    fn frontier(&mut self, _cells: &[[f64; 2]], _targets: &[(usize, [f64; 2])]) {}
    /// The run ended.
    fn finish(&mut self, _report: &MissionReport) {}
}

/// Drops everything (headless runs).
#[derive(Debug, Default, Clone, Copy)]
pub struct NoopRecorder;
impl Recorder for NoopRecorder {}

/// Keeps everything in memory (tests, figures).
#[derive(Debug, Default, Clone)]
pub struct MemoryRecorder {
    /// Whether the scene was received.
    pub scene_seen: bool,
    /// Every frame.
    pub frames: Vec<Frame>,
    /// Every event.
    pub events: Vec<Event>,
    /// The final report.
    pub report: Option<MissionReport>,
    /// The map and its inflation after the last change during the mission (collapses,
    /// clears, failed robots' rubble), if it changed.
    pub final_map: Option<(crate::map::OccupancyGrid, crate::map::InflatedMap)>,
}

impl Recorder for MemoryRecorder {
    fn scene(&mut self, _scene: &Scene<'_>) {
        self.scene_seen = true;
    }
    fn frame(&mut self, frame: &Frame) {
        self.frames.push(frame.clone());
    }
    fn event(&mut self, event: &Event) {
        self.events.push(event.clone());
    }
    fn finish(&mut self, report: &MissionReport) {
        self.report = Some(report.clone());
    }
    fn map_changed(&mut self, change: &MapChange<'_>) {
        self.final_map = Some((change.floor.grid.clone(), change.floor.inflated.clone()));
    }
}

impl MemoryRecorder {
    /// The trajectory of robot `index` split into its stretches in the building: a new one
    /// starts each time it comes back in after leaving.
    pub fn trips(&self, index: usize) -> Vec<Vec<[f64; 2]>> {
        let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
        let mut inside = false;
        for f in &self.frames {
            match f.robots.iter().find(|r| r.index == index) {
                Some(r) => {
                    if !inside {
                        out.push(Vec::new());
                        inside = true;
                    }
                    if let Some(t) = out.last_mut() {
                        t.push(r.position);
                    }
                }
                None => inside = false,
            }
        }
        out
    }

    /// The trajectory of robot `index`: its position at every frame it was in the building.
    pub fn trajectory(&self, index: usize) -> Vec<[f64; 2]> {
        self.frames
            .iter()
            .filter_map(|f| {
                f.robots
                    .iter()
                    .find(|r| r.index == index)
                    .map(|r| r.position)
            })
            .collect()
    }
}
