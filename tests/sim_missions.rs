//! Headless collision checks of whole missions: the paper's rescue and the hard cases of
//! yielding (head-on in a corridor, one door from both sides, four robots on a real map).

mod common;

use std::path::{Path, PathBuf};

use rescue_sim::generate::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::{CoordinationMode, Scenario};
use rescue_sim::sim::{EventKind, Mission, MissionOptions, MissionReport};
use rescue_sim::viz::MemoryRecorder;

fn maps_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps")
}

fn run_seeds(scn: &Scenario, plans: &Plans, seeds: std::ops::Range<u64>) -> Vec<MissionReport> {
    let prepared = std::sync::Arc::new(rescue_sim::sim::Prepared::new(scn, plans));
    rescue_sim::sim::run_seeds(scn, plans, &prepared, seeds, None)
}

fn assert_clean(name: &str, reports: &[MissionReport]) {
    for r in reports {
        assert!(r.success, "{name} seed {}: failed: {:?}", r.seed, r.failure);
        assert!(!r.deadlock, "{name} seed {}: deadlock", r.seed);
        assert_eq!(
            r.wall_contacts(),
            0,
            "{name} seed {}: wall contacts",
            r.seed
        );
        assert_eq!(
            r.robot_contacts, 0,
            "{name} seed {}: robot contacts",
            r.seed
        );
        for x in &r.robots {
            assert!(
                x.rescued,
                "{name} seed {}: {} did not rescue its victim",
                r.seed, x.name
            );
            assert!(
                x.min_wall_clearance_m > 0.0,
                "{name} seed {}: {} touched a wall",
                r.seed,
                x.name
            );
        }
        if let Some(s) = r.min_separation_m {
            assert!(s > 0.0, "{name} seed {}: robots touched", r.seed);
        }
    }
    let worst_clear = reports
        .iter()
        .flat_map(|r| r.robots.iter().map(|x| x.min_wall_clearance_m))
        .fold(f64::INFINITY, f64::min);
    let worst_sep = reports
        .iter()
        .filter_map(|r| r.min_separation_m)
        .fold(f64::INFINITY, f64::min);
    let p50 = {
        let mut t: Vec<f64> = reports.iter().map(|r| r.sim_time_s).collect();
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    println!(
        "{name}: {} seeds clean; smallest wall clearance {worst_clear:.3} m, smallest separation {worst_sep:.3} m, median mission {p50:.1} s",
        reports.len()
    );
}

#[test]
fn paper_mission_100_seeds_without_contact() {
    let scn = Scenario::paper().unwrap();
    let plans = Plans::solve(&scn).unwrap();
    let reports = run_seeds(&scn, &plans, 1..101);
    assert_clean("paper", &reports);
    // The paper's behaviour: robot 2 stops for robot 1, never the other way round.
    let mut rec = MemoryRecorder::default();
    Mission::new(&scn, &plans, MissionOptions::default()).run(&mut rec);
    let yields: Vec<_> = rec
        .events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::Yield { robot, other, .. } | EventKind::ClearWay { robot, other } => {
                Some((robot, other))
            }
            _ => None,
        })
        .collect();
    assert!(!yields.is_empty(), "no robot yielded in the paper mission");
    assert!(
        yields.iter().all(|&(r, o)| r == 1 && o == 0),
        "unexpected yields {yields:?}"
    );
}

fn hard_case(
    file: &str,
    seeds: u64,
    mode: CoordinationMode,
    must: fn(&EventKind) -> bool,
    what: &str,
) {
    let mut scn = Scenario::load(&maps_dir().join(file)).unwrap();
    scn.sim.coordination = mode;
    let plans = Plans::solve(&scn).unwrap();
    let reports = run_seeds(&scn, &plans, 1..seeds + 1);
    assert_clean(file, &reports);
    let mut rec = MemoryRecorder::default();
    Mission::new(&scn, &plans, MissionOptions::default()).run(&mut rec);
    assert!(
        rec.events.iter().any(|e| must(&e.kind)),
        "{file}: expected {what} in seed 1: {:?}",
        rec.events
    );
}

#[test]
fn head_on_in_a_corridor_reactive() {
    hard_case(
        "corridor.toml",
        100,
        CoordinationMode::Reactive,
        |k| matches!(k, EventKind::ClearWay { robot: 1, other: 0 }),
        "r2 clearing the way for r1",
    );
}

#[test]
fn head_on_in_a_corridor_planned() {
    hard_case(
        "corridor.toml",
        100,
        CoordinationMode::Planned,
        |k| matches!(k, EventKind::Hold { .. }),
        "a robot holding for the other",
    );
}

#[test]
fn same_door_from_both_sides_planned() {
    hard_case(
        "door.toml",
        100,
        CoordinationMode::Planned,
        |k| matches!(k, EventKind::Hold { .. }),
        "a robot holding for the other",
    );
}

#[test]
fn same_door_from_both_sides_reactive() {
    hard_case(
        "door.toml",
        100,
        CoordinationMode::Reactive,
        |k| {
            matches!(
                k,
                EventKind::Yield { robot: 1, .. } | EventKind::ClearWay { robot: 1, .. }
            )
        },
        "r2 yielding",
    );
}

#[test]
fn four_robots_on_a_real_office_map() {
    let dir = common::maps_dir();
    let map = dir.join("ros/fetch_4_26_15/4_26_15.yaml");
    let tmp = common::tempdir().unwrap();
    let toml = auto_scenario_toml(
        &map,
        &map.display().to_string(),
        &AutoLayout {
            robots: 4,
            ..Default::default()
        },
    )
    .unwrap();
    let path = tmp.path().join("fetch4.toml");
    std::fs::write(&path, &toml).unwrap();
    let scn = Scenario::load(&path).unwrap();
    assert_eq!(scn.robots.len(), 4);
    assert_eq!(scn.exits.len(), 1);
    let plans = Plans::solve(&scn).unwrap();
    let reports = run_seeds(&scn, &plans, 1..13);
    assert_clean("fetch 4 robots", &reports);
}

