//! `[sensing]`: the lidar against an independent reference (parry's ray casts on the world's
//! own wall colliders), the other robots' discs, its own random stream (adding a lidar never
//! moves a robot), determinism, the belief map's update rule, and the schema's errors.

mod common;

use parry2d::math::{Pose, Vector};
use parry2d::query::{Ray as ParryRay, RayCast};
use parry2d::shape::Cuboid;
use rand::SeedableRng;

use common::XorShift;
use rescue_sim::generate::floors::rooms_and_doors;
use rescue_sim::map::{load_map, Cell, LoadOptions, OccupancyGrid};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::{Scenario, SensingConfig};
use rescue_sim::sensing::{
    cast_disc, cast_walls, BeliefMap, Disc, Lidar, LogOdds, Ray, Return, Scan,
};
use rescue_sim::sim::world::wall_rects;
use rescue_sim::sim::{Frame, Mission, MissionOptions};
use rescue_sim::viz::Recorder;

/// The distance to the first wall collider of the world (parry, f32) along a ray.
fn parry_distance(walls: &[[f64; 4]], o: [f64; 2], d: [f64; 2], max: f64) -> Option<f64> {
    let ray = ParryRay::new(
        Vector::new(o[0] as f32, o[1] as f32),
        Vector::new(d[0] as f32, d[1] as f32),
    );
    walls
        .iter()
        .filter_map(|w| {
            let c = Cuboid::new(Vector::new(
                ((w[2] - w[0]) / 2.0) as f32,
                ((w[3] - w[1]) / 2.0) as f32,
            ));
            let pose = Pose::from_translation(Vector::new(
                ((w[0] + w[2]) / 2.0) as f32,
                ((w[1] + w[3]) / 2.0) as f32,
            ));
            c.cast_ray(&pose, &ray, max as f32, true)
        })
        .map(f64::from)
        .reduce(f64::min)
}

fn check_against_parry(grid: &OccupancyGrid, rays: usize, seed: u64) {
    let blocked = grid.blocked_mask(false);
    let walls = wall_rects(grid, &blocked);
    let free: Vec<usize> = (0..grid.len()).filter(|&i| !blocked[i]).collect();
    let mut rng = XorShift::new(seed);
    let res = grid.resolution();
    let mut disagreements = 0;
    for _ in 0..rays {
        let c = grid.cell_center(grid.cell_of(free[rng.below(free.len())]));
        // Anywhere in the cell, not only its centre.
        let o = [
            c[0] + rng.range(-0.45, 0.45) * res,
            c[1] + rng.range(-0.45, 0.45) * res,
        ];
        let a = rng.range(0.0, std::f64::consts::TAU);
        let d = [a.cos(), a.sin()];
        let ours = cast_walls(grid, false, o, d, 10.0);
        let theirs = parry_distance(&walls, o, d, 10.0);
        let agree = match (ours, theirs) {
            (Some(x), Some(y)) => (x - y).abs() < 1e-3,
            (None, None) => true,
            // Within f32 rounding of the range itself.
            (Some(x), None) | (None, Some(x)) => (x - 10.0).abs() < 1e-3,
        };
        if !agree {
            disagreements += 1;
            // A ray through the exact corner of two diagonal wall cells may pass between them
            // in one model and not the other: at most a few in many thousands.
            assert!(
                disagreements <= rays / 2000 + 1,
                "ray from {o:?} at {a} rad: grid traversal {ours:?}, parry {theirs:?}"
            );
        }
    }
}

#[test]
fn rays_agree_with_parry_on_the_worlds_own_wall_colliders() {
    check_against_parry(&rooms_and_doors(64, 48, 7, 2, 1.0, 3), 4000, 1);
    check_against_parry(&rooms_and_doors(40, 40, 5, 1, 0.25, 9), 4000, 2);
    let den = load_map(
        &common::maps_dir().join("movingai/den520d.map"),
        &LoadOptions::default(),
    )
    .unwrap();
    check_against_parry(&den, 2000, 3);
}

/// A noise-free default scan (heading east) by robot 0 at `me` with robot 1's disc at `other`
/// (both of radius 0.8 m).
fn exact_scan(g: &OccupancyGrid, me: [f64; 2], other: [f64; 2]) -> Scan {
    let mut lidar = Lidar::new(SensingConfig {
        range_sigma_m: 0.0,
        ..SensingConfig::default()
    });
    let disc = |robot, center| Disc {
        robot,
        center,
        radius: 0.8,
    };
    let (a, b) = (disc(0, me), disc(1, other));
    let mut scan = Scan::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    lidar.scan_into(g, false, &a, 0.0, 0.0, &[a, b], &mut rng, &mut scan);
    scan
}

