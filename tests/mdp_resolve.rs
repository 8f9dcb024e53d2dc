//! Re-solving after a map change (`Scenario::set_cells` + `Plans::resolve`) against a cold
//! `Plans::solve` of the changed scenario.
//!
//! Tolerances. Both solves stop when a sweep changes no value by `epsilon` or more. The error
//! left shrinks geometrically, by about `rho = 0.88` a sweep on these floors (the cold solve's
//! 154 sweeps from an error of ~500 m to 1e-6 m on 1024 x 1024), so each solve stops within about
//! `epsilon rho / (1 - rho) ~ 7 epsilon` of the fixed point, and the two within ~15 epsilon of
//! each other: the values are compared within `VALUE_TOL = 20 epsilon` (measured: at most 6.2
//! epsilon over every case here).
//! Distances must be equal bit for bit. The policies must agree except at near-ties, tested
//! precisely: if the resolved action `a` differs from the cold action `b` at a cell, then with
//! `delta` the largest value difference over the cell and its neighbours, `Q_cold(b) -
//! Q_cold(a) <= 2 delta` (each Q-value is a probability-weighted sum of those values, so the
//! resolve's maximiser can lose at most `2 delta` under the cold values).

mod common;

use rescue_sim::generate::floors::rooms_and_doors;
use rescue_sim::map::{Cell, InflatedMap, OccupancyGrid};
use rescue_sim::mdp::ValueIteration;
use rescue_sim::plans::{plan_goal, GoalPlan, Plans};
use rescue_sim::scenario::{BareMap, ModelKind, Scenario};

const EPS: f64 = 1e-6;
const VALUE_TOL: f64 = 20.0 * EPS;

fn write_ascii(grid: &OccupancyGrid, path: &std::path::Path) {
    std::fs::write(path, rescue_sim::map::formats::to_ascii(grid)).unwrap();
}

/// A scenario on `grid` with `goals` goals at admissible cells drawn from `seed`.
fn scenario(grid: &OccupancyGrid, goals: usize, seed: u64, model: ModelKind) -> Scenario {
    let dir = common::tempdir().unwrap();
    let path = dir.path().join("floor.txt");
    write_ascii(grid, &path);
    let inflated = InflatedMap::new(grid, 0.8, 0.2, false);
    let mut rng = common::XorShift::new(seed);
    let adm: Vec<usize> = (0..grid.len())
        .filter(|&i| inflated.admissible[i])
        .collect();
    let pts: Vec<(String, [f64; 2])> = (0..goals)
        .map(|k| {
            let i = adm[rng.below(adm.len())];
            (format!("g{k}"), grid.cell_center(grid.cell_of(i)))
        })
        .collect();
    let mut scn = Scenario::bare_map_with(
        &path,
        &pts,
        &BareMap {
            resolution: grid.resolution(),
            radius: 0.8,
            margin: 0.2,
            ..BareMap::default()
        },
    )
    .unwrap();
    if model == ModelKind::Paper {
        scn.planner = scn.planner.with_model(ModelKind::Paper);
    }
    scn
}

fn rect(grid: &OccupancyGrid, c0: usize, r0: usize, c1: usize, r1: usize) -> Vec<usize> {
    let w = grid.width();
    let mut v = Vec::new();
    for r in r0..=r1.min(grid.height() - 1) {
        for c in c0..=c1.min(w - 1) {
            v.push(r * w + c);
        }
    }
    v
}

/// Free cells of a wall segment: column `col` rows `r0..=r1` (a door of a rooms floor).
fn door(grid: &OccupancyGrid, col: usize, r0: usize, r1: usize) -> Vec<usize> {
    (r0..=r1)
        .map(|r| r * grid.width() + col)
        .filter(|&i| grid.cells()[i] == Cell::Free)
        .collect()
}

fn door_row(grid: &OccupancyGrid, row: usize, c0: usize, c1: usize) -> Vec<usize> {
    (c0..=c1)
        .map(|c| row * grid.width() + c)
        .filter(|&i| grid.cells()[i] == Cell::Free)
        .collect()
}

/// The 3 x 3 block centred on the middle of a door.
fn block_on(grid: &OccupancyGrid, cells: &[usize]) -> Vec<usize> {
    let w = grid.width();
    let m = cells[cells.len() / 2];
    let (c, r) = (m % w, m / w);
    rect(grid, c.saturating_sub(1), r.saturating_sub(1), c + 1, r + 1)
}

