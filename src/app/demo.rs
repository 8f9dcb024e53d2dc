//! The paper demo and the showcase: recordings, figures and markdown reports computed from our
//! own runs (nothing is typed in).
//!
//! - [`paper_demo`] reproduces the paper's Figs. 4-10 on the embedded paper scenario, records the
//!   two-robot rescue to `paper.rrd`, and (unless `quick`) measures the effect of epsilon and
//!   compares the paper's payoff with the stochastic-shortest-path model.
//! - [`showcase`] runs a multi-robot scenario (by default `maps/office.toml`, or one laid out
//!   automatically on any map) and records it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::generate::auto::{auto_scenario_toml, AutoLayout};
use crate::mdp::StopRule;
use crate::plans::{plan_goal, summarize, GoalPlan, PlanSummary, Plans};
use crate::scenario::{ModelKind, PlannerConfig, Scenario, ScenarioError};
use crate::sim::{
    BatchReport, Event, EventKind, Frame, Mission, MissionOptions, MissionReport, Names,
};
use crate::viz::figures::{
    palette, FigureError, LineChart, MapFigure, Marker, MarkerShape, Series, Trajectory,
};
use crate::viz::rerun_recorder::{RerunError, RerunRecorder};
use crate::viz::{plots, MemoryRecorder, Recorder, Scene};

/// Why a demo could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// Loading or planning a scenario failed.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A figure could not be rendered or written.
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// A file or folder could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Recording to Rerun failed.
    #[error("Rerun recording {}: {source}", path.display())]
    Rerun {
        /// The .rrd file.
        path: PathBuf,
        /// What failed.
        #[source]
        source: RerunError,
    },
    /// An option is out of range.
    #[error("{0}")]
    Invalid(String),
    /// The time limit is out of range.
    #[error(transparent)]
    TimeLimit(#[from] crate::scenario::defaults::TimeLimitError),
}

/// Options of [`paper_demo`].
#[derive(Debug, Clone, PartialEq)]
pub struct DemoOptions {
    /// Seed of the recorded mission (default: the scenario's).
    pub seed: Option<u64>,
    /// Simulated seconds before the recorded mission (and the comparison's) stops.
    pub time_limit: Option<f64>,
    /// Skip the epsilon study and the model comparison.
    pub quick: bool,
    /// Seeds per model in the model comparison (seeds 1..=n).
    pub comparison_seeds: u64,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            seed: None,
            time_limit: None,
            quick: false,
            comparison_seeds: 20,
        }
    }
}

/// A point where one robot yielded to another.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct YieldPoint {
    /// Simulated time, seconds.
    pub time: f64,
    /// The robot that yielded (index).
    pub robot: usize,
    /// The robot it yielded to (index).
    pub other: usize,
    /// `true` for a stop ([`EventKind::Yield`]), `false` for clearing the way.
    pub stopped: bool,
    /// Surface distance between the two when it stopped, metres (stops only).
    pub distance: Option<f64>,
    /// Position of the yielding robot, world metres.
    pub position: [f64; 2],
}

impl YieldPoint {
    /// The event it was taken from: a stop ([`EventKind::Yield`]), a hold at a stop of the
    /// joint plan ([`EventKind::Hold`]: a stop without a distance) or a way cleared.
    pub fn event_kind(&self) -> EventKind {
        let (robot, other) = (self.robot, self.other);
        match (self.stopped, self.distance) {
            (true, Some(distance)) => EventKind::Yield {
                robot,
                other,
                distance,
            },
            (true, None) => EventKind::Hold {
                robot,
                other,
                at: self.position,
            },
            (false, _) => EventKind::ClearWay { robot, other },
        }
    }
}

/// One row of the epsilon study.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpsilonRow {
    /// The stop rule: `Span` (MDPtoolbox, the scenario's default) or `Literal` (the paper read
    /// literally, `span < epsilon`).
    pub stop: String,
    /// The stopping threshold.
    pub epsilon: f64,
    /// Per goal (victims then exits): name, sweeps, coverage.
    pub goals: Vec<(String, usize, f64)>,
    /// Per Fig. 6 start: name, position, whether its greedy path reaches victim 1.
    pub fig6_reached: Vec<(String, [f64; 2], bool)>,
}

/// One model of the model comparison.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ModelRow {
    /// "paper" or "shortest".
    pub model: String,
    /// Per goal: the plan summary (coverage, path ratios, sweeps).
    pub goals: Vec<PlanSummary>,
    /// The missions over the comparison seeds.
    pub batch: BatchReport,
}

/// How the value function of one goal is ordered (the paper's claim on Fig. 8).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ValueCheck {
    /// Goal name.
    pub goal: String,
    /// Mean value of admissible cells within 10 m (path distance) of the goal.
    pub mean_near: f64,
    /// Mean value of admissible cells 50 m or more from the goal.
    pub mean_far: f64,
    /// Smallest value of an admissible cell.
    pub min_admissible: f64,
    /// Range of the values stored for blocked cells (walls and inflated zone), if any.
    pub blocked_range: Option<(f64, f64)>,
    /// Spearman rank correlation of value and path distance over reachable admissible cells.
    pub spearman_value_distance: f64,
}

/// A file written by a demo and what it shows.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DemoFile {
    /// File name inside the output folder.
    pub name: String,
    /// One line of what it shows.
    pub what: String,
}

