//! Generated scenario families: random floors of a kind with robots, victims and exits laid out
//! on them, for testing coordination on layouts nobody drew by hand (`rescue-sim generate`).
//!
//! Every family is drawn from one ChaCha8 stream seeded by the seed, so a kind, a seed and a
//! robot count give the same floor and scenario on every platform. Floors have 1 m cells; robots
//! are 0.8 m discs inflated by 0.2 m, so a corridor of `w` free cells admits robot centres on its
//! `w - 2` middle rows: a 4 m corridor is one lane (two discs cannot pass), a 5 m one is two.

use std::fmt::Write as _;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geom::dist;
use crate::map::{Cell, InflatedMap, OccupancyGrid};

/// The kinds of generated scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// A one-lane (4 m) corridor with passing niches between two rooms; half the robots start in
    /// each room and rescue a victim in the other one (two-way traffic), leaving by its exit.
    Corridor,
    /// Rooms with narrow doors on both sides of a corridor, entrance halls with an exit at each
    /// end; robots enter from both ends and their victims lie in rooms of the far half.
    Rooms,
    /// Shelves in rows with one-lane or two-lane aisles; robots start crowded in the loading
    /// area, victims lie in the aisles, exits at the two front corners.
    Warehouse,
    /// A hall with pillars; all robots start packed near the one exit and fan out to victims
    /// spread over the hall, then come back through the crowd.
    Crowd,
    /// A closed one-lane (3 m) corridor with a robot at each end whose victim lies behind the other:
    /// no joint plan exists (the coordinator must say so).
    DeadEnd,
}

impl Family {
    /// The families whose floors admit a joint plan: all but the dead end, which is infeasible
    /// by construction.
    pub const SOLVABLE: [Family; 4] = [
        Family::Corridor,
        Family::Rooms,
        Family::Warehouse,
        Family::Crowd,
    ];

    /// Every family.
    pub const ALL: [Family; 5] = [
        Family::Corridor,
        Family::Rooms,
        Family::Warehouse,
        Family::Crowd,
        Family::DeadEnd,
    ];

    /// kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Family::Corridor => "corridor",
            Family::Rooms => "rooms",
            Family::Warehouse => "warehouse",
            Family::Crowd => "crowd",
            Family::DeadEnd => "dead-end",
        }
    }
}

impl std::str::FromStr for Family {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Family::ALL
            .iter()
            .copied()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Family::ALL.iter().map(|f| f.name()).collect();
                format!(
                    "unknown family '{s}' (expected one of: {})",
                    names.join(", ")
                )
            })
    }
}

/// A generated scenario: its TOML (naming the map file `map_file`) and the ASCII map.
#[derive(Debug, Clone)]
pub struct Generated {
    /// Scenario name.
    pub name: String,
    /// The map's file name the TOML refers to.
    pub map_file: String,
    /// The map, ASCII art (`#` wall, `.` free).
    pub map_text: String,
    /// The scenario TOML.
    pub toml: String,
    /// A floor plan from before the damage (`knowledge.prior`): its file name and ASCII map
    /// (only under [`Explore::Damaged`]).
    pub prior: Option<(String, String)>,
}

/// What the team knows of a generated floor ([`generate_exploring`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Explore {
    /// Nothing: `[knowledge] prior = "none"`.
    Unknown,
    /// The building, not the victims: `prior = "map"`.
    Map,
    /// A floor plan from before the damage: the map gets rubble the plan misses and loses wall
    /// pieces the plan still shows (`generate KIND --damage`).
    Damaged,
}

impl Generated {
    /// The scenario, validated as if its files were written to the current folder.
    pub fn scenario(&self) -> Result<crate::scenario::Scenario, crate::scenario::ScenarioError> {
        match &self.prior {
            None => crate::scenario::Scenario::from_texts(
                &self.name,
                &self.toml,
                &self.map_file,
                &self.map_text,
            ),
            Some((_, prior)) => crate::scenario::Scenario::from_texts_with_prior(
                &self.name,
                &self.toml,
                &self.map_file,
                &self.map_text,
                prior,
            ),
        }
    }
}

/// Why a family could not be laid out with these parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot lay out {family} with {robots} robots (seed {seed}): {why}")]
pub struct FamilyError {
    /// Family name.
    pub family: &'static str,
    /// Robots asked for.
    pub robots: usize,
    /// Seed.
    pub seed: u64,
    /// Why.
    pub why: String,
}

