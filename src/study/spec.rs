//! The study file: a scenario (a file, the embedded paper scenario or a generated family),
//! fixed overrides, a grid and/or a list of parameter points, seeds per point, and plots.
//!
//! ```toml
//! name = "noise"
//! seeds = 100
//! [scenario]
//! file = "../maps/paper.toml"      # relative to the study; or paper = true; or
//!                                  # family = "corridor", seed = 1, robots = 4
//! [set]                            # applied to every point
//! sim.time_limit = 900
//! [[points]]                       # a list of points...
//! sim.noise = "slip"
//! sim.slip_probability = 0.1
//! [grid]                           # ...each crossed with every combination of the grid
//! sim.safety = [true, false]
//! [[plot]]
//! x = "sim.slip_probability"       # the x axis; one line per value of `series`
//! series = "sim.safety"
//! filter = { sim.noise = "slip" }  # only these points
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::{Table, Value};

use super::overrides::{value_text, Override};
use super::records::{Param, PlotSpec, MAX_POINTS, MAX_RUNS};
use super::{ScenarioInput, StudyError};
use crate::generate::family::Family;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStudy {
    name: Option<String>,
    seeds: u64,
    first_seed: Option<u64>,
    scenario: RawInput,
    #[serde(default)]
    set: Table,
    #[serde(default)]
    grid: Table,
    #[serde(default)]
    points: Vec<Table>,
    #[serde(default)]
    plot: Vec<RawPlot>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInput {
    file: Option<String>,
    paper: Option<bool>,
    family: Option<String>,
    seed: Option<u64>,
    robots: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlot {
    name: Option<String>,
    x: String,
    series: Option<String>,
    #[serde(default)]
    filter: Table,
}

/// A study, parsed and expanded into its points.
#[derive(Debug, Clone)]
pub struct Study {
    /// Name (default: the file's stem).
    pub name: String,
    /// The study file.
    pub path: PathBuf,
    /// The scenario.
    pub input: ScenarioInput,
    /// Overrides of every point.
    pub base: Vec<Override>,
    /// Every point: its overrides (list keys first, then grid keys).
    pub points: Vec<Vec<Override>>,
    /// Seeds per point.
    pub seeds: u64,
    /// First seed.
    pub first_seed: u64,
    /// Plots.
    pub plots: Vec<PlotSpec>,
}

/// A nested table as dotted paths to its leaves.
fn flatten(prefix: &str, t: &Table, out: &mut Vec<(String, Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(inner) => flatten(&key, inner, out),
            other => out.push((key, other.clone())),
        }
    }
}

impl Study {
    /// Reads a study file.
    pub fn load(path: &Path) -> Result<Self, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|e| StudyError::Io {
            path: path.to_path_buf(),
            what: "cannot read",
            source: e,
        })?;
        Self::parse(&text, path)
    }

    /// Parses study text that lives at `path` (a scenario file is relative to it).
    pub fn parse(text: &str, path: &Path) -> Result<Self, StudyError> {
        let file = path.display().to_string();
        let bad = |key: &str, message: String| StudyError::Study {
            file: file.clone(),
            key: key.to_string(),
            message,
        };
        let raw: RawStudy = toml::from_str(text)
            .map_err(|e| bad("toml", e.to_string().trim_end().replace('\n', "\n  ")))?;
        if raw.seeds == 0 {
            return Err(bad("seeds", "must be at least 1".into()));
        }
        let first_seed = raw.first_seed.unwrap_or(1);
        if first_seed.checked_add(raw.seeds - 1).is_none() {
            return Err(bad("seeds", "the last seed would pass 2^64 - 1".into()));
        }
        let s = &raw.scenario;
        let input = match (&s.file, s.paper, &s.family) {
            (Some(f), None | Some(false), None) => {
                if s.seed.is_some() || s.robots.is_some() {
                    return Err(bad(
                        "scenario",
                        "seed and robots are for a family, not a file".into(),
                    ));
                }
                let dir = path.parent().unwrap_or(Path::new("."));
                ScenarioInput::load(Some(&dir.join(f)))?
            }
            (None, Some(true), None) => ScenarioInput::Paper,
            (None, None | Some(false), Some(kind)) => {
                let kind: Family = kind.parse().map_err(|m| bad("scenario.family", m))?;
                ScenarioInput::family(
                    kind,
                    s.seed.unwrap_or(1),
                    s.robots
                        .ok_or_else(|| bad("scenario.robots", "a family needs robots".into()))?,
                )?
            }
            _ => {
                return Err(bad(
                    "scenario",
                    "give exactly one of file = \"...\", paper = true, family = \"KIND\"".into(),
                ))
            }
        };
        let mut base = Vec::new();
        let mut set = Vec::new();
        flatten("", &raw.set, &mut set);
        for (k, v) in set {
            base.push(Override::new(&k, v)?);
        }
        let mut grid = Vec::new();
        flatten("", &raw.grid, &mut grid);
        let mut axes: Vec<(String, Vec<Value>)> = Vec::new();
        for (k, v) in grid {
            match v {
                Value::Array(a) if !a.is_empty() => axes.push((k, a)),
                _ => {
                    return Err(bad(
                        &format!("grid.{k}"),
                        "must be a non-empty list of values".into(),
                    ))
                }
            }
        }
        let mut list: Vec<Vec<(String, Value)>> = Vec::new();
        for (i, t) in raw.points.iter().enumerate() {
            let mut p = Vec::new();
            flatten("", t, &mut p);
            if p.is_empty() {
                return Err(bad(&format!("points[{i}]"), "is empty".into()));
            }
            list.push(p);
        }
        if list.is_empty() {
            list.push(Vec::new());
        }
        // Counted before the grid is expanded, so that an absurd grid is refused, not built.
        let sizes = axes.iter().map(|(_, v)| v.len());
        check_size(list.len(), sizes, raw.seeds).map_err(|(key, m)| bad(key, m))?;
        // Every combination of the grid (the last key fastest).
        let mut combos: Vec<Vec<(String, Value)>> = vec![Vec::new()];
        for (k, vals) in &axes {
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    vals.iter().map(move |v| {
                        let mut c = c.clone();
                        c.push((k.clone(), v.clone()));
                        c
                    })
                })
                .collect();
        }
        let mut points = Vec::new();
        for l in &list {
            for c in &combos {
                let mut p = Vec::new();
                for (k, v) in l.iter().chain(c) {
                    if p.iter().any(|o: &Override| &o.key == k) {
                        return Err(bad(k, "is both in a point and in the grid".into()));
                    }
                    p.push(Override::new(k, v.clone())?);
                }
                points.push(p);
            }
        }
        let mut plots = Vec::new();
        for (i, p) in raw.plot.iter().enumerate() {
            let mut filter = Vec::new();
            flatten("", &p.filter, &mut filter);
            let known = |k: &str| points.iter().flatten().any(|o: &Override| o.key == k);
            for k in std::iter::once(&p.x)
                .chain(&p.series)
                .chain(filter.iter().map(|(k, _)| k))
            {
                if !known(k) {
                    return Err(bad(
                        &format!("plot[{i}]"),
                        format!("'{k}' is not a swept key"),
                    ));
                }
            }
            plots.push(PlotSpec {
                name: p.name.clone().unwrap_or_else(|| file_stem(&p.x)),
                x: p.x.clone(),
                series: p.series.clone(),
                filter: filter
                    .into_iter()
                    .map(|(key, v)| Param {
                        key,
                        value: value_text(&v),
                    })
                    .collect(),
            });
        }
        if raw.plot.is_empty() {
            for (k, vals) in &axes {
                if vals
                    .iter()
                    .all(|v| matches!(v, Value::Integer(_) | Value::Float(_)))
                {
                    plots.push(PlotSpec {
                        name: file_stem(k),
                        x: k.clone(),
                        series: None,
                        filter: Vec::new(),
                    });
                }
            }
        }
        let name = raw.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "study".into())
        });
        Ok(Study {
            name,
            path: path.to_path_buf(),
            input,
            base,
            points,
            seeds: raw.seeds,
            first_seed,
            plots,
        })
    }
}