fn open_grid(w: usize, h: usize) -> OccupancyGrid {
    OccupancyGrid::new(w, h, 1.0, [0.0, 0.0], vec![Cell::Free; w * h]).unwrap()
}

#[test]
fn a_scan_sees_the_other_robots_disc_not_its_own() {
    let g = open_grid(40, 20);
    let scan = exact_scan(&g, [10.0, 10.0], [14.0, 10.0]);
    assert_eq!(scan.ranges.len(), 360);
    // Beam 180 points along the heading (east): it hits r2's disc at 4 - 0.8 m.
    assert_eq!(scan.returns[180], Return::Robot(1));
    assert!((scan.ranges[180] as f64 - 3.2).abs() < 1e-5);
    // West: the map's border 10 m away is at the range's end: a wall at exactly 10 m.
    assert!(scan.ranges[0] as f64 <= 10.0);
    assert!(!scan.returns.contains(&Return::Robot(0)));
}

/// Lidar noise draws one number a returning beam from the scan's stream; the same stream
/// gives the same scan, bit for bit.
#[test]
fn scans_are_reproducible_and_noisy_within_sigma() {
    let g = rooms_and_doors(64, 48, 7, 2, 1.0, 3);
    let cfg = SensingConfig::default();
    let me = Disc {
        robot: 0,
        center: g.cell_center(g.cell_of(g.width() * 4 + 4)),
        radius: 0.8,
    };
    let scan = |seed: u64| {
        let mut lidar = Lidar::new(cfg);
        let mut s = Scan::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        lidar.scan_into(&g, false, &me, 0.3, 0.0, &[me], &mut rng, &mut s);
        s
    };
    let (a, b, c) = (scan(5), scan(5), scan(6));
    assert_eq!(a, b);
    assert_ne!(a.ranges, c.ranges);
    let exact = {
        let mut lidar = Lidar::new(SensingConfig {
            range_sigma_m: 0.0,
            ..cfg
        });
        let mut s = Scan::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        lidar.scan_into(&g, false, &me, 0.3, 0.0, &[me], &mut rng, &mut s);
        s
    };
    for k in 0..a.ranges.len() {
        let e = (a.ranges[k] - exact.ranges[k]).abs() as f64;
        assert!(e < 6.0 * cfg.range_sigma_m, "beam {k}: {e}");
    }
}

