//! The collision monitor: with it on (the default), actuation noise at the paper's slip figure
//! doubled and heading noise of 90 degrees touch no wall and no robot on the paper map.

mod common;

use rescue_sim::plans::Plans;
use rescue_sim::scenario::{NoiseConfig, Scenario};
use rescue_sim::sim::{run_seeds, Prepared};

fn contacts(noise: NoiseConfig, safety: bool, seeds: u64) -> (u32, u32, usize) {
    let mut scn = Scenario::paper().expect("paper");
    scn.sim.safety = safety;
    let plans = Plans::solve(&scn).expect("plans");
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    let reports = run_seeds(&scn, &plans, &prepared, 1..=seeds, Some(noise));
    let walls = reports
        .iter()
        .flat_map(|r| &r.robots)
        .map(|x| x.wall_contacts)
        .sum();
    let robots = reports.iter().map(|r| r.robot_contacts).sum();
    let ok = reports.iter().filter(|r| r.success).count();
    (walls, robots, ok)
}

#[test]
fn slip_noise_touches_nothing_with_the_monitor() {
    let (w, r, ok) = contacts(NoiseConfig::Slip { p: 0.2 }, true, 60);
    assert_eq!((w, r, ok), (0, 0, 60));
}

#[test]
fn heading_noise_of_90_degrees_touches_nothing_with_the_monitor() {
    let noise = NoiseConfig::Gaussian {
        speed_sigma: 0.1,
        heading_sigma_deg: 90.0,
    };
    let (w, r, ok) = contacts(noise, true, 40);
    assert_eq!((w, r, ok), (0, 0, 40));
}

#[test]
fn without_the_monitor_slip_noise_does_touch_walls() {
    // The edge of the guarantee: the same noise without the monitor is not safe, so the test
    // above measures the monitor and not an easy map.
    let (w, _, _) = contacts(NoiseConfig::Slip { p: 0.2 }, false, 30);
    assert!(w > 0);
}

fn rooms_with_heavy_noise(replan_deviation: f64) -> (Scenario, Plans) {
    let g =
        rescue_sim::generate::family::generate(rescue_sim::generate::family::Family::Rooms, 5, 8)
            .expect("layout");
    let mut scn = g.scenario().expect("scenario");
    scn.sim.noise = NoiseConfig::Gaussian {
        speed_sigma: 0.1,
        heading_sigma_deg: 90.0,
    };
    scn.sim.replan_deviation = replan_deviation;
    let plans = Plans::solve(&scn).expect("plans");
    (scn, plans)
}

/// Regression: the monitor let discs come within 0.02 m, where Rapier already reports a contact
/// (its prediction distance); eight robots under 90-degree heading noise touched in 9 of 10 runs.
#[test]
fn heading_noise_of_90_degrees_on_a_crowded_floor_touches_nothing() {
    let (scn, plans) = rooms_with_heavy_noise(1000.0);
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    for r in run_seeds(&scn, &plans, &prepared, 1..=6, None) {
        assert!(r.success, "seed {}: {:?}", r.seed, r.failure);
        assert_eq!(
            (r.robot_contacts, r.wall_contacts()),
            (0, 0),
            "seed {}",
            r.seed
        );
    }
}

/// Robots pushed off their routes make the coordinator plan them again from where they stand;
/// with a 5 cm tolerance that happens all the time, and the missions still end without contact.
#[test]
fn robots_off_their_routes_are_planned_again() {
    let (scn, plans) = rooms_with_heavy_noise(0.05);
    let mut rec = rescue_sim::viz::MemoryRecorder::default();
    let r = rescue_sim::sim::Mission::new(&scn, &plans, rescue_sim::sim::MissionOptions::default())
        .run(&mut rec);
    let replans = rec
        .events
        .iter()
        .filter(|e| matches!(e.kind, rescue_sim::sim::EventKind::Replanned { .. }))
        .count();
    assert!(replans > 10, "only {replans} replans");
    assert!(r.success, "{:?}", r.failure);
    assert_eq!((r.robot_contacts, r.wall_contacts()), (0, 0));
}

