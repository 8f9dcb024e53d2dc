//! Raw TOML values to a typed, checked [`Scenario`].

use std::collections::{HashSet, VecDeque};
use std::ops::Range;
use std::path::PathBuf;

use super::defaults;
use super::file::{
    line_col, RawEvent, RawGoal, RawMap, RawPlanner, RawRobot, RawScenario, RawSensing, RawSim,
    RawTasks,
};
use super::{
    AssignmentRule, EventSpec, GoalSpec, LogOdds, ModelKind, NoiseConfig, Objective, PlannerConfig,
    RobotSpec, Scenario, ScenarioError, ScenarioEvent, SensingConfig, SimConfig, Source,
    TaskConfig,
};
use crate::map::{Cell, InflatedMap, OccupancyGrid};
use crate::mdp::{ActionSet, StopRule, Sweep};

pub use super::defaults::crash_cost as default_crash_cost;

mod knowledge;

struct Ctx<'a> {
    source: &'a Source,
    text: &'a str,
}

impl Ctx<'_> {
    fn err(
        &self,
        span: Option<Range<usize>>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> ScenarioError {
        let location = match span {
            Some(s) => {
                let (l, c) = line_col(self.text, s.start);
                format!("{}:{l}:{c}", self.source)
            }
            None => self.source.to_string(),
        };
        ScenarioError::Invalid {
            location,
            key: key.into(),
            message: message.into(),
        }
    }

    fn finite(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(None, key, format!("must be a finite number, got {v}")))
        }
    }
    fn positive(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(None, key, format!("must be a positive number, got {v}")))
        }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(None, key, format!("must be a finite number >= 0, got {v}")))
        }
    }
    fn in_range(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(v)
        } else {
            Err(self.err(None, key, format!("must be in [{lo}, {hi}], got {v}")))
        }
    }
}

/// Checks the `[map]` numbers before the map is loaded (a bad resolution would otherwise show
/// up as a map error).
pub(crate) fn check_map_numbers(raw: &RawScenario, source: &Source) -> Result<(), ScenarioError> {
    let cx = Ctx { source, text: "" };
    if let Some(r) = raw.map.resolution {
        cx.positive("map.resolution", r)?;
    }
    if let Some([x, y]) = raw.map.origin {
        cx.finite("map.origin[0]", x)?;
        cx.finite("map.origin[1]", y)?;
    }
    if raw.map.max_cells == Some(0) {
        return Err(cx.err(None, "map.max_cells", "must be at least 1"));
    }
    Ok(())
}

/// A raw scenario and its loaded map to a [`Scenario`], section by section.
pub(crate) fn validate(
    raw: RawScenario,
    source: Source,
    map_file: PathBuf,
    grid: OccupancyGrid,
    text: &str,
) -> Result<Scenario, ScenarioError> {
    validate_with_prior(raw, source, map_file, grid, text, None)
}

/// [`validate`] with the floor plan of `knowledge.prior` given as a grid (a generated
/// scenario's, not read from a file).
pub(crate) fn validate_with_prior(
    raw: RawScenario,
    source: Source,
    map_file: PathBuf,
    grid: OccupancyGrid,
    text: &str,
    prior: Option<OccupancyGrid>,
) -> Result<Scenario, ScenarioError> {
    check_map_numbers(&raw, &source)?;
    let cx = Ctx {
        source: &source,
        text,
    };
    let mut map = map_section(&cx, &raw.map)?;
    // Under [knowledge] the scenario's grid is what the team knows at the start (unknown cells
    // blocked for planning), the map file's grid the true building.
    let (grid, know) = match &raw.knowledge {
        None => (grid, None),
        Some(k) => {
            let ks = knowledge::start(&cx, &raw, k, &grid, map.unknown_is_free, prior.as_ref())?;
            let victims = knowledge::victims(&cx, &raw, &grid, map.unknown_is_free)?;
            let truth_unknown_is_free = map.unknown_is_free;
            map.unknown_is_free = false;
            let known = ks.known.clone();
            (
                known,
                Some((ks, grid, truth_unknown_is_free, victims, k.span())),
            )
        }
    };
    if let Some((.., span)) = &know {
        // Checked before the robots: their victim keys name victims the team does not know.
        let named = raw
            .robots
            .iter()
            .enumerate()
            .find_map(|(i, r)| r.victim.as_ref().map(|v| (i, v)));
        let manual = raw
            .tasks
            .assignment
            .as_ref()
            .filter(|a| a.get_ref() == "manual");
        if named.is_some() || manual.is_some() {
            let (at, key) = match (named, manual) {
                (Some((i, v)), _) => (v.span(), format!("robots[{i}].victim")),
                (None, Some(a)) => (a.span(), "tasks.assignment".to_string()),
                (None, None) => (span.clone(), "knowledge".to_string()),
            };
            return Err(cx.err(
                Some(at),
                key,
                "under [knowledge] the victims are found during the mission, so they cannot be assigned by hand: remove the robots' victim keys and tasks.assignment = \"manual\"",
            ));
        }
    }
    let planner = planner_section(&cx, &raw.planner, &grid)?;
    check_names(&cx, &raw)?;
    let inflated = InflatedMap::new(
        &grid,
        largest_radius(&cx, &raw.robots)?,
        map.margin,
        map.unknown_is_free,
    );
    let admissible = if planner.inflate {
        inflated.admissible.clone()
    } else {
        grid.blocked_mask(map.unknown_is_free)
            .iter()
            .map(|b| !b)
            .collect()
    };
    let names_victim = raw.robots.iter().any(|r| r.victim.is_some());
    let tasks = tasks_section(&cx, &raw.tasks, names_victim)?;
    let places = Places {
        cx: &cx,
        grid: &grid,
        admissible: &admissible,
        inflated: &inflated,
        unknown_is_free: map.unknown_is_free,
        manual_inferred: raw.tasks.assignment.is_none() && names_victim,
    };
    // Under [knowledge] the victims are the mission's to find (or to be told of at time 0).
    let victim_goals: Vec<(&str, &toml::Spanned<[f64; 2]>)> = raw
        .victims
        .iter()
        .filter(|_| know.is_none())
        .map(|v| (v.name.as_str(), &v.position))
        .collect();
    if know.is_none() {
        if let Some((i, k)) = raw
            .victims
            .iter()
            .enumerate()
            .find_map(|(i, v)| v.known.as_ref().filter(|k| !*k.get_ref()).map(|k| (i, k)))
        {
            return Err(cx.err(
                Some(k.span()),
                format!("victims[{i}].known"),
                "false (a victim to be found by sensing) needs a [knowledge] section",
            ));
        }
    }
    let exit_goals: Vec<(&str, &toml::Spanned<[f64; 2]>)> = raw
        .exits
        .iter()
        .map(|v: &RawGoal| (v.name.as_str(), &v.position))
        .collect();
    let (mut victims, victim_cells) = places.goals("victims", &victim_goals)?;
    for (v, r) in victims.iter_mut().zip(&raw.victims) {
        v.priority = r.priority.unwrap_or(0);
    }
    let (exits, exit_cells) = places.goals("exits", &exit_goals)?;
    let robots = places.robots(&raw, &tasks, &victims, &victim_cells, &exits, &exit_cells)?;
    let sim = sim_section(&cx, &raw.sim, &robots, raw.knowledge.is_some())?;
    let events = events_section(&cx, &raw, &grid, &sim, &robots, &victims)?;
    check_reactive(&cx, &sim, &tasks, &robots, &victims, &events)?;
    let mut sensing = raw
        .sensing
        .as_ref()
        .map(|s| sensing_section(&cx, s, &sim))
        .transpose()?;
    let knowledge = match know {
        None => None,
        Some((ks, truth, truth_unknown_is_free, victims, span)) => {
            if sim.coordination != super::CoordinationMode::Planned {
                return Err(cx.err(
                    Some(span),
                    "knowledge",
                    "needs sim.coordination = \"planned\" (exploring robots move through the joint plans)",
                ));
            }
            if tasks.assignment == AssignmentRule::Manual {
                return Err(cx.err(
                    Some(span),
                    "knowledge",
                    "the victims are found during the mission, so they cannot be assigned by hand: remove the robots' victim keys and tasks.assignment = \"manual\"",
                ));
            }
            sensing.get_or_insert_with(SensingConfig::default);
            Some(super::Knowledge {
                prior: ks.prior,
                expected_victims: ks.expected_victims,
                strategy: ks.strategy,
                min_frontier_m: ks.min_frontier_m,
                comm: ks.comm,
                truth,
                truth_unknown_is_free,
                victims,
            })
        }
    };

    let name = raw.name.clone().unwrap_or_else(|| match &source {
        Source::File(p) => p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        Source::Embedded => "paper".into(),
    });
    Ok(Scenario {
        name,
        source,
        map_file,
        grid,
        unknown_is_free: map.unknown_is_free,
        inflated,
        planner,
        sim,
        robots,
        victims,
        exits,
        tasks,
        events,
        sensing,
        knowledge,
    })
}