/// What [`paper_demo`] wrote and measured.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DemoSummary {
    /// Every file written, in order.
    pub files: Vec<DemoFile>,
    /// The recorded mission.
    pub mission: MissionReport,
    /// Its yield points.
    pub yields: Vec<YieldPoint>,
    /// Victim 1's plan measured from the Fig. 6 starts.
    pub fig6: PlanSummary,
    /// Victim 2's plan measured from the Fig. 7 starts.
    pub fig7: PlanSummary,
    /// Value-function ordering of each goal.
    pub values: Vec<ValueCheck>,
    /// The epsilon study (empty with `quick`).
    pub epsilon: Vec<EpsilonRow>,
    /// The model comparison (empty with `quick`).
    pub models: Vec<ModelRow>,
}

/// Options of [`showcase`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ShowcaseOptions {
    /// The scenario to run (default `maps/office.toml` of this crate); ignored with `map`.
    pub scenario: Option<PathBuf>,
    /// A map file (ROS yaml, MovingAI .map, text) to lay a scenario out on automatically.
    pub map: Option<PathBuf>,
    /// The automatic layout (robots, exits, resolution, model, seed) used with `map`.
    pub layout: AutoLayout,
    /// Seed of the mission (default: the scenario's).
    pub seed: Option<u64>,
    /// Simulated seconds before the mission stops.
    pub time_limit: Option<f64>,
}

/// What [`showcase`] wrote and measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ShowcaseSummary {
    /// The scenario that ran (with `map`: the `scenario.toml` written into the output folder).
    pub scenario: PathBuf,
    /// Every file written.
    pub files: Vec<DemoFile>,
    /// The mission's report.
    pub report: MissionReport,
    /// Its yield points.
    pub yields: Vec<YieldPoint>,
    /// The event log, one line per event.
    pub events: Vec<String>,
}

/// The starts of the paper's Fig. 6 (paths to victim 1): the paper's [81, 22] and [86, 31], the
/// robot starts, and points spread over the building.
pub const FIG6_STARTS: [(&str, [f64; 2]); 6] = [
    ("paper A", [81.0, 22.0]),
    ("paper B", [86.0, 31.0]),
    ("r1 start", [5.0, 38.0]),
    ("r2 start", [1.0, 34.0]),
    ("south-west", [20.0, 6.0]),
    ("north", [45.0, 46.0]),
];

/// The starts of Fig. 7 (paths to victim 2).
pub const FIG7_STARTS: [(&str, [f64; 2]); 6] = [
    ("r1 start", [5.0, 38.0]),
    ("r2 start", [1.0, 34.0]),
    ("paper A", [81.0, 22.0]),
    ("south-east", [70.0, 5.0]),
    ("north-east", [85.0, 45.0]),
    ("south-west", [20.0, 6.0]),
];

/// The thresholds of the epsilon study.
pub const EPSILONS: [f64; 5] = [100.0, 10.0, 1.0, 0.1, 0.01];

/// Hands everything to two recorders.
struct Tee<'a> {
    a: &'a mut dyn Recorder,
    b: &'a mut dyn Recorder,
}

