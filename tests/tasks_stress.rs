//! Randomised missions on generated floors: every family, 2 to 12 robots (16 in wider runs) of
//! capacity 1 to 3, more victims than robots, optimal or greedy rounds, either objective, the
//! shortest or the paper model, each noise model, and random events (collapses, their clears,
//! victims found late, a robot failure). Every mission must end without a contact or a
//! deadlock, within its time limit, and either succeed or name victims that are truly cut off:
//! breadth-first search on the final map from the victim to the exits (an independent check),
//! or no working robot left.
//!
//! CI runs 12 seeds; `RESCUE_SIM_STRESS_SEEDS=440..700` (and `RESCUE_SIM_STRESS_ROBOTS=16`)
//! runs a wider study. Seven bugs were found this way, each with its mission in
//! `tests/data/regressions` (the first-trips fallback: the test at the end of this file), and
//! four more in session 19 on the lanes graph (`RESCUE_SIM_STRESS_SIM='coord_graph = "lanes"'`
//! puts extra `[sim]` lines into every case): their tests are in `tests/sim_safety.rs`.

mod common;

use rand::{RngExt, SeedableRng};
use rescue_sim::generate::family::{generate, Family};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{MemoryRecorder, Mission, MissionOptions, MissionReport};

/// Random events for `base`: up to three collapses, some cleared later, up to two victims found
/// late, maybe a robot failure.
fn events(base: &Scenario, rng: &mut rand_chacha::ChaCha8Rng, robots: usize) -> String {
    let admissible = base.admissible_mask();
    let free: Vec<usize> = (0..admissible.len()).filter(|&i| admissible[i]).collect();
    let at = |i: usize| base.grid.cell_center(base.grid.cell_of(i));
    let ext = base.grid.extent();
    let mut out = String::new();
    let mut rects = Vec::new();
    for _ in 0..rng.random_range(0..=3) {
        let c = at(free[rng.random_range(0..free.len())]);
        let (w, h) = (rng.random_range(1..6) as f64, rng.random_range(1..6) as f64);
        let r = [
            (c[0] - w / 2.0).max(ext[0]),
            (c[1] - h / 2.0).max(ext[1]),
            (c[0] + w / 2.0).min(ext[2]),
            (c[1] + h / 2.0).min(ext[3]),
        ];
        let t = rng.random_range(0.5..120.0);
        out += &format!(
            "\n[[events]]\ntime = {t:.1}\nkind = \"collapse\"\nrect = [{:.2}, {:.2}, {:.2}, {:.2}]\n",
            r[0], r[1], r[2], r[3]
        );
        rects.push((t, r));
    }
    for (t, r) in &rects {
        if rng.random_bool(0.4) {
            out += &format!(
                "\n[[events]]\ntime = {:.1}\nkind = \"clear\"\nrect = [{:.2}, {:.2}, {:.2}, {:.2}]\n",
                t + rng.random_range(1.0..100.0),
                r[0],
                r[1],
                r[2],
                r[3]
            );
        }
    }
    for j in 0..rng.random_range(0..=2) {
        let v = at(free[rng.random_range(0..free.len())]);
        out += &format!(
            "\n[[events]]\ntime = {:.1}\nkind = \"victim\"\nname = \"late{j}\"\nposition = [{:.2}, {:.2}]\npriority = {}\n",
            rng.random_range(1.0..150.0),
            v[0],
            v[1],
            rng.random_range(0..3)
        );
    }
    if rng.random_bool(0.5) {
        out += &format!(
            "\n[[events]]\ntime = {:.1}\nkind = \"robot_failure\"\nrobot = \"r{}\"\n",
            rng.random_range(1.0..150.0),
            rng.random_range(1..=robots)
        );
    }
    out
}

fn env_range(key: &str, default: std::ops::Range<u64>) -> std::ops::Range<u64> {
    std::env::var(key)
        .ok()
        .and_then(|s| {
            let (a, b) = s.split_once("..")?;
            Some(a.parse().ok()?..b.parse().ok()?)
        })
        .unwrap_or(default)
}

/// One random case: family number `k` of [`Family::ALL`] with seed `seed` and at most `most`
/// robots. `None` when the floor takes no layout; else the report and, when the mission broke a
/// rule, what it broke.
fn run_case(seed: u64, k: usize, most: usize) -> Option<(MissionReport, Option<String>)> {
    let family = Family::ALL[k];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed * 31 + k as u64);
    let robots = rng.random_range(2..=most);
    // The dead-end family is laid out for two robots; the auto layout puts more on it.
    let floor_robots = if family == Family::DeadEnd {
        2
    } else {
        robots.max(4)
    };
    let g = generate(family, seed, floor_robots).ok()?;
    // Extra `[sim]` lines (e.g. `coord_graph = "centres"`) to run the cases another way.
    let sim_keys = std::env::var("RESCUE_SIM_STRESS_SIM").unwrap_or_default();
    let sim_keys = sim_keys.replace("\\n", "\n");
    run_case_on(
        seed,
        k,
        most,
        &g.map_file,
        &g.map_text,
        &format!("{sim_keys}\n"),
    )
}

