//! `check` agrees with `run` at time 0 (issue 18): on generated floors of every family, with
//! manual and optimal assignment, automatic layouts and a floor whose first trips admit no joint
//! plan, what [`Prepared::start`] says (the answer `check` prints) is how the mission ends at
//! time 0 (an `infeasible:` failure or none); the binary's exit codes follow it.

mod common;

use std::process::Command;
use std::sync::Arc;

use rescue_sim::generate::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::generate::family::{generate, Family};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{End, Mission, MissionOptions, NoopRecorder, Prepared, Start};

/// A generated floor, with the optimal assignment instead of the family's manual one when
/// `optimal` (the robots' `victim =` lines dropped).
fn floor(family: Family, seed: u64, robots: usize, optimal: bool) -> Option<Scenario> {
    let mut g = generate(family, seed, robots).ok()?;
    if optimal {
        g.toml = to_optimal(&g.toml);
    }
    Some(
        g.scenario()
            .unwrap_or_else(|e| panic!("{family:?} {seed}: {e}")),
    )
}

/// A generated scenario's TOML with the optimal assignment: no `victim =` lines.
fn to_optimal(toml: &str) -> String {
    toml.replace("assignment = \"manual\"", "assignment = \"optimal\"")
        .lines()
        .filter(|l| !l.starts_with("victim = ") && !l.starts_with("exit = "))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `check`'s verdict: the failure a mission meets at time 0, if any, and whether everyone goes
/// out first.
fn verdict(prep: &Prepared) -> (Option<String>, bool) {
    match prep.start() {
        Start::Fails(why) => (Some(why.to_string()), false),
        Start::Reactive => (None, false),
        Start::Planned {
            everyone_out_first, ..
        } => (None, everyone_out_first),
    }
}

/// How a mission from `prep` (what `run` builds) ends at time 0: its first tick, if it gets
/// there.
fn failure_at_time_zero(scn: &Scenario, plans: &Plans, prep: Arc<Prepared>) -> Option<String> {
    let opts = MissionOptions {
        prepared: Some(prep),
        ..Default::default()
    };
    let mut m = Mission::new(scn, plans, opts);
    let mut rec = NoopRecorder;
    m.start(&mut rec);
    if m.end().is_none() {
        m.tick(&mut rec);
    }
    match m.end() {
        Some(End::Failure { reason, .. }) if m.time() == 0.0 => Some(reason.clone()),
        _ => None,
    }
}

/// Scenarios of `robots` robots and more victims laid out on the floor of `family` by
/// [`auto_scenario_toml`] (optimal assignment), one per victim count.
fn auto_layouts(dir: &std::path::Path, family: Family, seed: u64, robots: usize) -> Vec<Scenario> {
    let Ok(g) = generate(family, seed, if family == Family::DeadEnd { 2 } else { 4 }) else {
        return Vec::new();
    };
    let map = dir.join(&g.map_file);
    std::fs::write(&map, &g.map_text).unwrap();
    let shapes = (robots..robots + 3).flat_map(|v| [(v, 1), (v, 2)]);
    shapes
        .flat_map(|s| (1..=3).map(move |cap| (s.0, s.1, cap)))
        .filter_map(|(victims, exits, cap)| {
            let layout = AutoLayout {
                robots,
                victims: Some(victims),
                exits,
                ..Default::default()
            };
            let toml = auto_scenario_toml(&map, &map.display().to_string(), &layout)
                .ok()?
                .replace("[[robots]]\n", &format!("[[robots]]\ncapacity = {cap}\n"));
            let name = format!("{}-auto-{robots}-{victims}-{exits}-{cap}.toml", g.name);
            let path = dir.join(name);
            std::fs::write(&path, toml).unwrap();
            Some(Scenario::load(&path).unwrap_or_else(|e| panic!("{e}")))
        })
        .collect()
}

/// The dead-end floor of `tasks_stress`'s case of seed 1012 (its events left out: they come
/// later), whose first trips admit no joint plan: everyone goes out first. The floor is the
/// family's as it was until session 10, with a 4 m corridor (`tests/data/floors`), since the
/// family's 3 m corridor gives this layout no such trips; on the cell centres (pinned), where
/// that corridor is one lane (two with lanes).
fn stress_dead_ends(dir: &std::path::Path) -> Vec<(String, Scenario)> {
    use rand::{RngExt, SeedableRng};
    let k = Family::ALL
        .iter()
        .position(|&f| f == Family::DeadEnd)
        .unwrap();
    [1012u64]
        .into_iter()
        .filter_map(|seed| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed * 31 + k as u64);
            let robots = rng.random_range(2..=16usize);
            let floor = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(format!("tests/data/floors/dead-end-s{seed}-4m.txt"));
            let map = dir.join(format!("dead-end-s{seed}-n2.txt"));
            std::fs::copy(&floor, &map).unwrap_or_else(|e| panic!("{}: {e}", floor.display()));
            let toml = common::stress_case_toml(&map, &mut rng, robots, seed)?;
            let path = dir.join(format!("stress-{seed}.toml"));
            std::fs::write(&path, toml).unwrap();
            let mut scn = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            scn.sim.coord_graph = rescue_sim::scenario::CoordGraphKind::Centres;
            Some((format!("stress dead end {seed}, {robots} robots"), scn))
        })
        .collect()
}