impl Recorder for Tee<'_> {
    fn scene(&mut self, s: &Scene<'_>) {
        self.a.scene(s);
        self.b.scene(s);
    }
    fn frame(&mut self, f: &Frame) {
        self.a.frame(f);
        self.b.frame(f);
    }
    fn event(&mut self, e: &Event) {
        self.a.event(e);
        self.b.event(e);
    }
    fn plan(&mut self, c: &crate::coord::Coordination) {
        self.a.plan(c);
        self.b.plan(c);
    }
    fn map_changed(&mut self, change: &crate::sim::recorder::MapChange<'_>) {
        self.a.map_changed(change);
        self.b.map_changed(change);
    }
    fn finish(&mut self, r: &MissionReport) {
        self.a.finish(r);
        self.b.finish(r);
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> DemoError + '_ {
    move |source| DemoError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_text(path: &Path, text: &str) -> Result<(), DemoError> {
    std::fs::write(path, text).map_err(io_err(path))
}

/// Runs a mission, recording it to the .rrd file at `rrd` and into memory.
fn run_recorded(
    scn: &Scenario,
    plans: &Plans,
    opts: MissionOptions,
    rrd: &Path,
) -> Result<(MissionReport, MemoryRecorder), DemoError> {
    let rerun_err = |source: RerunError| DemoError::Rerun {
        path: rrd.to_path_buf(),
        source,
    };
    let stream = rerun::RecordingStreamBuilder::new("rescue-sim")
        .save(rrd)
        .map_err(|e| rerun_err(e.into()))?;
    let mut rerun = RerunRecorder::new(stream);
    let mut mem = MemoryRecorder::default();
    let report = Mission::new(scn, plans, opts).run(&mut Tee {
        a: &mut rerun,
        b: &mut mem,
    });
    let err = rerun.take_error();
    let flush = rerun.stream().flush_blocking();
    drop(rerun);
    if let Some(e) = err {
        return Err(rerun_err(e));
    }
    flush.map_err(|e| rerun_err(e.into()))?;
    Ok((report, mem))
}

/// The yield points of a recorded mission: position of the yielding robot at each Yield /
/// ClearWay event (the reactive rule) and the stop where it held at each Hold event (planned
/// coordination).
pub fn yield_points(rec: &MemoryRecorder) -> Vec<YieldPoint> {
    rec.events
        .iter()
        .filter_map(|e| {
            let (robot, other, stopped, distance) = match e.kind {
                EventKind::Yield {
                    robot,
                    other,
                    distance,
                } => (robot, other, true, Some(distance)),
                EventKind::ClearWay { robot, other } => (robot, other, false, None),
                EventKind::Hold { robot, other, at } => {
                    return Some(YieldPoint {
                        time: e.time,
                        robot,
                        other,
                        stopped: true,
                        distance: None,
                        position: at,
                    })
                }
                _ => return None,
            };
            // The frame of the event's tick, or the last one before it.
            let k = rec.frames.partition_point(|f| f.step <= e.step);
            let position = rec.frames[..k]
                .iter()
                .rev()
                .chain(rec.frames[k..].iter())
                .find_map(|f| f.robots.iter().find(|r| r.index == robot))?
                .position;
            Some(YieldPoint {
                time: e.time,
                robot,
                other,
                stopped,
                distance,
                position,
            })
        })
        .collect()
}

/// The mission figure: trajectories, each robot's disc at its last position, yield points
/// (triangles), victims, exits and starts.
pub fn trajectory_figure(
    scn: &Scenario,
    rec: &MemoryRecorder,
    yields: &[YieldPoint],
    title: &str,
) -> MapFigure {
    // The building as it ended (rubble drawn as walls) with the victims found on the way.
    let mut after = scn.clone();
    if let Some((grid, inflated)) = &rec.final_map {
        after.grid = grid.clone();
        after.inflated = inflated.clone();
    }
    for e in &rec.events {
        if let crate::sim::EventKind::VictimFound { name, position, .. } = &e.kind {
            after.victims.push(crate::scenario::GoalSpec {
                name: name.clone(),
                position: *position,
                priority: 0,
            });
        }
    }
    let mut f = plots::inflated_map_figure(&after, title);
    let rescued = rec
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Rescued { .. }))
        .count();
    f.legend_markers = plots::goal_legend(
        &after,
        &format!("victim ({rescued} of {} rescued)", after.victims.len()),
    );
    f.legend_markers.push((
        plots::START_GREY,
        MarkerShape::Circle { radius_m: 0.0 },
        "robot's disc at its start and at its end".into(),
    ));
    if !yields.is_empty() {
        f.legend_markers.push((
            plots::START_GREY,
            MarkerShape::Triangle,
            "where a robot gave way".into(),
        ));
    }
    if let Some(k) = &scn.knowledge {
        // The belief is drawn as it ended: walls seen are not rubble. Victims no robot saw
        // are drawn where they were, as crosses.
        let mut first = true;
        for (v, _) in &k.victims {
            if after.victims.iter().any(|a| a.name == v.name) {
                continue;
            }
            f.markers.push(Marker {
                label: v.name.clone(),
                pos: v.position,
                color: [120, 120, 120],
                shape: MarkerShape::Cross,
                show_in_legend: false,
            });
            if std::mem::take(&mut first) {
                f.legend_markers.push((
                    [120, 120, 120],
                    MarkerShape::Cross,
                    "victim never seen".into(),
                ));
            }
        }
    } else {
        change_markers(scn, &after, &mut f);
    }
    let labelled = scn.robots.len() <= plots::LABELLED_ROBOTS;
    for (k, r) in scn.robots.iter().enumerate() {
        let t = rec.trajectory(k);
        let failed = rec
            .events
            .iter()
            .any(|e| matches!(e.kind, EventKind::RobotFailed { robot, .. } if robot == k));
        if let Some(&last) = t.last() {
            f.markers.push(Marker {
                label: match (labelled, failed) {
                    (true, true) => format!("{} failed", r.name),
                    (true, false) => format!("{} last", r.name),
                    (false, _) => String::new(),
                },
                pos: last,
                color: palette(k),
                shape: MarkerShape::Circle { radius_m: r.radius },
                show_in_legend: false,
            });
        }
        // One polyline per stretch in the building (a robot that left by one exit and came back
        // through another is not joined across the outside); one legend row per robot.
        for (j, points) in rec.trips(k).into_iter().enumerate() {
            f.trajectories.push(Trajectory {
                // Many robots: one legend row for all, not a row each.
                label: match (labelled, k, j) {
                    (true, _, 0) => format!("{} trajectory", r.name),
                    (false, 0, 0) => format!(
                        "trajectories of {} robots (a colour each)",
                        scn.robots.len()
                    ),
                    _ => String::new(),
                },
                color: palette(k),
                points,
                width_px: 3,
            });
        }
    }
    for y in yields {
        // Unlabelled: the title explains the triangles; labels would bury the corridor.
        f.markers.push(Marker {
            label: String::new(),
            pos: y.position,
            color: palette(y.robot),
            shape: MarkerShape::Triangle,
            show_in_legend: false,
        });
    }
    f
}