fn plans(p: &Plans) -> Vec<&GoalPlan> {
    p.victims.iter().chain(&p.exits).map(|g| &**g).collect()
}

/// Checks resolved plans against a cold solve of the same scenario; returns the largest value
/// difference.
fn check(resolved: &Plans, scn: &Scenario, buried: &[String]) -> f64 {
    let paper = scn.planner.model == ModelKind::Paper;
    let mut worst = 0.0f64;
    for r in plans(resolved) {
        if buried.contains(&r.name) {
            assert!(!scn.admissible_mask()[r.mdp.goal()]);
            continue;
        }
        let cold = plan_goal(scn, &scn.planner, &r.name, r.position, |_, _| {}).unwrap();
        let c = &cold;
        assert_eq!(r.mdp.blocked(), c.mdp.blocked(), "{}: mask", r.name);
        let same_bits = r
            .distances
            .iter()
            .zip(&c.distances)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same_bits, "{}: distances differ", r.name);
        let (vr, vc) = (&r.solution.values, &c.solution.values);
        let n = vr.len();
        let w = r.mdp.width();
        let mut diff = vec![0.0f64; n];
        for i in 0..n {
            if r.mdp.is_blocked(i) && !paper {
                continue;
            }
            diff[i] = (vr[i] - vc[i]).abs();
            if !paper {
                assert!(
                    diff[i] <= VALUE_TOL,
                    "{}: cell {i} value {} against cold {} ({})",
                    r.name,
                    vr[i],
                    vc[i],
                    diff[i]
                );
            }
            worst = worst.max(diff[i]);
        }
        let (ar, ac) = (r.policy.raw(), c.policy.raw());
        for i in 0..n {
            if ar[i] == ac[i] {
                continue;
            }
            let (col, row) = ((i % w) as isize, (i / w) as isize);
            let mut delta = diff[i];
            for dr in -1..=1isize {
                for dc in -1..=1isize {
                    let (cc, rr) = (col + dc, row + dr);
                    if cc >= 0 && rr >= 0 && (cc as usize) < w && (rr as usize) < r.mdp.height() {
                        delta = delta.max(diff[rr as usize * w + cc as usize]);
                    }
                }
            }
            let q = ValueIteration::action_values(&c.mdp, vc, i);
            let qa = q.iter().find(|(a, _)| *a as u8 == ar[i]).map(|x| x.1);
            let qb = q.iter().find(|(a, _)| *a as u8 == ac[i]).map(|x| x.1);
            let (Some(qa), Some(qb)) = (qa, qb) else {
                panic!(
                    "{}: cell {i}: actions {} / {} not both defined",
                    r.name, ar[i], ac[i]
                );
            };
            assert!(
                qb - qa <= 2.0 * delta + 1e-12 * qb.abs().max(1.0),
                "{}: cell {i}: resolved action {} Q {qa}, cold {} Q {qb}, delta {delta}",
                r.name,
                ar[i],
                ac[i]
            );
        }
    }
    worst
}

/// Applies a change and checks; returns the stats.
fn change_and_check(
    scn: &mut Scenario,
    p: &mut Plans,
    cells: &[usize],
    blocked: bool,
) -> rescue_sim::plans::ResolveStats {
    let changed = scn.set_cells(cells, blocked);
    let st = p.resolve(scn, &changed).unwrap();
    let worst = check(p, scn, &st.buried);
    eprintln!(
        "{} cells {}: changed {}, worst value difference {worst:.2e}, region {:?}, sweeps {:?}, {:.4} s",
        cells.len(),
        if blocked { "blocked" } else { "freed" },
        changed.len(),
        st.region_cells,
        st.sweeps,
        st.seconds
    );
    st
}