/// The cells a scan lists for mapping, against an independent re-traversal: each beam walked
/// again with `Ray` (floats, not the lidar's fixed point) from the origin along its angle to its
/// measured end plus the hair; the cells it leaves before the end are free, the cell of the end
/// is hit (a wall) or free (nothing out to the range) or unmarked (a robot). With noise up to
/// half a cell (a measured end before the wall's face, or through the wall and beyond) and other
/// robots' discs in view.
#[test]
fn a_scans_cell_lists_equal_a_re_traversal_of_each_beam() {
    use std::collections::BTreeSet;
    let mut rng = XorShift::new(11);
    let mut checked = 0;
    for (g, seed) in [
        (rooms_and_doors(64, 48, 7, 2, 1.0, 3), 1u64),
        (rooms_and_doors(40, 40, 5, 1, 0.25, 9), 2),
    ] {
        let res = g.resolution();
        let blocked = g.blocked_mask(false);
        let free: Vec<usize> = (0..g.len()).filter(|&i| !blocked[i]).collect();
        for (sigma, range) in [(0.0, 10.0), (0.01, 10.0), (0.5 * res, 8.0)] {
            let cfg = SensingConfig {
                range_sigma_m: sigma,
                range_m: range,
                ..SensingConfig::default()
            };
            let mut lidar = Lidar::new(cfg);
            let mut noise = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..40 {
                let at = |rng: &mut XorShift| {
                    let c = g.cell_center(g.cell_of(free[rng.below(free.len())]));
                    [
                        c[0] + rng.range(-0.4, 0.4) * res,
                        c[1] + rng.range(-0.4, 0.4) * res,
                    ]
                };
                let discs: Vec<Disc> = (0..4)
                    .map(|robot| Disc {
                        robot,
                        center: at(&mut rng),
                        radius: 0.8 * res,
                    })
                    .collect();
                let heading = rng.range(-3.0, 3.0);
                let mut scan = Scan::default();
                lidar.scan_into(
                    &g, false, &discs[0], heading, 0.0, &discs, &mut noise, &mut scan,
                );
                let (mut free_ref, mut hits_ref) = (BTreeSet::new(), BTreeSet::new());
                for k in 0..scan.ranges.len() {
                    // A wall's end is looked up five sigma past the range, at most a quarter cell.
                    let slack = (5.0 * sigma).min(0.25 * res);
                    let r = match scan.returns[k] {
                        Return::Nothing => range,
                        Return::Wall => scan.ranges[k] as f64 + slack,
                        Return::Robot(_) => scan.ranges[k] as f64,
                    };
                    let into = r + 1e-6 * (res + r);
                    let d = [scan.angles[k].cos(), scan.angles[k].sin()];
                    // A wall's return whose end (with its slack) reaches the wall's cell: the
                    // hit is that cell, every cell before it free.
                    let mut entry = 0.0;
                    let mut wall = None;
                    let (w, h) = (g.width() as i64, g.height() as i64);
                    for (col, row, exit) in Ray::new(&g, scan.origin, d) {
                        if col < 0 || row < 0 || col >= w || row >= h {
                            break;
                        }
                        if g.cells()[(row * w + col) as usize] != Cell::Free {
                            wall = Some(((row * w + col) as u32, entry));
                            break;
                        }
                        entry = exit;
                    }
                    if let (Return::Wall, Some((cell, at))) = (scan.returns[k], wall) {
                        if into >= at - 1e-9 {
                            for (col, row, _) in Ray::new(&g, scan.origin, d) {
                                let i = (row * w + col) as u32;
                                if i == cell {
                                    break;
                                }
                                free_ref.insert(i);
                            }
                            hits_ref.insert(cell);
                            continue;
                        }
                    }
                    for (col, row, exit) in Ray::new(&g, scan.origin, d) {
                        let (w, h) = (g.width() as i64, g.height() as i64);
                        if col < 0 || row < 0 || col >= w || row >= h {
                            break;
                        }
                        let i = (row * w + col) as u32;
                        if exit < into {
                            free_ref.insert(i);
                            continue;
                        }
                        match scan.returns[k] {
                            Return::Wall => hits_ref.insert(i),
                            Return::Nothing => free_ref.insert(i),
                            Return::Robot(_) => false,
                        };
                        break;
                    }
                }
                let free_set: BTreeSet<u32> = scan.free.iter().copied().collect();
                let hit_set: BTreeSet<u32> = scan.hits.iter().copied().collect();
                assert_eq!(free_set.len(), scan.free.len(), "a cell listed free twice");
                assert_eq!(hit_set.len(), scan.hits.len(), "a cell listed hit twice");
                assert_eq!(free_set, free_ref, "free cells, sigma {sigma}, res {res}");
                assert_eq!(hit_set, hits_ref, "hit cells, sigma {sigma}, res {res}");
                checked += scan.free.len();
            }
        }
    }
    assert!(checked > 10_000, "{checked}");
}

/// Every beam's return against brute force: the nearest of the walls (`cast_walls`) and every
/// other disc (`cast_disc` on all of them), noise off, for fields of view all round and partial
/// (359 degrees meets a disc behind on both ends), few beams and many, and discs near, far,
/// touching and holding the lidar. The lidar tests a disc only on the beams its angular span
/// can reach; this is the check that the pruning loses none.
#[test]
fn beams_meet_the_nearest_disc_as_brute_force_does() {
    let g = open_grid(60, 60);
    let mut rng = XorShift::new(5);
    for (beams, fov) in [
        (360, 360.0),
        (7, 360.0),
        (3, 360.0),
        (2, 360.0),
        (1, 360.0),
        (359, 359.0),
        (100, 270.0),
        (33, 90.0),
        (1, 90.0),
    ] {
        let cfg = SensingConfig {
            beams,
            fov_deg: fov,
            range_sigma_m: 0.0,
            ..SensingConfig::default()
        };
        let mut lidar = Lidar::new(cfg);
        for _ in 0..30 {
            let me = Disc {
                robot: 0,
                center: [30.0 + rng.range(-1.0, 1.0), 30.0 + rng.range(-1.0, 1.0)],
                radius: 0.8,
            };
            let mut discs = vec![me];
            for robot in 1..8 {
                let (a, r) = (rng.range(-3.2, 3.2), rng.range(0.5, 12.0));
                discs.push(Disc {
                    robot,
                    center: [me.center[0] + r * a.cos(), me.center[1] + r * a.sin()],
                    radius: rng.range(0.2, 1.5),
                });
            }
            let heading = rng.range(-3.2, 3.2);
            let mut scan = Scan::default();
            let mut noise = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            lidar.scan_into(&g, false, &me, heading, 0.0, &discs, &mut noise, &mut scan);
            for k in 0..scan.ranges.len() {
                let a = scan.angles[k];
                let d = [a.cos(), a.sin()];
                let mut best = match cast_walls(&g, false, me.center, d, cfg.range_m) {
                    Some(t) => (t, Return::Wall),
                    None => (cfg.range_m, Return::Nothing),
                };
                for o in &discs[1..] {
                    if let Some(t) = cast_disc(me.center, d, o.center, o.radius) {
                        if t < best.0 {
                            best = (t, Return::Robot(o.robot));
                        }
                    }
                }
                assert_eq!(
                    scan.returns[k], best.1,
                    "{beams} beams over {fov} deg, beam {k}"
                );
                assert!(
                    (scan.ranges[k] as f64 - best.0).abs() < 1e-5,
                    "{beams} beams, beam {k}: {} vs {}",
                    scan.ranges[k],
                    best.0
                );
            }
        }
    }
}

