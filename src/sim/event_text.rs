//! The one text of each [`Event`]: the command line's event log (`run --events`), Rerun's text
//! log and the demo's yield list all print [`Event::display`].

use std::fmt;

use super::{Event, EventKind};
use crate::scenario::Scenario;

/// The names an event's text uses: robots, victims (the scenario's, then those found during
/// the mission, in the order they were found) and exits.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Names {
    robots: Vec<String>,
    victims: Vec<String>,
    exits: Vec<String>,
}

impl Names {
    /// The names of a scenario's robots, victims and exits.
    pub fn of(scn: &Scenario) -> Self {
        Self {
            robots: scn.robots.iter().map(|r| r.name.clone()).collect(),
            victims: scn.victims.iter().map(|v| v.name.clone()).collect(),
            exits: scn.exits.iter().map(|e| e.name.clone()).collect(),
        }
    }

    /// Learns the names an event brings: a victim found during the mission. Call it with each
    /// event in order, before displaying it.
    pub fn note(&mut self, e: &Event) {
        if let EventKind::VictimFound { victim, name, .. } = &e.kind {
            if self.victims.len() <= *victim {
                self.victims.resize(*victim + 1, "?".to_string());
            }
            self.victims[*victim] = name.clone();
        }
    }

    /// Robot `i`'s name (`?` if unknown).
    pub fn robot(&self, i: usize) -> &str {
        self.robots.get(i).map_or("?", String::as_str)
    }

    /// Victim `i`'s name (`?` if unknown).
    pub fn victim(&self, i: usize) -> &str {
        self.victims.get(i).map_or("?", String::as_str)
    }

    /// Exit `i`'s name (`?` if unknown).
    pub fn exit(&self, i: usize) -> &str {
        self.exits.get(i).map_or("?", String::as_str)
    }
}

/// An event's text with its names ([`Event::display`]).
#[derive(Debug, Clone, Copy)]
pub struct EventText<'a> {
    kind: &'a EventKind,
    names: &'a Names,
}

impl Event {
    /// The event's one text, with robot, victim and exit names from `names` (which must have
    /// [noted](Names::note) the events before it).
    pub fn display<'a>(&'a self, names: &'a Names) -> EventText<'a> {
        self.kind.display(names)
    }

    /// The event log's line: the time, then [`Event::display`].
    pub fn log_line(&self, names: &Names) -> String {
        format!("{:8.2} s  {}", self.time, self.display(names))
    }
}

impl EventKind {
    /// [`Event::display`] of an event of this kind.
    pub fn display<'a>(&'a self, names: &'a Names) -> EventText<'a> {
        EventText { kind: self, names }
    }
}

impl fmt::Display for EventText<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use EventKind as K;
        let (k, n) = (self.kind, self.names);
        // Every kind is named here, so a new one does not compile without its text.
        match k {
            K::Yield { .. }
            | K::ClearWay { .. }
            | K::GoFirst { .. }
            | K::Hold { .. }
            | K::Replanned { .. }
            | K::Resume { .. }
            | K::WallContact { .. }
            | K::RobotContact { .. } => robot_text(k, n, f),
            K::PickedUp { .. }
            | K::Exited { .. }
            | K::Rescued { .. }
            | K::Assigned { .. }
            | K::Reentered { .. }
            | K::RobotFailed { .. }
            | K::RobotFreed { .. }
            | K::VictimUnreachable { .. } => trip_text(k, n, f),
            K::Collapse { .. }
            | K::CellsClosed { .. }
            | K::Clear { .. }
            | K::VictimFound { .. }
            | K::Resolved { .. }
            | K::Success
            | K::Failure { .. } => building_text(k, f),
        }
    }
}

/// The text of what a robot did about the others, or touched.
fn robot_text(k: &EventKind, n: &Names, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    let r = |i: usize| n.robot(i);
    match k {
        EventKind::Yield {
            robot,
            other,
            distance,
        } => write!(
            f,
            "{} stops for {} ({distance:.2} m apart)",
            r(*robot),
            r(*other)
        ),
        EventKind::ClearWay { robot, other } => {
            write!(f, "{} clears the way for {}", r(*robot), r(*other))
        }
        EventKind::GoFirst { robot, other } => write!(
            f,
            "{} has no room to clear the way for {} and goes first",
            r(*robot),
            r(*other)
        ),
        EventKind::Hold { robot, other, at } => write!(
            f,
            "{} holds for {} at [{:.1}, {:.1}]",
            r(*robot),
            r(*other),
            at[0],
            at[1]
        ),
        EventKind::Replanned { robot } => {
            write!(f, "joint plan made again: {} left its route", r(*robot))
        }
        EventKind::Resume { robot } => write!(f, "{} drives on", r(*robot)),
        EventKind::WallContact { robot } => write!(f, "{} touched a wall", r(*robot)),
        EventKind::RobotContact { a, b } => write!(f, "{} and {} touched", r(*a), r(*b)),
        _ => Ok(()),
    }
}