/// The wall queries the collision monitor reads see walls as soon as they exist: right after
/// the world is built and right after `set_walls` replaced them, before any physics step.
#[test]
fn wall_queries_see_rebuilt_walls_before_the_next_step() {
    use rescue_sim::sim::safety;
    use rescue_sim::sim::world::World;
    let border = vec![[0.0, 0.0, 30.0, 1.0], [0.0, 5.0, 30.0, 6.0]];
    let mut w = World::with_walls(border.clone(), 1.0 / 60.0);
    let p = [12.9, 3.0];
    // Before any step: the nearest wall is the border, 2 m below the centre.
    assert!(
        (w.wall_distance(p) - 2.0).abs() < 1e-5,
        "{}",
        w.wall_distance(p)
    );
    // Rubble 0.9 m to the left of the centre, i.e. 0.1 m from a 0.8 m disc.
    let mut walls = border.clone();
    walls.push([9.0, 1.0, 12.0, 5.0]);
    w.set_walls(walls);
    assert!(
        (w.wall_distance(p) - 0.9).abs() < 1e-5,
        "{}",
        w.wall_distance(p)
    );
    let v = safety::limit(&w, p, 0.8, [-1.2, 0.3], 0.1, &[]);
    assert!(
        v[0] > -0.3,
        "the monitor let the disc drive into the new wall: {v:?}"
    );
    // Another rebuild, elsewhere: the rubble beside the disc is still seen.
    let mut again = border;
    again.push([9.0, 1.0, 12.0, 5.0]);
    again.push([20.0, 3.0, 25.0, 4.0]);
    w.set_walls(again);
    assert!(
        (w.wall_distance(p) - 0.9).abs() < 1e-5,
        "{}",
        w.wall_distance(p)
    );
    let v = safety::limit(&w, p, 0.8, [-1.2, 0.3], 0.1, &[]);
    assert!(v[0] > -0.3, "after a second rebuild: {v:?}");
}

/// The mission that found it: a collapse rebuilt the walls while a robot stood 0.09 m from
/// rubble, and the robot touched it in the next tick (tests/data/regressions). Since the round
/// fallback (everyone out when a round's trips admit no joint plan) the mission runs another
/// way and succeeds; the test above pins the cause itself.
#[test]
fn walls_rebuilt_mid_mission_stay_untouched() {
    let r = regression("dead-end-403-events.toml");
    assert_eq!(r.wall_contacts(), 0, "{:?}", r.events);
    assert_eq!(r.robot_contacts, 0);
    assert!(!r.deadlock);
    assert!(r.success, "{:?} {:?}", r.failure, r.events);
}

/// A disc standing within rounding of the buffer from a wall, commanded into it (a slip's
/// turn), is held off it whatever the exact gap: parry's shape cast with a target distance
/// reports no hit at 0.07999 m against the 0.08 m buffer, so the monitor also asks a proximity
/// query (the cause of warehouse-1088-centres.toml below). The walls of that mission's floor,
/// its robot's position and command at 53.1 s, every gap in 0.0790..0.0810 m.
#[test]
fn a_disc_at_the_buffer_from_a_wall_is_held_off_it() {
    use rescue_sim::sim::safety::{self, BUFFER};
    use rescue_sim::sim::world::World;
    let scn = common::regression_scenario("warehouse-1088-centres.toml");
    let w = World::new(&scn.grid, &scn.grid.blocked_mask(false), 0.1);
    let tick = 0.1;
    let x = 47.965911865234375;
    let top = 37.0;
    let mut held = 0;
    for k in 0..=2000 {
        let gap = 0.079 + k as f64 * 1e-6;
        let p = [x, top - 0.8 - gap];
        let v = safety::limit(
            &w,
            p,
            0.8,
            [0.7436570723286109, 0.6685612603012826],
            tick,
            &[],
        );
        // Closer than half the buffer never; within the buffer, nothing into the wall.
        let after = gap - v[1] * tick;
        assert!(
            after >= BUFFER / 2.0 - 1e-6,
            "gap {gap}: {v:?} leaves {after}"
        );
        if gap <= BUFFER - 1e-6 {
            assert!(v[1] <= 1e-3, "gap {gap}: {v:?} drives into the wall");
            held += 1;
        }
        // Along the wall it still drives.
        assert!(v[0] > 0.7, "gap {gap}: {v:?}");
    }
    assert!(held > 900);
    // The mission's own position: the disc's top 0.07999 m below the wall.
    let v = safety::limit(
        &w,
        [x, 36.12001037597656],
        0.8,
        [0.7436570723286109, 0.6685612603012826],
        tick,
        &[],
    );
    assert!(v[1] <= 1e-3, "{v:?}");
}

