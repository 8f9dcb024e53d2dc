//! Studies: `--set` overrides, per-run records (JSONL and CSV), shards run as separate
//! processes and merged, missing and duplicate shards, sweeps with plots, saved plans.

mod common;

use std::path::Path;

use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::study::records;

use common::{bin, run, text};

/// The record lines of a records file (its header line(s) left out), sorted.
fn sorted_lines(path: &Path) -> Vec<String> {
    let t = std::fs::read_to_string(path).unwrap();
    let skip = if t.starts_with("# ") { 2 } else { 1 };
    let mut v: Vec<String> = t.lines().skip(skip).map(str::to_string).collect();
    v.sort();
    v
}

#[test]
fn set_errors_name_the_key_and_exit_2() {
    let d = common::tempdir().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["check", "--set", "sim.no_such_key=1"], "sim.no_such_key"),
        (&["check", "--set", "nosection.key=1"], "nosection"),
        (
            &["check", "--set", "sim.heading_sigma_deg=-5"],
            "sim.heading_sigma_deg",
        ),
        (
            &["check", "--set", "sim.heading_sigma_deg=fast"],
            "sim.heading_sigma_deg",
        ),
        (&["check", "--set", "planner.model=best"], "planner.model"),
        (&["check", "--set", "robots[7].start=[1, 2]"], "robots[7]"),
        (&["check", "--set", "no-equals-sign"], "KEY=VALUE"),
        (&["run", "--set", "sim.dt=5"], "sim.dt"),
        (&["plan", "--set", "planner.gamma=2"], "planner.gamma"),
        (
            &["batch", "--seeds", "1", "--set", "sim.yield_distance=-1"],
            "sim.yield_distance",
        ),
    ];
    for (args, key) in cases {
        let out = run(args, d.path());
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(key),
            "{args:?}: the error should name {key}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // A good override changes the scenario and is validated as the file would be.
    let out = run(
        &[
            "check",
            "--set",
            "sim.heading_sigma_deg=30",
            "--set",
            "planner.model=shortest",
        ],
        d.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("shortest model"),
        "{}",
        text(&out.stdout)
    );
}

