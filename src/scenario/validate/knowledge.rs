//! `[knowledge]`: what the team knows at the start (the prior, and a look around from each
//! start and exit on the true building), the victims to be found, the strategy.

use std::path::{Path, PathBuf};

use super::super::file::{RawKnowledge, RawScenario};
use super::super::{Comm, ExploreStrategy, GoalSpec, Prior, Source};
use super::Ctx;
use crate::map::{Cell, OccupancyGrid};
use crate::scenario::{defaults, ScenarioError, SensingConfig};

/// Beams of the look around at each start and exit (denser than a lidar, so that nothing
/// within its range is missed between beams).
const LOOK_BEAMS: usize = 1440;

/// `[knowledge]` before the robots are validated: the settings, and the grid the team knows at
/// the start (which robots, exits and reported victims are then validated on).
pub(crate) struct KnowledgeStart {
    pub prior: Prior,
    pub expected_victims: Option<usize>,
    pub strategy: ExploreStrategy,
    pub min_frontier_m: f64,
    pub comm: Comm,
    pub known: OccupancyGrid,
}

/// Reads `[knowledge]` and builds the grid the team knows at the start: the prior's cells, then
/// what a noise-free look around (over the full circle, up to the lidar's range, through the
/// true building) from every robot's start and every exit sees.
pub(crate) fn start(
    cx: &Ctx<'_>,
    raw: &RawScenario,
    k: &toml::Spanned<RawKnowledge>,
    truth: &OccupancyGrid,
    unknown_is_free: bool,
    given: Option<&OccupancyGrid>,
) -> Result<KnowledgeStart, ScenarioError> {
    let kr = k.get_ref();
    let prior = match kr.prior.as_ref() {
        None => Prior::None,
        Some(p) => match p.get_ref().as_str() {
            "none" => Prior::None,
            "map" => Prior::Map,
            "" => {
                return Err(cx.err(
                    Some(p.span()),
                    "knowledge.prior",
                    "must be \"none\", \"map\" or a floor plan's file, got an empty string",
                ))
            }
            f => Prior::File(PathBuf::from(f)),
        },
    };
    let mut known: Vec<Cell> = match &prior {
        Prior::None => vec![Cell::Unknown; truth.len()],
        Prior::Map => truth.cells().to_vec(),
        Prior::File(f) => match given {
            Some(g) => same_grid(cx, kr, f, g, truth)?.cells().to_vec(),
            None => load_prior(cx, kr, f, truth)?.cells().to_vec(),
        },
    };
    let expected_victims = match &kr.expected_victims {
        None => None,
        Some(e) if (0..=1_000_000).contains(e.get_ref()) => Some(*e.get_ref() as usize),
        Some(e) => {
            return Err(cx.err(
                Some(e.span()),
                "knowledge.expected_victims",
                format!(
                    "must be a number of victims from 0 to 1000000, got {}",
                    e.get_ref()
                ),
            ))
        }
    };
    let strategy = match kr
        .strategy
        .as_ref()
        .map(|s| (s.get_ref().as_str(), s.span()))
    {
        None | Some(("coordinated", _)) => ExploreStrategy::Coordinated,
        Some(("nearest", _)) => ExploreStrategy::Nearest,
        Some((other, span)) => {
            return Err(cx.err(
                Some(span),
                "knowledge.strategy",
                format!("unknown strategy '{other}' (expected \"coordinated\" or \"nearest\")"),
            ))
        }
    };
    let min_frontier_m = match &kr.min_frontier_m {
        None => defaults::MIN_FRONTIER_M,
        Some(m) => {
            let v = *m.get_ref();
            if !(0.0..=1000.0).contains(&v) {
                return Err(cx.err(
                    Some(m.span()),
                    "knowledge.min_frontier_m",
                    format!("must be in [0, 1000] metres, got {v}"),
                ));
            }
            v
        }
    };
    let comm = comm(cx, kr, raw.robots.len(), truth.len())?;
    let range = look_range(raw);
    let points = raw
        .robots
        .iter()
        .map(|r| *r.start.get_ref())
        .chain(raw.exits.iter().map(|e| *e.position.get_ref()))
        .filter(|p| p[0].is_finite() && p[1].is_finite());
    for p in points {
        crate::map::ray::look_around(truth, unknown_is_free, p, range, LOOK_BEAMS, &mut known);
    }
    let known = OccupancyGrid::new(
        truth.width(),
        truth.height(),
        truth.resolution(),
        truth.origin(),
        known,
    )
    .expect("the geometry of a valid grid");
    Ok(KnowledgeStart {
        prior,
        expected_victims,
        strategy,
        min_frontier_m,
        comm,
        known,
    })
}