/// `[sensing]`: the lidar's numbers, each in its range.
fn sensing_section(
    cx: &Ctx<'_>,
    raw: &toml::Spanned<RawSensing>,
    sim: &SimConfig,
) -> Result<SensingConfig, ScenarioError> {
    let s = raw.get_ref();
    let d = SensingConfig::default();
    let beams = match s.beams {
        None => d.beams,
        Some(b) if (1..=defaults::MAX_BEAMS as i64).contains(&b) => b as usize,
        Some(b) => {
            return Err(cx.err(
                Some(raw.span()),
                "sensing.beams",
                format!(
                    "must be a whole number in [1, {}], got {b}",
                    defaults::MAX_BEAMS
                ),
            ))
        }
    };
    let fov_deg = s.fov_deg.unwrap_or(d.fov_deg);
    if !(fov_deg.is_finite() && fov_deg > 0.0 && fov_deg <= 360.0) {
        return Err(cx.err(
            Some(raw.span()),
            "sensing.fov_deg",
            format!("must be in (0, 360] degrees, got {fov_deg}"),
        ));
    }
    let range_m = s.range_m.unwrap_or(d.range_m);
    if !(range_m.is_finite() && range_m > 0.0 && range_m <= defaults::MAX_LIDAR_RANGE) {
        return Err(cx.err(
            Some(raw.span()),
            "sensing.range_m",
            format!(
                "must be in (0, {}] metres, got {range_m}",
                defaults::MAX_LIDAR_RANGE
            ),
        ));
    }
    let range_sigma_m = cx.in_range(
        "sensing.range_sigma_m",
        s.range_sigma_m.unwrap_or(d.range_sigma_m),
        0.0,
        range_m,
    )?;
    let rate_hz = s.rate_hz.unwrap_or(d.rate_hz);
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= sim.control_rate) {
        return Err(cx.err(
            Some(raw.span()),
            "sensing.rate_hz",
            format!(
                "must be in (0, {}] (sim.control_rate: a scan is taken on a control tick), got {rate_hz}",
                sim.control_rate
            ),
        ));
    }
    let victim_range_m = s.victim_range_m.unwrap_or(d.victim_range_m);
    if !(victim_range_m.is_finite()
        && victim_range_m > 0.0
        && victim_range_m <= defaults::MAX_LIDAR_RANGE)
    {
        return Err(cx.err(
            Some(raw.span()),
            "sensing.victim_range_m",
            format!(
                "must be in (0, {}] metres, got {victim_range_m}",
                defaults::MAX_LIDAR_RANGE
            ),
        ));
    }
    Ok(SensingConfig {
        beams,
        fov_deg,
        range_m,
        range_sigma_m,
        rate_hz,
        victim_range_m,
        logodds: logodds(cx, raw)?,
    })
}