/// Most robots a family lays out.
pub const MAX_ROBOTS: usize = 256;

struct Canvas {
    w: usize,
    h: usize,
    free: Vec<bool>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            free: vec![false; w * h],
        }
    }
    /// Frees cells `x0..x1` x `y0..y1` (clipped to the canvas inside its border).
    fn carve(&mut self, x0: usize, y0: usize, x1: usize, y1: usize) {
        for y in y0.max(1)..y1.min(self.h - 1) {
            for x in x0.max(1)..x1.min(self.w - 1) {
                self.free[y * self.w + x] = true;
            }
        }
    }
    fn fill(&mut self, x0: usize, y0: usize, x1: usize, y1: usize) {
        for y in y0..y1.min(self.h) {
            for x in x0..x1.min(self.w) {
                self.free[y * self.w + x] = false;
            }
        }
    }
    fn grid(&self) -> OccupancyGrid {
        let cells = self
            .free
            .iter()
            .map(|&f| if f { Cell::Free } else { Cell::Occupied })
            .collect();
        OccupancyGrid::new(self.w, self.h, 1.0, [0.0, 0.0], cells).expect("canvas grid is valid")
    }
    fn text(&self) -> String {
        let mut t = String::with_capacity((self.w + 1) * self.h);
        for y in (0..self.h).rev() {
            for x in 0..self.w {
                t.push(if self.free[y * self.w + x] { '.' } else { '#' });
            }
            t.push('\n');
        }
        t
    }
}

/// A rectangle of cells `[x0, y0, x1, y1)`.
type Region = [usize; 4];

struct Layout {
    starts: Vec<[f64; 2]>,
    victims: Vec<[f64; 2]>,
    exits: Vec<(String, [f64; 2])>,
    /// Exit each robot must use (`None`: the nearest reachable one).
    robot_exit: Vec<Option<usize>>,
}

/// Generates a scenario of `family` with `robots` robots from `seed`.
pub fn generate(family: Family, seed: u64, robots: usize) -> Result<Generated, FamilyError> {
    generate_as(family, seed, robots, None)
}

/// The scenario of [`generate`] for a team that does not know the building (`[knowledge]`,
/// `docs/exploration.md`): the same floor and layout, no victim assigned by hand, and what the
/// team knows by `explore`. Under [`Explore::Damaged`] the map is the floor with rubble and
/// fallen walls ([`damage`], from a stream of its own), the prior the floor as generated.
pub fn generate_exploring(
    family: Family,
    seed: u64,
    robots: usize,
    explore: Explore,
) -> Result<Generated, FamilyError> {
    generate_as(family, seed, robots, Some(explore))
}

fn generate_as(
    family: Family,
    seed: u64,
    robots: usize,
    explore: Option<Explore>,
) -> Result<Generated, FamilyError> {
    let err = |why: String| FamilyError {
        family: family.name(),
        robots,
        seed,
        why,
    };
    if robots == 0 || robots > MAX_ROBOTS {
        return Err(err(format!("the robot count must be 1 to {MAX_ROBOTS}")));
    }
    let salt = family as u64 + 1;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let (canvas, plan) = match family {
        Family::Corridor => corridor(&mut rng, robots),
        Family::Rooms => rooms(&mut rng, robots),
        Family::Warehouse => warehouse(&mut rng, robots),
        Family::Crowd => crowd(&mut rng, robots),
        Family::DeadEnd => dead_end(&mut rng, robots),
    };
    let grid = canvas.grid();
    let inflated = InflatedMap::new(&grid, 0.8, 0.2, false);
    let layout = plan(&grid, &inflated.admissible, &mut rng).map_err(err)?;
    let suffix = match explore {
        None => "",
        Some(Explore::Unknown) => "-unknown",
        Some(Explore::Map) => "-map",
        Some(Explore::Damaged) => "-damaged",
    };
    let name = format!("{}-s{seed}-n{robots}{suffix}", family.name());
    let map_file = format!("{name}.txt");
    let (map_text, prior, knowledge) = match explore {
        None => (canvas.text(), None, None),
        Some(Explore::Unknown) => (canvas.text(), None, Some("\"none\"".to_string())),
        Some(Explore::Map) => (canvas.text(), None, Some("\"map\"".to_string())),
        Some(Explore::Damaged) => {
            let prior_file = format!("{name}.prior.txt");
            let truth = damage(&canvas, &layout, seed);
            let k = format!("{prior_file:?}");
            (truth.text(), Some((prior_file, canvas.text())), Some(k))
        }
    };
    Ok(Generated {
        toml: scenario_toml(
            &name,
            &map_file,
            family,
            seed,
            &layout,
            knowledge.as_deref(),
        ),
        name,
        map_file,
        map_text,
        prior,
    })
}