/// A disc within the buffer of another disc, commanded slightly toward it, slides along it
/// (the gap never shrinks) instead of freezing; straight at it, it stops. Frozen, two robots
/// that each steered back to their own routes slightly toward the other stood face to face
/// until the watchdog ended the mission (the three lanes missions below).
#[test]
fn a_disc_within_the_buffer_of_another_slides_along_it() {
    use rescue_sim::sim::safety::{self, Obstacle};
    use rescue_sim::sim::world::World;
    let w = World::with_walls(vec![[0.0, 0.0, 30.0, 1.0], [0.0, 29.0, 30.0, 30.0]], 0.1);
    let tick = 0.1;
    let p = [10.0, 10.0];
    // The other disc up and to the right, 0.03 m away (its radius grown by nothing: it stands).
    let d = 1.6 + 0.03;
    let (ux, uy) = (0.7f64, 0.71f64);
    let n = ux.hypot(uy);
    let other = Obstacle {
        centre: [p[0] + d * ux / n, p[1] + d * uy / n],
        radius: 0.8,
    };
    // Toward its own route, down and to the right, with a small component toward the other.
    let v = safety::limit(&w, p, 0.8, [0.76, -0.65], tick, &[other]);
    assert!(v[0].hypot(v[1]) > 0.5, "frozen: {v:?}");
    let q = [p[0] + v[0] * tick, p[1] + v[1] * tick];
    let gap = |a: [f64; 2]| (a[0] - other.centre[0]).hypot(a[1] - other.centre[1]) - 1.6;
    assert!(gap(q) >= gap(p) - 1e-9, "{} -> {}", gap(p), gap(q));
    // Straight at it: nothing is left of the command.
    let v = safety::limit(&w, p, 0.8, [0.7, 0.71], tick, &[other]);
    assert!(v[0].hypot(v[1]) < 1e-6, "{v:?}");
}