/// `sensing.logodds_*`: a hit raises a cell's log-odds and a miss lowers it, and the clamps
/// lie on either side of 0 (the class boundary), or a cell could never change class.
fn logodds(cx: &Ctx<'_>, raw: &toml::Spanned<RawSensing>) -> Result<LogOdds, ScenarioError> {
    let s = raw.get_ref();
    let d = LogOdds::default();
    let m = defaults::MAX_LOGODDS;
    let one = |key: &str, v: Option<f64>, dv: f32, positive: bool| {
        let v = v.unwrap_or(f64::from(dv));
        let ok = v.is_finite() && v.abs() <= m && if positive { v > 0.0 } else { v < 0.0 };
        if ok {
            Ok(v as f32)
        } else {
            let want = if positive {
                format!("(0, {m}]")
            } else {
                format!("[-{m}, 0)")
            };
            Err(cx.err(
                Some(raw.span()),
                key,
                format!("must be in {want} (log-odds), got {v}"),
            ))
        }
    };
    Ok(LogOdds {
        hit: one("sensing.logodds_hit", s.logodds_hit, d.hit, true)?,
        miss: one("sensing.logodds_miss", s.logodds_miss, d.miss, false)?,
        min: one("sensing.logodds_min", s.logodds_min, d.min, false)?,
        max: one("sensing.logodds_max", s.logodds_max, d.max, true)?,
    })
}

/// `[tasks]`: the assignment rule and its objective. Without `tasks.assignment`, a file whose
/// robots name victims (as every file did before `[tasks]` existed) is assigned by hand.
fn tasks_section(
    cx: &Ctx<'_>,
    t: &RawTasks,
    names_victim: bool,
) -> Result<TaskConfig, ScenarioError> {
    let d = TaskConfig::default();
    let assignment = match &t.assignment {
        None if names_victim => AssignmentRule::Manual,
        None => d.assignment,
        Some(a) => match a.get_ref().as_str() {
            "optimal" => AssignmentRule::Optimal,
            "greedy" => AssignmentRule::Greedy,
            "manual" => AssignmentRule::Manual,
            other => {
                return Err(cx.err(
                    Some(a.span()),
                    "tasks.assignment",
                    format!(
                    "unknown assignment '{other}' (expected \"optimal\", \"greedy\" or \"manual\")"
                ),
                ))
            }
        },
    };
    let objective = match &t.objective {
        None => d.objective,
        Some(o) => match o.get_ref().as_str() {
            "makespan" => Objective::Makespan,
            "sum_of_times" => Objective::SumOfTimes,
            other => {
                return Err(cx.err(
                    Some(o.span()),
                    "tasks.objective",
                    format!(
                        "unknown objective '{other}' (expected \"makespan\" or \"sum_of_times\")"
                    ),
                ))
            }
        },
    };
    Ok(TaskConfig {
        assignment,
        objective,
    })
}

/// The cells of a `collapse` or `clear` event: a rectangle in world metres (every cell it
/// overlaps) or a list of world points (the cell of each); all inside the map.
fn event_cells(
    cx: &Ctx<'_>,
    key: &str,
    e: &RawEvent,
    grid: &OccupancyGrid,
) -> Result<Vec<usize>, ScenarioError> {
    let [ox, oy] = grid.origin();
    let res = grid.resolution();
    let (w, h) = (grid.width() as f64, grid.height() as f64);
    let ext = grid.extent();
    match (&e.rect, &e.cells) {
        (Some(_), Some(c)) => Err(cx.err(
            Some(c.span()),
            format!("{key}.cells"),
            "give either rect or cells, not both",
        )),
        (None, None) => Err(cx.err(
            Some(e.kind.span()),
            key,
            format!(
                "a '{}' event needs rect = [x0, y0, x1, y1] or cells = [[x, y], ...]",
                e.kind.get_ref()
            ),
        )),
        (Some(r), None) => {
            let [x0, y0, x1, y1] = *r.get_ref();
            let bad = |m: String| cx.err(Some(r.span()), format!("{key}.rect"), m);
            if ![x0, y0, x1, y1].iter().all(|v| v.is_finite()) {
                return Err(bad(format!(
                    "[{x0}, {y0}, {x1}, {y1}] has a number that is not finite"
                )));
            }
            if !(x0 < x1 && y0 < y1) {
                return Err(bad(format!(
                    "[{x0}, {y0}, {x1}, {y1}] is empty: need x0 < x1 and y0 < y1"
                )));
            }
            if x0 < ext[0] - 1e-9 || y0 < ext[1] - 1e-9 || x1 > ext[2] + 1e-9 || y1 > ext[3] + 1e-9
            {
                return Err(bad(format!(
                    "[{x0}, {y0}, {x1}, {y1}] reaches outside the map, which spans [{}, {}, {}, {}]",
                    ext[0], ext[1], ext[2], ext[3]
                )));
            }
            let c0 = ((x0 - ox) / res + 1e-9).floor().clamp(0.0, w - 1.0) as usize;
            let r0 = ((y0 - oy) / res + 1e-9).floor().clamp(0.0, h - 1.0) as usize;
            let c1 = ((x1 - ox) / res - 1e-9).ceil().clamp(1.0, w) as usize;
            let r1 = ((y1 - oy) / res - 1e-9).ceil().clamp(1.0, h) as usize;
            let mut cells = Vec::new();
            for row in r0..r1.max(r0 + 1) {
                for col in c0..c1.max(c0 + 1) {
                    cells.push(row * grid.width() + col);
                }
            }
            Ok(cells)
        }
        (None, Some(c)) => {
            if c.get_ref().is_empty() {
                return Err(cx.err(Some(c.span()), format!("{key}.cells"), "is empty"));
            }
            let mut cells = Vec::new();
            for (k, p) in c.get_ref().iter().enumerate() {
                let cell = grid.world_to_cell(*p).map_err(|m| {
                    cx.err(Some(c.span()), format!("{key}.cells[{k}]"), m.to_string())
                })?;
                cells.push(grid.index(cell));
            }
            cells.sort_unstable();
            cells.dedup();
            Ok(cells)
        }
    }
}