/// The floor after the damage, from a stream of its own (so the floor and layout stay those of
/// the seed): 2x2 rubble blocks on free cells at least 3.5 m from every start, victim and exit,
/// each kept only when every victim and exit can still be reached from a start over the
/// admissible cells; and pieces of inner walls (one cell thick, free on both sides) fallen.
/// About one block per 150 free cells and one fallen piece per 60 wall cells.
fn damage(canvas: &Canvas, l: &Layout, seed: u64) -> Canvas {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xDA4A_6E5E_ED00_0001);
    let mut c = Canvas {
        w: canvas.w,
        h: canvas.h,
        free: canvas.free.clone(),
    };
    let (w, h) = (c.w, c.h);
    let points: Vec<[f64; 2]> = l
        .starts
        .iter()
        .chain(&l.victims)
        .chain(l.exits.iter().map(|e| &e.1))
        .copied()
        .collect();
    let free_cells = c.free.iter().filter(|f| **f).count();
    let blocks = (free_cells / 150).max(1);
    let mut placed = 0;
    for _ in 0..blocks * 20 {
        if placed == blocks {
            break;
        }
        let (x, y) = (rng.random_range(1..w - 2), rng.random_range(1..h - 2));
        let cells = [
            y * w + x,
            y * w + x + 1,
            (y + 1) * w + x,
            (y + 1) * w + x + 1,
        ];
        if !cells.iter().all(|&i| c.free[i]) {
            continue;
        }
        let near = cells.iter().any(|&i| {
            let p = centre(i % w, i / w);
            points.iter().any(|&q| dist(p, q) < 3.5)
        });
        if near {
            continue;
        }
        for &i in &cells {
            c.free[i] = false;
        }
        if connected(&c, l) {
            placed += 1;
        } else {
            for &i in &cells {
                c.free[i] = true;
            }
        }
    }
    // Inner wall cells free on both sides (west and east, or south and north).
    let thin: Vec<usize> = (0..w * h)
        .filter(|&i| {
            let (x, y) = (i % w, i / w);
            !c.free[i]
                && x > 0
                && y > 0
                && x + 1 < w
                && y + 1 < h
                && ((c.free[i - 1] && c.free[i + 1]) || (c.free[i - w] && c.free[i + w]))
        })
        .collect();
    let walls = c.free.iter().filter(|f| !**f).count();
    let pieces = (walls / 60).max(1).min(thin.len());
    for _ in 0..pieces {
        let Some(&i) = thin.get(rng.random_range(0..thin.len().max(1))) else {
            break;
        };
        // Up to four cells of the wall fall, along it.
        let step = if c.free[i - 1] && c.free[i + 1] { w } else { 1 };
        for k in 0..4 {
            let j = i + k * step;
            let (x, y) = (j % w, j / w);
            let inner = x > 0 && y > 0 && x + 1 < w && y + 1 < h;
            let thin_here = inner
                && !c.free[j]
                && if step == w {
                    c.free[j - 1] && c.free[j + 1]
                } else {
                    c.free[j - w] && c.free[j + w]
                };
            if !thin_here {
                break;
            }
            c.free[j] = true;
        }
    }
    c
}

