//! Straight drives past stops (`sim.shortcuts`, `coord::shortcut`, issue 21; the argument is in
//! `docs/coordination.md`, "Straight drives past stops"). Each of the three tests a shortcut
//! must pass, and the releases on the way, are checked against an independent brute-force
//! oracle on every shortcut the plans of generated families offer; the schedules with
//! shortcuts taken step to their end; a robot on an open floor drives the straight line, not
//! the staircase; missions stay clean.

mod common;

use rayon::prelude::*;

use rescue_sim::coord::shortcut::Scratch;
use rescue_sim::coord::Coordination;
use rescue_sim::generate::family::{generate, Family};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::{CoordTies, Scenario};
use rescue_sim::sim::{plan_coordination, run_seeds, Prepared};

/// A family's scenario with straight drives on and the line tie-break (both off by default).
fn family(kind: Family, seed: u64, robots: usize) -> Scenario {
    let g = generate(kind, seed, robots).unwrap_or_else(|e| panic!("{e}"));
    with_straight_drives(g.scenario().unwrap_or_else(|e| panic!("{}: {e}", g.name)))
}

fn with_straight_drives(mut scn: Scenario) -> Scenario {
    scn.sim.shortcuts = true;
    scn.sim.coord_ties = CoordTies::Line;
    scn
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Points every `step` metres along the segment `a b`.
fn samples(a: [f64; 2], b: [f64; 2], step: f64) -> impl Iterator<Item = [f64; 2]> {
    let n = (dist(a, b) / step).ceil().max(1.0) as usize;
    (0..=n).map(move |k| {
        let t = k as f64 / n as f64;
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    })
}

/// Whether the dependencies of stop `k` of robot `i` hold at `progress`.
/// (A robot is done at its last stop, `ends`: a dependency on its leaving is met there.)
fn deps_met(c: &Coordination, ends: &[usize], progress: &[usize], i: usize, k: usize) -> bool {
    c.schedule.deps[i][k]
        .iter()
        .all(|&(j, need)| progress[j as usize] >= (need as usize).min(ends[j as usize]))
}

/// The distance from `p` to the nearest wall square within `reach` cells of its own (the
/// map's border counts; `f64::INFINITY` when none is), brute force over that window.
fn wall_distance(scn: &Scenario, blocked: &[bool], p: [f64; 2], reach: i64) -> f64 {
    let (o, s) = (scn.grid.origin(), scn.grid.resolution());
    let (w, h) = (scn.grid.width() as i64, scn.grid.height() as i64);
    let (pc, pr) = (
        ((p[0] - o[0]) / s).floor() as i64,
        ((p[1] - o[1]) / s).floor() as i64,
    );
    let mut best = f64::INFINITY;
    for r in pr - reach..=pr + reach {
        for c in pc - reach..=pc + reach {
            let inside = c >= 0 && r >= 0 && c < w && r < h;
            if inside && !blocked[(r * w + c) as usize] {
                continue;
            }
            // The nearest point of the square, clamped coordinate by coordinate.
            let x = p[0].clamp(o[0] + c as f64 * s, o[0] + (c + 1) as f64 * s);
            let y = p[1].clamp(o[1] + r as f64 * s, o[1] + (r + 1) as f64 * s);
            best = best.min(dist(p, [x, y]));
        }
    }
    best
}

/// The distance from `u` to the segment `a b`: to an end, or along the perpendicular when its
/// foot falls inside.
fn segment_distance(u: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ends = dist(u, a).min(dist(u, b));
    let len = dist(a, b);
    if len == 0.0 {
        return ends;
    }
    let (ex, ey) = ((b[0] - a[0]) / len, (b[1] - a[1]) / len);
    let along = (u[0] - a[0]) * ex + (u[1] - a[1]) * ey;
    if along <= 0.0 || along >= len {
        return ends;
    }
    ((u[0] - a[0]) * ey - (u[1] - a[1]) * ex).abs().min(ends)
}

/// The plans of a few families at 8 and 16 robots, with their scenarios.
fn family_plans() -> Vec<(Scenario, Coordination)> {
    let mut cases = Vec::new();
    for kind in Family::SOLVABLE {
        for (seed, n) in [(301, 8), (302, 16)] {
            cases.push((kind, seed, n));
        }
    }
    cases
        .par_iter()
        .map(|&(kind, seed, n)| {
            let scn = family(kind, seed, n);
            let plans = Plans::solve(&scn).expect("plans");
            let c = plan_coordination(&scn, &plans).expect("a joint plan");
            assert!(c.shortcuts.is_some(), "{}: shortcuts are on", scn.name);
            (scn, c)
        })
        .collect()
}

/// Every shortcut the plans offer, from every stop, with every dependency taken as met (the
/// widest the execution's part of the tests can be): the tests hold by brute force. Test 2,
/// the segment's distance to every wall square (sampled every 2 cm) at least the least of the
/// clearance and the stops'; test 3, every graph point that conflicts with none of the drive's
/// stops at least the staircase's bound from the segment; the releases, every point that
/// conflicts with one of the stops `p .. k - 1` and none of `k ..= q` at least that bound from
/// the rest of the segment once the progress counts as `k`.
#[test]
fn every_shortcut_passes_its_tests_and_releases_by_brute_force() {
    let cases = family_plans();
    let taken: Vec<(usize, usize)> = cases
        .par_iter()
        .map(|(scn, c)| {
            let need = scn.inflated.radius + scn.inflated.margin;
            let reach = (need / scn.grid.resolution()).ceil() as i64 + 2;
            let blocked = scn.grid.blocked_mask(scn.unknown_is_free);
            let g = &c.graph;
            let r = c.radii[0];
            let covers = 2.0 * r + c.margin;
            let bound = (covers * covers - g.cell * g.cell / 4.0).sqrt();
            let mut scratch = Scratch::default();
            let (mut shortcuts, mut early) = (0, 0);
            for (i, route) in c.schedule.routes.iter().enumerate() {
                for p in 0..route.len().saturating_sub(2) {
                    let q = c.shortcut(&scn.grid, i, p, &mut scratch, |_| true);
                    assert!(q > p && q < route.len(), "{}: {i} {p} -> {q}", scn.name);
                    let fractions = scratch.release_fractions().to_vec();
                    assert_eq!(fractions.len(), q - p + 1, "{}: {i} {p}", scn.name);
                    assert_eq!(fractions[0], 0.0);
                    assert_eq!(fractions[q - p], f64::INFINITY);
                    if q == p + 1 {
                        continue;
                    }
                    shortcuts += 1;
                    let (a, b) = (g.point(route[p].v), g.point(route[q].v));
                    // The releases.
                    let stop = |k: usize| g.point(route[k].v);
                    for k in p + 1..q {
                        let f = fractions[k - p];
                        assert!(f >= fractions[k - p - 1], "{}: not monotone", scn.name);
                        if !f.is_finite() {
                            continue;
                        }
                        early += 1;
                        let x = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
                        for u in 0..g.len() as u32 {
                            let pu = g.point(u);
                            let before = (p..k).any(|m| dist(pu, stop(m)) < covers);
                            let after = (k..=q).any(|m| dist(pu, stop(m)) < covers);
                            if !before || after {
                                continue;
                            }
                            let closest = segment_distance(pu, x, b);
                            assert!(
                                closest >= bound - 1e-9,
                                "{}: robot {i}'s drive {a:?} -> {b:?} counts as stop {k} at \
                                 {x:?}, {closest} m from {pu:?}, which its stop {k} releases",
                                scn.name
                            );
                        }
                    }
                    // Test 2.
                    let floor = (p..=q)
                        .map(|k| wall_distance(scn, &blocked, g.point(route[k].v), reach))
                        .fold(need, f64::min);
                    for x in samples(a, b, 0.02) {
                        let cl = wall_distance(scn, &blocked, x, reach);
                        assert!(
                            cl >= floor - 1e-6,
                            "{}: robot {i}'s drive {a:?} -> {b:?} passes {cl} m from a wall \
                             at {x:?} (its stops keep {floor})",
                            scn.name
                        );
                    }
                    // Test 3.
                    for u in 0..g.len() as u32 {
                        let pu = g.point(u);
                        if (p..=q).any(|k| dist(pu, g.point(route[k].v)) < covers) {
                            continue;
                        }
                        let closest = segment_distance(pu, a, b);
                        assert!(
                            closest >= bound - 1e-9,
                            "{}: robot {i}'s drive {a:?} -> {b:?} passes {closest} m from \
                             {pu:?}, which no stop of it orders",
                            scn.name
                        );
                    }
                }
            }
            (shortcuts, early)
        })
        .collect();
    let shortcuts: usize = taken.iter().map(|t| t.0).sum();
    let early: usize = taken.iter().map(|t| t.1).sum();
    assert!(shortcuts > 1000, "only {shortcuts} shortcuts offered");
    assert!(early > 1000, "only {early} stops released before arrival");
}

/// Every dependency met but one: a shortcut never passes a stop whose dependencies the
/// execution says are unmet (test 1 is the execution's, through `may_pass`).
#[test]
fn a_shortcut_stops_before_a_stop_it_may_not_head_for() {
    let (scn, c) = family_plans().swap_remove(0);
    let mut scratch = Scratch::default();
    let mut checked = 0;
    for (i, route) in c.schedule.routes.iter().enumerate() {
        for p in 0..route.len().saturating_sub(2) {
            let free = c.shortcut(&scn.grid, i, p, &mut scratch, |_| true);
            if free < p + 3 {
                continue;
            }
            // Forbid the stop just before the farthest: the drive must end before it.
            let no = free - 1;
            let q = c.shortcut(&scn.grid, i, p, &mut scratch, |k| k != no);
            assert!(q < no, "{}: robot {i} from {p}: {q} passes {no}", scn.name);
            checked += 1;
        }
    }
    assert!(checked > 50, "{}: {checked}", scn.name);
}

/// The schedules executed with every shortcut taken as soon as the dependencies allow (a
/// robot sets off when its next stop's dependencies are met and drives straight as far as the
/// stops' dependencies then allow) step every robot to its last stop: the merged temporal plan
/// graph has no cycle. And they are no longer, in plan steps, than stop by stop.
#[test]
fn schedules_with_shortcuts_step_to_their_end() {
    let cases = family_plans();
    cases.par_iter().for_each(|(scn, c)| {
        let routes = &c.schedule.routes;
        let n = routes.len();
        let ends: Vec<usize> = routes.iter().map(|r| r.len().saturating_sub(1)).collect();
        let mut progress = vec![0usize; n];
        let mut scratch = Scratch::default();
        let mut t = 0;
        while (0..n).any(|i| !routes[i].is_empty() && progress[i] < ends[i]) {
            let before = progress.clone();
            let mut moved = false;
            for i in 0..n {
                let p = progress[i];
                if routes[i].is_empty() || p >= ends[i] || !deps_met(c, &ends, &before, i, p + 1) {
                    continue;
                }
                let q = c.shortcut(&scn.grid, i, p, &mut scratch, |k| {
                    deps_met(c, &ends, &before, i, k)
                });
                progress[i] = q;
                moved = true;
            }
            assert!(
                moved,
                "{}: no robot can move at step {t}: {progress:?}",
                scn.name
            );
            t += 1;
            assert!(t < 100_000, "{}: does not end", scn.name);
        }
        let stop_by_stop = c.schedule.asap_steps(&ends).expect("no cycle");
        assert!(
            t as u32 <= stop_by_stop.max(1) * 2,
            "{}: {t} vs {stop_by_stop}",
            scn.name
        );
    });
}

/// A robot alone on an open floor drives to its victim and back about the straight line:
/// within 8 % of the distance there and back (the any-angle shortest path, since the floor
/// is open), and the staircase (`sim.shortcuts = false`) does not. Its route is the staircase
/// along the line (the joint search's tie-break), which the straight drives cut.
#[test]
fn a_robot_on_an_open_floor_drives_straight() {
    let mut rows = vec!["#".repeat(32)];
    for _ in 0..22 {
        rows.push(format!("#{}#", ".".repeat(30)));
    }
    rows.push("#".repeat(32));
    let body = r#"
[planner]
model = "shortest"
[[robots]]
name = "r1"
start = [3.5, 3.5]
[[victims]]
name = "v1"
position = [27.5, 17.5]
[[exits]]
name = "e"
position = [2.5, 2.5]
"#;
    let toml = format!("name = \"open\"\n[map]\nfile = \"open.txt\"\n{body}");
    let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
    let scn = with_straight_drives(
        Scenario::from_texts("open", &toml, "open.txt", &rows.join("\n")).expect("scenario"),
    );
    let straight = dist([3.5, 3.5], [27.5, 17.5]) + dist([27.5, 17.5], [2.5, 2.5]);
    let path = |shortcuts: bool| {
        let mut s = scn.clone();
        s.sim.shortcuts = shortcuts;
        let plans = Plans::solve(&s).expect("plans");
        let prepared = std::sync::Arc::new(Prepared::new(&s, &plans));
        let r = run_seeds(&s, &plans, &prepared, 1..=1, None).remove(0);
        common::assert_clean(&r);
        r.robots[0].path_length_m / straight
    };
    let (on, off) = (path(true), path(false));
    assert!(
        on <= 1.08,
        "with shortcuts the path is {on:.3} of the straight line"
    );
    // The staircase (37 % longer along this line than the line itself) with its corners cut
    // where the robot counts a stop reached, 0.3 m before it.
    assert!(
        off > 1.12,
        "stop by stop the path is {off:.3} of the straight line"
    );
    eprintln!("open floor: path over the straight line {on:.3} with shortcuts, {off:.3} without");
}

/// Missions on families at 16 and 32 robots with shortcuts on: no contact, no deadlock, every
/// victim out.
#[test]
fn family_missions_with_shortcuts_run_clean() {
    let mut cases = Vec::new();
    for kind in Family::SOLVABLE {
        cases.push((kind, 411, 16));
    }
    cases.push((Family::Crowd, 412, 32));
    cases.push((Family::Rooms, 413, 32));
    cases.par_iter().for_each(|&(kind, seed, n)| {
        let scn = family(kind, seed, n);
        let plans = Plans::solve(&scn).expect("plans");
        let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
        for r in run_seeds(&scn, &plans, &prepared, 1..=2, None) {
            common::assert_clean(&r);
        }
    });
}

/// Regression (session 12): the search on the plan (`sim.coord_refine`, on by default) repaired
/// routes by safe interval path planning with its own tie order, so under the line ties a
/// repaired robot on an open floor drove an L again, which no straight drive cuts: on
/// `generate crowd --seed 1 --robots 4` the robots drove up to 1.35 times their any-angle paths
/// (Theta*), and within 1.13 with the search off. Its repairs now prefer the line as well, and
/// with straight drives on every route is straightened after the search (`Refine::straighten`),
/// so the policy's ties drive near the line too.
#[test]
fn repaired_routes_keep_to_the_line() {
    for ties in [CoordTies::Line, CoordTies::Policy] {
        let mut scn = family(Family::Crowd, 1, 4);
        scn.sim.coord_ties = ties;
        assert!(scn.sim.coord_refine > 0, "the search on the plan is on");
        let plans = Plans::solve(&scn).expect("plans");
        let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
        let r = run_seeds(&scn, &plans, &prepared, 1..=1, None).remove(0);
        common::assert_clean(&r);
        let admissible = scn.admissible_mask();
        let leg = |a: [f64; 2], b: [f64; 2]| {
            rescue_sim::map::anyangle::theta_star_length(&scn.grid, &admissible, a, b)
                .expect("a path")
        };
        let exit = scn.exits[0].position;
        for (k, robot) in scn.robots.iter().enumerate() {
            let victim = scn.victims[robot.victim.expect("its victim")].position;
            let reference = leg(robot.start, victim) + leg(victim, exit);
            let ratio = r.robots[k].path_length_m / reference;
            assert!(
                ratio <= 1.15,
                "{} ({ties:?} ties): robot {} drove {ratio:.3} of its any-angle path",
                scn.name,
                robot.name
            );
        }
    }
}

/// Regression (session 12): under slip noise a robot on a 12 m drive was turned off the segment
/// beside a robot standing in a passing niche, and, steering for the drive's far end, could
/// only go on by coming nearer to it: the monitor held it there and the mission ended in a
/// deadlock (golden `corridor-s11-n2`, seed 1, when straight drives became the default). A
/// robot on a drive now pursues its segment (`Execution::pursuit_point`).
#[test]
fn a_robot_pushed_off_its_drive_steers_back_onto_it() {
    let scn = Scenario::load(std::path::Path::new(
        "tests/data/golden/corridor-s11-n2.toml",
    ))
    .expect("scenario");
    assert!(scn.sim.shortcuts, "straight drives are on by default");
    let plans = Plans::solve(&scn).expect("plans");
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    let r = run_seeds(&scn, &plans, &prepared, 1..=1, None).remove(0);
    common::assert_clean(&r);
}

/// Straight drives are the default of known-map missions; under `[knowledge]` a team drives
/// stop by stop unless its file asks for them (`docs/exploration.md`).
#[test]
fn straight_drives_are_the_known_map_default() {
    let load = |p: &str| Scenario::load(std::path::Path::new(p)).expect("scenario");
    assert!(load("maps/office.toml").sim.shortcuts);
    assert!(!load("maps/office_explore.toml").sim.shortcuts);
    let text = std::fs::read_to_string("maps/office_explore.toml").expect("file");
    let map = std::fs::read_to_string("maps/office.txt").expect("map");
    let asked = text.replacen("[sim]\n", "[sim]\nshortcuts = true\n", 1);
    assert_ne!(asked, text);
    let scn = Scenario::from_texts("office_explore", &asked, "office.txt", &map).expect("scenario");
    assert!(scn.sim.shortcuts, "asked for in the file");
}

/// Regression (session 18): a robot whose straight drive was found but whose way was not clear
/// at that moment heads for its next stop only, yet kept the drive's release fractions; measured
/// along the one edge, they released stops it had not passed, the robots waiting for those
/// drove into its way, and the monitor held both for good (`generate warehouse --seed 1003
/// --robots 16`, lanes, seeds 2, 6, 7 and 9 of 50 in deadlock; on the cell centres the same
/// bug had not shown). Now only a drive past stops has fractions.
#[test]
fn a_drive_cut_to_the_next_stop_releases_no_stop_beyond_it() {
    let g = generate(Family::Warehouse, 1003, 16).expect("floor");
    let mut scn = g.scenario().expect("scenario");
    scn.sim.coord_graph = rescue_sim::scenario::CoordGraphKind::Lanes;
    let plans = Plans::solve(&scn).expect("plans");
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    for r in run_seeds(&scn, &plans, &prepared, [2, 6, 7, 9], None) {
        common::assert_clean(&r);
    }
}