/// Squares on the cells a mission's events changed: rubble (brown) and cells forced open
/// (green), one legend row each.
fn change_markers(before: &Scenario, after: &Scenario, f: &mut MapFigure) {
    use crate::map::Cell;
    let (b, a) = (before.grid.cells(), after.grid.cells());
    let mut first = [true, true];
    for i in 0..b.len().min(a.len()) {
        let kind = match (b[i], a[i]) {
            (Cell::Free, Cell::Occupied) | (Cell::Unknown, Cell::Occupied) => 0,
            (Cell::Occupied, Cell::Free) => 1,
            _ => continue,
        };
        let label = if std::mem::take(&mut first[kind]) {
            ["rubble", "forced open"][kind].to_string()
        } else {
            String::new()
        };
        f.markers.push(Marker {
            show_in_legend: !label.is_empty(),
            label,
            pos: after.grid.cell_center(after.grid.cell_of(i)),
            color: [[150, 90, 40], [40, 170, 90]][kind],
            shape: MarkerShape::Square,
        });
    }
}

fn starts_of(
    scn: &Scenario,
    list: &[(&str, [f64; 2])],
) -> Result<Vec<(String, [f64; 2])>, DemoError> {
    list.iter()
        .map(|(n, p)| match scn.admissible_cell(*p) {
            Ok(_) => Ok((n.to_string(), *p)),
            Err(why) => Err(DemoError::Invalid(format!(
                "start {n} [{}, {}] is not admissible: {why}",
                p[0], p[1]
            ))),
        })
        .collect()
}