/// `knowledge.comm`: one team map (`"shared"`), or a map a robot, merged between robots within
/// `knowledge.comm_range_m` (`"range"`, which needs it; bounded by
/// [`defaults::MAX_RANGE_MAP_CELLS`] robot-cells).
fn comm(
    cx: &Ctx<'_>,
    kr: &RawKnowledge,
    robots: usize,
    cells: usize,
) -> Result<Comm, ScenarioError> {
    let range = kr.comm_range_m.as_ref();
    let shared_with_range = |r: &toml::Spanned<f64>| {
        cx.err(
            Some(r.span()),
            "knowledge.comm_range_m",
            "is only read with knowledge.comm = \"range\" (the default \"shared\" keeps one team map)",
        )
    };
    let Some(c) = &kr.comm else {
        return match range {
            Some(r) => Err(shared_with_range(r)),
            None => Ok(Comm::Shared),
        };
    };
    match c.get_ref().as_str() {
        "shared" => match range {
            Some(r) => Err(shared_with_range(r)),
            None => Ok(Comm::Shared),
        },
        "range" => {
            let Some(r) = range else {
                return Err(cx.err(
                    Some(c.span()),
                    "knowledge.comm",
                    "\"range\" needs knowledge.comm_range_m: the distance in metres within which robots merge their maps",
                ));
            };
            let v = *r.get_ref();
            if !(v.is_finite() && v > 0.0 && v <= defaults::MAX_COMM_RANGE) {
                return Err(cx.err(
                    Some(r.span()),
                    "knowledge.comm_range_m",
                    format!(
                        "must be in (0, {}] metres, got {v}",
                        defaults::MAX_COMM_RANGE
                    ),
                ));
            }
            if robots.saturating_mul(cells) > defaults::MAX_RANGE_MAP_CELLS {
                return Err(cx.err(
                    Some(c.span()),
                    "knowledge.comm",
                    format!(
                        "\"range\" keeps a map a robot: {robots} robots x {cells} cells is more than {} (use \"shared\", fewer robots or a coarser map)",
                        defaults::MAX_RANGE_MAP_CELLS
                    ),
                ));
            }
            Ok(Comm::Range(v))
        }
        other => Err(cx.err(
            Some(c.span()),
            "knowledge.comm",
            format!("unknown value '{other}' (expected \"shared\" or \"range\")"),
        )),
    }
}

/// The lidar's range for the look around (its default when `[sensing]` gives none or a value
/// that validation refuses later).
fn look_range(raw: &RawScenario) -> f64 {
    let d = SensingConfig::default().range_m;
    raw.sensing
        .as_ref()
        .and_then(|s| s.get_ref().range_m)
        .filter(|r| r.is_finite() && *r > 0.0 && *r <= defaults::MAX_LIDAR_RANGE)
        .unwrap_or(d)
}

/// The prior floor plan `file` (relative to the scenario's folder), of the true grid's
/// geometry.
fn load_prior(
    cx: &Ctx<'_>,
    kr: &RawKnowledge,
    file: &Path,
    truth: &OccupancyGrid,
) -> Result<OccupancyGrid, ScenarioError> {
    let span = kr.prior.as_ref().map(|p| p.span());
    let dir = match cx.source {
        Source::File(p) => p.parent().unwrap_or(Path::new(".")).to_path_buf(),
        Source::Embedded => PathBuf::from("."),
    };
    let path = dir.join(file);
    let opts = crate::map::LoadOptions {
        resolution: truth.resolution(),
        origin: truth.origin(),
        max_cells: truth.len() as u64,
    };
    let prior = crate::map::load_map(&path, &opts).map_err(|e| {
        cx.err(
            span.clone(),
            "knowledge.prior",
            format!("the floor plan {} could not be read: {e}", path.display()),
        )
    })?;
    same_grid(cx, kr, &path, &prior, truth)?;
    Ok(prior)
}

/// `prior` (from `path`) when it has the true grid's width and height (its resolution and
/// origin are the map's by construction).
fn same_grid<'g>(
    cx: &Ctx<'_>,
    kr: &RawKnowledge,
    path: &Path,
    prior: &'g OccupancyGrid,
    truth: &OccupancyGrid,
) -> Result<&'g OccupancyGrid, ScenarioError> {
    if prior.width() != truth.width() || prior.height() != truth.height() {
        return Err(cx.err(
            kr.prior.as_ref().map(|p| p.span()),
            "knowledge.prior",
            format!(
                "the floor plan {} is {}x{} cells, the map {}x{}: a prior must have the map's grid (width, height, resolution and origin)",
                path.display(),
                prior.width(),
                prior.height(),
                truth.width(),
                truth.height()
            ),
        ));
    }
    Ok(prior)
}

/// Every victim under `[knowledge]`, on the true building: on the map, on a free cell; with
/// whether it was reported (`known`, default false).
pub(crate) fn victims(
    cx: &Ctx<'_>,
    raw: &RawScenario,
    truth: &OccupancyGrid,
    unknown_is_free: bool,
) -> Result<Vec<(GoalSpec, bool)>, ScenarioError> {
    let mut out = Vec::with_capacity(raw.victims.len());
    for (i, v) in raw.victims.iter().enumerate() {
        let key = format!("victims[{i}].position ('{}')", v.name);
        let p = *v.position.get_ref();
        let cell = truth
            .world_to_cell(p)
            .map_err(|_| cx.err(Some(v.position.span()), key.clone(), "is off the map"))?;
        let free = match truth.cells()[truth.index(cell)] {
            Cell::Free => true,
            Cell::Unknown => unknown_is_free,
            Cell::Occupied => false,
        };
        if !free {
            return Err(cx.err(
                Some(v.position.span()),
                key,
                "is inside a wall of the true building (the map file)",
            ));
        }
        out.push((
            GoalSpec {
                name: v.name.clone(),
                position: p,
                priority: v.priority.unwrap_or(0),
            },
            v.known.as_ref().is_some_and(|k| *k.get_ref()),
        ));
    }
    Ok(out)
}