/// Frames and scans of a mission.
#[derive(Default)]
struct Taps {
    frames: Vec<Frame>,
    scans: Vec<Scan>,
}
impl Recorder for Taps {
    fn frame(&mut self, f: &Frame) {
        self.frames.push(f.clone());
    }
    fn scan(&mut self, s: &Scan) {
        self.scans.push(s.clone());
    }
}

fn tapped(scn: &Scenario, plans: &Plans, seed: u64) -> Taps {
    let mut t = Taps::default();
    Mission::new(
        scn,
        plans,
        MissionOptions {
            seed: Some(seed),
            ..Default::default()
        },
    )
    .run(&mut t);
    t
}

#[test]
fn adding_a_lidar_never_moves_a_robot_and_scans_are_deterministic() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for (scn, seed) in [
        (Scenario::paper().unwrap(), 3),
        (Scenario::load(&root.join("maps/rescue.toml")).unwrap(), 1),
    ] {
        let plans = Plans::solve(&scn).unwrap();
        let mut with = scn.clone();
        with.sensing = Some(SensingConfig::default());
        let base = tapped(&scn, &plans, seed);
        let a = tapped(&with, &plans, seed);
        let b = tapped(&with, &plans, seed);
        assert_eq!(
            base.frames, a.frames,
            "{}: the lidar moved a robot",
            scn.name
        );
        assert!(base.scans.is_empty());
        assert_eq!(a.scans, b.scans, "{}: scans differ between runs", scn.name);
        // 10 Hz on the control rate: a scan a robot every tick at 10 Hz control.
        let ticks = a.frames.len();
        let first_tick_robots = a.frames[0].robots.len();
        assert!(
            a.scans.len() >= first_tick_robots * ticks / 2,
            "{} scans in {ticks} ticks",
            a.scans.len()
        );
        // Every scan is of the true building: no return beyond the range, no NaN.
        for s in &a.scans {
            assert!(s
                .ranges
                .iter()
                .all(|r| r.is_finite() && *r >= 0.0 && *r <= 10.0));
        }
    }
}

#[test]
fn the_belief_updates_a_cell_once_a_scan_and_never_maps_a_robot() {
    let g = rooms_and_doors(30, 20, 9, 2, 1.0, 4);
    let truth = g.blocked_mask(false);
    let other_center = [8.5, 5.5];
    let scan = exact_scan(&g, [5.5, 5.5], other_center);
    assert!(scan.returns.contains(&Return::Robot(1)));
    let p = LogOdds::default();
    let mut b = BeliefMap::unknown(&g, p);
    let up = b.integrate(&scan);
    assert!(up.cells > 0 && up.newly_known == up.cells);
    for i in 0..g.len() {
        let l = b.logodds(i);
        // Once a scan: exactly one hit or one miss, whatever the number of beams through it.
        assert!(l == 0.0 || l == p.hit || l == p.miss, "cell {i}: {l}");
        match b.cell(i) {
            Cell::Occupied => assert!(truth[i], "cell {i} mapped occupied, truly free"),
            Cell::Free => assert!(!truth[i], "cell {i} mapped free, truly a wall"),
            Cell::Unknown => {}
        }
    }
    // The other robot's cell is not a wall.
    let rc = g.index(g.world_to_cell(other_center).unwrap());
    assert_ne!(b.cell(rc), Cell::Occupied);
    // Repeated scans clamp.
    for _ in 0..20 {
        b.integrate(&scan);
    }
    for i in 0..g.len() {
        assert!(b.logodds(i) >= p.min && b.logodds(i) <= p.max);
    }
    // A prior floor plan starts known.
    let prior = BeliefMap::from_prior(&g, p);
    assert_eq!(prior.known_cells(), g.len());
    assert_eq!(prior.to_grid().cells(), g.cells());
}

