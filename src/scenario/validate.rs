//! Raw TOML values to a typed, checked [`Scenario`].

use std::collections::{HashSet, VecDeque};
use std::ops::Range;
use std::path::PathBuf;

use super::defaults;
use super::file::{line_col, RawGoal, RawMap, RawPlanner, RawRobot, RawScenario, RawSim};
use super::{
    GoalSpec, ModelKind, NoiseConfig, PlannerConfig, RobotSpec, Scenario, ScenarioError, SimConfig,
    Source,
};
use crate::map::{Cell, InflatedMap, OccupancyGrid};
use crate::mdp::{ActionSet, StopRule, Sweep};

pub use super::defaults::crash_cost as default_crash_cost;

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
    check_map_numbers(&raw, &source)?;
    let cx = Ctx {
        source: &source,
        text,
    };
    let map = map_section(&cx, &raw.map)?;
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
    let places = Places {
        cx: &cx,
        grid: &grid,
        admissible: &admissible,
        inflated: &inflated,
        unknown_is_free: map.unknown_is_free,
    };
    let (victims, victim_cells) = places.goals("victims", &raw.victims)?;
    let (exits, exit_cells) = places.goals("exits", &raw.exits)?;
    let robots = places.robots(&raw, &victims, &victim_cells, &exits, &exit_cells)?;
    let sim = sim_section(&cx, &raw.sim, &robots)?;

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
    })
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

/// `[sim]`: every key, defaults from [`SimConfig::default`]; `robots` for `sim.priority`.
fn sim_section(cx: &Ctx<'_>, s: &RawSim, robots: &[RobotSpec]) -> Result<SimConfig, ScenarioError> {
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
}

impl Places<'_> {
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
        raw: &[RawGoal],
    ) -> Result<(Vec<GoalSpec>, Vec<usize>), ScenarioError> {
        let mut goals = Vec::new();
        let mut cells = Vec::new();
        for (i, v) in raw.iter().enumerate() {
            cells.push(self.cell(
                &format!("{table}[{i}].position ('{}')", v.name),
                &v.position,
            )?);
            goals.push(GoalSpec {
                name: v.name.clone(),
                position: *v.position.get_ref(),
            });
        }
        Ok((goals, cells))
    }

    /// `[[robots]]`: starts admissible and apart, one robot per victim, victim and exit
    /// reachable.
    fn robots(
        &self,
        raw: &RawScenario,
        victims: &[GoalSpec],
        victim_cells: &[usize],
        exits: &[GoalSpec],
        exit_cells: &[usize],
    ) -> Result<Vec<RobotSpec>, ScenarioError> {
        let cx = self.cx;
        let mut robots: Vec<RobotSpec> = Vec::new();
        let mut claimed: Vec<Option<String>> = vec![None; victims.len()];
        for (i, r) in raw.robots.iter().enumerate() {
            let key = format!("robots[{i}]");
            let start_cell = self.cell(&format!("{key}.start ('{}')", r.name), &r.start)?;
            let radius = r.radius.unwrap_or(defaults::ROBOT_RADIUS);
            let victim = victims
                .iter()
                .position(|v| v.name == r.victim)
                .ok_or_else(|| {
                    cx.err(
                        None,
                        format!("{key}.victim"),
                        format!(
                            "'{}' is not a defined victim (victims: {})",
                            r.victim,
                            list(victims)
                        ),
                    )
                })?;
            if let Some(other) = &claimed[victim] {
                return Err(cx.err(
                    None,
                    format!("{key}.victim"),
                    format!(
                        "victim '{}' is already assigned to robot '{other}'",
                        r.victim
                    ),
                ));
            }
            claimed[victim] = Some(r.name.clone());
            let reach = bfs(self.grid, self.admissible, start_cell);
            if reach[victim_cells[victim]] == u32::MAX {
                return Err(cx.err(
                    Some(r.start.span()),
                    format!("{key}.start ('{}')", r.name),
                    format!(
                        "victim '{}' at [{}, {}] cannot be reached from the start through \
                         admissible cells",
                        r.victim, victims[victim].position[0], victims[victim].position[1]
                    ),
                ));
            }
            let from_victim = bfs(self.grid, self.admissible, victim_cells[victim]);
            let exit = match &r.exit {
                Some(name) => {
                    let e = exits.iter().position(|x| &x.name == name).ok_or_else(|| {
                        cx.err(
                            None,
                            format!("{key}.exit"),
                            format!("'{name}' is not a defined exit (exits: {})", list(exits)),
                        )
                    })?;
                    if from_victim[exit_cells[e]] == u32::MAX {
                        return Err(cx.err(
                            None,
                            format!("{key}.exit"),
                            format!("exit '{name}' cannot be reached from victim '{}'", r.victim),
                        ));
                    }
                    e
                }
                None => (0..exits.len())
                    .filter(|&e| from_victim[exit_cells[e]] != u32::MAX)
                    .min_by_key(|&e| (from_victim[exit_cells[e]], e))
                    .ok_or_else(|| {
                        cx.err(
                            None,
                            format!("victims ('{}')", r.victim),
                            "no exit can be reached from this victim through admissible cells",
                        )
                    })?,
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
            });
        }
        if let Some(v) = claimed.iter().position(|c| c.is_none()) {
            return Err(cx.err(
                Some(raw.victims[v].position.span()),
                format!("victims[{v}] ('{}')", victims[v].name),
                "no robot is assigned to this victim, so the mission could never succeed",
            ));
        }
        Ok(robots)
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