/// [`run_case`] on the floor `map_text` (its file name `map_file`) instead of the family's.
fn run_case_on(
    seed: u64,
    k: usize,
    most: usize,
    map_file: &str,
    map_text: &str,
    sim_keys: &str,
) -> Option<(MissionReport, Option<String>)> {
    let family = Family::ALL[k];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed * 31 + k as u64);
    let robots = rng.random_range(2..=most);
    let dir = common::tempdir().unwrap();
    let map = dir.path().join(map_file);
    std::fs::write(&map, map_text).unwrap();
    let toml = common::stress_case_toml(&map, &mut rng, robots, seed)?.replacen(
        "[sim]\n",
        &format!("[sim]\n{sim_keys}"),
        1,
    );
    let base_path = dir.path().join("base.toml");
    std::fs::write(&base_path, &toml).unwrap();
    let base = Scenario::load(&base_path).unwrap_or_else(|e| panic!("{e}"));
    let path = dir.path().join("events.toml");
    std::fs::write(&path, format!("{toml}{}", events(&base, &mut rng, robots))).unwrap();
    let scn = Scenario::load(&path).unwrap_or_else(|e| panic!("{family:?} {seed}: {e}"));
    let plans = Plans::solve(&scn).unwrap();
    let mut rec = MemoryRecorder::default();
    let r = Mission::new(&scn, &plans, MissionOptions::default()).run(&mut rec);
    let ended_well = r.success
        || r.failure.as_deref().is_some_and(|f| {
            f.starts_with("unreachable: ") || f.starts_with("no working robot left")
        });
    let wrong = common::falsely_unreachable(&scn, &r, &rec);
    let broke = (r.deadlock
        || r.robot_contacts + r.wall_contacts() > 0
        || !ended_well
        || !wrong.is_empty())
    .then(|| {
        format!(
            "{family:?} seed {seed}, {robots} robots: {:?} {:?} (reachable: {wrong:?})",
            r.failure, r.events
        )
    });
    Some((r, broke))
}

#[test]
fn random_tasks_and_events_on_generated_floors_end_cleanly() {
    let seeds = env_range("RESCUE_SIM_STRESS_SEEDS", 1000..1012);
    let most: usize = std::env::var("RESCUE_SIM_STRESS_ROBOTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(12);
    let (mut missions, mut bad) = (0, Vec::new());
    let floors = 5 * (seeds.end - seeds.start) as usize;
    for seed in seeds {
        for k in 0..Family::ALL.len() {
            let Some((_, broke)) = run_case(seed, k, most) else {
                continue;
            };
            missions += 1;
            bad.extend(broke);
        }
    }
    eprintln!("{missions} missions, {} bad", bad.len());
    // A floor is skipped only when it takes no layout (about one in seven).
    assert!(
        missions * 3 >= floors * 2,
        "only {missions} missions of {floors} floors"
    );
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The case that found the first-trips fallback: on the dead-end floor of seed 1012 (at most 16
/// robots) the first trips of the three robots admit no joint plan, and the mission ended at
/// time 0 with `infeasible`. Now every robot goes out first and the rounds send them back in.
/// The floor is the family's until session 10 (a 4 m corridor, `tests/data/floors`), on the
/// cell centres (pinned, in case the default changes), where that corridor is one lane (two
/// with lanes, and then the first trips have a plan).
#[test]
fn first_trips_without_a_joint_plan_send_everyone_out_first() {
    let dead_end = Family::ALL
        .iter()
        .position(|&f| f == Family::DeadEnd)
        .unwrap();
    let floor = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/floors/dead-end-s1012-4m.txt");
    let text =
        std::fs::read_to_string(&floor).unwrap_or_else(|e| panic!("{}: {e}", floor.display()));
    let centres = "coord_graph = \"centres\"\n";
    let (r, broke) = run_case_on(1012, dead_end, 16, "dead-end-s1012-n2.txt", &text, centres)
        .expect("the floor takes a layout");
    assert_eq!(broke, None);
    assert!(
        r.events
            .iter()
            .any(|e| e.contains("the first trips admit no joint plan")),
        "{:?}",
        r.events
    );
    assert!(r.sim_time_s > 1.0, "{:?}", r.failure);
}