/// Whether every start, victim and exit of `l` can be reached from the first start over the
/// admissible cells of `c` (the damage parts no robot from any place it may need).
fn connected(c: &Canvas, l: &Layout) -> bool {
    let grid = c.grid();
    let inflated = InflatedMap::new(&grid, 0.8, 0.2, false);
    let adm = &inflated.admissible;
    let w = c.w;
    let cell = |p: [f64; 2]| (p[1] as usize) * w + p[0] as usize;
    let mut seen = vec![false; adm.len()];
    let mut queue: std::collections::VecDeque<usize> = l
        .starts
        .iter()
        .take(1)
        .map(|&p| cell(p))
        .filter(|&i| adm[i])
        .collect();
    for &i in &queue {
        seen[i] = true;
    }
    while let Some(i) = queue.pop_front() {
        for j in grid.neighbors4(i) {
            if adm[j] && !seen[j] {
                seen[j] = true;
                queue.push_back(j);
            }
        }
    }
    l.starts
        .iter()
        .chain(&l.victims)
        .chain(l.exits.iter().map(|e| &e.1))
        .all(|&p| seen[cell(p)])
}

type Planner = Box<dyn Fn(&OccupancyGrid, &[bool], &mut ChaCha8Rng) -> Result<Layout, String>>;

fn scenario_toml(
    name: &str,
    map_file: &str,
    family: Family,
    seed: u64,
    l: &Layout,
    knowledge: Option<&str>,
) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Generated by `rescue-sim generate {} --seed {seed} --robots {}`.",
        family.name(),
        l.starts.len()
    );
    let _ = writeln!(
        t,
        "name = {name:?}\n\n[map]\nfile = {map_file:?}\nresolution = 1.0\n"
    );
    let _ = writeln!(t, "[planner]\nmodel = \"shortest\"\n");
    // A team that does not know the building is not told which victim is whose.
    if knowledge.is_none() {
        let _ = writeln!(t, "[tasks]\nassignment = \"manual\"\n");
    }
    let _ = writeln!(
        t,
        "[sim]\nseed = {seed}\ntime_limit = {:.0}\n",
        (1200.0 + 60.0 * l.starts.len() as f64) * if knowledge.is_some() { 2.0 } else { 1.0 }
    );
    for (k, p) in l.starts.iter().enumerate() {
        let _ = writeln!(
            t,
            "[[robots]]\nname = \"r{}\"\nstart = [{:.1}, {:.1}]",
            k + 1,
            p[0],
            p[1],
        );
        if knowledge.is_none() {
            let _ = writeln!(t, "victim = \"v{}\"", k + 1);
            if let Some(e) = l.robot_exit[k] {
                let _ = writeln!(t, "exit = {:?}", l.exits[e].0);
            }
        }
        t.push('\n');
    }
    for (k, p) in l.victims.iter().enumerate() {
        let _ = writeln!(
            t,
            "[[victims]]\nname = \"v{}\"\nposition = [{:.1}, {:.1}]\n",
            k + 1,
            p[0],
            p[1]
        );
    }
    for (n, p) in &l.exits {
        let _ = writeln!(
            t,
            "[[exits]]\nname = {n:?}\nposition = [{:.1}, {:.1}]\n",
            p[0], p[1]
        );
    }
    if let Some(prior) = knowledge {
        let _ = writeln!(t, "[knowledge]\nprior = {prior}");
    }
    t
}

fn centre(x: usize, y: usize) -> [f64; 2] {
    [x as f64 + 0.5, y as f64 + 0.5]
}

/// What to place: how many, how far apart, away from which points, and its name for errors.
struct Ask<'a> {
    count: usize,
    spacing: f64,
    avoid: &'a [[f64; 2]],
    what: &'a str,
}

/// `ask.count` admissible cell centres of `region`, in random order, each at least
/// `ask.spacing` from the others and from `ask.avoid`.
fn pick_cells(
    grid: &OccupancyGrid,
    admissible: &[bool],
    rng: &mut ChaCha8Rng,
    region: Region,
    ask: Ask<'_>,
) -> Result<Vec<[f64; 2]>, String> {
    let Ask {
        count,
        spacing,
        avoid,
        what,
    } = ask;
    let w = grid.width();
    let mut cells: Vec<[f64; 2]> = Vec::new();
    for y in region[1]..region[3].min(grid.height()) {
        for x in region[0]..region[2].min(w) {
            if admissible[y * w + x] {
                cells.push(centre(x, y));
            }
        }
    }
    // Fisher-Yates with the family's stream.
    for i in (1..cells.len()).rev() {
        let j = rng.random_range(0..=i);
        cells.swap(i, j);
    }
    let mut out: Vec<[f64; 2]> = Vec::new();
    for p in cells {
        if out.len() == count {
            break;
        }
        if out.iter().chain(avoid).all(|&q| dist(p, q) >= spacing) {
            out.push(p);
        }
    }
    if out.len() < count {
        return Err(format!("room for only {} of {count} {what}", out.len()));
    }
    Ok(out)
}