/// Within the buffer of a wall and of another disc at once (a corner the two make), the
/// command moves into neither: the one allowed nearest it, zero when it points out of the
/// wedge they leave, a slide along the wall when it points into the wall only. Dropping the
/// components one after the other (wall, then disc: session 19) put a component back into the
/// wall, held then only by a cast that misses at the buffer's exact distance. The walls and
/// command of `a_disc_at_the_buffer_from_a_wall_is_held_off_it`, another disc below and to the
/// right, 0.03 m off; every wall gap within the buffer from 0.079 m, in 1e-6 m steps.
#[test]
fn a_disc_in_the_buffer_of_a_wall_and_a_disc_moves_into_neither() {
    use rescue_sim::sim::safety::{self, Obstacle};
    use rescue_sim::sim::world::World;
    let scn = common::regression_scenario("warehouse-1088-centres.toml");
    let w = World::new(&scn.grid, &scn.grid.blocked_mask(false), 0.1);
    let tick = 0.1;
    let (x, top) = (47.965911865234375, 37.0);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    for k in 0..1000 {
        let gap = 0.079 + k as f64 * 1e-6;
        let p = [x, top - 0.8 - gap];
        let d = 1.6 + 0.03;
        let other = Obstacle {
            centre: [p[0] + d * s, p[1] - d * s],
            radius: 0.8,
        };
        let toward_other = |v: [f64; 2]| (v[0] - v[1]) * s;
        // Up and to the right: the wall takes the up, the disc the right; nothing is left.
        let v = safety::limit(
            &w,
            p,
            0.8,
            [0.7436570723286109, 0.6685612603012826],
            tick,
            &[other],
        );
        assert!(v[1] <= 1e-9, "gap {gap}: {v:?} drives into the wall");
        assert!(
            toward_other(v) <= 1e-9,
            "gap {gap}: {v:?} drives into the disc"
        );
        assert!(v[0].hypot(v[1]) < 1e-9, "gap {gap}: {v:?}");
        // Up and to the left: it slides left along the wall, away from the disc.
        let v = safety::limit(
            &w,
            p,
            0.8,
            [-0.7436570723286109, 0.6685612603012826],
            tick,
            &[other],
        );
        // (Off the wall by parry's f32 normals' rounding at most.)
        assert!(v[1] <= 1e-9 && v[1] > -1e-4, "gap {gap}: {v:?}");
        assert!(toward_other(v) <= 0.0, "gap {gap}: {v:?}");
        assert!(v[0] < -0.7, "gap {gap}: {v:?}");
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
    /// `safety::project_onto_cone` against brute force: of every vector on a fine grid over the
    /// square around the command that moves into no half-plane (the origin included), none is
    /// nearer the command than the projection, which itself moves into none.
    #[test]
    fn the_command_kept_off_near_obstacles_is_the_nearest_allowed(
        vx in -1.0f64..1.0,
        vy in -1.0f64..1.0,
        angles in proptest::collection::vec(0.0f64..std::f64::consts::TAU, 1..5),
    ) {
        let v = [vx, vy];
        let normals: Vec<[f64; 2]> = angles.iter().map(|a| [a.cos(), a.sin()]).collect();
        let p = rescue_sim::sim::safety::project_onto_cone(v, &normals);
        let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
        let speed = vx.hypot(vy);
        for n in &normals {
            proptest::prop_assert!(dot(p, *n) <= 1e-9 * speed.max(1e-300), "{p:?} into {n:?}");
        }
        let dist = (p[0] - vx).hypot(p[1] - vy);
        let steps = 400;
        let h = 2.0 * speed / steps as f64;
        let mut best = speed; // the origin
        for i in 0..=steps {
            for j in 0..=steps {
                let w = [vx - speed + i as f64 * h, vy - speed + j as f64 * h];
                if normals.iter().all(|n| dot(w, *n) <= 0.0) {
                    best = best.min((w[0] - vx).hypot(w[1] - vy));
                }
            }
        }
        proptest::prop_assert!(dist <= best + 1e-12, "{p:?} at {dist}, a grid point at {best}");
    }
}

/// Runs a regression mission of `tests/data/regressions`.
fn regression(name: &str) -> rescue_sim::sim::MissionReport {
    use rescue_sim::sim::{Mission, MissionOptions, NoopRecorder};
    let scn = common::regression_scenario(name);
    let plans = Plans::solve(&scn).expect("plans");
    Mission::new(&scn, &plans, MissionOptions::default()).run(&mut NoopRecorder)
}

/// The mission that found the wall case above: r3 touched the top wall of a warehouse floor
/// at 53.22 s (tests/data/regressions/warehouse-1088-centres.toml).
#[test]
fn a_slip_at_the_buffer_from_a_wall_touches_nothing() {
    let r = regression("warehouse-1088-centres.toml");
    assert_eq!(
        (r.wall_contacts(), r.robot_contacts),
        (0, 0),
        "{:?}",
        r.events
    );
    assert!(r.success, "{:?} {:?}", r.failure, r.events);
}

/// A slip pushed a robot 0.9 m off its straight drive beside a robot standing at its stop;
/// both were frozen by the monitor and the mission ended in a deadlock at 86.8 s
/// (tests/data/regressions/rooms-1001-lanes.toml).
#[test]
fn slip_off_a_straight_drive_steers_back_without_a_deadlock() {
    let r = regression("rooms-1001-lanes.toml");
    assert!(!r.deadlock, "{:?}", r.failure);
    assert_eq!((r.wall_contacts(), r.robot_contacts), (0, 0));
    assert!(r.success, "{:?}", r.failure);
}

/// Two robots passing on rows 2 m apart, one slipped toward the other's row: frozen face to
/// face before the monitor slid discs along each other (crowd-1006-lanes.toml,
/// corridor-1052-lanes.toml).
#[test]
fn slip_into_a_passing_lane_slides_along_the_other_disc() {
    for name in ["crowd-1006-lanes.toml", "corridor-1052-lanes.toml"] {
        let r = regression(name);
        assert!(!r.deadlock, "{name}: {:?}", r.failure);
        assert_eq!((r.wall_contacts(), r.robot_contacts), (0, 0), "{name}");
        // crowd-1006's v15 lies where a collapse cut it off (as on the cell centres).
        let ok = r.success
            || r.failure
                .as_deref()
                .is_some_and(|f| f.starts_with("unreachable: v15 ("));
        assert!(ok, "{name}: {:?}", r.failure);
    }
}

/// A robot trapped 0.03 m off its stop, its centre in the inflated zone, is freed by the clear
/// that opens its way out (judged from its stop), so the others' plans never drive into its
/// disc (tests/data/regressions/rooms-1082-lanes.toml).
#[test]
fn a_trapped_robot_off_its_stop_is_freed_when_a_clear_opens_its_way() {
    let r = regression("rooms-1082-lanes.toml");
    assert_eq!(
        (r.wall_contacts(), r.robot_contacts),
        (0, 0),
        "{:?}",
        r.events
    );
    assert!(
        r.events
            .iter()
            .any(|e| e.contains("r4 can reach an exit again")),
        "{:?}",
        r.events
    );
    assert!(r.success, "{:?}", r.failure);
}