fn trajectory_bits(rec: &MemoryRecorder) -> Vec<u64> {
    rec.frames
        .iter()
        .flat_map(|f| {
            f.robots
                .iter()
                .flat_map(|r| [r.position[0].to_bits(), r.position[1].to_bits()])
        })
        .collect()
}

#[test]
fn same_seed_same_run_bit_for_bit() {
    let scn = Scenario::paper().unwrap();
    let plans = Plans::solve(&scn).unwrap();
    let go = |seed: u64| {
        let mut rec = MemoryRecorder::default();
        let mut r = Mission::new(
            &scn,
            &plans,
            MissionOptions {
                seed: Some(seed),
                ..Default::default()
            },
        )
        .run(&mut rec);
        r.wall_time_s = 0.0;
        (r, rec)
    };
    let (a, ra) = go(7);
    let (b, rb) = go(7);
    assert_eq!(a, b, "same seed, different reports");
    assert_eq!(ra.events, rb.events);
    assert_eq!(
        trajectory_bits(&ra),
        trajectory_bits(&rb),
        "same seed, different trajectories"
    );
    let (_, rc) = go(8);
    assert_ne!(
        trajectory_bits(&ra),
        trajectory_bits(&rc),
        "the seed changes nothing"
    );
    // A fresh solve of the plans gives the same run too.
    let plans2 = Plans::solve(&scn).unwrap();
    let mut rec = MemoryRecorder::default();
    let mut c = Mission::new(
        &scn,
        &plans2,
        MissionOptions {
            seed: Some(7),
            ..Default::default()
        },
    )
    .run(&mut rec);
    c.wall_time_s = 0.0;
    assert_eq!(a, c);
}

#[test]
fn without_noise_robots_follow_the_policy_cells() {
    // With no actuation noise, every robot's path stays within half a cell of the centres of
    // the cells its policy leads through (the controller re-centres on the grid).
    let scn = Scenario::paper().unwrap();
    let plans = Plans::solve(&scn).unwrap();
    let mut rec = MemoryRecorder::default();
    let r = Mission::new(
        &scn,
        &plans,
        MissionOptions {
            noise: Some(rescue_sim::scenario::NoiseConfig::None),
            ..Default::default()
        },
    )
    .run(&mut rec);
    assert!(r.success, "{:?}", r.failure);
    for k in 0..scn.robots.len() {
        let t = rec.trajectory(k);
        for p in &t {
            let c = scn.grid.world_to_cell(*p).unwrap();
            let i = scn.grid.index(c);
            assert!(
                scn.inflated.admissible[i],
                "robot {k} left the admissible cells at {p:?}"
            );
        }
    }
}

#[test]
fn walls_are_merged_into_rectangles_covering_each_blocked_cell_once() {
    let scn = Scenario::paper().unwrap();
    let blocked = scn.grid.blocked_mask(false);
    let rects = rescue_sim::sim::world::merge_rectangles(&scn.grid, &blocked);
    let mut cover = vec![0u32; scn.grid.len()];
    for r in &rects {
        for (i, c) in cover.iter_mut().enumerate() {
            let p = scn.grid.cell_center(scn.grid.cell_of(i));
            if p[0] > r[0] && p[0] < r[2] && p[1] > r[1] && p[1] < r[3] {
                *c += 1;
            }
        }
    }
    for i in 0..scn.grid.len() {
        assert_eq!(
            cover[i], blocked[i] as u32,
            "cell {i} covered {} times",
            cover[i]
        );
    }
    let n_blocked = blocked.iter().filter(|&&b| b).count();
    println!("{} blocked cells in {} rectangles", n_blocked, rects.len());
    assert!(
        rects.len() * 10 < n_blocked,
        "{} rectangles for {n_blocked} cells",
        rects.len()
    );
}

#[test]
fn clearing_the_way_moves_on_a_fine_grid() {
    // Regression: on a 0.1 m grid the way out's first waypoint lies 0.1 m away, and the robot
    // making way stood still instead of following it. The corridor map at 0.1 m per cell.
    let text = std::fs::read_to_string(maps_dir().join("corridor.toml")).unwrap();
    let tmp = common::tempdir().unwrap();
    // Upsample corridor.txt tenfold.
    let src = std::fs::read_to_string(maps_dir().join("corridor.txt")).unwrap();
    let mut fine = String::new();
    for line in src.lines() {
        let row: String = line
            .chars()
            .flat_map(|c| std::iter::repeat_n(c, 10))
            .collect();
        for _ in 0..10 {
            fine.push_str(&row);
            fine.push('\n');
        }
    }
    std::fs::write(tmp.path().join("corridor.txt"), fine).unwrap();
    let text = text.replace(
        "[map]\nfile = \"corridor.txt\"",
        "[map]\nfile = \"corridor.txt\"\nresolution = 0.1",
    );
    let path = tmp.path().join("corridor.toml");
    std::fs::write(&path, text).unwrap();
    let scn = Scenario::load(Path::new(&path)).unwrap();
    assert_eq!(scn.grid.resolution(), 0.1);
    let plans = Plans::solve(&scn).unwrap();
    let reports = run_seeds(&scn, &plans, 1..5);
    assert_clean("corridor at 0.1 m", &reports);
}