/// The starts of two-way traffic: `counts[0]` robots in the west region, then `counts[1]` in the
/// east one (`place` names them in errors).
fn two_way_starts(
    grid: &OccupancyGrid,
    admissible: &[bool],
    rng: &mut ChaCha8Rng,
    [west, east]: [Region; 2],
    [nw, ne]: [usize; 2],
    place: &str,
) -> Result<Vec<[f64; 2]>, String> {
    let what = format!("robots in the west {place}");
    let mut starts = pick_cells(
        grid,
        admissible,
        rng,
        west,
        Ask {
            count: nw,
            spacing: START_SPACING,
            avoid: &[],
            what: &what,
        },
    )?;
    let what = format!("robots in the east {place}");
    let east_starts = pick_cells(
        grid,
        admissible,
        rng,
        east,
        Ask {
            count: ne,
            spacing: START_SPACING,
            avoid: &starts,
            what: &what,
        },
    )?;
    starts.extend(east_starts);
    Ok(starts)
}

/// Robots start this far apart (centres), victims this far from each other and from starts.
const START_SPACING: f64 = 2.5;
const VICTIM_SPACING: f64 = 2.5;

fn room_side(per_room: usize) -> usize {
    // Robots on a 2.5 m lattice in the admissible inside (side - 2 cells), with slack.
    let k = (per_room as f64).sqrt().ceil() as usize;
    (k * 3 + 4).max(10)
}

fn corridor(rng: &mut ChaCha8Rng, n: usize) -> (Canvas, Planner) {
    // Each room holds the starts of one half and the victims of the other.
    let side = room_side(n);
    let len = rng.random_range(30..=60usize);
    let w = 2 * side + len + 2;
    let h = side + 10;
    let mut c = Canvas::new(w, h);
    let cy = h / 2 - 2; // corridor rows cy..cy+4
    let (wx0, ex0) = (1, side + 1 + len);
    c.carve(wx0, (h - side) / 2, wx0 + side, (h - side) / 2 + side);
    c.carve(ex0, (h - side) / 2, ex0 + side, (h - side) / 2 + side);
    c.carve(wx0 + side, cy, ex0, cy + 4);
    // Passing niches: 5 m wide, 3 m deep, above or below the corridor, at least 8 m apart.
    let niches = 1 + len / 20;
    let mut xs: Vec<usize> = Vec::new();
    for _ in 0..50 {
        if xs.len() == niches {
            break;
        }
        let x = rng.random_range(wx0 + side + 4..ex0 - 9);
        if xs.iter().all(|&o| o.abs_diff(x) >= 8) {
            xs.push(x);
        }
    }
    for &x in &xs {
        if rng.random_bool(0.5) {
            c.carve(x, cy + 4, x + 5, cy + 7);
        } else {
            c.carve(x, cy - 3, x + 5, cy);
        }
    }
    let west: Region = [wx0, 0, wx0 + side, h];
    let east: Region = [ex0, 0, ex0 + side, h];
    let plan: Planner = Box::new(move |grid, adm, rng| {
        let nw = n.div_ceil(2);
        let ne = n - nw;
        let starts = two_way_starts(grid, adm, rng, [west, east], [nw, ne], "room")?;
        let mut victims = pick_cells(
            grid,
            adm,
            rng,
            east,
            Ask {
                count: nw,
                spacing: VICTIM_SPACING,
                avoid: &starts,
                what: "victims in the east room",
            },
        )?;
        victims.extend(pick_cells(
            grid,
            adm,
            rng,
            west,
            Ask {
                count: ne,
                spacing: VICTIM_SPACING,
                avoid: &[starts.clone(), victims.clone()].concat(),
                what: "victims in the west room",
            },
        )?);
        let exits = vec![
            ("west".to_string(), centre(wx0 + 1, h / 2)),
            ("east".to_string(), centre(ex0 + side - 2, h / 2)),
        ];
        let robot_exit = (0..n).map(|k| Some(if k < nw { 1 } else { 0 })).collect();
        Ok(Layout {
            starts,
            victims,
            exits,
            robot_exit,
        })
    });
    (c, plan)
}