#[test]
fn rooms_collapse_and_clear_match_cold_shortest() {
    for (n, seed) in [(64usize, 1u64), (64, 2), (96, 3)] {
        let grid = rooms_and_doors(n, n, 15, 4, 1.0, seed);
        let mut scn = scenario(&grid, 5, seed, ModelKind::Shortest);
        let mut p = Plans::solve(&scn).unwrap();
        // A doorway between the first two rooms (column 16, rows 1..15), on many routes.
        let d = door(&scn.grid, 16, 1, 15);
        let blk = block_on(&scn.grid, &d);
        let st = change_and_check(&mut scn, &mut p, &blk, true);
        assert_eq!(st.resolved.len() + st.buried.len(), 5);
        // A single cell in the middle of a room.
        change_and_check(&mut scn, &mut p, &[40 * n + 40], true);
        // A rectangle at the map's edge (the outer wall and the room beside it).
        let edge = rect(&scn.grid, n - 4, 20, n - 1, 26);
        change_and_check(&mut scn, &mut p, &edge, true);
        // Clear everything again: the plans must be those of the original map.
        change_and_check(&mut scn, &mut p, &[40 * n + 40], false);
        change_and_check(&mut scn, &mut p, &blk, false);
        // The outer wall is part of the rectangle: clearing it frees the map's edge.
        change_and_check(&mut scn, &mut p, &edge, false);
    }
}

#[test]
fn cutting_a_room_off_and_freeing_it_match_cold() {
    let n = 64;
    let grid = rooms_and_doors(n, n, 15, 4, 1.0, 5);
    let mut scn = scenario(&grid, 4, 9, ModelKind::Shortest);
    let mut p = Plans::solve(&scn).unwrap();
    // The bottom-left room (cells 1..15) has its doors in column 16 and row 16.
    let mut doors = door(&scn.grid, 16, 1, 15);
    doors.extend(door_row(&scn.grid, 16, 1, 15));
    change_and_check(&mut scn, &mut p, &doors, true);
    // The room is cut off: nothing outside reaches a cell inside, and the reverse.
    let inside = 8 * n + 8;
    for g in plans(&p) {
        let gi = g.mdp.goal();
        let goal_inside = gi % n < 16 && gi / n < 16;
        if !goal_inside {
            assert!(g.distances[inside].is_infinite());
        }
    }
    change_and_check(&mut scn, &mut p, &doors, false);
    for g in plans(&p) {
        assert!(g.distances[inside].is_finite());
    }
}

#[test]
fn buried_goal_is_reported_and_left() {
    let n = 64;
    let grid = rooms_and_doors(n, n, 15, 4, 1.0, 2);
    let mut scn = scenario(&grid, 3, 4, ModelKind::Shortest);
    let mut p = Plans::solve(&scn).unwrap();
    let g = p
        .victims
        .first()
        .map_or(p.exits[0].mdp.goal(), |v| v.mdp.goal());
    let name = plans(&p)[0].name.clone();
    let before = plans(&p)[0].solution.values.clone();
    let (c, r) = (g % n, g / n);
    let changed = scn.set_cells(&rect(&scn.grid, c - 1, r - 1, c + 1, r + 1), true);
    let st = p.resolve(&scn, &changed).unwrap();
    assert_eq!(st.buried, vec![name.clone()]);
    assert_eq!(
        plans(&p)[0].solution.values,
        before,
        "a buried goal's plan is left"
    );
    check(&p, &scn, &st.buried);
    // Freed again, the stale plan is brought up to date.
    let changed = scn.set_cells(&rect(&scn.grid, c - 1, r - 1, c + 1, r + 1), false);
    let st = p.resolve(&scn, &changed).unwrap();
    assert!(st.buried.is_empty());
    check(&p, &scn, &[]);
}

#[test]
fn paper_model_matches_cold_policy() {
    let n = 64;
    let grid = rooms_and_doors(n, n, 15, 4, 1.0, 1);
    let mut scn = scenario(&grid, 3, 2, ModelKind::Paper);
    let mut p = Plans::solve(&scn).unwrap();
    let d = door(&scn.grid, 16, 1, 15);
    let blk = block_on(&scn.grid, &d);
    let st = change_and_check(&mut scn, &mut p, &blk, true);
    assert!(st.sweeps.iter().all(|&s| s > 0));
    change_and_check(&mut scn, &mut p, &blk, false);
}