fn plans_with(scn: &Scenario, cfg: &PlannerConfig) -> Result<Plans, DemoError> {
    let solve = |g: &crate::scenario::GoalSpec| {
        plan_goal(scn, cfg, &g.name, g.position, |_, _| {}).map(std::sync::Arc::new)
    };
    let victims = scn
        .victims
        .iter()
        .map(solve)
        .collect::<Result<Vec<_>, _>>()?;
    let exits = scn.exits.iter().map(solve).collect::<Result<Vec<_>, _>>()?;
    Ok(Plans { victims, exits })
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

/// How a plan's values are ordered: near the goal vs far, admissible vs blocked.
pub fn value_check(plan: &GoalPlan) -> ValueCheck {
    let mdp = &plan.mdp;
    let v = &plan.solution.values;
    let d: Vec<f64> = (0..plan.distances.len())
        .map(|i| plan.distance(i))
        .collect();
    let (mut near, mut far, mut vs, mut ds) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut min_adm = f64::INFINITY;
    let mut blocked: Option<(f64, f64)> = None;
    for i in 0..mdp.num_states() {
        if mdp.is_blocked(i) {
            if v[i].is_finite() {
                blocked = Some(blocked.map_or((v[i], v[i]), |(a, b)| (a.min(v[i]), b.max(v[i]))));
            }
            continue;
        }
        min_adm = min_adm.min(v[i]);
        if d[i].is_finite() {
            if d[i] <= 10.0 {
                near.push(v[i]);
            }
            if d[i] >= 50.0 {
                far.push(v[i]);
            }
            vs.push(v[i]);
            ds.push(d[i]);
        }
    }
    let mean = |x: &[f64]| {
        if x.is_empty() {
            f64::NAN
        } else {
            x.iter().sum::<f64>() / x.len() as f64
        }
    };
    ValueCheck {
        goal: plan.name.clone(),
        mean_near: mean(&near),
        mean_far: mean(&far),
        min_admissible: min_adm,
        blocked_range: blocked,
        spearman_value_distance: pearson(&ranks(&vs), &ranks(&ds)),
    }
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

fn describe_yields(scn: &Scenario, yields: &[YieldPoint]) -> String {
    let names = Names::of(scn);
    let mut s = String::new();
    for y in yields {
        let what = y.event_kind();
        let _ = write!(s, "- {:.1} s: {}", y.time, what.display(&names));
        // A hold names its stop; a stop or a way cleared is placed here.
        if !matches!(what, EventKind::Hold { .. }) {
            let _ = write!(s, " at [{:.1}, {:.1}]", y.position[0], y.position[1]);
        }
        s.push('\n');
    }
    if yields.is_empty() {
        s.push_str("- no robot yielded\n");
    }
    s
}

fn create_dir(out: &Path) -> Result<(), DemoError> {
    std::fs::create_dir_all(out).map_err(io_err(out))
}

/// Writes the paper demo into `out` (created if missing): `paper.rrd`, the paper's Figs. 4-10
/// from our run, the epsilon study and model comparison (unless `quick`), and `summary.md`.
pub fn paper_demo(out: &Path, opts: &DemoOptions) -> Result<DemoSummary, DemoError> {
    crate::scenario::defaults::check_time_limit(opts.time_limit)?;
    create_dir(out)?;
    let scn = Scenario::paper()?;
    let plans = Plans::solve(&scn)?;
    let mut files = Vec::new();
    let mut file = |name: &str, what: String| {
        files.push(DemoFile {
            name: name.to_string(),
            what,
        })
    };

    // The mission, recorded.
    let mopts = MissionOptions {
        seed: opts.seed,
        noise: None,
        time_limit: opts.time_limit,
        ..Default::default()
    };
    let (mission, mem) = run_recorded(&scn, &plans, mopts, &out.join("paper.rrd"))?;
    file(
        "paper.rrd",
        format!(
            "Rerun recording of the two-robot rescue, seed {} (open with `rerun paper.rrd`)",
            mission.seed
        ),
    );
    let yields = yield_points(&mem);

    // Fig. 4.
    plots::inflated_map_figure(&scn, "Fig. 4: inflated map, robot starts, victims and exit")
        .render_png(&out.join("fig4_inflated_map.png"))?;
    file(
        "fig4_inflated_map.png",
        format!(
            "Fig. 4: the map inflated by the robot radius {} m + margin {} m, starts, victims, exit",
            scn.inflated.radius, scn.inflated.margin
        ),
    );

    // Fig. 5.
    trajectory_figure(
        &scn,
        &mem,
        &yields,
        &format!(
            "Fig. 5: trajectories, last positions, yield points (triangles) (seed {}, {:.0} s{})",
            mission.seed,
            mission.sim_time_s,
            if mission.success {
                ""
            } else {
                ", not finished"
            }
        ),
    )
    .render_png(&out.join("fig5_final_positions.png"))?;
    file(
        "fig5_final_positions.png",
        format!(
            "Fig. 5: both trajectories, each robot's disc at its last position, {} yield point(s)",
            yields.len()
        ),
    );

    // Figs. 6 and 7.
    let s6 = starts_of(&scn, &FIG6_STARTS)?;
    let s7 = starts_of(&scn, &FIG7_STARTS)?;
    let v1 = &plans.victims[0];
    let v2 = &plans.victims[1];
    plots::paths_figure(
        &scn,
        v1,
        &format!(
            "Fig. 6: greedy paths to victim {} (epsilon {})",
            v1.name, scn.planner.epsilon
        ),
        &s6,
    )
    .render_png(&out.join("fig6_paths_v1.png"))?;
    let fig6 = summarize(&scn.grid, v1, &s6);
    file(
        "fig6_paths_v1.png",
        format!(
            "Fig. 6: greedy paths to {} from {} starts; {} reach it",
            v1.name,
            s6.len(),
            fig6.starts.iter().filter(|s| s.reached).count()
        ),
    );
    plots::paths_figure(
        &scn,
        v2,
        &format!(
            "Fig. 7: greedy paths to victim {} (epsilon {})",
            v2.name, scn.planner.epsilon
        ),
        &s7,
    )
    .render_png(&out.join("fig7_paths_v2.png"))?;
    let fig7 = summarize(&scn.grid, v2, &s7);
    file(
        "fig7_paths_v2.png",
        format!(
            "Fig. 7: greedy paths to {} from {} starts; {} reach it",
            v2.name,
            s7.len(),
            fig7.starts.iter().filter(|s| s.reached).count()
        ),
    );

    // Figs. 8-10.
    let robot_starts: Vec<(String, [f64; 2])> = scn
        .robots
        .iter()
        .map(|r| (format!("{} start", r.name), r.start))
        .collect();
    let value_figs = [
        ("fig8_value_v1.png", "Fig. 8", &plans.victims[0]),
        ("fig9_value_v2.png", "Fig. 9", &plans.victims[1]),
        ("fig10_value_exit.png", "Fig. 10", &plans.exits[0]),
    ];
    let mut values = Vec::new();
    for (name, fig, plan) in value_figs {
        plots::value_figure(
            &scn,
            plan,
            &format!("{fig}: value function and policy, goal {}", plan.name),
            &robot_starts,
        )
        .render_png(&out.join(name))?;
        file(
            name,
            format!(
                "{fig}: value function (heatmap) and policy arrows for goal {}",
                plan.name
            ),
        );
        values.push(value_check(plan));
    }

    let (epsilon, models) = if opts.quick {
        (Vec::new(), Vec::new())
    } else {
        let eps = epsilon_study(&scn, &s6)?;
        write_epsilon(out, &scn, &eps)?;
        file(
            "epsilon_study.md",
            "sweeps, coverage per goal and whether each Fig. 6 start reaches v1, per epsilon"
                .into(),
        );
        file(
            "epsilon_study.png",
            "coverage of each goal's policy vs epsilon (log x)".into(),
        );
        file(
            "epsilon_sweeps.png",
            "value-iteration sweeps vs epsilon (log x)".into(),
        );
        let models = model_comparison(&scn, opts)?;
        write_text(
            &out.join("model_comparison.md"),
            &models_md(&scn, &models, opts),
        )?;
        file(
            "model_comparison.md",
            format!(
                "paper vs shortest model: coverage, path ratios, {} missions each",
                opts.comparison_seeds
            ),
        );
        (eps, models)
    };
    file("summary.md", "this list and the key numbers".into());

    let summary = DemoSummary {
        files,
        mission,
        yields,
        fig6,
        fig7,
        values,
        epsilon,
        models,
    };
    write_text(&out.join("summary.md"), &summary_md(&scn, &summary))?;
    Ok(summary)
}

fn epsilon_study(scn: &Scenario, s6: &[(String, [f64; 2])]) -> Result<Vec<EpsilonRow>, DemoError> {
    let base = scn.planner.with_model(ModelKind::Paper);
    let mut cases = Vec::new();
    for stop in [StopRule::Span, StopRule::Literal] {
        for &epsilon in &EPSILONS {
            cases.push((stop, epsilon));
        }
    }
    cases
        .into_iter()
        .map(|(stop, epsilon)| {
            let cfg = PlannerConfig {
                epsilon,
                stop,
                ..base.clone()
            };
            let plans = plans_with(scn, &cfg)?;
            let mut goals = Vec::new();
            let mut fig6_reached = Vec::new();
            for (k, p) in plans.victims.iter().chain(&plans.exits).enumerate() {
                let s = summarize(&scn.grid, p, if k == 0 { s6 } else { &[] });
                goals.push((p.name.clone(), s.sweeps, s.coverage));
                if k == 0 {
                    fig6_reached = s
                        .starts
                        .iter()
                        .map(|st| (st.name.clone(), st.position, st.reached))
                        .collect();
                }
            }
            Ok(EpsilonRow {
                stop: format!("{stop:?}"),
                epsilon,
                goals,
                fig6_reached,
            })
        })
        .collect()
}

fn write_epsilon(out: &Path, scn: &Scenario, rows: &[EpsilonRow]) -> Result<(), DemoError> {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Epsilon study (paper model, gamma {})\n\nStop rules: `Span` stops when span(V_k - V_(k-1)) < epsilon (1 - gamma) / gamma (MDPtoolbox, the scenario's rule: {:?}); `Literal` stops when span(V_k - V_(k-1)) < epsilon (the paper's sentence read literally).\n",
        scn.planner.gamma, scn.planner.stop
    );
    let _ = writeln!(
        s,
        "Coverage: share of admissible cells connected to the goal whose greedy path reaches it.\n"
    );
    let goals: Vec<&str> = rows
        .first()
        .map(|r| r.goals.iter().map(|g| g.0.as_str()).collect())
        .unwrap_or_default();
    let starts: Vec<(String, [f64; 2])> = rows
        .first()
        .map(|r| r.fig6_reached.iter().map(|x| (x.0.clone(), x.1)).collect())
        .unwrap_or_default();
    let mut head = "| stop rule | epsilon |".to_string();
    let mut rule = "|---|---|".to_string();
    for g in &goals {
        let _ = write!(head, " sweeps {g} | coverage {g} |");
        rule.push_str("---|---|");
    }
    for (n, p) in &starts {
        let _ = write!(head, " {n} [{}, {}] reaches v1 |", p[0], p[1]);
        rule.push_str("---|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for r in rows {
        let _ = write!(s, "| {} | {} |", r.stop, r.epsilon);
        for g in &r.goals {
            let _ = write!(s, " {} | {:.1} % |", g.1, 100.0 * g.2);
        }
        for st in &r.fig6_reached {
            let _ = write!(s, " {} |", yes(st.2));
        }
        s.push('\n');
    }
    write_text(&out.join("epsilon_study.md"), &s)?;
    let series = |f: &dyn Fn(&(String, usize, f64)) -> f64| -> Vec<Series> {
        let mut v = Vec::new();
        for (j, stop) in ["Span", "Literal"].iter().enumerate() {
            for (k, g) in goals.iter().enumerate() {
                v.push(Series {
                    label: format!("goal {g}, {stop} rule"),
                    color: palette(k + 3 * j),
                    points: rows
                        .iter()
                        .filter(|r| r.stop == *stop)
                        .map(|r| (r.epsilon, f(&r.goals[k])))
                        .collect(),
                    intervals: Vec::new(),
                });
            }
        }
        v
    };
    LineChart {
        title: "Policy coverage vs epsilon (paper model)".into(),
        x_label: "epsilon (log scale)".into(),
        y_label: "coverage: cells whose greedy path reaches the goal (%)".into(),
        log_x: true,
        series: series(&|g| 100.0 * g.2),
        y_range: Some((50.0, 101.0)),
    }
    .render_png(&out.join("epsilon_study.png"))?;
    LineChart {
        title: "Value-iteration sweeps vs epsilon (paper model)".into(),
        x_label: "epsilon (log scale)".into(),
        y_label: "sweeps until the stop rule holds".into(),
        log_x: true,
        series: series(&|g| g.1 as f64),
        y_range: None,
    }
    .render_png(&out.join("epsilon_sweeps.png"))?;
    Ok(())
}

fn model_comparison(scn: &Scenario, opts: &DemoOptions) -> Result<Vec<ModelRow>, DemoError> {
    [ModelKind::Paper, ModelKind::Shortest]
        .into_iter()
        .map(|m| {
            let cfg = scn.planner.with_model(m);
            let plans = plans_with(scn, &cfg)?;
            let goals = plans
                .victims
                .iter()
                .chain(&plans.exits)
                .map(|p| summarize(&scn.grid, p, &[]))
                .collect();
            let reports: Vec<MissionReport> = (1..=opts.comparison_seeds)
                .into_par_iter()
                .map(|seed| {
                    Mission::new(
                        scn,
                        &plans,
                        MissionOptions {
                            seed: Some(seed),
                            noise: None,
                            time_limit: opts.time_limit,
                            ..Default::default()
                        },
                    )
                    .run(&mut crate::viz::NoopRecorder)
                })
                .collect();
            Ok(ModelRow {
                model: format!("{m:?}").to_lowercase(),
                goals,
                batch: BatchReport::from_reports(&scn.name, &reports),
            })
        })
        .collect()
}

fn models_md(scn: &Scenario, rows: &[ModelRow], opts: &DemoOptions) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Model comparison on the paper scenario\n\nPlanning: coverage (share of connected admissible cells whose greedy path reaches the goal) and greedy / shortest path length ratio over covered cells. Missions: seeds 1..={}, noise {}{}.\n",
        opts.comparison_seeds,
        scn.sim.noise.name(),
        opts.time_limit.map_or(String::new(), |t| format!(", time limit {t} s"))
    );
    let _ = writeln!(
        s,
        "| model | goal | sweeps | solve | coverage | mean path ratio | max path ratio |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for r in rows {
        for g in &r.goals {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.3} s | {:.1} % | {:.3} | {:.3} |",
                r.model,
                g.goal,
                g.sweeps,
                g.solve_seconds,
                100.0 * g.coverage,
                g.mean_path_ratio,
                g.max_path_ratio
            );
        }
    }
    let _ = writeln!(
        s,
        "\n| model | runs | success rate | median mission time | p95 | max | wall contacts | robot contacts | deadlocks |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let b = &r.batch;
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} % | {} | {} | {} | {} | {} | {} |",
            r.model,
            b.runs,
            100.0 * b.success_rate,
            crate::text::opt_seconds(b.mission_time_p50_s),
            crate::text::opt_seconds(b.mission_time_p95_s),
            crate::text::opt_seconds(b.mission_time_max_s),
            b.wall_contacts,
            b.robot_contacts,
            b.deadlocks
        );
    }
    for r in rows {
        for f in &r.batch.failures {
            let _ = writeln!(s, "\n- {} seed {}: {}", r.model, f.seed, f.reason);
        }
    }
    s
}