/// Every case of the property: each family's generated floors under manual and optimal
/// assignment, and automatic layouts of three robots on them.
fn cases(dir: &std::path::Path) -> Vec<(String, Scenario)> {
    let mut out = Vec::new();
    for family in Family::ALL {
        let counts: &[usize] = if family == Family::DeadEnd {
            &[2]
        } else {
            &[2, 4]
        };
        for seed in 300..303u64 {
            for &robots in counts {
                for optimal in [false, true] {
                    if let Some(scn) = floor(family, seed, robots, optimal) {
                        let label =
                            format!("{family:?} seed {seed}, {robots} robots, optimal {optimal}");
                        out.push((label, scn));
                    }
                }
            }
            let crowded: &[usize] = if family == Family::DeadEnd {
                &[3, 4, 5]
            } else {
                &[3]
            };
            for scn in crowded
                .iter()
                .flat_map(|&n| auto_layouts(dir, family, seed, n))
            {
                out.push((
                    format!("{family:?} seed {seed}, auto layout {}", scn.name),
                    scn,
                ));
            }
        }
    }
    out.extend(stress_dead_ends(dir));
    out
}

#[test]
fn check_says_what_the_mission_does_at_time_zero_on_generated_floors() {
    let dir = common::tempdir().unwrap();
    let (mut total, mut failing, mut fallback) = (0, 0, 0);
    for (label, scn) in cases(dir.path()) {
        let plans = Plans::solve(&scn).expect("plans");
        let prep = Arc::new(Prepared::new(&scn, &plans));
        let (said, out_first) = verdict(&prep);
        let done = failure_at_time_zero(&scn, &plans, prep);
        assert_eq!(said, done, "{label}");
        if let Some(why) = &said {
            assert!(why.starts_with("infeasible: "), "{label}: {why}");
            failing += 1;
        }
        fallback += usize::from(out_first);
        // The dead end is infeasible by construction under manual assignment.
        if label.starts_with("DeadEnd") && label.ends_with("optimal false") {
            assert!(said.is_some(), "{label}: {said:?}");
        }
        total += 1;
    }
    eprintln!("{total} scenarios, {failing} fail at time 0, {fallback} go out first");
    assert!(total >= 40, "only {total} scenarios took a layout");
    assert!(
        failing >= 3 && fallback >= 1,
        "{failing} failing, {fallback} fallbacks"
    );
}