#[test]
fn shards_as_processes_merge_to_the_unsharded_batch() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    let common_args = [
        "batch",
        "--seeds",
        "7",
        "--no-wall-time",
        "--set",
        "sim.heading_sigma_deg=20",
    ];
    let mut whole = common_args.to_vec();
    whole.extend(["--records", "whole.jsonl", "--json"]);
    let one = run(&whole, p);
    assert_eq!(one.status.code(), Some(0), "{}", text(&one.stderr));
    // The log line off a terminal.
    assert!(
        text(&one.stderr).contains("missions/s"),
        "{}",
        text(&one.stderr)
    );
    let n = 3;
    let children: Vec<_> = (0..n)
        .map(|i| {
            let shard = format!("{i}/{n}");
            let file = format!("shard{i}.jsonl");
            let mut a: Vec<&str> = common_args.to_vec();
            a.extend(["--shard", &shard, "--records", &file, "--jobs", "1"]);
            bin()
                .args(&a)
                .current_dir(p)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let out = c.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    }
    let shards: Vec<String> = (0..n).map(|i| format!("shard{i}.jsonl")).collect();
    let mut m = vec!["merge", "--json", "--out", "merged"];
    m.extend(shards.iter().map(String::as_str));
    let merged = run(&m, p);
    assert_eq!(merged.status.code(), Some(0), "{}", text(&merged.stderr));
    // Same keys and values as `batch --json`.
    let a: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&merged.stdout).unwrap();
    assert_eq!(a, b);
    assert_eq!(a["runs"], 7);
    // Byte-identical records after sorting.
    let mut all: Vec<String> = shards
        .iter()
        .flat_map(|s| sorted_lines(&p.join(s)))
        .collect();
    all.sort();
    assert_eq!(all, sorted_lines(&p.join("whole.jsonl")));
    assert_eq!(all, sorted_lines(&p.join("merged/records.jsonl")));
    assert_eq!(all.len(), 7);
    // Each shard holds its share (runs 0..7 modulo 3: 3, 2, 2).
    let sizes: Vec<usize> = shards
        .iter()
        .map(|s| sorted_lines(&p.join(s)).len())
        .collect();
    assert_eq!(sizes, [3, 2, 2]);

    // A missing shard is reported with the shard it belongs to.
    let out = run(&["merge", "shard0.jsonl", "shard2.jsonl"], p);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("2 of 7 runs are missing") && err.contains("1/3"),
        "{err}"
    );
    // With --allow-missing: a summary of what is there, exit 1.
    let out = run(
        &[
            "merge",
            "--allow-missing",
            "--json",
            "shard0.jsonl",
            "shard2.jsonl",
        ],
        p,
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["runs"], 5);
    // A shard given twice is refused.
    let out = run(
        &[
            "merge",
            "shard0.jsonl",
            "shard1.jsonl",
            "shard2.jsonl",
            "shard1.jsonl",
        ],
        p,
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("duplicate run"), "{err}");
    // Records of another study are refused.
    let other = run(
        &[
            "batch",
            "--seeds",
            "2",
            "--records",
            "other.jsonl",
            "--shard",
            "1/3",
        ],
        p,
    );
    assert_eq!(other.status.code(), Some(0), "{}", text(&other.stderr));
    let out = run(&["merge", "shard0.jsonl", "other.jsonl"], p);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("another study"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn csv_and_jsonl_records_have_their_schema_and_the_same_summary() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    for (f, fmt) in [("r.jsonl", "jsonl"), ("r.csv", "csv")] {
        let out = run(
            &[
                "batch",
                "--seeds",
                "3",
                "--no-wall-time",
                "--set",
                "sim.safety=false",
                "--records",
                f,
                "--format",
                fmt,
            ],
            p,
        );
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    }
    let csv = std::fs::read_to_string(p.join("r.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("# {\"rescue_sim_records\":1"));
    assert_eq!(
        lines.next().unwrap(),
        "point,sim.safety,scenario,seed,success,sim_time_s,wall_time_s,robot_contacts,\
         wall_contacts,min_separation_m,min_wall_clearance_m,deadlock,failure,robots"
    );
    assert_eq!(lines.clone().count(), 3);
    assert!(lines.next().unwrap().starts_with("0,false,paper,"));
    let jsonl = std::fs::read_to_string(p.join("r.jsonl")).unwrap();
    let head: serde_json::Value = serde_json::from_str(jsonl.lines().next().unwrap()).unwrap();
    for k in [
        "rescue_sim_records",
        "kind",
        "study",
        "points",
        "seeds",
        "first_seed",
        "shard",
    ] {
        assert!(head.get(k).is_some(), "header key {k}: {head}");
    }
    let rec: serde_json::Value = serde_json::from_str(jsonl.lines().nth(1).unwrap()).unwrap();
    for k in [
        "point",
        "params",
        "scenario",
        "seed",
        "success",
        "sim_time_s",
        "wall_time_s",
        "robot_contacts",
        "min_separation_m",
        "deadlock",
        "failure",
        "robots",
        "wall_contacts",
        "min_wall_clearance_m",
    ] {
        assert!(rec.get(k).is_some(), "record key {k}: {rec}");
    }
    assert_eq!(rec["params"][0]["key"], "sim.safety");
    assert_eq!(rec["wall_time_s"], 0.0);
    for k in [
        "name",
        "rescued",
        "pickup_time_s",
        "exit_time_s",
        "path_length_m",
        "wall_contacts",
        "min_wall_clearance_m",
        "yield_events",
        "yield_time_s",
    ] {
        assert!(rec["robots"][0].get(k).is_some(), "robot key {k}");
    }
    // Both read back to the same records and the same summary.
    let a = records::read(&p.join("r.jsonl")).unwrap();
    let b = records::read(&p.join("r.csv")).unwrap();
    let ra: Vec<_> = a.records.iter().map(|r| r.2.clone()).collect();
    let rb: Vec<_> = b.records.iter().map(|r| r.2.clone()).collect();
    assert_eq!(ra.len(), 3);
    let key = |r: &records::Record| (r.point, r.report.seed);
    let mut ra = ra;
    let mut rb = rb;
    ra.sort_by_key(key);
    rb.sort_by_key(key);
    // CSV numbers parse back exactly (Rust's own parser); serde_json's default float parsing
    // may be off in the last bit, so the two agree to 1e-14 relative.
    let close = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-14 * a.abs().max(b.abs());
    for (x, y) in ra.iter().zip(&rb) {
        assert_eq!(
            (x.point, &x.params, x.report.seed),
            (y.point, &y.params, y.report.seed)
        );
        assert!(close(x.report.sim_time_s, y.report.sim_time_s));
        assert_eq!(x.report.success, y.report.success);
        assert_eq!(x.wall_contacts, y.wall_contacts);
        assert!(close(x.min_wall_clearance_m, y.min_wall_clearance_m));
        assert_eq!(x.report.robots.len(), y.report.robots.len());
        for (u, v) in x.report.robots.iter().zip(&y.report.robots) {
            assert_eq!(
                (&u.name, u.rescued, u.yield_events),
                (&v.name, v.rescued, v.yield_events)
            );
            assert!(close(u.path_length_m, v.path_length_m));
        }
    }
    let csv_back = records::read(&p.join("r.csv")).unwrap();
    let lines_back: Vec<String> = csv_back.records.iter().map(|r| r.1.clone()).collect();
    assert_eq!(
        lines_back,
        csv.lines().skip(2).map(str::to_string).collect::<Vec<_>>()
    );
    let ja = run(&["merge", "--json", "r.jsonl"], p);
    let jb = run(&["merge", "--json", "r.csv"], p);
    let (ja, jb): (serde_json::Value, serde_json::Value) = (
        serde_json::from_slice(&ja.stdout).unwrap(),
        serde_json::from_slice(&jb.stdout).unwrap(),
    );
    assert_eq!(ja["runs"], jb["runs"]);
    assert_eq!(ja["success_rate"], jb["success_rate"]);
    assert_eq!(ja["failures"], jb["failures"]);
    // A damaged line names the file and the line.
    std::fs::write(p.join("bad.jsonl"), format!("{}{{\"point\": 0}}\n", jsonl)).unwrap();
    let out = run(&["merge", "bad.jsonl"], p);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("bad.jsonl:5:"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn a_sweep_writes_records_tables_and_plots_and_shards_merge() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    std::fs::write(
        p.join("study.toml"),
        r#"
name = "tiny"
seeds = 2
[scenario]
paper = true
[set]
sim.noise = "gaussian"
[grid]
sim.heading_sigma_deg = [0, 30]
sim.safety = [true, false]
[[plot]]
x = "sim.heading_sigma_deg"
series = "sim.safety"
"#,
    )
    .unwrap();
    let out = run(&["sweep", "study.toml", "--out", "o", "--no-wall-time"], p);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let md = std::fs::read_to_string(p.join("o/summary.md")).unwrap();
    assert_eq!(md.lines().count(), 2 + 4, "{md}");
    assert!(
        md.contains("`sim.heading_sigma_deg`") && md.contains("[0.342, 1.000]"),
        "{md}"
    );
    let csv = std::fs::read_to_string(p.join("o/summary.csv")).unwrap();
    assert!(
        csv.starts_with("point,sim.heading_sigma_deg,sim.safety,runs,successes,"),
        "{csv}"
    );
    for f in [
        "sim_heading_sigma_deg_success",
        "sim_heading_sigma_deg_contact",
        "sim_heading_sigma_deg_time",
    ] {
        let png = std::fs::read(p.join(format!("o/{f}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{f}");
    }
    for i in 0..2 {
        let shard = format!("{i}/2");
        let out = run(
            &[
                "sweep",
                "study.toml",
                "--out",
                "s",
                "--no-wall-time",
                "--shard",
                &shard,
                "--format",
                "csv",
            ],
            p,
        );
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    }
    let out = run(
        &[
            "merge",
            "--out",
            "m",
            "s/records-0-of-2.csv",
            "s/records-1-of-2.csv",
        ],
        p,
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(std::fs::read_to_string(p.join("m/summary.md")).unwrap(), md);
    // Unknown keys of the study file are errors naming them.
    std::fs::write(
        p.join("bad.toml"),
        "seeds = 1\n[scenario]\npaper = true\n[grid]\nsim.nope = [1]\n",
    )
    .unwrap();
    let out = run(&["sweep", "bad.toml", "--out", "b"], p);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("sim.nope"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn saved_plans_round_trip_exactly_and_are_refused_for_another_scenario() {
    let scn = Scenario::paper().unwrap();
    let plans = Plans::solve(&scn).unwrap();
    let d = common::tempdir().unwrap();
    let f = d.path().join("paper.plans");
    plans.save(&scn, &f).unwrap();
    let back = Plans::load(&scn, &f).unwrap();
    for (a, b) in plans
        .victims
        .iter()
        .chain(&plans.exits)
        .zip(back.victims.iter().chain(&back.exits))
    {
        assert_eq!(a.name, b.name);
        assert_eq!(a.position, b.position);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.solution.values), bits(&b.solution.values));
        let bits32 = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits32(&a.distances), bits32(&b.distances));
        assert_eq!(a.policy.raw(), b.policy.raw());
        assert_eq!(a.solution.sweeps, b.solution.sweeps);
        assert_eq!(a.mdp.blocked(), b.mdp.blocked());
    }
    // Another planner setting: refused with a clear error.
    let mut other = scn.clone();
    other.planner.gamma = 0.8;
    let e = Plans::load(&other, &f).unwrap_err().to_string();
    assert!(e.contains("another map or planner settings"), "{e}");
    // A file of the format before 4-byte path lengths (version 1): refused, saying why and
    // what to do, not misread.
    let bytes = std::fs::read(&f).unwrap();
    let mut old = bytes.clone();
    old[8..12].copy_from_slice(&1u32.to_le_bytes());
    let g = d.path().join("v1.plans");
    std::fs::write(&g, &old).unwrap();
    let e = Plans::load(&scn, &g).unwrap_err().to_string();
    assert!(
        e.contains("version 1") && e.contains("older") && e.contains("--save-plans"),
        "{e}"
    );
    // A truncated file.
    std::fs::write(&f, &bytes[..bytes.len() / 2]).unwrap();
    assert!(Plans::load(&scn, &f)
        .unwrap_err()
        .to_string()
        .contains("truncated"));

    // Through the command line: the same records with saved plans as with solved ones.
    let p = d.path();
    let out = run(&["plan", "--save-plans", "p.plans"], p);
    assert_ne!(out.status.code(), Some(2), "{}", text(&out.stderr));
    for (f, extra) in [("solved.jsonl", None), ("loaded.jsonl", Some("p.plans"))] {
        let mut a = vec!["batch", "--seeds", "3", "--no-wall-time", "--records", f];
        if let Some(x) = extra {
            a.extend(["--plans", x]);
        }
        let out = run(&a, p);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    }
    assert_eq!(
        std::fs::read(p.join("solved.jsonl")).unwrap().len(),
        std::fs::read(p.join("loaded.jsonl")).unwrap().len()
    );
    assert_eq!(
        sorted_lines(&p.join("solved.jsonl")),
        sorted_lines(&p.join("loaded.jsonl"))
    );
    let out = run(
        &[
            "batch",
            "--seeds",
            "1",
            "--plans",
            "p.plans",
            "--set",
            "planner.epsilon=0.1",
        ],
        p,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("p.plans"),
        "{}",
        text(&out.stderr)
    );
}
