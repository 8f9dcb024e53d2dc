//! Every validation error of a scenario file is a clear message (file, key, `:line:col` where
//! the value has a span, the specific problem), never a panic; the binary exits with code 2
//! and a one-line `error: ...`.
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use rescue_sim::scenario::Scenario;

/// Two rooms of 8 x 8 free cells split by a wall (x 9..10), 1 m cells, origin [0, 0]. With
/// radius 0.8 + margin 0.2 the admissible cells of the left room are x, y in 2..8 (centres
/// 2.5..7.5); the right room is unreachable from the left.
const MAP: &str = "\
####################
#........#.........#
#........#.........#
#........#.........#
#........#.........#
#........#.........#
#........#.........#
#........#.........#
#........#.........#
####################
";

const BASE: &str = r#"name = "two-rooms"

[map]
file = "rooms.txt"
resolution = 1.0

[planner]
model = "shortest"

[sim]
seed = 3
time_limit = 100.0

[tasks]
assignment = "manual"

[[robots]]
name = "r1"
start = [3.5, 3.5]
radius = 0.8
victim = "v1"

[[victims]]
name = "v1"
position = [6.5, 6.5]

[[exits]]
name = "exit"
position = [2.5, 6.5]
"#;

struct Dir {
    _tmp: common::TempDir,
    path: PathBuf,
}

fn dir() -> Dir {
    let tmp = common::tempdir().unwrap();
    let path = tmp.path().to_path_buf();
    std::fs::write(path.join("rooms.txt"), MAP).unwrap();
    Dir { _tmp: tmp, path }
}

fn write(d: &Dir, name: &str, text: &str) -> PathBuf {
    let p = d.path.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The base scenario with `from` replaced by `to` (which must occur).
fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "base has no {from:?}");
    BASE.replacen(from, to, 1)
}

/// 1-based `line:col` of the first occurrence of `needle` in `text`, plus `offset` chars.
fn line_col(text: &str, needle: &str, offset: usize) -> String {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle:?} not in text"))
        + offset;
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let col = at - before.rfind('\n').map_or(0, |p| p + 1) + 1;
    format!("{line}:{col}")
}

/// Loads `text` as `name` in a fresh folder, expects an error, checks it names the file and
/// contains every needle, and returns the message.
fn fails(name: &str, text: &str, needles: &[&str]) -> String {
    let d = dir();
    let p = write(&d, name, text);
    let msg = match std::panic::catch_unwind(|| Scenario::load(&p)) {
        Ok(Ok(_)) => panic!("{name}: loaded but should fail"),
        Ok(Err(e)) => e.to_string(),
        Err(_) => panic!("{name}: validation panicked"),
    };
    let shown = p.display().to_string();
    assert!(
        msg.contains(&shown),
        "{name}: message does not name {shown}: {msg}"
    );
    for n in needles {
        assert!(msg.contains(n), "{name}: message lacks {n:?}: {msg}");
    }
    println!("{name}: {msg}");
    msg
}

/// The same for errors whose value has a span: `key` must be followed by nothing but the
/// location `file:line:col` of `needle` (+ offset) in `text`.
fn fails_at(name: &str, text: &str, span_of: &str, offset: usize, needles: &[&str]) {
    let msg = fails(name, text, needles);
    let lc = line_col(text, span_of, offset);
    assert!(
        msg.contains(&format!("{name}:{lc}")),
        "{name}: expected location {name}:{lc} in: {msg}"
    );
}

#[test]
fn base_scenario_is_valid() {
    let d = dir();
    let p = write(&d, "ok.toml", BASE);
    let s = Scenario::load(&p).unwrap();
    assert_eq!(s.robots.len(), 1);
    assert_eq!(s.sim.time_limit, 100.0);
}

#[test]
fn unknown_keys() {
    let msg = fails(
        "top.toml",
        &edit(
            "name = \"two-rooms\"\n",
            "name = \"two-rooms\"\nspeed = 3\n",
        ),
        &["speed", "unknown field", "line 2, column 1"],
    );
    assert!(!msg.contains("panicked"));
    fails(
        "sim.toml",
        &edit("seed = 3\n", "seed = 3\nbogus_key = 2\n"),
        &["bogus_key", "unknown field", "line 12, column 1"],
    );
}

