//! Scenarios laid out automatically on any map: an entrance with robots waiting by it, and
//! victims spread through the building.

use std::collections::VecDeque;
use std::fmt::Write;
use std::path::Path;

use crate::geom::dist;
use crate::map::{load_map, InflatedMap, LoadOptions, OccupancyGrid};
use crate::scenario::defaults::{INFLATION_MARGIN, ROBOT_RADIUS};
use crate::scenario::ScenarioError;

/// What [`auto_scenario_toml`] lays out.
#[derive(Debug, Clone, PartialEq)]
pub struct AutoLayout {
    /// Number of robots.
    pub robots: usize,
    /// Number of victims: `None`, one per robot, each robot given its own
    /// (`tasks.assignment = "manual"`); `Some(n)`, `n` victims assigned by the optimal rule.
    pub victims: Option<usize>,
    /// Number of exits (1 or 2).
    pub exits: usize,
    /// Metres per cell for formats that carry none.
    pub resolution: f64,
    /// Planner model name ("shortest" or "paper").
    pub model: String,
    /// Seed written into the scenario.
    pub seed: u64,
}

impl Default for AutoLayout {
    fn default() -> Self {
        Self {
            robots: 4,
            victims: None,
            exits: 1,
            resolution: 1.0,
            model: "shortest".into(),
            seed: 1,
        }
    }
}