/// `[[events]]`: each time in [0, sim.time_limit], a known kind with exactly its keys, cells
/// inside the map, victims with new names inside the map and not inside a wall that no earlier
/// `clear` opens, robots by name. Sorted by time (stable).
fn events_section(
    cx: &Ctx<'_>,
    raw: &RawScenario,
    grid: &OccupancyGrid,
    sim: &SimConfig,
    robots: &[RobotSpec],
    victims: &[GoalSpec],
) -> Result<Vec<ScenarioEvent>, ScenarioError> {
    let mut out: Vec<ScenarioEvent> = Vec::new();
    let mut names: HashSet<String> = raw
        .robots
        .iter()
        .map(|r| r.name.clone())
        .chain(victims.iter().map(|v| v.name.clone()))
        .chain(raw.exits.iter().map(|e| e.name.clone()))
        .collect();
    let mut failed: HashSet<usize> = HashSet::new();
    // Cells opened by `clear` events so far, in file order of time (checked after sorting).
    let mut order: Vec<usize> = (0..raw.events.len()).collect();
    order.sort_by(|&a, &b| {
        raw.events[a]
            .get_ref()
            .time
            .get_ref()
            .total_cmp(raw.events[b].get_ref().time.get_ref())
            .then(a.cmp(&b))
    });
    let mut opened: HashSet<usize> = HashSet::new();
    for i in order {
        let e = raw.events[i].get_ref();
        let key = format!("events[{i}]");
        let t = *e.time.get_ref();
        if !(t.is_finite() && t >= 0.0) {
            return Err(cx.err(
                Some(e.time.span()),
                format!("{key}.time"),
                format!("must be a time >= 0 s, got {t}"),
            ));
        }
        if t > sim.time_limit {
            return Err(cx.err(
                Some(e.time.span()),
                format!("{key}.time"),
                format!(
                    "{t} s is past sim.time_limit ({} s): the event could never happen",
                    sim.time_limit
                ),
            ));
        }
        let kind = e.kind.get_ref().as_str();
        let allowed: &[&str] = match kind {
            "collapse" | "clear" => &["rect", "cells"],
            "victim" => &["name", "position", "priority", "report_delay"],
            "robot_failure" => &["robot"],
            other => {
                return Err(cx.err(
                    Some(e.kind.span()),
                    format!("{key}.kind"),
                    format!(
                        "unknown kind '{other}' (expected \"collapse\", \"clear\", \"victim\" or \"robot_failure\")"
                    ),
                ))
            }
        };
        let present: [(&str, Option<Range<usize>>); 7] = [
            ("rect", e.rect.as_ref().map(|x| x.span())),
            ("cells", e.cells.as_ref().map(|x| x.span())),
            ("name", e.name.as_ref().map(|x| x.span())),
            ("position", e.position.as_ref().map(|x| x.span())),
            ("priority", e.priority.as_ref().map(|x| x.span())),
            ("report_delay", e.report_delay.as_ref().map(|x| x.span())),
            ("robot", e.robot.as_ref().map(|x| x.span())),
        ];
        for (k, span) in present {
            if let Some(span) = span {
                if !allowed.contains(&k) {
                    return Err(cx.err(
                        Some(span),
                        format!("{key}.{k}"),
                        format!(
                            "does not apply to a '{kind}' event (its keys: {})",
                            allowed.join(", ")
                        ),
                    ));
                }
            }
        }
        let spec = match kind {
            "collapse" => {
                let cells = event_cells(cx, &key, e, grid)?;
                for c in &cells {
                    opened.remove(c);
                }
                EventSpec::Collapse { cells }
            }
            "clear" => {
                let cells = event_cells(cx, &key, e, grid)?;
                opened.extend(cells.iter().copied());
                EventSpec::Clear { cells }
            }
            "victim" => {
                let name = e.name.as_ref().ok_or_else(|| {
                    cx.err(
                        Some(e.kind.span()),
                        format!("{key}.name"),
                        "a 'victim' event needs name",
                    )
                })?;
                let n = name.get_ref();
                if n.is_empty()
                    || !n
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
                {
                    return Err(cx.err(
                        Some(name.span()),
                        format!("{key}.name"),
                        format!("'{n}': use letters, digits, '_' and '-' only (names become entity paths)"),
                    ));
                }
                if !names.insert(n.clone()) {
                    return Err(cx.err(
                        Some(name.span()),
                        format!("{key}.name"),
                        format!("duplicate name '{n}'"),
                    ));
                }
                let pos = e.position.as_ref().ok_or_else(|| {
                    cx.err(
                        Some(e.kind.span()),
                        format!("{key}.position"),
                        "a 'victim' event needs position = [x, y]",
                    )
                })?;
                let p = *pos.get_ref();
                let cell = grid.world_to_cell(p).map_err(|m| {
                    cx.err(Some(pos.span()), format!("{key}.position"), m.to_string())
                })?;
                let flat = grid.index(cell);
                if grid.cells()[flat] == Cell::Occupied && !opened.contains(&flat) {
                    return Err(cx.err(
                        Some(pos.span()),
                        format!("{key}.position"),
                        format!(
                            "[{}, {}] is inside a wall, and no earlier 'clear' event opens it",
                            p[0], p[1]
                        ),
                    ));
                }
                let report_delay = match &e.report_delay {
                    None => 0.0,
                    Some(d) => {
                        let v = *d.get_ref();
                        if !(v.is_finite() && v >= 0.0) {
                            return Err(cx.err(
                                Some(d.span()),
                                format!("{key}.report_delay"),
                                format!("must be a finite number of seconds >= 0, got {v}"),
                            ));
                        }
                        v
                    }
                };
                EventSpec::Victim {
                    victim: GoalSpec {
                        name: n.clone(),
                        position: p,
                        priority: e.priority.as_ref().map_or(0, |x| *x.get_ref()),
                    },
                    report_delay,
                }
            }
            _ => {
                let r = e.robot.as_ref().ok_or_else(|| {
                    cx.err(
                        Some(e.kind.span()),
                        format!("{key}.robot"),
                        "a 'robot_failure' event needs robot",
                    )
                })?;
                let robot = robots
                    .iter()
                    .position(|x| &x.name == r.get_ref())
                    .ok_or_else(|| {
                        cx.err(
                            Some(r.span()),
                            format!("{key}.robot"),
                            format!("'{}' is not a robot", r.get_ref()),
                        )
                    })?;
                if !failed.insert(robot) {
                    return Err(cx.err(
                        Some(r.span()),
                        format!("{key}.robot"),
                        format!("robot '{}' already fails in an earlier event", r.get_ref()),
                    ));
                }
                EventSpec::RobotFailure { robot }
            }
        };
        out.push(ScenarioEvent {
            time: t,
            kind: spec,
        });
    }
    Ok(out)
}