#[test]
fn sensing_keys_are_validated_with_the_key_named() {
    let base = "[map]\nfile = \"office.txt\"\n[[robots]]\nname = \"r1\"\nstart = [5.0, 20.0]\n[[victims]]\nname = \"v1\"\nposition = [12.0, 37.0]\n[[exits]]\nname = \"e\"\nposition = [2.0, 22.0]\n";
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for (sensing, key) in [
        ("beams = 0", "sensing.beams"),
        ("beams = 100000", "sensing.beams"),
        ("fov_deg = 400", "sensing.fov_deg"),
        ("fov_deg = nan", "sensing.fov_deg"),
        ("range_m = -1", "sensing.range_m"),
        ("range_sigma_m = -0.1", "sensing.range_sigma_m"),
        ("rate_hz = 0", "sensing.rate_hz"),
        ("rate_hz = 11", "sensing.rate_hz"),
        ("victim_range_m = inf", "sensing.victim_range_m"),
        ("logodds_hit = -0.5", "sensing.logodds_hit"),
        ("logodds_miss = 0.4", "sensing.logodds_miss"),
        ("logodds_min = nan", "sensing.logodds_min"),
        ("logodds_max = 0", "sensing.logodds_max"),
        ("logodds_max = 1e9", "sensing.logodds_max"),
        ("lasers = 3", "lasers"),
    ] {
        let text = format!("{base}[sensing]\n{sensing}\n");
        let err = Scenario::from_toml(&text, &root.join("maps/s.toml"))
            .expect_err(sensing)
            .to_string();
        assert!(err.contains(key), "{sensing}: {err}");
    }
    let text = format!("{base}[sensing]\nbeams = 90\nfov_deg = 180\n");
    let s = Scenario::from_toml(&text, &root.join("maps/s.toml")).unwrap();
    assert_eq!(s.sensing.unwrap().beams, 90);
    assert_eq!(s.sensing.unwrap().logodds, LogOdds::default());
    let text = format!(
        "{base}[sensing]\nlogodds_hit = 2.0\nlogodds_miss = -1.0\nlogodds_min = -4\nlogodds_max = 6\n"
    );
    let s = Scenario::from_toml(&text, &root.join("maps/s.toml")).unwrap();
    assert_eq!(
        s.sensing.unwrap().logodds,
        LogOdds {
            hit: 2.0,
            miss: -1.0,
            min: -4.0,
            max: 6.0
        }
    );
    assert!(Scenario::from_toml(base, &root.join("maps/s.toml"))
        .unwrap()
        .sensing
        .is_none());
}

/// Generated floors of every family (unseen seeds, growing teams, events where the family has
/// them): a lidar on every robot never moves one, whatever the coordination does (rounds,
/// replans, trapped robots); scans stay within range and are reproducible.
#[test]
fn on_every_family_a_lidar_changes_no_trajectory() {
    use rescue_sim::generate::family::{generate, Family};
    let mut ran = 0;
    for (i, family) in Family::ALL.iter().enumerate() {
        let teams = if *family == Family::DeadEnd {
            vec![(2usize, 5100 + i as u64), (2, 5200 + i as u64)]
        } else {
            vec![(4usize, 5100 + i as u64), (12, 5200 + i as u64)]
        };
        for (robots, seed) in teams {
            let g = generate(*family, seed, robots).unwrap();
            ran += 1;
            let scn = g.scenario().unwrap();
            let plans = Plans::solve(&scn).unwrap();
            let mut with = scn.clone();
            with.sensing = Some(SensingConfig {
                beams: 90,
                ..SensingConfig::default()
            });
            let base = tapped(&scn, &plans, seed);
            let a = tapped(&with, &plans, seed);
            assert_eq!(
                base.frames, a.frames,
                "{} seed {seed}, {robots} robots: the lidar moved a robot",
                scn.name
            );
            assert!(!a.scans.is_empty() || a.frames.is_empty());
            assert!(a.scans.iter().all(|s| s.ranges.len() == 90
                && s.ranges
                    .iter()
                    .all(|r| r.is_finite() && (0.0..=10.0).contains(r))));
            // (A dead end has no joint plan: it ends at time 0, as without a lidar.)
            if *family != Family::DeadEnd {
                assert!(
                    a.frames.len() > 10,
                    "{}: {} ticks",
                    scn.name,
                    a.frames.len()
                );
            }
        }
    }
    assert_eq!(ran, 10);
}