fn dead_end(rng: &mut ChaCha8Rng, n: usize) -> (Canvas, Planner) {
    let len = rng.random_range(14..=30usize);
    // 3 m wide: one lane for 0.8 m discs whatever the graph (`sim.coord_graph = "lanes"`
    // makes a 4 m corridor two lanes).
    let mut c = Canvas::new(len + 2, 5);
    c.carve(1, 1, len + 1, 4);
    let plan: Planner = Box::new(move |_grid, _adm, _rng| {
        if n != 2 {
            return Err("the dead-end family has exactly 2 robots".into());
        }
        // v2 ... r1 ... exit ... r2 ... v1: each victim lies behind the other robot.
        let y = 2.5;
        let (xa, xb) = (6.5, len as f64 - 4.5);
        Ok(Layout {
            starts: vec![[xa, y], [xb, y]],
            victims: vec![[len as f64 - 0.5, y], [2.5, y]],
            exits: vec![("exit".to_string(), [(len / 2) as f64 + 1.5, y])],
            robot_exit: vec![None, None],
        })
    });
    (c, plan)
}

fn rooms(rng: &mut ChaCha8Rng, n: usize) -> (Canvas, Planner) {
    let hall = room_side(n.div_ceil(2));
    let corridor_w = if rng.random_bool(0.5) { 4 } else { 5 };
    let room_w = rng.random_range(8..=12usize);
    let room_d = rng.random_range(7..=10usize);
    let rooms_per_side = rng.random_range(3..=6usize).max(n.div_ceil(4));
    let len = rooms_per_side * (room_w + 1) + 1;
    let w = 2 * hall + len + 2;
    let h = (2 * room_d + corridor_w + 4).max(hall + 2);
    let mut c = Canvas::new(w, h);
    let cy = h / 2 - corridor_w / 2;
    let (x0, x1) = (hall + 1, hall + 1 + len);
    c.carve(1, (h - hall) / 2, 1 + hall, (h - hall) / 2 + hall);
    c.carve(x1, (h - hall) / 2, x1 + hall, (h - hall) / 2 + hall);
    c.carve(x0, cy, x1, cy + corridor_w);
    let mut rooms: Vec<Region> = Vec::new();
    for k in 0..rooms_per_side {
        let rx = x0 + 1 + k * (room_w + 1);
        for north in [true, false] {
            let (ry0, ry1) = if north {
                (cy + corridor_w + 1, cy + corridor_w + 1 + room_d)
            } else {
                (cy - 1 - room_d, cy - 1)
            };
            c.carve(rx, ry0, rx + room_w, ry1);
            let door = rng.random_range(3..=4usize);
            let dx = rx + rng.random_range(0..=room_w - door);
            let wall = if north { cy + corridor_w } else { cy - 1 };
            c.carve(dx, wall, dx + door, wall + 1);
            rooms.push([rx, ry0, rx + room_w, ry1]);
        }
    }
    let west: Region = [1, 0, 1 + hall, h];
    let east: Region = [x1, 0, x1 + hall, h];
    let mid = (x0 + x1) / 2;
    let plan: Planner = Box::new(move |grid, adm, rng| {
        let nw = n.div_ceil(2);
        let ne = n - nw;
        let starts = two_way_starts(grid, adm, rng, [west, east], [nw, ne], "hall")?;
        let east_rooms: Vec<Region> = rooms.iter().copied().filter(|r| r[0] >= mid).collect();
        let west_rooms: Vec<Region> = rooms.iter().copied().filter(|r| r[2] <= mid).collect();
        let mut victims: Vec<[f64; 2]> = Vec::new();
        for k in 0..n {
            let set = if k < nw { &east_rooms } else { &west_rooms };
            let set = if set.is_empty() { &rooms } else { set };
            let region = set[rng.random_range(0..set.len())];
            let avoid = [starts.clone(), victims.clone()].concat();
            let v = pick_cells(
                grid,
                adm,
                rng,
                region,
                Ask {
                    count: 1,
                    spacing: VICTIM_SPACING,
                    avoid: &avoid,
                    what: "victims in a room",
                },
            )
            .or_else(|_| {
                let r = if k < nw { east } else { west };
                pick_cells(
                    grid,
                    adm,
                    rng,
                    [mid.min(r[0]), 0, r[2], grid.height()],
                    Ask {
                        count: 1,
                        spacing: VICTIM_SPACING,
                        avoid: &avoid,
                        what: "victims",
                    },
                )
            })?;
            victims.extend(v);
        }
        let exits = vec![
            ("west".to_string(), centre(2, h / 2)),
            ("east".to_string(), centre(x1 + hall - 2, h / 2)),
        ];
        Ok(Layout {
            starts,
            victims,
            exits,
            robot_exit: vec![None; n],
        })
    });
    (c, plan)
}