/// The paper's reactive rule serves one victim per robot on an unchanging map.
fn check_reactive(
    cx: &Ctx<'_>,
    sim: &SimConfig,
    tasks: &TaskConfig,
    robots: &[RobotSpec],
    victims: &[GoalSpec],
    events: &[ScenarioEvent],
) -> Result<(), ScenarioError> {
    if sim.coordination != super::CoordinationMode::Reactive {
        return Ok(());
    }
    let why = if !events.is_empty() {
        Some("[[events]]".to_string())
    } else if victims.len() != robots.len() {
        Some(format!(
            "{} victims for {} robots",
            victims.len(),
            robots.len()
        ))
    } else if robots.iter().any(|r| r.capacity != 1) {
        Some("a robot capacity above 1".to_string())
    } else {
        None
    };
    match why {
        Some(w) => Err(cx.err(
            None,
            "sim.coordination",
            format!(
                "\"reactive\" (the paper's rule) serves exactly one victim per robot on a map that does not change; this scenario has {w}: use \"planned\" (tasks: {})",
                tasks.assignment.name()
            ),
        )),
        None => Ok(()),
    }
}

/// The `[map]` settings that validation needs beyond the loaded grid.
struct MapSection {
    margin: f64,
    unknown_is_free: bool,
}

fn map_section(cx: &Ctx<'_>, m: &RawMap) -> Result<MapSection, ScenarioError> {
    Ok(MapSection {
        margin: cx.non_negative(
            "map.inflation_margin",
            m.inflation_margin.unwrap_or(defaults::INFLATION_MARGIN),
        )?,
        unknown_is_free: m.unknown_is_free.unwrap_or(false),
    })
}

/// `[planner]`: every key, defaults from [`PlannerConfig::defaults`].
fn planner_section(
    cx: &Ctx<'_>,
    p: &RawPlanner,
    grid: &OccupancyGrid,
) -> Result<PlannerConfig, ScenarioError> {
    let model = p.model.unwrap_or(defaults::MODEL);
    let d = PlannerConfig::defaults(model, grid);
    let gamma = p.gamma.unwrap_or(d.gamma);
    if !(gamma.is_finite() && gamma > 0.0 && gamma <= 1.0) {
        return Err(cx.err(
            None,
            "planner.gamma",
            format!("must be in (0, 1], got {gamma}"),
        ));
    }
    if model == ModelKind::Paper && gamma >= 1.0 {
        return Err(cx.err(
            None,
            "planner.gamma",
            format!("the paper model discounts every payoff and needs gamma < 1, got {gamma}"),
        ));
    }
    let epsilon = cx.positive("planner.epsilon", p.epsilon.unwrap_or(d.epsilon))?;
    let stop = match p.stop.as_deref() {
        None => d.stop,
        Some("span") => StopRule::Span,
        Some("literal") => StopRule::Literal,
        Some("max-change") => StopRule::MaxChange,
        Some(other) => {
            return Err(cx.err(
                None,
                "planner.stop",
                format!("unknown stopping rule '{other}' (expected \"span\", \"literal\" or \"max-change\")"),
            ))
        }
    };
    let actions = match p.actions {
        None => d.actions,
        Some(4) => ActionSet::Four,
        Some(8) => ActionSet::Eight,
        Some(n) => return Err(cx.err(None, "planner.actions", format!("must be 4 or 8, got {n}"))),
    };
    let slip = cx.in_range("planner.slip", p.slip.unwrap_or(d.slip), 0.0, 0.5)?;
    let goal_reward = cx.finite(
        "planner.goal_reward",
        p.goal_reward.unwrap_or(defaults::goal_reward(gamma)),
    )?;
    let crash_cost = cx.non_negative("planner.crash_cost", p.crash_cost.unwrap_or(d.crash_cost))?;
    let sweep = match p.sweep.as_deref() {
        None => d.sweep,
        Some("jacobi") => Sweep::Jacobi,
        Some("gauss-seidel") => Sweep::GaussSeidel,
        Some("ordered") => Sweep::Ordered,
        Some(other) => {
            return Err(cx.err(
                None,
                "planner.sweep",
                format!(
                    "unknown sweep '{other}' (expected \"jacobi\", \"gauss-seidel\" or \"ordered\")"
                ),
            ))
        }
    };
    let max_sweeps = p.max_sweeps.unwrap_or(d.max_sweeps);
    if max_sweeps == 0 {
        return Err(cx.err(None, "planner.max_sweeps", "must be at least 1"));
    }
    Ok(PlannerConfig {
        model,
        gamma,
        epsilon,
        stop,
        actions,
        slip,
        goal_reward,
        crash_cost,
        slip_crash: p.slip_crash.unwrap_or(d.slip_crash),
        sweep,
        max_sweeps,
        inflate: p.inflate.unwrap_or(d.inflate),
    })
}