#[test]
fn missing_map_file_names_the_map() {
    let d = dir();
    let p = write(
        &d,
        "missing.toml",
        &edit("file = \"rooms.txt\"", "file = \"nope.txt\""),
    );
    let msg = Scenario::load(&p).unwrap_err().to_string();
    println!("missing map: {msg}");
    let map = d.path.join("nope.txt").display().to_string();
    assert!(msg.contains(&map) && msg.contains("cannot read"), "{msg}");
    // The scenario file, the line and column of the value, and the key that named the map.
    let at = format!(
        "{}:{}: map.file:",
        p.display(),
        line_col(BASE, "\"rooms.txt\"", 0)
    );
    assert!(msg.starts_with(&at), "{msg}");
}

#[test]
fn bad_map_character_gives_map_line_and_column() {
    let d = dir();
    let bad = MAP.replacen("#........#", "#...X....#", 1);
    std::fs::write(d.path.join("bad.txt"), bad).unwrap();
    let p = write(
        &d,
        "badmap.toml",
        &edit("file = \"rooms.txt\"", "file = \"bad.txt\""),
    );
    let msg = Scenario::load(&p).unwrap_err().to_string();
    println!("bad map char: {msg}");
    assert!(msg.contains("bad.txt:2:5"), "{msg}");
    assert!(msg.contains("unexpected character"), "{msg}");
}

#[test]
fn start_inside_a_wall() {
    let t = edit("start = [3.5, 3.5]", "start = [0.5, 0.5]");
    fails_at(
        "wall.toml",
        &t,
        "start = [0.5",
        8,
        &[
            "robots[0].start ('r1')",
            "inside a wall",
            "nearest admissible",
        ],
    );
}

#[test]
fn start_inside_the_inflated_zone_gives_the_distance() {
    let t = edit("start = [3.5, 3.5]", "start = [1.5, 1.5]");
    // Nearest admissible centre [2.5, 2.5] is sqrt(2) = 1.41 m away.
    fails_at(
        "inflated.toml",
        &t,
        "start = [1.5",
        8,
        &[
            "robots[0].start ('r1')",
            "inflated zone",
            "[2.50, 2.50], 1.41 m away",
        ],
    );
}

#[test]
fn victim_off_the_map() {
    let t = edit("position = [6.5, 6.5]", "position = [60.5, 6.5]");
    fails_at(
        "off.toml",
        &t,
        "position = [60.5",
        11,
        &["victims[0].position ('v1')", "off the map"],
    );
}

#[test]
fn exit_unreachable_from_the_victim() {
    // Exit in the right room; the robot names it explicitly, then implicitly.
    let t = edit("position = [2.5, 6.5]", "position = [14.5, 4.5]");
    fails(
        "exit-implicit.toml",
        &t,
        &["no exit can be reached from this victim"],
    );
    let t2 = t.replacen("victim = \"v1\"\n", "victim = \"v1\"\nexit = \"exit\"\n", 1);
    fails(
        "exit-explicit.toml",
        &t2,
        &[
            "robots[0].exit",
            "exit 'exit' cannot be reached from victim 'v1'",
        ],
    );
}

#[test]
fn victim_unreachable_from_start() {
    let t = edit("position = [6.5, 6.5]", "position = [14.5, 6.5]");
    fails_at(
        "victim.toml",
        &t,
        "start = [3.5",
        8,
        &["robots[0].start ('r1')", "victim 'v1'", "cannot be reached"],
    );
}

#[test]
fn duplicate_names() {
    let t = edit("name = \"exit\"", "name = \"v1\"");
    fails("dup.toml", &t, &["exits[0].name", "duplicate name 'v1'"]);
}

#[test]
fn robot_victim_undefined() {
    let t = edit("victim = \"v1\"", "victim = \"ghost\"");
    fails(
        "ghost.toml",
        &t,
        &["robots[0].victim", "'ghost' is not a defined victim", "v1"],
    );
}

#[test]
fn victim_assigned_to_no_robot() {
    let t = format!("{BASE}\n[[victims]]\nname = \"v2\"\nposition = [5.5, 2.5]\n");
    fails_at(
        "orphan.toml",
        &t,
        "position = [5.5",
        11,
        &["victims[1] ('v2')", "no robot is assigned"],
    );
}