/// A study of `list` points, each crossed with a grid of axes of `sizes`, over `seeds` seeds:
/// at most `MAX_POINTS` points and `MAX_RUNS` runs, else the key to blame and the message.
fn check_size(
    list: usize,
    sizes: impl Iterator<Item = usize>,
    seeds: u64,
) -> Result<(), (&'static str, String)> {
    let mut points = Some(list as u64);
    for n in sizes {
        points = points.and_then(|p| p.checked_mul(n as u64));
    }
    match points {
        Some(p) if p <= MAX_POINTS => {}
        _ => {
            let p = points.map_or("more than 2^64".into(), |p| p.to_string());
            return Err(("grid", format!("{p} points: more than {MAX_POINTS}")));
        }
    }
    let points = points.unwrap_or(0);
    if points.checked_mul(seeds).is_none_or(|n| n > MAX_RUNS) {
        return Err((
            "seeds",
            format!("{points} points x {seeds} seeds: more than {MAX_RUNS} runs"),
        ));
    }
    Ok(())
}

/// A key as a file name: `sim.heading_sigma_deg` -> `sim_heading_sigma_deg`.
pub fn file_stem(key: &str) -> String {
    key.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// A point's overrides as record parameters.
pub fn params(p: &[Override]) -> Vec<Param> {
    p.iter()
        .map(|o| Param {
            key: o.key.clone(),
            value: value_text(&o.value),
        })
        .collect()
}
