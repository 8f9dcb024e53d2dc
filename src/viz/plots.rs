//! Figures of a scenario: the inflated map, value functions with policy arrows, paths from
//! starts and mission trajectories, built on [`super::figures`].

use super::figures::{palette, Arrow, Background, MapFigure, Marker, MarkerShape, Trajectory};
use crate::map::Cell;
use crate::mdp::analysis::{RolloutEnd, Rollouts};
use crate::plans::GoalPlan;
use crate::scenario::Scenario;

/// Up to this many robots (and victims), figures label each; beyond, labels would overlap and
/// the legend would list every robot, so they are left out (markers stay).
pub const LABELLED_ROBOTS: usize = 8;

/// Image width of the map figures, pixels.
pub const FIGURE_WIDTH: u32 = 1400;

/// Categorical background: free, wall, unknown, inflated zone.
pub fn map_background(scn: &Scenario) -> Background {
    let classes = scn
        .grid
        .cells()
        .iter()
        .zip(&scn.inflated.admissible)
        .map(|(c, &adm)| match c {
            Cell::Occupied => 1,
            Cell::Unknown if !scn.unknown_is_free => 2,
            _ if !adm => 3,
            _ => 0,
        })
        .collect();
    Background::Classes {
        classes,
        palette: vec![
            ("free".into(), [255, 255, 255]),
            ("wall".into(), [30, 30, 30]),
            ("unknown".into(), [150, 150, 150]),
            (
                format!(
                    "inflated ({} m + {} m)",
                    scn.inflated.radius, scn.inflated.margin
                ),
                [250, 190, 180],
            ),
        ],
    }
}

/// Markers for the victims and exits.
pub fn goal_markers(scn: &Scenario) -> Vec<Marker> {
    let labelled = scn.victims.len() <= LABELLED_ROBOTS;
    let mut m: Vec<Marker> = scn
        .victims
        .iter()
        .map(|v| Marker {
            label: if labelled {
                format!("victim {}", v.name)
            } else {
                String::new()
            },
            pos: v.position,
            color: VICTIM_RED,
            shape: MarkerShape::Cross,
            show_in_legend: false,
        })
        .collect();
    m.extend(scn.exits.iter().map(|e| Marker {
        label: if e.name.starts_with("exit") {
            e.name.clone()
        } else {
            format!("exit {}", e.name)
        },
        pos: e.position,
        color: EXIT_GREEN,
        shape: MarkerShape::Square,
        show_in_legend: false,
    }));
    m
}

/// The neutral colour of a legend row for markers drawn in each robot's colour.
pub const START_GREY: [u8; 3] = [130, 130, 130];

/// Legend rows of [`goal_markers`]: `victim` names the crosses, then the exits' squares.
pub fn goal_legend(scn: &Scenario, victim: &str) -> Vec<([u8; 3], MarkerShape, String)> {
    let mut rows = Vec::new();
    if !scn.victims.is_empty() {
        rows.push((VICTIM_RED, MarkerShape::Cross, victim.to_string()));
    }
    if !scn.exits.is_empty() {
        rows.push((EXIT_GREEN, MarkerShape::Square, "exit".to_string()));
    }
    rows
}

/// Victims' crosses.
const VICTIM_RED: [u8; 3] = [220, 40, 40];
/// Exits' squares.
const EXIT_GREEN: [u8; 3] = [0, 140, 60];

/// The star marking a plan's goal.
fn goal_marker(plan: &GoalPlan, color: [u8; 3]) -> Marker {
    Marker {
        label: format!("goal {}", plan.name),
        pos: plan.position,
        color,
        shape: MarkerShape::Star,
        show_in_legend: false,
    }
}

fn base(scn: &Scenario, title: &str, background: Background) -> MapFigure {
    MapFigure {
        title: title.to_string(),
        width: scn.grid.width(),
        height: scn.grid.height(),
        extent: scn.grid.extent(),
        background,
        arrows: Vec::new(),
        arrow_color: [255, 255, 255],
        trajectories: Vec::new(),
        markers: Vec::new(),
        legend_markers: Vec::new(),
        image_width_px: FIGURE_WIDTH,
    }
}