/// Runs `rescue-sim ARGS`; its exit code and its output (stdout, then stderr).
fn cli(args: &[&std::ffi::OsStr]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rescue-sim"))
        .args(args)
        .output()
        .expect("the binary runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code().unwrap_or(-1), text)
}

/// Writes a generated floor and its scenario into `dir`; the scenario's path.
fn write_floor(dir: &std::path::Path, family: &str, seed: u64) -> std::path::PathBuf {
    let (code, text) = cli(&[
        "generate".as_ref(),
        family.as_ref(),
        "--seed".as_ref(),
        seed.to_string().as_ref(),
        "--robots".as_ref(),
        "2".as_ref(),
        "-o".as_ref(),
        dir.as_os_str(),
    ]);
    assert_eq!(code, 0, "{text}");
    let toml = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "toml"))
        .expect("a scenario file");
    toml
}

#[test]
fn check_exits_as_run_would_start() {
    let dir = common::tempdir().unwrap();
    let dead = dir.path().join("dead");
    let open = dir.path().join("open");
    std::fs::create_dir_all(&dead).unwrap();
    std::fs::create_dir_all(&open).unwrap();
    let dead = write_floor(&dead, "dead-end", 4);
    let open = write_floor(&open, "corridor", 9);

    // Infeasible: check exits 1 with run's failure text; run fails at time 0 with it.
    let (code, text) = cli(&["check".as_ref(), dead.as_os_str()]);
    assert_eq!(code, 1, "{text}");
    let line = text
        .lines()
        .find(|l| l.contains("a mission fails at time 0: infeasible: "))
        .unwrap_or_else(|| panic!("{text}"));
    let said = line.split_once("time 0: ").unwrap().1;
    let (code, json) = cli(&["run".as_ref(), dead.as_os_str(), "--json".as_ref()]);
    assert_eq!(code, 1, "{json}");
    let r: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(r["failure"].as_str(), Some(said));
    assert_eq!(r["sim_time_s"].as_f64(), Some(0.0));

    // Under the optimal assignment the robots swap victims: a joint plan, exit 0.
    let text = std::fs::read_to_string(&dead).unwrap();
    let optimal = dead.with_file_name("optimal.toml");
    std::fs::write(&optimal, to_optimal(&text)).unwrap();
    let (code, text) = cli(&["check".as_ref(), optimal.as_os_str()]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("joint plan (lacam, attempt "), "{text}");

    // A corridor with passing places: a joint plan, exit 0.
    let (code, text) = cli(&["check".as_ref(), open.as_os_str()]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("joint plan (lacam, attempt "), "{text}");

    // The paper scenario runs the reactive rule: no joint plan to make, exit 0.
    let (code, text) = cli(&["check".as_ref()]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("under the reactive rule"), "{text}");

    // Invalid input stays 2.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "name = 3\n").unwrap();
    let (code, text) = cli(&["check".as_ref(), bad.as_os_str()]);
    assert_eq!(code, 2, "{text}");
}

/// `check --plans` reads saved plans as `run --plans` does: the scenario's own are taken (the
/// same verdict as solving them), another scenario's are refused with exit 2.
#[test]
fn check_takes_saved_plans_as_run_does() {
    let dir = common::tempdir().unwrap();
    let open = dir.path().join("open");
    std::fs::create_dir_all(&open).unwrap();
    let open = write_floor(&open, "corridor", 9);
    let saved = dir.path().join("corridor.plans");
    let (code, text) = cli(&[
        "plan".as_ref(),
        open.as_os_str(),
        "--save-plans".as_ref(),
        saved.as_os_str(),
    ]);
    assert!(
        saved.is_file(),
        "plan --save-plans wrote nothing (exit {code}): {text}"
    );
    let (code, text) = cli(&[
        "check".as_ref(),
        open.as_os_str(),
        "--plans".as_ref(),
        saved.as_os_str(),
    ]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("joint plan (lacam, attempt "), "{text}");
    // The paper scenario with the corridor's plans: refused, naming the file.
    let (code, text) = cli(&["check".as_ref(), "--plans".as_ref(), saved.as_os_str()]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("corridor.plans"), "{text}");
}