/// Writes a scenario (TOML text) for the map at `map`: on the largest connected admissible area
/// (robot radius [`ROBOT_RADIUS`] + margin [`INFLATION_MARGIN`]), the first exit is the most open spot (largest clearance,
/// ties to the area's centre), the robots wait near it at least 3 m apart, a second exit (if asked) is the
/// point farthest from the first, and the victims are spread by farthest-point sampling of path
/// distance. Deterministic: the same map gives the same scenario. `map_ref` is the path written
/// into the TOML (relative to where the TOML will be saved, or absolute).
pub fn auto_scenario_toml(
    map: &Path,
    map_ref: &str,
    layout: &AutoLayout,
) -> Result<String, ScenarioError> {
    let bad = |m: String| ScenarioError::Invalid {
        location: map.display().to_string(),
        key: "auto layout".into(),
        message: m,
    };
    if layout.robots == 0 || !(1..=2).contains(&layout.exits) {
        return Err(bad(format!(
            "needs at least one robot and 1 or 2 exits, got {} and {}",
            layout.robots, layout.exits
        )));
    }
    let grid = load_map(
        map,
        &LoadOptions {
            resolution: layout.resolution,
            origin: [0.0, 0.0],
            ..Default::default()
        },
    )?;
    let inflated = InflatedMap::new(&grid, ROBOT_RADIUS, INFLATION_MARGIN, false);
    let comp = largest_component(&grid, &inflated.admissible);
    if comp.is_empty() {
        return Err(bad(format!(
            "the map has no admissible cell for a {ROBOT_RADIUS} m robot"
        )));
    }
    let res = grid.resolution();
    let centroid = {
        let (mut sx, mut sy) = (0.0, 0.0);
        for &i in &comp {
            let p = grid.cell_center(grid.cell_of(i));
            sx += p[0];
            sy += p[1];
        }
        [sx / comp.len() as f64, sy / comp.len() as f64]
    };
    let centre = *comp
        .iter()
        .min_by(|&&a, &&b| {
            let pa = grid.cell_center(grid.cell_of(a));
            let pb = grid.cell_center(grid.cell_of(b));
            let da = (pa[0] - centroid[0]).powi(2) + (pa[1] - centroid[1]).powi(2);
            let db = (pb[0] - centroid[0]).powi(2) + (pb[1] - centroid[1]).powi(2);
            da.total_cmp(&db).then(a.cmp(&b))
        })
        .expect("non-empty");
    // The entrance (first exit) is the most open spot: the largest clearance, ties to the
    // centre. Robots gather there, with room to pass each other.
    let d0 = bfs(&grid, &inflated.admissible, centre);
    let exit1 = *comp
        .iter()
        .max_by(|&&a, &&b| {
            let ca = inflated.clearance.squared_cells(a);
            let cb = inflated.clearance.squared_cells(b);
            ca.cmp(&cb).then(d0[b].cmp(&d0[a])).then(b.cmp(&a))
        })
        .expect("non-empty");
    let mut exits = vec![exit1];
    let d_exit = bfs(&grid, &inflated.admissible, exit1);
    if layout.exits == 2 {
        exits.push(argmax(&comp, &d_exit));
    }
    // Robots wait near the first exit, in BFS order, >= 3 m from it and from each other.
    let mut order: Vec<usize> = comp
        .iter()
        .copied()
        .filter(|&i| d_exit[i] != u32::MAX)
        .collect();
    order.sort_by_key(|&i| (d_exit[i], i));
    let mut starts: Vec<[f64; 2]> = Vec::new();
    let ex = grid.cell_center(grid.cell_of(exit1));
    for &i in &order {
        if starts.len() == layout.robots {
            break;
        }
        let p = grid.cell_center(grid.cell_of(i));
        if dist(p, ex) >= 3.0 && starts.iter().all(|&q| dist(p, q) >= 3.0) {
            starts.push(p);
        }
    }
    if starts.len() < layout.robots {
        return Err(bad(format!(
            "room for only {} robots 3 m apart",
            starts.len()
        )));
    }
    // Victims: farthest-point sampling from the exits and starts.
    let mut mind: Vec<u32> = vec![u32::MAX; grid.len()];
    let mut seeds: Vec<usize> = exits.clone();
    seeds.extend(
        starts
            .iter()
            .map(|p| grid.index(grid.world_to_cell(*p).expect("on map"))),
    );
    for &s in &seeds {
        let d = bfs(&grid, &inflated.admissible, s);
        for (m, x) in mind.iter_mut().zip(d) {
            *m = (*m).min(x);
        }
    }
    let mut victims = Vec::new();
    for _ in 0..layout.victims.unwrap_or(layout.robots) {
        let v = argmax(&comp, &mind);
        victims.push(grid.cell_center(grid.cell_of(v)));
        let d = bfs(&grid, &inflated.admissible, v);
        for (m, x) in mind.iter_mut().zip(d) {
            *m = (*m).min(x);
        }
    }
    let mut t = String::new();
    let name = map
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "auto".into());
    let _ = writeln!(
        t,
        "# Laid out by rescue-sim's auto layout on {} ({} robots).",
        map.display(),
        layout.robots
    );
    let _ = writeln!(t, "name = \"{name}-{}\"\n", layout.robots);
    let _ = writeln!(t, "[map]\nfile = {map_ref:?}\nresolution = {res}\n");
    let _ = writeln!(t, "[planner]\nmodel = \"{}\"\n", layout.model);
    let _ = writeln!(
        t,
        "[sim]\nseed = {}\ntime_limit = {:.0}\n",
        layout.seed,
        900.0f64.max(
            6.0 * d_exit
                .iter()
                .filter(|&&d| d != u32::MAX)
                .max()
                .copied()
                .unwrap_or(0) as f64
                * res
        )
    );
    let manual = layout.victims.is_none();
    let _ = writeln!(
        t,
        "[tasks]\nassignment = \"{}\"\n",
        if manual { "manual" } else { "optimal" }
    );
    for (k, p) in starts.iter().enumerate() {
        let _ = writeln!(
            t,
            "[[robots]]\nname = \"r{}\"\nstart = [{:.3}, {:.3}]",
            k + 1,
            p[0],
            p[1]
        );
        if manual {
            let _ = writeln!(t, "victim = \"v{}\"", k + 1);
        }
        t.push('\n');
    }
    for (k, p) in victims.iter().enumerate() {
        let _ = writeln!(
            t,
            "[[victims]]\nname = \"v{}\"\nposition = [{:.3}, {:.3}]\n",
            k + 1,
            p[0],
            p[1]
        );
    }
    for (k, &e) in exits.iter().enumerate() {
        let p = grid.cell_center(grid.cell_of(e));
        let _ = writeln!(
            t,
            "[[exits]]\nname = \"exit{}\"\nposition = [{:.3}, {:.3}]\n",
            k + 1,
            p[0],
            p[1]
        );
    }
    Ok(t)
}

fn argmax(cells: &[usize], d: &[u32]) -> usize {
    *cells
        .iter()
        .filter(|&&i| d[i] != u32::MAX)
        .max_by_key(|&&i| (d[i], std::cmp::Reverse(i)))
        .unwrap_or(&cells[0])
}

fn bfs(grid: &OccupancyGrid, admissible: &[bool], from: usize) -> Vec<u32> {
    crate::scenario::bfs(grid, admissible, from)
}

fn largest_component(grid: &OccupancyGrid, admissible: &[bool]) -> Vec<usize> {
    let (w, h) = (grid.width(), grid.height());
    let mut label = vec![u32::MAX; w * h];
    let mut best: Vec<usize> = Vec::new();
    let mut q = VecDeque::new();
    for s in 0..w * h {
        if !admissible[s] || label[s] != u32::MAX {
            continue;
        }
        let mut comp = vec![s];
        label[s] = s as u32;
        q.push_back(s);
        while let Some(x) = q.pop_front() {
            for y in grid.neighbors4(x) {
                if admissible[y] && label[y] == u32::MAX {
                    label[y] = s as u32;
                    comp.push(y);
                    q.push_back(y);
                }
            }
        }
        if comp.len() > best.len() {
            best = comp;
        }
    }
    best.sort_unstable();
    best
}