/// The report's exploration figures: `explored` once a second from t = 0, never falling, its
/// last value the share of the reachable free cells that the final belief knows (recounted here
/// from scratch), `t50_s` where it first reaches 0.5; without `[sensing]` no such key.
#[test]
fn explored_is_sampled_each_second_and_matches_a_recount_of_the_belief() {
    let scn = Scenario::paper().unwrap();
    let plans = Plans::solve(&scn).unwrap();
    let mut with = scn.clone();
    with.sensing = Some(SensingConfig::default());
    let mut m = Mission::new(&with, &plans, MissionOptions::default());
    let mut rec = rescue_sim::viz::NoopRecorder;
    m.start(&mut rec);
    while m.tick(&mut rec).is_none() {}
    // The reachable free cells, by a breadth-first search of our own.
    let g = &scn.grid;
    let mut reach = vec![false; g.len()];
    let mut stack: Vec<usize> = scn
        .robots
        .iter()
        .map(|r| g.index(g.world_to_cell(r.start).unwrap()))
        .collect();
    for &i in &stack {
        reach[i] = true;
    }
    while let Some(i) = stack.pop() {
        for j in g.neighbors4(i) {
            if !reach[j] && g.cells()[j] == Cell::Free {
                reach[j] = true;
                stack.push(j);
            }
        }
    }
    let belief = m.belief().unwrap();
    let known = (0..g.len())
        .filter(|&i| reach[i] && belief.is_known(i))
        .count();
    let total = reach.iter().filter(|r| **r).count();
    let r = m.finish(&mut rec);
    let e = r.explored.as_ref().unwrap();
    assert_eq!(
        e.len(),
        r.sim_time_s.floor() as usize + 1,
        "{} s",
        r.sim_time_s
    );
    assert!(e.windows(2).all(|w| w[0] <= w[1]) && e.iter().all(|x| (0.0..=1.0).contains(x)));
    // The last sample is at the last whole second; the belief may know a little more by the end.
    let last = known as f64 / total as f64;
    assert!(
        *e.last().unwrap() <= last && last - e.last().unwrap() < 0.05,
        "{e:?} vs {last}"
    );
    let t50 = r.t50_s.unwrap();
    assert!(e[t50 as usize] >= 0.5 && (t50 == 0.0 || e[t50 as usize - 1] < 0.5));
    assert!(r
        .robots
        .iter()
        .all(|x| x.idle_scans.is_some_and(|i| (0.0..=1.0).contains(&i))));
    let plain = serde_json::to_string(&tapped_report(&scn, &plans)).unwrap();
    for key in ["explored", "t50_s", "t90_s", "t99_s", "idle_scans"] {
        assert!(!plain.contains(key), "{key} in a report without [sensing]");
    }
}

/// `sensing.logodds_*` reach the mission's belief: with a miss of -5 clamped at -1, every cell
/// a lidar crossed and never hit sits at exactly -1 after one scan (the default would give
/// -0.4, then -0.8, ...), and no cell leaves [min, max].
#[test]
fn the_missions_belief_uses_the_configured_log_odds() {
    let scn = Scenario::paper().unwrap();
    let plans = Plans::solve(&scn).unwrap();
    let mut with = scn.clone();
    let p = LogOdds {
        hit: 0.5,
        miss: -5.0,
        min: -1.0,
        max: 1.25,
    };
    with.sensing = Some(SensingConfig {
        logodds: p,
        ..SensingConfig::default()
    });
    with.sim.time_limit = 5.0;
    let mut m = Mission::new(&with, &plans, MissionOptions::default());
    let mut rec = rescue_sim::viz::NoopRecorder;
    m.start(&mut rec);
    while m.tick(&mut rec).is_none() {}
    let b = m.belief().unwrap();
    assert_eq!(b.params(), p);
    let (mut free, mut at_min) = (0, 0);
    for i in 0..scn.grid.len() {
        let l = b.logodds(i);
        assert!((p.min..=p.max).contains(&l), "cell {i}: {l}");
        if b.cell(i) == Cell::Free {
            free += 1;
            at_min += usize::from(l == p.min);
        }
    }
    // A free cell is hit only by a rare noisy return: nearly all sit at the clamp.
    assert!(free > 100 && at_min * 10 >= free * 9, "{at_min} of {free}");
}

fn tapped_report(scn: &Scenario, plans: &Plans) -> rescue_sim::sim::MissionReport {
    Mission::new(scn, plans, MissionOptions::default()).run(&mut rescue_sim::viz::NoopRecorder)
}

