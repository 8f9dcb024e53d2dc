//! Phase 6 of a tick: has the mission ended? Success once every victim is out; failure when
//! victims are left that no robot can reach, no working robot is left, the plans could not be
//! solved again, the time limit is reached or the watchdog sees no progress. And the report.

use super::robot::RobotState;
use super::state::{MissionState, VictimStatus};
use crate::scenario::EventSpec;
use crate::sim::{MissionReport, VictimReport};

/// How a mission ended.
#[derive(Debug, Clone, PartialEq)]
pub enum End {
    /// Every victim is out.
    Success,
    /// It failed: why, and whether the watchdog called it a deadlock.
    Failure {
        /// Why (the report's `failure`).
        reason: String,
        /// The watchdog ended it.
        deadlock: bool,
    },
}

impl End {
    pub(crate) fn failure(reason: String) -> Self {
        End::Failure {
            reason,
            deadlock: false,
        }
    }
}

/// The end of the mission, if it has come by its rules: success once every victim is out and
/// every working robot outside, with no victim still to be found; failure when victims are left
/// that no robot can reach (and no `clear` event is still to come), or no working robot is
/// left, or the plans could not be solved again.
pub(crate) fn outcome(st: &MissionState<'_>) -> Option<End> {
    let end = known_map_outcome(st)?;
    // Under [knowledge] the victims never found fail the mission too.
    Some(match (end, not_found(st)) {
        (end, None) => end,
        (End::Success, Some(why)) => End::failure(why),
        (End::Failure { reason, deadlock }, Some(why)) => End::Failure {
            reason: format!("{reason}; {why}"),
            deadlock,
        },
    })
}