#[test]
fn robots_overlapping_at_start() {
    let t = format!(
        "{BASE}\n[[victims]]\nname = \"v2\"\nposition = [5.5, 2.5]\n\n[[robots]]\nname = \"r2\"\nstart = [4.5, 3.5]\nvictim = \"v2\"\n"
    );
    fails_at(
        "overlap.toml",
        &t,
        "start = [4.5",
        8,
        &[
            "robots[1].start ('r2')",
            "overlaps robot 'r1'",
            "1.00 m apart, radii sum 1.60 m",
        ],
    );
}

#[test]
fn gamma_out_of_range() {
    for g in ["0.0", "1.5", "-0.1"] {
        fails(
            &format!("gamma{g}.toml"),
            &edit(
                "model = \"shortest\"",
                &format!("model = \"shortest\"\ngamma = {g}"),
            ),
            &["planner.gamma", "must be in (0, 1]"],
        );
    }
    fails(
        "gamma-paper.toml",
        &edit("model = \"shortest\"", "model = \"paper\"\ngamma = 1.0"),
        &["planner.gamma", "paper model", "gamma < 1"],
    );
}

#[test]
fn non_positive_numbers() {
    fails(
        "radius.toml",
        &edit("radius = 0.8", "radius = 0.0"),
        &["robots[0].radius", "must be a positive number, got 0"],
    );
    fails(
        "radius-neg.toml",
        &edit("radius = 0.8", "radius = -1.0"),
        &["robots[0].radius", "must be a positive number"],
    );
    fails(
        "res.toml",
        &edit("resolution = 1.0", "resolution = 0.0"),
        &["map.resolution", "must be a positive number"],
    );
    fails(
        "res-neg.toml",
        &edit("resolution = 1.0", "resolution = -0.5"),
        &["map.resolution", "must be a positive number"],
    );
    fails(
        "time.toml",
        &edit("time_limit = 100.0", "time_limit = -5.0"),
        &[
            "sim.time_limit",
            "must be a positive number of seconds, got -5",
        ],
    );
}

#[test]
fn nan_numbers() {
    fails(
        "nan-eps.toml",
        &edit(
            "model = \"shortest\"",
            "model = \"shortest\"\nepsilon = nan",
        ),
        &["planner.epsilon", "NaN"],
    );
    fails(
        "nan-time.toml",
        &edit("time_limit = 100.0", "time_limit = nan"),
        &["sim.time_limit", "NaN"],
    );
    fails(
        "nan-radius.toml",
        &edit("radius = 0.8", "radius = nan"),
        &["robots[0].radius", "NaN"],
    );
    fails(
        "nan-res.toml",
        &edit("resolution = 1.0", "resolution = nan"),
        &["map.resolution", "NaN"],
    );
    fails_at(
        "nan-start.toml",
        &edit("start = [3.5, 3.5]", "start = [nan, 3.5]"),
        "start = [nan",
        8,
        &["robots[0].start ('r1')", "not a finite point"],
    );
}

#[test]
fn slip_out_of_range() {
    for s in ["0.7", "-0.1", "nan"] {
        fails(
            &format!("slip{s}.toml"),
            &edit(
                "model = \"shortest\"",
                &format!("model = \"shortest\"\nslip = {s}"),
            ),
            &["planner.slip", "must be in [0, 0.5]"],
        );
    }
    fails(
        "simslip.toml",
        &edit(
            "seed = 3",
            "seed = 3\nnoise = \"slip\"\nslip_probability = 0.9",
        ),
        &["sim.slip_probability", "must be in [0, 0.5]"],
    );
}

#[test]
fn unknown_coordination_graph() {
    fails(
        "graph.toml",
        &edit("seed = 3", "seed = 3\ncoord_graph = \"wide\""),
        &[
            "sim.coord_graph",
            "unknown coordination graph 'wide'",
            "\"lanes\"",
        ],
    );
}

#[test]
fn unknown_coordination_tie_break_and_a_shortcuts_flag_that_is_not_a_bool() {
    fails(
        "ties.toml",
        &edit("seed = 3", "seed = 3\ncoord_ties = \"diagonal\""),
        &[
            "sim.coord_ties",
            "unknown tie-break 'diagonal'",
            "\"policy\"",
        ],
    );
    fails(
        "shortcuts.toml",
        &edit("seed = 3", "seed = 3\nshortcuts = \"yes\""),
        &["shortcuts", "bool"],
    );
}