fn summary_md(scn: &Scenario, d: &DemoSummary) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Paper demo: files and key numbers\n");
    let _ = writeln!(s, "| file | what it shows |\n|---|---|");
    for f in &d.files {
        let _ = writeln!(s, "| `{}` | {} |", f.name, f.what);
    }
    let _ = writeln!(
        s,
        "\n## Mission\n\n{}",
        d.mission.summary(crate::sim::TableStyle::Markdown)
    );
    let _ = writeln!(s, "Yield points:\n\n{}", describe_yields(scn, &d.yields));
    for (fig, p) in [("Fig. 6", &d.fig6), ("Fig. 7", &d.fig7)] {
        let _ = writeln!(
            s,
            "## {fig}: goal {} ({} model, {} sweeps, coverage {:.1} %)\n",
            p.goal,
            p.model,
            p.sweeps,
            100.0 * p.coverage
        );
        let _ = writeln!(
            s,
            "| start | position | reaches | path | shortest | success probability with slip |\n|---|---|---|---|---|---|"
        );
        for st in &p.starts {
            let _ = writeln!(
                s,
                "| {} | [{}, {}] | {} | {} | {} | {:.3} |",
                st.name,
                st.position[0],
                st.position[1],
                if st.reached {
                    "yes".to_string()
                } else {
                    format!("no ({})", st.stuck.as_deref().unwrap_or("?"))
                },
                st.path_length_m.map_or("-".into(), |m| format!("{m:.1} m")),
                st.shortest_m.map_or("-".into(), |m| format!("{m:.1} m")),
                st.success_probability
            );
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "## Figs. 8-10: value ordering\n\n| goal | mean value within 10 m | mean value 50 m or more away | min admissible | blocked cells | Spearman(value, path distance) |\n|---|---|---|---|---|---|"
    );
    for v in &d.values {
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.1} | {:.1} | {} | {:.3} |",
            v.goal,
            v.mean_near,
            v.mean_far,
            v.min_admissible,
            v.blocked_range
                .map_or("not valued".into(), |(a, b)| format!("{a:.1} .. {b:.1}")),
            v.spearman_value_distance
        );
    }
    if !d.epsilon.is_empty() {
        let _ = writeln!(s, "\n## Epsilon study (paper model)\n\n| stop rule | epsilon | sweeps | coverage | Fig. 6 starts reaching v1 |\n|---|---|---|---|---|");
        for r in &d.epsilon {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {}/{} |",
                r.stop,
                r.epsilon,
                r.goals
                    .iter()
                    .map(|g| format!("{} {}", g.0, g.1))
                    .collect::<Vec<_>>()
                    .join(", "),
                r.goals
                    .iter()
                    .map(|g| format!("{} {:.1} %", g.0, 100.0 * g.2))
                    .collect::<Vec<_>>()
                    .join(", "),
                r.fig6_reached.iter().filter(|x| x.2).count(),
                r.fig6_reached.len()
            );
        }
    }
    if !d.models.is_empty() {
        let _ = writeln!(s, "\n## Model comparison\n\n| model | mean coverage | success rate | median mission time |\n|---|---|---|---|");
        for m in &d.models {
            let cov = m.goals.iter().map(|g| g.coverage).sum::<f64>() / m.goals.len() as f64;
            let _ = writeln!(
                s,
                "| {} | {:.1} % | {:.0} % of {} | {} |",
                m.model,
                100.0 * cov,
                100.0 * m.batch.success_rate,
                m.batch.runs,
                crate::text::opt_seconds(m.batch.mission_time_p50_s)
            );
        }
    }
    s
}