/// `[sim]`: every key, defaults from [`SimConfig::default`]; `robots` for `sim.priority`;
/// `exploring`: the scenario has a `[knowledge]` section.
fn sim_section(
    cx: &Ctx<'_>,
    s: &RawSim,
    robots: &[RobotSpec],
    exploring: bool,
) -> Result<SimConfig, ScenarioError> {
    let d = SimConfig::default();
    let noise = match s.noise.as_deref().unwrap_or(d.noise.name()) {
        "none" => NoiseConfig::None,
        "gaussian" => {
            let NoiseConfig::Gaussian {
                speed_sigma,
                heading_sigma_deg,
            } = NoiseConfig::GAUSSIAN
            else {
                unreachable!("NoiseConfig::GAUSSIAN is Gaussian")
            };
            NoiseConfig::Gaussian {
                speed_sigma: cx
                    .non_negative("sim.speed_sigma", s.speed_sigma.unwrap_or(speed_sigma))?,
                heading_sigma_deg: cx.non_negative(
                    "sim.heading_sigma_deg",
                    s.heading_sigma_deg.unwrap_or(heading_sigma_deg),
                )?,
            }
        }
        "slip" => {
            let NoiseConfig::Slip { p } = NoiseConfig::SLIP else {
                unreachable!("NoiseConfig::SLIP is Slip")
            };
            NoiseConfig::Slip {
                p: cx.in_range(
                    "sim.slip_probability",
                    s.slip_probability.unwrap_or(p),
                    0.0,
                    0.5,
                )?,
            }
        }
        other => {
            return Err(cx.err(
                None,
                "sim.noise",
                format!("unknown noise '{other}' (expected \"gaussian\", \"slip\" or \"none\")"),
            ))
        }
    };
    let dt = s.dt.unwrap_or(d.dt);
    if !(dt.is_finite() && (defaults::MIN_DT..=defaults::MAX_DT).contains(&dt)) {
        return Err(cx.err(
            None,
            "sim.dt",
            format!(
                "must be a physics step in [{}, {}] s (above it the physics is unstable), got {dt}",
                defaults::MIN_DT,
                defaults::MAX_DT
            ),
        ));
    }
    let control_rate = cx.positive("sim.control_rate", s.control_rate.unwrap_or(d.control_rate))?;
    if let Some(m) = defaults::control_rate_problem(dt, control_rate) {
        return Err(cx.err(None, "sim.control_rate", m));
    }
    let time_limit = s.time_limit.unwrap_or(d.time_limit);
    if let Some(m) = defaults::time_limit_problem(time_limit) {
        return Err(cx.err(None, "sim.time_limit", m));
    }
    let priority = match &s.priority {
        None => robots.iter().map(|r| r.name.clone()).collect(),
        Some(p) => {
            let mut seen = HashSet::new();
            for n in p {
                if !robots.iter().any(|r| &r.name == n) {
                    return Err(cx.err(None, "sim.priority", format!("'{n}' is not a robot")));
                }
                if !seen.insert(n.clone()) {
                    return Err(cx.err(None, "sim.priority", format!("'{n}' is listed twice")));
                }
            }
            if seen.len() != robots.len() {
                return Err(cx.err(None, "sim.priority", "must list every robot exactly once"));
            }
            p.clone()
        }
    };
    Ok(SimConfig {
        seed: s.seed.unwrap_or(d.seed),
        yield_distance: cx.non_negative(
            "sim.yield_distance",
            s.yield_distance.unwrap_or(d.yield_distance),
        )?,
        time_limit,
        dt,
        control_rate,
        max_speed: cx.positive("sim.max_speed", s.max_speed.unwrap_or(d.max_speed))?,
        noise,
        priority,
        pickup_radius: cx.positive(
            "sim.pickup_radius",
            s.pickup_radius.unwrap_or(d.pickup_radius),
        )?,
        exit_radius: cx.positive("sim.exit_radius", s.exit_radius.unwrap_or(d.exit_radius))?,
        watchdog: cx.positive("sim.watchdog", s.watchdog.unwrap_or(d.watchdog))?,
        coordination: match s.coordination.as_deref() {
            None => d.coordination,
            Some("planned") => super::CoordinationMode::Planned,
            Some("reactive") => super::CoordinationMode::Reactive,
            Some(other) => {
                return Err(cx.err(
                    None,
                    "sim.coordination",
                    format!(
                        "unknown coordination '{other}' (expected \"planned\" or \"reactive\")"
                    ),
                ))
            }
        },
        coord_margin: cx.in_range(
            "sim.coord_margin",
            s.coord_margin.unwrap_or(d.coord_margin),
            0.05,
            5.0,
        )?,
        coord_graph: match s.coord_graph.as_deref() {
            None if exploring => defaults::EXPLORING_COORD_GRAPH,
            None => d.coord_graph,
            Some("centres") => super::CoordGraphKind::Centres,
            Some("lanes") => super::CoordGraphKind::Lanes,
            Some("auto") => super::CoordGraphKind::Auto,
            Some(other) => {
                return Err(cx.err(
                    None,
                    "sim.coord_graph",
                    format!(
                        "unknown coordination graph '{other}' (expected \"auto\", \"lanes\" or \"centres\")"
                    ),
                ))
            }
        },
        coord_refine: match s.coord_refine {
            None => d.coord_refine,
            Some(k) if (0..=defaults::MAX_COORD_REFINE).contains(&k) => k as u32,
            Some(k) => {
                return Err(cx.err(
                    None,
                    "sim.coord_refine",
                    format!(
                        "must be an integer in [0, {}], got {k}",
                        defaults::MAX_COORD_REFINE
                    ),
                ))
            }
        },
        // Straight drives are the default of known-map missions only: an exploring team
        // drives stop by stop unless its file asks for them (measured: docs/exploration.md).
        shortcuts: s.shortcuts.unwrap_or(d.shortcuts && !exploring),
        coord_ties: match s.coord_ties.as_deref() {
            None => d.coord_ties,
            Some("line") => super::CoordTies::Line,
            Some("policy") => super::CoordTies::Policy,
            Some(other) => {
                return Err(cx.err(
                    None,
                    "sim.coord_ties",
                    format!("unknown tie-break '{other}' (expected \"line\" or \"policy\")"),
                ))
            }
        },
        safety: s.safety.unwrap_or(d.safety),
        replan_deviation: cx.in_range(
            "sim.replan_deviation",
            s.replan_deviation.unwrap_or(d.replan_deviation),
            0.01,
            1000.0,
        )?,
    })
}

/// At least one robot, victim and exit; every name non-empty, path-safe and unique.
fn check_names(cx: &Ctx<'_>, raw: &RawScenario) -> Result<(), ScenarioError> {
    if raw.robots.is_empty() {
        return Err(cx.err(None, "robots", "at least one [[robots]] is needed"));
    }
    if raw.victims.is_empty() {
        return Err(cx.err(None, "victims", "at least one [[victims]] is needed"));
    }
    if raw.exits.is_empty() {
        return Err(cx.err(None, "exits", "at least one [[exits]] is needed"));
    }
    let mut names = HashSet::new();
    let mut keyed: Vec<(String, &String)> = Vec::new();
    for (i, r) in raw.robots.iter().enumerate() {
        keyed.push((format!("robots[{i}].name"), &r.name));
    }
    for (i, v) in raw.victims.iter().enumerate() {
        keyed.push((format!("victims[{i}].name"), &v.name));
    }
    for (i, x) in raw.exits.iter().enumerate() {
        keyed.push((format!("exits[{i}].name"), &x.name));
    }
    for (key, name) in keyed {
        if name.is_empty() {
            return Err(cx.err(None, key, "must not be empty"));
        }
        if !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(cx.err(
                None,
                key,
                format!(
                    "'{name}': use letters, digits, '_' and '-' only (names become entity paths)"
                ),
            ));
        }
        if !names.insert(name.clone()) {
            return Err(cx.err(None, key, format!("duplicate name '{name}'")));
        }
    }
    Ok(())
}