#[test]
fn unknown_noise_name() {
    fails(
        "noise.toml",
        &edit("seed = 3", "seed = 3\nnoise = \"pink\""),
        &["sim.noise", "unknown noise 'pink'", "gaussian"],
    );
}

// ---------------------------------------------------------------------------------------------
// The binary.

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rescue-sim"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn one_line_error(what: &str, code: i32, stderr: &str, names: &Path) {
    println!("{what}: exit {code}, stderr: {stderr}");
    assert_eq!(code, 2, "{what}: exit code {code}, stderr {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{what}: not one line: {stderr:?}");
    assert!(lines[0].starts_with("error: "), "{what}: {stderr}");
    let shown = names.display().to_string();
    assert!(
        lines[0].contains(&shown),
        "{what}: does not name {shown}: {stderr}"
    );
}

#[test]
fn binary_check_bad_scenario() {
    let d = dir();
    let p = write(
        &d,
        "bad.toml",
        &edit("start = [3.5, 3.5]", "start = [0.5, 0.5]"),
    );
    let (code, _, err) = run(&["check", p.to_str().unwrap()]);
    one_line_error("check bad.toml", code, &err, &p);
    assert!(err.contains("inside a wall"));
}

#[test]
fn binary_map_info_bad_map() {
    let d = dir();
    let p = write(&d, "bad.txt", "####\n#.X#\n####\n");
    let (code, _, err) = run(&["map", "info", p.to_str().unwrap()]);
    one_line_error("map info bad.txt", code, &err, &p);
    assert!(err.contains(":2:3"), "{err}");
}