fn warehouse(rng: &mut ChaCha8Rng, n: usize) -> (Canvas, Planner) {
    let aisle = if rng.random_bool(0.5) { 4 } else { 5 };
    let shelf = 2;
    let aisles = rng.random_range(4..=8usize).max(n.div_ceil(3));
    let mut depth = rng.random_range(18..=30usize);
    // Above 128 robots (where the family once stopped) a floor as long as three robots an
    // aisle would make it is some 600 m across: the aisles go half as many and half as deep
    // again, six robots an aisle, and the loading area is deeper (128 robots and fewer lay out
    // as before, seed for seed).
    let (aisles, front) = if n > 128 {
        depth = depth * 3 / 2;
        (n.div_ceil(6), 16)
    } else {
        (aisles, room_side(n).clamp(8, 12))
    };
    let w = aisles * (aisle + shelf) + shelf + 2;
    let h = front + depth + 6;
    let mut c = Canvas::new(w, h);
    c.carve(1, 1, w - 1, h - 1);
    for k in 0..=aisles {
        let x = 1 + k * (aisle + shelf);
        c.fill(x, front + 1, x + shelf, front + 1 + depth);
    }
    // Keep the outer wall closed.
    let plan: Planner = Box::new(move |grid, adm, rng| {
        let starts = pick_cells(
            grid,
            adm,
            rng,
            [1, 1, w - 1, front],
            Ask {
                count: n,
                spacing: START_SPACING,
                avoid: &[],
                what: "robots in the loading area",
            },
        )?;
        let victims = pick_cells(
            grid,
            adm,
            rng,
            [1, front + 1, w - 1, front + 1 + depth],
            Ask {
                count: n,
                spacing: VICTIM_SPACING,
                avoid: &starts,
                what: "victims in the aisles",
            },
        )?;
        let exits = vec![
            ("front-west".to_string(), centre(2, 2)),
            ("front-east".to_string(), centre(w - 3, 2)),
        ];
        Ok(Layout {
            starts,
            victims,
            exits,
            robot_exit: vec![None; n],
        })
    });
    (c, plan)
}

fn crowd(rng: &mut ChaCha8Rng, n: usize) -> (Canvas, Planner) {
    let side = (room_side(n) * 3).max(30);
    let w = side + rng.random_range(0..=10usize);
    let h = side * 2 / 3 + rng.random_range(0..=8usize);
    let mut c = Canvas::new(w, h);
    c.carve(1, 1, w - 1, h - 1);
    let corner = room_side(n);
    let pillars = (w * h) / 120;
    for _ in 0..pillars {
        let x = rng.random_range(2..w - 4);
        let y = rng.random_range(2..h - 4);
        if x < corner + 3 && y < corner + 3 {
            continue;
        }
        c.fill(x, y, x + 2, y + 2);
    }
    let plan: Planner = Box::new(move |grid, adm, rng| {
        let exit = centre(2, 2);
        let starts = pick_cells(
            grid,
            adm,
            rng,
            [1, 1, corner + 1, corner + 1],
            Ask {
                count: n,
                spacing: START_SPACING,
                avoid: &[exit],
                what: "robots by the entrance",
            },
        )?;
        let victims = pick_cells(
            grid,
            adm,
            rng,
            [corner / 2, corner / 2, w - 1, h - 1],
            Ask {
                count: n,
                spacing: VICTIM_SPACING,
                avoid: &[starts.clone(), vec![exit]].concat(),
                what: "victims in the hall",
            },
        )?;
        Ok(Layout {
            starts,
            victims,
            exits: vec![("entrance".to_string(), exit)],
            robot_exit: vec![None; n],
        })
    });
    (c, plan)
}