#[test]
fn den312d_collapse_and_clear_match_cold() {
    let path = common::maps_dir().join("movingai/den312d.map");
    let grid = rescue_sim::map::load_map(
        &path,
        &rescue_sim::map::LoadOptions {
            resolution: 1.0,
            ..Default::default()
        },
    )
    .unwrap();
    let mut scn = scenario(&grid, 4, 7, ModelKind::Shortest);
    let mut p = Plans::solve(&scn).unwrap();
    // Collapses on the route between the first two goals: 3 x 3 blocks on their greedy path.
    let g0 = &plans(&p)[0];
    let g1 = plans(&p)[1].mdp.goal();
    let mut x = g1;
    let mut route = Vec::new();
    for _ in 0..10_000 {
        match g0.policy.next_cell(x) {
            Some(y) => {
                route.push(y);
                x = y;
            }
            None => break,
        }
    }
    let w = grid.width();
    let m = route[route.len() / 2];
    let blk = rect(&grid, m % w - 1, m / w - 1, m % w + 1, m / w + 1);
    change_and_check(&mut scn, &mut p, &blk, true);
    change_and_check(&mut scn, &mut p, &blk, false);
}

#[test]
fn resolve_is_deterministic() {
    let n = 64;
    let grid = rooms_and_doors(n, n, 15, 4, 1.0, 3);
    let mut scn = scenario(&grid, 4, 1, ModelKind::Shortest);
    let p0 = Plans::solve(&scn).unwrap();
    let d = door(&scn.grid, 16, 1, 15);
    let changed = scn.set_cells(&block_on(&scn.grid, &d), true);
    let (mut a, mut b) = (p0.clone(), p0);
    a.resolve(&scn, &changed).unwrap();
    b.resolve(&scn, &changed).unwrap();
    for (x, y) in plans(&a).into_iter().zip(plans(&b)) {
        let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&x.solution.values), bits(&y.solution.values));
        assert_eq!(x.policy, y.policy);
        let bits32 = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits32(&x.distances), bits32(&y.distances));
    }
}

#[test]
fn nothing_changed_costs_nothing() {
    let n = 64;
    let grid = rooms_and_doors(n, n, 15, 4, 1.0, 3);
    let mut scn = scenario(&grid, 4, 1, ModelKind::Shortest);
    let mut p = Plans::solve(&scn).unwrap();
    // Blocking a wall cell that is already occupied changes no mask cell.
    let changed = scn.set_cells(&[0], true);
    assert!(changed.is_empty());
    let st = p.resolve(&scn, &changed).unwrap();
    assert!(st.resolved.is_empty() && st.buried.is_empty());
}

#[test]
fn eight_actions_and_crashing_slips_match_cold() {
    let n = 64;
    let grid = rooms_and_doors(n, n, 15, 4, 1.0, 4);
    for crash in [false, true] {
        let mut scn = scenario(&grid, 3, 5, ModelKind::Shortest);
        scn.planner.actions = rescue_sim::mdp::ActionSet::Eight;
        scn.planner.slip_crash = crash;
        let mut p = Plans::solve(&scn).unwrap();
        let d = door(&scn.grid, 16, 1, 15);
        let blk = block_on(&scn.grid, &d);
        change_and_check(&mut scn, &mut p, &blk, true);
        change_and_check(&mut scn, &mut p, &[40 * n + 40], true);
        change_and_check(&mut scn, &mut p, &blk, false);
    }
}

#[test]
fn change_beside_a_goal_falls_back_to_the_cold_solve() {
    let n = 64;
    let grid = rooms_and_doors(n, n, 15, 4, 1.0, 2);
    let mut scn = scenario(&grid, 3, 4, ModelKind::Shortest);
    let mut p = Plans::solve(&scn).unwrap();
    let g = plans(&p)[0].mdp.goal();
    let (c, r) = (g % n, g / n);
    // A 2 x 2 collapse three cells beside the goal: inflated, it leaves the goal admissible.
    let cells = rect(&scn.grid, c + 3, r, c + 4, r + 1);
    let changed = scn.set_cells(&cells, true);
    assert!(!changed.is_empty());
    let st = p.resolve(&scn, &changed).unwrap();
    assert!(st.buried.is_empty());
    check(&p, &scn, &[]);
    let name = plans(&p)[0].name.clone();
    assert_eq!(
        st.cold,
        vec![name.clone()],
        "expected the fallback for {name} only"
    );
    let free = scn.admissible_mask().iter().filter(|&&a| a).count() - 1;
    let k = st.resolved.iter().position(|x| *x == name).unwrap();
    assert_eq!(st.region_cells[k], free);
    // Solved whole by the cold solver, but started from the warm values (not bit for bit the
    // cold plan): `check` above compared it with a cold `plan_goal` within the tolerances.
    // Its sweeps are the whole solve's.
    let g0 = plans(&p)[0];
    assert_eq!(st.sweeps[k], g0.solution.sweeps);
}