/// Regression (review of session 6): ranges are stored as f32, rounded down about half the
/// time; the belief stopped one cell short of the wall and never marked it, and on fine grids
/// marked the free cell before it. Without noise, on 0.1 m and 1 m cells and beams at every
/// angle, every wall a beam hits is marked occupied and no free cell is.
#[test]
fn without_noise_every_wall_hit_is_mapped_exactly_on_fine_grids() {
    for (res, room) in [(1.0, 7usize), (0.1, 40)] {
        let g = rooms_and_doors(120, 90, room, 6, res, 5);
        let truth = g.blocked_mask(false);
        let cfg = SensingConfig {
            range_sigma_m: 0.0,
            beams: 720,
            range_m: 60.0 * res,
            ..SensingConfig::default()
        };
        let mut lidar = Lidar::new(cfg);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut b = BeliefMap::unknown(&g, LogOdds::default());
        let free: Vec<usize> = (0..g.len()).filter(|&i| !truth[i]).collect();
        for k in 0..12 {
            let me = Disc {
                robot: 0,
                center: g.cell_center(g.cell_of(free[k * free.len() / 12])),
                radius: 0.8 * res,
            };
            let mut scan = Scan::default();
            lidar.scan_into(
                &g,
                false,
                &me,
                0.37 * k as f64,
                0.0,
                &[me],
                &mut rng,
                &mut scan,
            );
            b.integrate(&scan);
            for j in 0..scan.ranges.len() {
                if scan.returns[j] != Return::Wall {
                    continue;
                }
                let p = scan.endpoint(j);
                let a = scan.angles[j];
                // A wall cell at the measured end (the one just past it along the beam, or at
                // an exact corner the one beside it the traversal stepped into) is mapped.
                let near: Vec<usize> = [
                    [1e-4 * a.cos(), 1e-4 * a.sin()],
                    [1e-4 * a.cos().signum(), 0.0],
                    [0.0, 1e-4 * a.sin().signum()],
                ]
                .iter()
                .filter_map(|o| g.world_to_cell([p[0] + o[0] * res, p[1] + o[1] * res]).ok())
                .map(|c| g.index(c))
                .collect();
                if !near.is_empty() {
                    assert!(
                        near.iter().any(|&i| truth[i]),
                        "res {res}: beam {j} ends before a free cell"
                    );
                    assert!(
                        near.iter()
                            .any(|&i| truth[i] && b.cell(i) == Cell::Occupied),
                        "res {res}: the wall hit by beam {j} is not mapped"
                    );
                }
            }
        }
        for i in 0..g.len() {
            if b.cell(i) == Cell::Occupied {
                assert!(truth[i], "res {res}: free cell {i} mapped occupied");
            }
        }
    }
}