#[test]
fn binary_plan_unknown_goal() {
    let d = dir();
    let p = write(&d, "ok.toml", BASE);
    let (code, _, err) = run(&["plan", p.to_str().unwrap(), "--goal", "nope"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown goal 'nope'"), "{err}");
    one_line_error("plan --goal nope", code, &err, &p);
}

#[test]
fn binary_check_unknown_key() {
    let d = dir();
    let p = write(
        &d,
        "key.toml",
        &edit("seed = 3\n", "seed = 3\nbogus_key = 2\n"),
    );
    let (code, _, err) = run(&["check", p.to_str().unwrap()]);
    println!("check key.toml: exit {code}, stderr: {err}");
    assert_eq!(code, 2, "{err}");
    let first = err.lines().next().unwrap_or("");
    assert!(
        first.starts_with("error: ") && first.contains(&p.display().to_string()),
        "{err}"
    );
    assert!(first.contains("line 12, column 1"), "{err}");
    assert!(err.contains("bogus_key"), "{err}");
    // TOML errors are deliberately continued on indented lines (the problem itself).
    println!("check key.toml: {} stderr lines", err.lines().count());
}

// ---------------------------------------------------------------------------------------------
// Range checks of the simulation numbers.

#[test]
fn physics_step_time_limit_and_control_rate_ranges() {
    for dt in ["1e-6", "0.0", "0.5"] {
        fails(
            "dt.toml",
            &edit("seed = 3", &format!("seed = 3\ndt = {dt}")),
            &["sim.dt", "must be a physics step in [0.0001, 0.1] s"],
        );
    }
    fails(
        "tl.toml",
        &edit("time_limit = 100.0", "time_limit = 1e7"),
        &["sim.time_limit", "at most 86400 s"],
    );
    let msg = fails(
        "rate.toml",
        &edit("seed = 3", "seed = 3\ncontrol_rate = 7.0"),
        &[
            "sim.control_rate",
            "does not divide the physics rate 60.00 Hz",
            "6.67 Hz",
        ],
    );
    assert!(!msg.contains("faster"), "{msg}");
    fails(
        "fast.toml",
        &edit("seed = 3", "seed = 3\ncontrol_rate = 120.0"),
        &["sim.control_rate", "faster than the physics rate"],
    );
    // Rates that divide the physics rate are fine, also with another step.
    let d = dir();
    for (dt, rate) in [
        ("0.01", "20.0"),
        ("0.02", "50.0"),
        ("0.016666666666666666", "12.0"),
    ] {
        let p = write(
            &d,
            "ok.toml",
            &edit(
                "seed = 3",
                &format!("seed = 3\ndt = {dt}\ncontrol_rate = {rate}"),
            ),
        );
        let s = Scenario::load(&p).unwrap_or_else(|e| panic!("dt {dt}, rate {rate}: {e}"));
        assert_eq!(s.sim.control_rate.to_string(), rate.trim_end_matches(".0"));
    }
}

// ---------------------------------------------------------------------------------------------
// The binary: defects found in use.

#[test]
fn binary_check_missing_map_names_scenario_key_and_map_once() {
    let d = dir();
    let p = write(
        &d,
        "lost.toml",
        &edit("file = \"rooms.txt\"", "file = \"nope.txt\""),
    );
    let (code, _, err) = run(&["check", p.to_str().unwrap()]);
    one_line_error("check lost.toml", code, &err, &p);
    assert!(err.contains("lost.toml:4:8: map.file:"), "{err}");
    assert!(
        err.contains(&d.path.join("nope.txt").display().to_string()),
        "{err}"
    );
    assert_eq!(
        err.matches("os error").count(),
        1,
        "the OS error twice: {err}"
    );
}

#[test]
fn binary_map_info_truncated_ros_image_names_yaml_and_image() {
    let d = dir();
    std::fs::write(d.path.join("cut.pgm"), b"P5\n4 4\n255\n\x00\x00").unwrap();
    let y = write(
        &d,
        "cut.yaml",
        "image: cut.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n",
    );
    let (code, _, err) = run(&["map", "info", y.to_str().unwrap()]);
    one_line_error("map info cut.yaml", code, &err, &y);
    assert!(
        err.contains("cut.yaml:1:8: image:") && err.contains("cut.pgm"),
        "{err}"
    );
    assert!(
        err.contains("pixel data has 2 bytes, expected 4 x 4 = 16"),
        "{err}"
    );
}

#[test]
fn binary_max_cells_is_applied_to_scenarios_and_maps() {
    let d = dir();
    let p = write(&d, "ok.toml", BASE);
    let (code, _, err) = run(&["check", p.to_str().unwrap(), "--max-cells", "100"]);
    one_line_error("check --max-cells 100", code, &err, &p);
    assert!(
        err.contains("map.file:") && err.contains("exceeds the cell budget of 100"),
        "{err}"
    );
    let (code, _, err) = run(&["check", p.to_str().unwrap(), "--max-cells", "200"]);
    assert_eq!(code, 0, "{err}");
    let map = d.path.join("rooms.txt");
    let (code, _, err) = run(&["map", "info", map.to_str().unwrap(), "--max-cells", "199"]);
    one_line_error("map info --max-cells 199", code, &err, &map);
    let (code, _, err) = run(&["check", p.to_str().unwrap(), "--max-cells", "0"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn binary_numeric_arguments_are_range_checked() {
    let (code, _, err) = run(&["run", "--speed", "1e-30"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--speed must be in [0.001, 1000000]"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let (code, _, err) = run(&["run", "--time-limit", "1e9"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--time-limit must be at most 86400 s"),
        "{err}"
    );
    let (code, out, err) = run(&[
        "batch",
        "--first-seed",
        "18446744073709551615",
        "--seeds",
        "2",
    ]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(
        err.contains("the last seed would pass 18446744073709551615"),
        "{err}"
    );
    let (code, _, err) = run(&["batch", "--seeds", "0"]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = run(&["batch", "--jobs", "0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("1..=1024"), "{err}");
}

#[test]
fn binary_plan_no_inflate_checks_starts_on_the_raw_map() {
    let d = dir();
    let map = d.path.join("rooms.txt");
    let m = map.to_str().unwrap();
    // [1.5, 1.5] is free but 0.5 m from the walls: inside the inflated zone.
    let (code, _, err) = run(&[
        "plan",
        "--map",
        m,
        "--goal-at",
        "4.5,4.5",
        "--from",
        "1.5,1.5",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("inside the inflated zone"), "{err}");
    let (code, out, err) = run(&[
        "plan",
        "--map",
        m,
        "--goal-at",
        "4.5,4.5",
        "--from",
        "1.5,1.5",
        "--no-inflate",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("from from-1 [1.5, 1.5]: reached"), "{out}");
    // The goal itself may be in the inflated zone with --no-inflate.
    let (code, out, err) = run(&["plan", "--map", m, "--goal-at", "1.5,1.5", "--no-inflate"]);
    assert_eq!(code, 0, "{out}{err}");
}

#[test]
fn binary_plan_exits_1_when_a_start_does_not_reach_its_goal() {
    let d = dir();
    let map = d.path.join("rooms.txt");
    let m = map.to_str().unwrap();
    // The right room is walled off from the left one.
    let (code, out, err) = run(&[
        "plan",
        "--map",
        m,
        "--goal-at",
        "4.5,4.5",
        "--from",
        "14.5,4.5",
    ]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.contains("from from-1 [14.5, 4.5]: NOT reached"),
        "{out}"
    );
    assert!(
        err.contains("plan falls short") && err.contains("from-1"),
        "{err}"
    );
    let (code, out, err) = run(&[
        "plan",
        "--map",
        m,
        "--goal-at",
        "4.5,4.5",
        "--from",
        "3.5,6.5",
    ]);
    assert_eq!(code, 0, "{out}{err}");
}

// ---------------------------------------------------------------------------------------------
// Files written before `[tasks]` existed: robots that name their victims are assigned by hand.

/// The base scenario without its `[tasks]` table.
fn old_style() -> String {
    edit("[tasks]\nassignment = \"manual\"\n\n", "")
}

#[test]
fn a_file_without_tasks_whose_robots_name_victims_is_manual() {
    use rescue_sim::scenario::AssignmentRule;
    let d = dir();
    for (name, text) in [
        ("old.toml", old_style()),
        (
            "objective-only.toml",
            edit(
                "assignment = \"manual\"\n",
                "objective = \"sum_of_times\"\n",
            ),
        ),
    ] {
        let p = write(&d, name, &text);
        let s = Scenario::load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.tasks.assignment, AssignmentRule::Manual, "{name}");
        assert_eq!(s.robots[0].victim, Some(0), "{name}");
    }
    // With no robot naming a victim, the default stays the optimal rule.
    let p = write(
        &d,
        "none.toml",
        &old_style().replace("victim = \"v1\"\n", ""),
    );
    let s = Scenario::load(&p).unwrap();
    assert_eq!(s.tasks.assignment, AssignmentRule::Optimal);
    assert_eq!(s.robots[0].victim, None);
}

#[test]
fn explicit_optimal_or_greedy_with_a_victim_is_still_an_error() {
    for rule in ["optimal", "greedy"] {
        let t = edit(
            "assignment = \"manual\"",
            &format!("assignment = \"{rule}\""),
        );
        let msg = format!("'v1' is set, but tasks.assignment is \"{rule}\"");
        fails_at(
            &format!("{rule}.toml"),
            &t,
            "victim = \"v1\"",
            9,
            &["robots[0].victim", &msg],
        );
    }
}

#[test]
fn an_inferred_manual_assignment_says_why_a_robot_needs_a_victim() {
    let t = format!(
        "{}\n[[robots]]\nname = \"r2\"\nstart = [3.5, 6.5]\n",
        old_style()
    );
    fails(
        "half.toml",
        &t,
        &[
            "robots[1].victim",
            "robot 'r2' names no victim",
            "tasks.assignment is not set",
        ],
    );
}

#[test]
fn binary_runs_an_old_style_file_and_set_takes_the_same_path() {
    let d = dir();
    let p = write(&d, "old.toml", &old_style());
    let file = p.to_str().unwrap();
    let (code, out, err) = run(&["run", file]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("success"), "{out}");
    let (code, out, err) = run(&["check", file, "--set", "sim.seed=4"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("tasks: manual assignment"), "{out}");
    for rule in ["optimal", "greedy"] {
        let set = format!("tasks.assignment={rule}");
        let (code, _, err) = run(&["check", file, "--set", &set]);
        one_line_error(&set, code, &err, &p);
        assert!(
            err.contains(&format!("'v1' is set, but tasks.assignment is \"{rule}\"")),
            "{err}"
        );
    }
    let (code, out, err) = run(&["check", file, "--set", "tasks.assignment=manual"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("tasks: manual assignment"), "{out}");
}