/// [`outcome`] over the victims the robots know of.
fn known_map_outcome(st: &MissionState<'_>) -> Option<End> {
    if let Some(why) = &st.abort {
        return Some(End::failure(why.clone()));
    }
    if st.robots.iter().any(|r| r.active()) {
        return None;
    }
    let pending = &st.agenda.pending;
    let clear_to_come = pending
        .iter()
        .any(|e| matches!(e.kind, EventSpec::Clear { .. }));
    let trapped = st
        .robots
        .iter()
        .any(|r| matches!(r.state, RobotState::Trapped { .. }));
    if clear_to_come && trapped {
        // A clear may free the trapped robots.
        return None;
    }
    let more_victims = !st.agenda.unreported.is_empty()
        || pending
            .iter()
            .any(|e| matches!(e.kind, EventSpec::Victim { .. }));
    let with = |s: VictimStatus| {
        (0..st.victims.len())
            .filter(move |&v| st.victims[v].status == s)
            .map(|v| st.victim_name(v).to_string())
    };
    let left: Vec<String> = with(VictimStatus::Waiting).collect();
    let unreachable: Vec<String> = with(VictimStatus::Unreachable).collect();
    let working = st.robots.iter().any(|r| r.state == RobotState::Exited);
    if !working && (!left.is_empty() || !unreachable.is_empty() || more_victims) {
        let names: Vec<String> = left.into_iter().chain(unreachable).collect();
        return Some(End::failure(format!(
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
            return Some(End::Success);
        }
        if clear_to_come && working {
            return None;
        }
        return Some(End::failure(format!(
            "unreachable: {} (no working robot can reach them, or no exit from them); every other victim is out",
            unreachable.join(", ")
        )));
    }
    // Victims wait (or are still to be found) and robots outside work: a round sends them.
    None
}

/// The time limit, reached.
pub(crate) fn time_limit(st: &MissionState<'_>) -> Option<End> {
    if st.time() < st.time_limit - 1e-9 {
        return None;
    }
    let not_out = st
        .victims
        .iter()
        .filter(|v| !matches!(v.status, VictimStatus::Rescued(..)))
        .count()
        + st.agenda.unreported.len()
        + st.explore.as_ref().map_or(0, |x| x.unfound().len());
    Some(End::failure(format!(
        "time limit of {:.0} s reached with {not_out} victim(s) not out",
        st.time_limit
    )))
}

/// The watchdog: no robot made progress for `sim.watchdog` seconds.
pub(crate) fn watchdog(st: &MissionState<'_>) -> Option<End> {
    if st.time() - st.last_progress <= st.scn.sim.watchdog {
        return None;
    }
    let states: Vec<String> = st
        .robots
        .iter()
        .filter(|r| r.active())
        .map(|r| {
            format!(
                "{} {} {} at [{:.1}, {:.1}]",
                r.name,
                r.phase().name(),
                r.status().name(),
                r.pos[0],
                r.pos[1]
            )
        })
        .collect();
    Some(End::Failure {
        reason: format!(
            "deadlock: no robot made progress for {:.0} s ({})",
            st.scn.sim.watchdog,
            states.join("; ")
        ),
        deadlock: true,
    })
}

/// The report of a mission that ended with `end` after `wall_time_s` seconds.
pub(crate) fn report(st: &mut MissionState<'_>, end: &End, wall_time_s: f64) -> MissionReport {
    let robots = st.robots.iter().map(|r| r.report.clone()).collect();
    let victims = victim_reports(st);
    let rescued: Vec<f64> = victims.iter().filter_map(|v| v.rescue_time_s).collect();
    let all_out = victims.iter().all(|v| v.rescued) && st.agenda.unreported.is_empty();
    let (failure, deadlock) = match end {
        End::Success => (None, false),
        End::Failure { reason, deadlock } => (Some(reason.clone()), *deadlock),
    };
    let all_found_s = st.explore.as_ref().and_then(|x| {
        x.unfound().is_empty().then(|| {
            victims
                .iter()
                .filter_map(|v| v.found_at_s)
                .fold(0.0, f64::max)
        })
    });
    MissionReport {
        all_found_s,
        makespan_s: if all_out {
            rescued.iter().copied().reduce(f64::max)
        } else {
            None
        },
        sum_of_times_s: rescued.iter().sum(),
        victims,
        events: std::mem::take(&mut st.event_log),
        scenario: st.scn.name.clone(),
        seed: st.seed,
        success: failure.is_none(),
        sim_time_s: st.time(),
        wall_time_s,
        robot_contacts: st.measures.robot_contacts,
        min_separation_m: st.measures.min_separation,
        deadlock,
        failure,
        robots,
        ..Default::default()
    }
}

/// Each victim's outcome, for the report.
fn victim_reports(st: &MissionState<'_>) -> Vec<VictimReport> {
    st.victims
        .iter()
        .enumerate()
        .map(|(v, x)| {
            let (rescued, by, at, status) = match x.status {
                VictimStatus::Rescued(r, t) => {
                    (true, Some(st.robots[r].name.clone()), Some(t), "rescued")
                }
                VictimStatus::Unreachable => (false, None, None, "unreachable"),
                _ => (false, None, None, "not_rescued"),
            };
            VictimReport {
                name: st.victim_name(v).to_string(),
                rescued,
                rescued_by: by,
                rescue_time_s: at,
                status: status.to_string(),
                found_at_s: Some(x.found_at),
                found_by: x.found_by.map(|k| st.robots[k].name.clone()),
            }
        })
        .chain(st.explore.iter().flat_map(|x| {
            x.unfound().into_iter().map(|name| VictimReport {
                name,
                rescued: false,
                rescued_by: None,
                rescue_time_s: None,
                status: "not_found".to_string(),
                found_at_s: None,
                found_by: None,
            })
        }))
        .collect()
}

/// Under `[knowledge]`, once the robots are out: the victims never found, and why the search
/// ended without them (a frontier the robots could not stand at, or none left with space
/// unknown). `None` when every victim was found.
fn not_found(st: &MissionState<'_>) -> Option<String> {
    let x = st.explore.as_ref()?;
    let names = x.unfound();
    if names.is_empty() {
        return None;
    }
    let mut why = format!("victims not found: {}", names.join(", "));
    let found = x.victims.len() - names.len();
    let expected = st.scn.knowledge.as_ref().and_then(|k| k.expected_victims);
    if let Some(e) = expected.filter(|&e| found >= e) {
        why.push_str(&format!(
            "; the search stopped at the {e} victim(s) expected"
        ));
    } else if let Some(p) = x.unreachable.first() {
        let more = x.unreachable.len() - 1;
        why.push_str(&format!(
            "; frontier unreachable at [{:.1}, {:.1}]",
            p[0], p[1]
        ));
        if more > 0 {
            why.push_str(&format!(" (and {more} more)"));
        }
    } else if unknown_space_left(st) {
        why.push_str("; no frontier left with unknown space remaining");
    }
    Some(why)
}

/// Whether a true free cell reachable from a start is still unknown to the team.
fn unknown_space_left(st: &MissionState<'_>) -> bool {
    let unknown_is_free = st.true_unknown_is_free();
    let reachable = super::sense::reachable_from_starts(st.true_grid(), st.scn, |c| match c {
        crate::map::Cell::Free => true,
        crate::map::Cell::Unknown => unknown_is_free,
        crate::map::Cell::Occupied => false,
    });
    let known = st.building.grid().cells();
    (0..known.len()).any(|i| reachable[i] && known[i] == crate::map::Cell::Unknown)
}
