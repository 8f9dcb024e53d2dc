//! Phase 4 of a tick: how the team moves. A [`Coordinator`] takes the command each robot's
//! policy wants and decides what each robot under control does about the others: the paper's
//! reactive rule (`reactive.rs`) or the execution of a joint plan (`planned.rs`).

use super::state::MissionState;
use crate::coord::Coordination;
use crate::sim::recorder::Recorder;
use crate::sim::MissionReport;

/// How the team moves: one implementation per rule of `sim.coordination`.
pub(crate) trait Coordinator {
    /// Sets the command of every robot under control for this tick; `commands` holds what
    /// each robot's policy wants (noise-free).
    fn steer(
        &mut self,
        st: &mut MissionState<'_>,
        commands: &mut [[f64; 2]],
        rec: &mut dyn Recorder,
    );

    /// Whether the rule reads the policy's noise-free command of each robot (phase 3 computes
    /// it only then).
    fn uses_policy(&self) -> bool {
        false
    }

    /// Robot `k` picked up the next victim of its trip (phase 2).
    fn picked_up(&mut self, _k: usize) {}

    /// The joint plan in force, if the rule plans.
    fn joint_plan(&self) -> Option<&Coordination> {
        None
    }

    /// What the rule measured of itself, into the mission's report (planned coordination:
    /// the makespan's factors, replans, rounds, waits).
    fn fill_report(&self, _st: &MissionState<'_>, _report: &mut MissionReport) {}
}

/// Planned coordination that found no joint plan: the mission ends before its first tick
/// (`infeasible: ...`), so nothing is ever steered.
pub(crate) struct NoPlan;

impl Coordinator for NoPlan {
    fn steer(&mut self, _: &mut MissionState<'_>, _: &mut [[f64; 2]], _: &mut dyn Recorder) {}
}