/// The largest robot radius (each one checked), which the map is inflated by.
fn largest_radius(cx: &Ctx<'_>, robots: &[RawRobot]) -> Result<f64, ScenarioError> {
    let mut m: f64 = 0.0;
    for (i, r) in robots.iter().enumerate() {
        m = m.max(cx.positive(
            &format!("robots[{i}].radius"),
            r.radius.unwrap_or(defaults::ROBOT_RADIUS),
        )?);
    }
    Ok(m)
}

/// What checking positions against the map needs.
struct Places<'a> {
    cx: &'a Ctx<'a>,
    grid: &'a OccupancyGrid,
    admissible: &'a [bool],
    inflated: &'a InflatedMap,
    unknown_is_free: bool,
    /// Manual assignment because `tasks.assignment` is absent and a robot names a victim.
    manual_inferred: bool,
}

impl Places<'_> {
    /// Why the assignment is manual, for messages.
    fn why_manual(&self) -> &'static str {
        if self.manual_inferred {
            "assignment is manual since tasks.assignment is not set and a robot names its victim"
        } else {
            "tasks.assignment = \"manual\""
        }
    }

    /// The flat cell of a position, or an error at its line and column.
    fn cell(&self, key: &str, sp: &toml::Spanned<[f64; 2]>) -> Result<usize, ScenarioError> {
        point_cell(
            self.grid,
            self.admissible,
            self.inflated,
            self.unknown_is_free,
            *sp.get_ref(),
        )
        .map_err(|m| self.cx.err(Some(sp.span()), key, m))
    }

    /// `[[victims]]` or `[[exits]]` (`table`): each position admissible.
    fn goals(
        &self,
        table: &str,
        raw: &[(&str, &toml::Spanned<[f64; 2]>)],
    ) -> Result<(Vec<GoalSpec>, Vec<usize>), ScenarioError> {
        let mut goals = Vec::new();
        let mut cells = Vec::new();
        for (i, (name, position)) in raw.iter().enumerate() {
            cells.push(self.cell(&format!("{table}[{i}].position ('{name}')"), position)?);
            goals.push(GoalSpec {
                name: name.to_string(),
                position: *position.get_ref(),
                priority: 0,
            });
        }
        Ok((goals, cells))
    }

    /// `[[robots]]`: starts admissible and apart; under manual assignment one victim per robot
    /// and a robot per victim, else none named; every victim reachable from some start and some
    /// exit reachable from it (from the robot's victim, under manual assignment).
    fn robots(
        &self,
        raw: &RawScenario,
        tasks: &TaskConfig,
        victims: &[GoalSpec],
        victim_cells: &[usize],
        exits: &[GoalSpec],
        exit_cells: &[usize],
    ) -> Result<Vec<RobotSpec>, ScenarioError> {
        let cx = self.cx;
        let manual = tasks.assignment == AssignmentRule::Manual;
        let mut robots: Vec<RobotSpec> = Vec::new();
        let mut claimed: Vec<Option<String>> = vec![None; victims.len()];
        let mut reached = vec![false; victims.len()];
        let victim_reach: Vec<Vec<u32>> = victim_cells
            .iter()
            .map(|&c| bfs(self.grid, self.admissible, c))
            .collect();
        for (i, r) in raw.robots.iter().enumerate() {
            let key = format!("robots[{i}]");
            let start_cell = self.cell(&format!("{key}.start ('{}')", r.name), &r.start)?;
            let radius = r.radius.unwrap_or(defaults::ROBOT_RADIUS);
            let capacity = match &r.capacity {
                None => 1,
                Some(c) => {
                    let v = *c.get_ref();
                    let max = crate::coord::lacam::MAX_TRIP as i64;
                    if !(1..=max).contains(&v) {
                        return Err(cx.err(
                            Some(c.span()),
                            format!("{key}.capacity"),
                            format!("must be a number of victims from 1 to {max}, got {v}"),
                        ));
                    }
                    v as usize
                }
            };
            for (v, reach) in victim_reach.iter().enumerate() {
                reached[v] |= reach[start_cell] != u32::MAX;
            }
            let (victim, exit) = if manual {
                let (victim, exit) = self.manual_task(
                    &key,
                    r,
                    victims,
                    victim_cells,
                    exits,
                    exit_cells,
                    start_cell,
                )?;
                if let Some(other) = &claimed[victim] {
                    return Err(cx.err(
                        r.victim.as_ref().map(|v| v.span()),
                        format!("{key}.victim"),
                        format!(
                            "victim '{}' is already assigned to robot '{other}'",
                            victims[victim].name
                        ),
                    ));
                }
                claimed[victim] = Some(r.name.clone());
                (Some(victim), exit)
            } else {
                for (k, v) in [("victim", &r.victim), ("exit", &r.exit)] {
                    if let Some(v) = v {
                        return Err(cx.err(
                            Some(v.span()),
                            format!("{key}.{k}"),
                            format!(
                                "'{}' is set, but tasks.assignment is \"{}\", which chooses victims and exits itself: set tasks.assignment = \"manual\" to keep hand-assigned victims, or remove this key",
                                v.get_ref(),
                                tasks.assignment.name()
                            ),
                        ));
                    }
                }
                (None, None)
            };
            let start = *r.start.get_ref();
            for o in &robots {
                let d = crate::geom::dist(start, o.start);
                if d < radius + o.radius {
                    return Err(cx.err(
                        Some(r.start.span()),
                        format!("{key}.start ('{}')", r.name),
                        format!(
                            "overlaps robot '{}' at start: centres {d:.2} m apart, radii sum {:.2} m",
                            o.name,
                            radius + o.radius
                        ),
                    ));
                }
            }
            robots.push(RobotSpec {
                name: r.name.clone(),
                start,
                radius,
                victim,
                exit,
                capacity,
            });
        }
        if manual {
            if let Some(v) = claimed.iter().position(|c| c.is_none()) {
                return Err(cx.err(
                    Some(raw.victims[v].position.span()),
                    format!("victims[{v}] ('{}')", victims[v].name),
                    format!(
                        "no robot is assigned to this victim ({}), so the mission could never succeed",
                        self.why_manual()
                    ),
                ));
            }
        }
        for (v, from_victim) in victim_reach.iter().enumerate() {
            if !exit_cells.iter().any(|&e| from_victim[e] != u32::MAX) {
                return Err(cx.err(
                    None,
                    format!("victims[{v}] ('{}')", victims[v].name),
                    "no exit can be reached from this victim through admissible cells",
                ));
            }
        }
        if let Some(v) = reached.iter().position(|r| !r) {
            return Err(cx.err(
                Some(raw.victims[v].position.span()),
                format!("victims[{v}] ('{}')", victims[v].name),
                "no robot can reach this victim from its start through admissible cells",
            ));
        }
        Ok(robots)
    }

    /// A robot's hand-assigned victim and exit: the victim named and reachable from its start,
    /// the exit named (or none) and reachable from the victim.
    #[allow(clippy::too_many_arguments)]
    fn manual_task(
        &self,
        key: &str,
        r: &RawRobot,
        victims: &[GoalSpec],
        victim_cells: &[usize],
        exits: &[GoalSpec],
        exit_cells: &[usize],
        start_cell: usize,
    ) -> Result<(usize, Option<usize>), ScenarioError> {
        let cx = self.cx;
        let named = r.victim.as_ref().ok_or_else(|| {
            cx.err(
                Some(r.start.span()),
                format!("{key}.victim"),
                format!(
                    "robot '{}' names no victim, which it needs ({}; victims: {})",
                    r.name,
                    self.why_manual(),
                    list(victims)
                ),
            )
        })?;
        let victim = victims
            .iter()
            .position(|v| &v.name == named.get_ref())
            .ok_or_else(|| {
                cx.err(
                    Some(named.span()),
                    format!("{key}.victim"),
                    format!(
                        "'{}' is not a defined victim (victims: {})",
                        named.get_ref(),
                        list(victims)
                    ),
                )
            })?;
        let reach = bfs(self.grid, self.admissible, start_cell);
        if reach[victim_cells[victim]] == u32::MAX {
            return Err(cx.err(
                Some(r.start.span()),
                format!("{key}.start ('{}')", r.name),
                format!(
                    "victim '{}' at [{}, {}] cannot be reached from the start through \
                     admissible cells",
                    named.get_ref(),
                    victims[victim].position[0],
                    victims[victim].position[1]
                ),
            ));
        }
        let Some(name) = &r.exit else {
            return Ok((victim, None));
        };
        let e = exits
            .iter()
            .position(|x| &x.name == name.get_ref())
            .ok_or_else(|| {
                cx.err(
                    Some(name.span()),
                    format!("{key}.exit"),
                    format!(
                        "'{}' is not a defined exit (exits: {})",
                        name.get_ref(),
                        list(exits)
                    ),
                )
            })?;
        let from_victim = bfs(self.grid, self.admissible, victim_cells[victim]);
        if from_victim[exit_cells[e]] == u32::MAX {
            return Err(cx.err(
                Some(name.span()),
                format!("{key}.exit"),
                format!(
                    "exit '{}' cannot be reached from victim '{}'",
                    name.get_ref(),
                    named.get_ref()
                ),
            ));
        }
        Ok((victim, Some(e)))
    }
}