/// Most points a series of [`explored_figure`] draws (one every few seconds on long missions).
const EXPLORED_POINTS: usize = 120;

/// Under `[knowledge]`: the explored share against time of the recorded run (`report`, by
/// `strategy`) and of the same floor and seed explored by the other strategy, side by side.
fn explored_figure(
    scn: &Scenario,
    plans: &Plans,
    strategy: crate::scenario::ExploreStrategy,
    report: &MissionReport,
    opts: &ShowcaseOptions,
    path: &Path,
) -> Result<(), DemoError> {
    use crate::scenario::ExploreStrategy::{Coordinated, Nearest};
    let other = match strategy {
        Coordinated => Nearest,
        Nearest => Coordinated,
    };
    let mut alt = scn.clone();
    if let Some(k) = &mut alt.knowledge {
        k.strategy = other;
    }
    let alt_report = Mission::new(
        &alt,
        plans,
        MissionOptions {
            seed: opts.seed,
            noise: None,
            time_limit: opts.time_limit,
            ..Default::default()
        },
    )
    .run(&mut crate::sim::NoopRecorder);
    let series = |r: &MissionReport, k: crate::scenario::ExploreStrategy, color| {
        let e = r.explored.clone().unwrap_or_default();
        let step = e.len().div_ceil(EXPLORED_POINTS).max(1);
        let mut points: Vec<(f64, f64)> = e
            .iter()
            .enumerate()
            .step_by(step)
            .map(|(t, x)| (t as f64, 100.0 * x))
            .collect();
        if let Some(&last) = e.last() {
            if !(e.len() - 1).is_multiple_of(step) {
                points.push(((e.len() - 1) as f64, 100.0 * last));
            }
        }
        let t90 = r
            .t90_s
            .map_or_else(|| "never".to_string(), |t| format!("{t:.0} s"));
        Series {
            label: format!(
                "{} (t90 {t90}, {})",
                k.name(),
                match (r.success, r.makespan_s) {
                    (true, Some(m)) => format!("last victim out at {m:.0} s"),
                    _ => "not every victim out".to_string(),
                }
            ),
            color,
            points,
            intervals: Vec::new(),
        }
    };
    let (coord, near) = match strategy {
        Coordinated => (report, &alt_report),
        Nearest => (&alt_report, report),
    };
    LineChart {
        title: format!(
            "{}, {} robots, seed {}: explored against time",
            scn.name,
            scn.robots.len(),
            report.seed
        ),
        x_label: "simulated time (s)".into(),
        y_label: "explored (% of the free cells reachable from a start)".into(),
        log_x: false,
        series: vec![
            series(coord, Coordinated, palette(0)),
            series(near, Nearest, palette(1)),
        ],
        y_range: Some((0.0, 101.0)),
    }
    .render_png(path)?;
    Ok(())
}