/// The text of a trip's events and of a robot's failures.
fn trip_text(k: &EventKind, n: &Names, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    let (r, v, x) = (|i| n.robot(i), |i| n.victim(i), |i| n.exit(i));
    match k {
        EventKind::PickedUp { robot, victim } => {
            write!(f, "{} picked up victim {}", r(*robot), v(*victim))
        }
        EventKind::Exited { robot, exit } => {
            write!(f, "{} left through exit {}", r(*robot), x(*exit))
        }
        EventKind::Rescued { victim, robot } => {
            write!(f, "victim {} is out with {}", v(*victim), r(*robot))
        }
        EventKind::Assigned {
            robot,
            victims,
            exit,
        } => {
            let names: Vec<&str> = victims.iter().map(|&k| v(k)).collect();
            let (who, what) = (r(*robot), names.join(", "));
            write!(f, "{who} is to rescue {what} and leave by {}", x(*exit))
        }
        EventKind::Reentered { robot, exit } => {
            write!(f, "{} goes back in through {}", r(*robot), x(*exit))
        }
        EventKind::RobotFailed { robot, why } if why == "trapped" => {
            write!(f, "{} is cut off from every exit: it waits", r(*robot))
        }
        EventKind::RobotFailed { robot, why } => {
            write!(f, "{} stopped for good ({why})", r(*robot))
        }
        EventKind::RobotFreed { robot } => {
            write!(f, "{} can reach an exit again and drives on", r(*robot))
        }
        EventKind::VictimUnreachable { victim } => {
            write!(f, "victim {} cannot be reached", v(*victim))
        }
        _ => Ok(()),
    }
}

/// The text of the building's changes, re-solves and the mission's end.
fn building_text(k: &EventKind, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    match k {
        EventKind::Collapse { cells, deferred } if *deferred > 0 => write!(
            f,
            "collapse: {cells} cells blocked, {deferred} more once the robots near them have left"
        ),
        EventKind::Collapse { cells, .. } => write!(f, "collapse: {cells} cells blocked"),
        EventKind::CellsClosed { cells } => {
            write!(
                f,
                "collapse: {cells} cells blocked after the robots left them"
            )
        }
        EventKind::Clear { cells } => write!(f, "clear: {cells} cells opened"),
        EventKind::VictimFound { name, position, .. } => write!(
            f,
            "victim {name} found at [{:.1}, {:.1}]",
            position[0], position[1]
        ),
        EventKind::Resolved { goals, millis } => {
            write!(f, "{goals} plans solved again in {millis:.1} ms")
        }
        EventKind::Success => write!(f, "mission succeeded: every victim is out"),
        EventKind::Failure { reason } => write!(f, "mission failed: {reason}"),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(kind: EventKind) -> Event {
        Event {
            time: 17.25,
            step: 172,
            kind,
        }
    }

    #[test]
    fn one_text_per_event_with_names_found_on_the_way() {
        let scn = Scenario::paper().unwrap();
        let mut names = Names::of(&scn);
        let stop = at(EventKind::Yield {
            robot: 1,
            other: 0,
            distance: 4.081,
        });
        assert_eq!(
            stop.display(&names).to_string(),
            "r2 stops for r1 (4.08 m apart)"
        );
        assert_eq!(
            stop.log_line(&names),
            "   17.25 s  r2 stops for r1 (4.08 m apart)"
        );
        // A victim found during the mission is named from its event on; before, `?`.
        let late = scn.victims.len() + 1;
        let pick = at(EventKind::PickedUp {
            robot: 0,
            victim: late,
        });
        assert_eq!(pick.display(&names).to_string(), "r1 picked up victim ?");
        names.note(&at(EventKind::VictimFound {
            victim: late,
            name: "v9".into(),
            position: [1.0, 2.0],
        }));
        assert_eq!(pick.display(&names).to_string(), "r1 picked up victim v9");
        let out = at(EventKind::Exited { robot: 7, exit: 0 });
        assert_eq!(out.display(&names).to_string(), "? left through exit exit");
    }
}