fn list(goals: &[GoalSpec]) -> String {
    goals
        .iter()
        .map(|g| g.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// 4-connected BFS step counts over admissible cells (`u32::MAX` = unreachable).
pub(crate) fn bfs(grid: &OccupancyGrid, admissible: &[bool], from: usize) -> Vec<u32> {
    let mut d = vec![u32::MAX; grid.len()];
    let mut q = VecDeque::new();
    if !admissible[from] {
        return d;
    }
    d[from] = 0;
    q.push_back(from);
    while let Some(x) = q.pop_front() {
        for y in grid.neighbors4(x) {
            if admissible[y] && d[y] == u32::MAX {
                d[y] = d[x] + 1;
                q.push_back(y);
            }
        }
    }
    d
}

/// The admissible cell centre nearest to `p`, and its distance.
pub(crate) fn nearest_admissible(
    grid: &OccupancyGrid,
    admissible: &[bool],
    p: [f64; 2],
) -> Option<([f64; 2], f64)> {
    let mut best: Option<([f64; 2], f64)> = None;
    for (i, &a) in admissible.iter().enumerate() {
        if !a {
            continue;
        }
        let q = grid.cell_center(grid.cell_of(i));
        let d = crate::geom::dist(q, p);
        if best.is_none_or(|(_, bd)| d < bd) {
            best = Some((q, d));
        }
    }
    best
}

/// The flat cell of `p` if a robot's centre may be there, else a message saying why not (off
/// the map, inside a wall, unknown, inside the inflated zone) and where the nearest admissible
/// cell is.
pub(crate) fn point_cell(
    grid: &OccupancyGrid,
    admissible: &[bool],
    inflated: &InflatedMap,
    unknown_is_free: bool,
    p: [f64; 2],
) -> Result<usize, String> {
    if !(p[0].is_finite() && p[1].is_finite()) {
        return Err(format!("[{}, {}] is not a finite point", p[0], p[1]));
    }
    let c = grid.world_to_cell(p).map_err(|e| e.to_string())?;
    let i = grid.index(c);
    if admissible[i] {
        return Ok(i);
    }
    let why = match grid.cells()[i] {
        Cell::Occupied => "is inside a wall".to_string(),
        Cell::Unknown if !unknown_is_free => {
            "is in an unknown cell (treated as blocked; set map.unknown_is_free = true to allow)"
                .to_string()
        }
        _ => format!(
            "is inside the inflated zone: clearance {:.2} m < radius {:.2} m + margin {:.2} m",
            inflated.clearance.clearance(i),
            inflated.radius,
            inflated.margin
        ),
    };
    let hint = nearest_admissible(grid, admissible, p)
        .map(|(q, d)| {
            format!(
                "; the nearest admissible cell centre is [{:.2}, {:.2}], {d:.2} m away",
                q[0], q[1]
            )
        })
        .unwrap_or_else(|| "; the map has no admissible cell".into());
    Err(format!("[{}, {}] {why}{hint}", p[0], p[1]))
}