/// Runs a multi-robot scenario and writes `<name>.rrd` and `<name>_trajectories.png` into `out`
/// (`<name>` is the scenario file's stem: `office` for the default). With `map`, first lays a
/// scenario out with [`auto_scenario_toml`] and writes it as `out/scenario.toml`, so it can be
/// edited and rerun with `rescue-sim run out/scenario.toml`.
pub fn showcase(out: &Path, opts: &ShowcaseOptions) -> Result<ShowcaseSummary, DemoError> {
    crate::scenario::defaults::check_time_limit(opts.time_limit)?;
    create_dir(out)?;
    let mut files = Vec::new();
    let path = match &opts.map {
        Some(map) => {
            let abs = std::fs::canonicalize(map).map_err(io_err(map))?;
            let toml = auto_scenario_toml(&abs, &abs.display().to_string(), &opts.layout)?;
            let p = out.join("scenario.toml");
            write_text(&p, &toml)?;
            files.push(DemoFile {
                name: "scenario.toml".into(),
                what: format!("the scenario laid out on {}", map.display()),
            });
            p
        }
        None => opts
            .scenario
            .clone()
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/office.toml")),
    };
    let scn = Scenario::load(&path)?;
    let plans = Plans::solve(&scn)?;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("showcase")
        .to_string();
    let rrd = format!("{stem}.rrd");
    let png = format!("{stem}_trajectories.png");
    let (report, mem) = run_recorded(
        &scn,
        &plans,
        MissionOptions {
            seed: opts.seed,
            noise: None,
            time_limit: opts.time_limit,
            ..Default::default()
        },
        &out.join(&rrd),
    )?;
    let yields = yield_points(&mem);
    trajectory_figure(
        &scn,
        &mem,
        &yields,
        &format!(
            "{}: {} robots, seed {}, {} after {:.0} s ({})",
            scn.name,
            scn.robots.len(),
            report.seed,
            if report.success {
                "all victims out"
            } else {
                "not finished"
            },
            report.sim_time_s,
            if scn.knowledge.is_some() {
                "the team's map at the end; triangles: where a robot gave way"
            } else {
                "triangles: where a robot gave way"
            }
        ),
    )
    .render_png(&out.join(&png))?;
    files.push(DemoFile {
        name: rrd,
        what: format!("Rerun recording of '{}'", scn.name),
    });
    files.push(DemoFile {
        name: png,
        what: if scn.knowledge.is_some() {
            "the team's final belief (grey: never seen), trajectories, last positions, victims found and not found, exits".into()
        } else {
            "trajectories, last positions, yield points, victims and exits".into()
        },
    });
    if let Some(k) = &scn.knowledge {
        let png = format!("{stem}_explored.png");
        explored_figure(&scn, &plans, k.strategy, &report, opts, &out.join(&png))?;
        files.push(DemoFile {
            name: png,
            what: "explored share against time, coordinated and nearest-frontier exploration side by side (same floor and seed)".into(),
        });
    }
    let mut names = Names::of(&scn);
    let events = mem
        .events
        .iter()
        .map(|e| {
            names.note(e);
            e.log_line(&names)
        })
        .collect();
    Ok(ShowcaseSummary {
        scenario: path,
        files,
        report,
        yields,
        events,
    })
}