/// Regression: a noisy return from a wall on a cell boundary fell short of it half the time and
/// marked the free cell in front of the wall occupied, so the belief grew every wall by a cell
/// (an exit beside the map's edge became unusable once the team planned on its belief). After
/// many noisy scans the cells in front of a wall are believed free and the wall occupied.
#[test]
fn noisy_returns_do_not_thicken_walls_in_the_belief() {
    let (w, h) = (30, 21);
    let cells: Vec<Cell> = (0..w * h)
        .map(|i| {
            if i % w == 20 {
                Cell::Occupied
            } else {
                Cell::Free
            }
        })
        .collect();
    let g = OccupancyGrid::new(w, h, 1.0, [0.0, 0.0], cells).unwrap();
    let cfg = SensingConfig {
        range_sigma_m: 0.01,
        range_m: 15.0,
        ..SensingConfig::default()
    };
    let mut lidar = Lidar::new(cfg);
    let mut belief = BeliefMap::unknown(&g, LogOdds::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let disc = Disc {
        robot: 0,
        center: [10.3, 10.6],
        radius: 0.8,
    };
    let mut scan = Scan::default();
    for t in 0..50 {
        lidar.scan_into(&g, false, &disc, 0.0, t as f64, &[], &mut rng, &mut scan);
        belief.integrate(&scan);
    }
    for row in 4..17 {
        assert_eq!(
            belief.cell(row * w + 19),
            Cell::Free,
            "row {row}, in front of the wall"
        );
        assert_eq!(
            belief.cell(row * w + 20),
            Cell::Occupied,
            "row {row}, the wall"
        );
    }
}

/// Regression: a beam that only clipped a wall's corner (a chord shorter than the range noise,
/// or none at an exact corner) had its end looked up along the beam, in the free cell behind
/// the corner, which the belief then took for a wall: on a generated rooms floor explored by
/// one robot, the 3 m doors closed at their edges and the robot was cut off from every exit.
/// With noise, from many places on a rooms-and-doors floor, no free cell is believed occupied.
#[test]
fn beams_clipping_corners_do_not_close_doors() {
    let g = rooms_and_doors(80, 50, 7, 3, 1.0, 9);
    let truth = g.blocked_mask(false);
    let mut lidar = Lidar::new(SensingConfig::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut b = BeliefMap::unknown(&g, LogOdds::default());
    let free: Vec<usize> = (0..g.len()).filter(|&i| !truth[i]).collect();
    let mut scan = Scan::default();
    for k in 0..400 {
        let me = Disc {
            robot: 0,
            center: g.cell_center(g.cell_of(free[(k * 7919) % free.len()])),
            radius: 0.8,
        };
        lidar.scan_into(
            &g,
            false,
            &me,
            0.1 * k as f64,
            k as f64,
            &[],
            &mut rng,
            &mut scan,
        );
        b.integrate(&scan);
    }
    let wrong: Vec<usize> = (0..g.len())
        .filter(|&i| !truth[i] && b.cell(i) == Cell::Occupied)
        .collect();
    assert!(wrong.is_empty(), "free cells believed occupied: {wrong:?}");
}

/// A noisy scan from `me` at `time` on `g` (no other robot).
fn scan_at(g: &OccupancyGrid, me: [f64; 2], time: f64, seed: u64) -> Scan {
    let mut lidar = Lidar::new(SensingConfig {
        range_sigma_m: 0.05,
        ..SensingConfig::default()
    });
    let a = Disc {
        robot: 0,
        center: me,
        radius: 0.8,
    };
    let mut scan = Scan::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    lidar.scan_into(g, false, &a, 0.0, time, &[a], &mut rng, &mut scan);
    scan
}

fn cells_of(b: &BeliefMap, n: usize) -> Vec<(bool, f32)> {
    (0..n).map(|i| (b.is_known(i), b.logodds(i))).collect()
}

fn merged(a: &BeliefMap, b: &BeliefMap) -> BeliefMap {
    let mut m = a.clone();
    m.merge(b);
    m
}

/// `comm = "range"`'s map merge is a join: commutative, associative and idempotent (robots
/// that meet in any order, any number of times, end with one map), and of two observations of
/// a cell the newer wins.
#[test]
fn merging_maps_is_a_join_and_the_newer_observation_wins() {
    let g = rooms_and_doors(40, 30, 9, 2, 1.0, 7);
    let free: Vec<[f64; 2]> = (0..g.len())
        .filter(|&i| g.cells()[i] == Cell::Free)
        .map(|i| g.cell_center(g.cell_of(i)))
        .collect();
    let mut rng = XorShift::new(11);
    let n = g.len();
    for case in 0..20 {
        let mut maps: Vec<BeliefMap> = (0..3)
            .map(|_| BeliefMap::unknown(&g, LogOdds::default()))
            .collect();
        for (m, map) in maps.iter_mut().enumerate() {
            for s in 0..1 + rng.below(4) {
                let p = free[rng.below(free.len())];
                let t = (rng.below(50) as f64) * 0.1;
                map.integrate(&scan_at(&g, p, t, (case * 10 + m * 3 + s) as u64));
            }
        }
        let [a, b, c] = [&maps[0], &maps[1], &maps[2]];
        assert_eq!(
            cells_of(&merged(a, b), n),
            cells_of(&merged(b, a), n),
            "case {case}: commutative"
        );
        assert_eq!(
            cells_of(&merged(&merged(a, b), c), n),
            cells_of(&merged(a, &merged(b, c)), n),
            "case {case}: associative"
        );
        assert_eq!(
            cells_of(&merged(a, a), n),
            cells_of(a, n),
            "case {case}: idempotent"
        );
        let ab = merged(a, b);
        assert_eq!(
            cells_of(&merged(&ab, b), n),
            cells_of(&ab, n),
            "case {case}: again"
        );
        for i in 0..n {
            // A cell known to one map only is copied; the union of what both knew is known.
            assert_eq!(ab.is_known(i), a.is_known(i) || b.is_known(i));
            if a.is_known(i) && !b.is_known(i) {
                assert_eq!(ab.logodds(i), a.logodds(i));
            }
        }
    }
    // The newer wins: a cell seen free many times early, then seen once later by another map.
    let p = free[0];
    let mut old = BeliefMap::unknown(&g, LogOdds::default());
    for k in 0..5 {
        old.integrate(&scan_at(&g, p, 0.1 * k as f64, k));
    }
    let mut new = BeliefMap::unknown(&g, LogOdds::default());
    new.integrate(&scan_at(&g, p, 9.0, 99));
    let m = merged(&old, &new);
    let mut checked = 0;
    for i in 0..n {
        if old.is_known(i) && new.is_known(i) {
            assert_eq!(m.logodds(i), new.logodds(i), "cell {i}");
            checked += usize::from(old.logodds(i) != new.logodds(i));
        }
    }
    assert!(checked > 20, "{checked} cells told apart");
}