/// The inflated map with robots at their starts, victims and exits (the paper's Fig. 4).
pub fn inflated_map_figure(scn: &Scenario, title: &str) -> MapFigure {
    let mut f = base(scn, title, map_background(scn));
    f.markers = goal_markers(scn);
    f.legend_markers = goal_legend(scn, "victim");
    if !scn.robots.is_empty() {
        f.legend_markers.push((
            START_GREY,
            MarkerShape::Circle { radius_m: 0.0 },
            "robot at its start (its colour)".into(),
        ));
    }
    let labelled = scn.robots.len() <= LABELLED_ROBOTS;
    for (k, r) in scn.robots.iter().enumerate() {
        f.markers.push(Marker {
            label: if labelled {
                format!("{} start", r.name)
            } else {
                String::new()
            },
            pos: r.start,
            color: palette(k),
            shape: MarkerShape::Circle { radius_m: r.radius },
            show_in_legend: false,
        });
    }
    f
}

/// The value function of a plan as a heatmap, with its policy as arrows on admissible cells
/// (thinned so the arrows stay readable) and optional start markers (the paper's Figs. 8-10).
pub fn value_figure(
    scn: &Scenario,
    plan: &GoalPlan,
    title: &str,
    starts: &[(String, [f64; 2])],
) -> MapFigure {
    let mdp = &plan.mdp;
    let masked: Vec<bool> = (0..mdp.num_states()).map(|i| mdp.is_blocked(i)).collect();
    let values: Vec<f64> = plan.solution.values.clone();
    let label = match mdp.model() {
        crate::mdp::Model::Paper { .. } => "value".to_string(),
        crate::mdp::Model::Shortest { .. } => "value (= - expected cost, m)".to_string(),
    };
    let mut f = base(
        scn,
        title,
        Background::Values {
            values,
            masked,
            label,
            limits: None,
        },
    );
    let (w, h) = (mdp.width(), mdp.height());
    let stride = ((w.max(h) as f64 / 60.0).ceil() as usize).max(1);
    let res = scn.grid.resolution();
    for r in (0..h).step_by(stride) {
        for c in (0..w).step_by(stride) {
            let i = r * w + c;
            if mdp.is_blocked(i) {
                continue;
            }
            if let Some(a) = plan.policy.action(i) {
                let (dc, dr) = a.delta();
                let p = scn.grid.cell_center(scn.grid.cell_of(i));
                let len = 0.7 * res * stride as f64;
                let n = ((dc * dc + dr * dr) as f64).sqrt();
                f.arrows.push(Arrow {
                    from: [
                        p[0] - 0.5 * len * dc as f64 / n,
                        p[1] - 0.5 * len * dr as f64 / n,
                    ],
                    delta: [len * dc as f64 / n, len * dr as f64 / n],
                });
            }
        }
    }
    f.markers.push(goal_marker(plan, [255, 255, 255]));
    for (k, (name, p)) in starts.iter().enumerate() {
        f.markers.push(Marker {
            label: name.clone(),
            pos: *p,
            color: palette(k),
            shape: MarkerShape::Circle { radius_m: 0.8 },
            show_in_legend: false,
        });
    }
    f
}

/// Greedy paths (intended moves, no slip) from several starts to a plan's goal (the paper's
/// Figs. 6 and 7); a start whose path does not reach the goal is labelled "stuck".
pub fn paths_figure(
    scn: &Scenario,
    plan: &GoalPlan,
    title: &str,
    starts: &[(String, [f64; 2])],
) -> MapFigure {
    let mut f = base(scn, title, map_background(scn));
    let rollouts = Rollouts::compute(&plan.mdp, &plan.policy);
    for (k, (name, p)) in starts.iter().enumerate() {
        let Ok(c) = scn.grid.world_to_cell(*p) else {
            continue;
        };
        let mut i = scn.grid.index(c);
        let mut pts = vec![*p];
        let mut seen = std::collections::HashSet::new();
        while seen.insert(i) && i != plan.mdp.goal() && !plan.mdp.is_blocked(i) {
            match plan.policy.next_cell(i) {
                Some(j) => {
                    i = j;
                    pts.push(scn.grid.cell_center(scn.grid.cell_of(j)));
                }
                None => break,
            }
        }
        if i == plan.mdp.goal() {
            pts.push(plan.position);
        }
        let reached = rollouts.end[scn.grid.index(c)] == RolloutEnd::Goal;
        let label = if reached {
            format!("from {name} [{}, {}]", p[0], p[1])
        } else {
            format!("from {name} [{}, {}]: stuck", p[0], p[1])
        };
        f.trajectories.push(Trajectory {
            label,
            color: palette(k),
            points: pts,
            width_px: 3,
        });
    }
    f.markers.push(goal_marker(plan, [220, 40, 40]));
    f
}
