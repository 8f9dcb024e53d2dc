//! The paper mission recorded to an .rrd through `viz::rerun_recorder`, checked with the
//! `rerun` CLI (`rerun rrd verify`, `rerun rrd print`).
//!
//! Needs `rerun` 0.36.3 on PATH: run `scripts/ensure-rerun-cli.sh` (CI does). The test fails,
//! never skips, without it. Set `RESCUE_SIM_RRD_OUT=/some/file.rrd` to keep the recording.
mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{Mission, MissionOptions};
use rescue_sim::viz::rerun_recorder::{
    arrow_cells, blueprint, log_plans, RerunRecorder, MAX_ARROWS, TRAIL_EVERY,
};
use rescue_sim::viz::MemoryRecorder;

const RERUN_VERSION: &str = "0.36.3";

fn rerun_cli() -> &'static str {
    let out = Command::new("rerun").arg("--version").output();
    match out {
        Ok(o) if o.status.success() => {
            let v = String::from_utf8_lossy(&o.stdout);
            assert!(
                v.contains(RERUN_VERSION),
                "`rerun --version` reports {v:?}, not {RERUN_VERSION}: run scripts/ensure-rerun-cli.sh"
            );
            "rerun"
        }
        _ => panic!(
            "the `rerun` command is missing (needed to check the .rrd): run scripts/ensure-rerun-cli.sh \
             to install rerun-sdk=={RERUN_VERSION}"
        ),
    }
}

/// Runs the mission of `scn` into the `.rrd` file `file` through the Rerun recorder; the file
/// is closed when this returns (recorder and stream dropped).
fn record(scn: &Scenario, plans: &Plans, file: &Path) -> rescue_sim::sim::MissionReport {
    let rec = rerun::RecordingStreamBuilder::new("rescue-sim")
        .save(file)
        .expect("save stream");
    let mut rr = RerunRecorder::new(rec);
    let report = Mission::new(scn, plans, MissionOptions::default()).run(&mut rr);
    if let Some(e) = rr.take_error() {
        panic!("logging failed: {e}");
    }
    report
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("run rerun");
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Rows of `entity` that carry `column` (e.g. `Points3D:positions`), from the chunk summaries of
/// `rerun rrd print` (`Chunk(..) with N rows (..) - /entity - data columns: [..]`).
fn rows_with(rerun: &str, file: &Path, entity: &str, column: &str) -> u64 {
    let text = run(Command::new(rerun)
        .args(["rrd", "print", "--entity"])
        .arg(format!("/{entity}"))
        .arg(file));
    chunk_rows(&text, entity, column)
}

fn chunk_rows(text: &str, entity: &str, column: &str) -> u64 {
    let tag = format!(" - /{entity} - data columns: [");
    text.lines()
        .filter(|l| l.starts_with("Chunk(") && l.contains(&tag))
        .filter(|l| {
            l.split(&tag)
                .nth(1)
                .is_some_and(|cols| cols.split([' ', ']']).any(|c| c == column))
        })
        .filter_map(|l| {
            l.split(" with ")
                .nth(1)?
                .split(' ')
                .next()?
                .parse::<u64>()
                .ok()
        })
        .sum()
}

#[test]
fn paper_mission_rrd() {
    let rerun = rerun_cli();
    let scn = Scenario::paper().expect("paper scenario");
    let plans = Plans::solve(&scn).expect("plans");

    let mut mem = MemoryRecorder::default();
    let mem_report = Mission::new(&scn, &plans, MissionOptions::default()).run(&mut mem);

    let dir = common::tempdir().expect("tempdir");
    let file = dir.path().join("paper.rrd");
    let report = record(&scn, &plans, &file);
    let mut a = report.clone();
    let mut b = mem_report.clone();
    a.wall_time_s = 0.0;
    b.wall_time_s = 0.0;
    assert_eq!(a, b, "the run is deterministic");
    // The recording is checked whatever the outcome (success is the simulation's business).
    println!(
        "paper mission: success {}, {:.1} s, failure {:?}",
        report.success, report.sim_time_s, report.failure
    );

    let size = std::fs::metadata(&file).expect("rrd").len();
    println!("paper .rrd: {size} bytes ({:.2} MB)", size as f64 / 1e6);
    if let Some(out) = std::env::var_os("RESCUE_SIM_RRD_OUT") {
        std::fs::copy(&file, &out).expect("copy rrd");
        println!("kept at {}", Path::new(&out).display());
    }
    assert!(
        size < 20_000_000,
        "the paper .rrd stays small, got {size} bytes"
    );

    run(Command::new(rerun).args(["rrd", "verify"]).arg(&file));

    let summary = run(Command::new(rerun).args(["rrd", "print"]).arg(&file));
    let mut expected: Vec<String> = vec![
        "world".into(),
        "world/map".into(),
        "world/map/inflated".into(),
        "events".into(),
    ];
    for v in &scn.victims {
        expected.push(format!("world/victims/{}", v.name));
    }
    for e in &scn.exits {
        expected.push(format!("world/exits/{}", e.name));
    }
    for g in scn.goals() {
        expected.push(format!("world/policy/{}/value", g.name));
        expected.push(format!("world/policy/{}/arrows", g.name));
    }
    for r in &scn.robots {
        for p in [
            "world/robots/{}",
            "world/robots/{}/trail",
            "world/robots/{}/sensor",
            "state/{}/phase",
            "state/{}/yield",
            "metrics/speed/{}",
            "metrics/wall_clearance/{}",
        ] {
            expected.push(p.replace("{}", &r.name));
        }
    }
    for i in 0..scn.robots.len() {
        for j in i + 1..scn.robots.len() {
            expected.push(format!(
                "metrics/separation/{}-{}",
                scn.robots[i].name, scn.robots[j].name
            ));
        }
    }
    for e in &expected {
        assert!(
            summary.contains(&format!("/{e} "))
                || summary.contains(&format!("/{e}\n"))
                || summary.contains(&format!("{e} ")),
            "entity {e} missing from `rerun rrd print`:\n{}",
            &summary[..summary.len().min(4000)]
        );
    }

    // One robot position per frame the robot was in the building (compared with the in-memory
    // run of the same seed), plus one colour/label update when it exits.
    let mut frames: BTreeMap<usize, u64> = BTreeMap::new();
    for f in &mem.frames {
        for r in &f.robots {
            *frames.entry(r.index).or_default() += 1;
        }
    }
    for (k, r) in scn.robots.iter().enumerate() {
        let n = frames.get(&k).copied().unwrap_or(0);
        assert!(n > 100, "{} has frames", r.name);
        let rows = rows_with(
            rerun,
            &file,
            &format!("world/robots/{}", r.name),
            "Points3D:positions",
        );
        assert_eq!(
            rows, n,
            "positions of world/robots/{}: one per frame",
            r.name
        );
        let exits = rows_with(
            rerun,
            &file,
            &format!("world/robots/{}", r.name),
            "Points3D:colors",
        ) - rows;
        assert_eq!(
            exits,
            u64::from(report.robots[k].rescued),
            "one exit update of {}",
            r.name
        );
        let speed = rows_with(
            rerun,
            &file,
            &format!("metrics/speed/{}", r.name),
            "Scalars:scalars",
        );
        assert_eq!(speed, n, "one speed sample per frame of {}", r.name);
        let trail = rows_with(
            rerun,
            &file,
            &format!("world/robots/{}/trail", r.name),
            "LineStrips3D:strips",
        );
        assert!(
            trail >= n / TRAIL_EVERY && trail <= n / TRAIL_EVERY + 3,
            "{}: {trail} trail rows for {n} frames",
            r.name
        );
    }
}

#[test]
fn plans_and_blueprint_without_mission() {
    let scn = Scenario::paper().expect("paper scenario");
    let plans = Plans::solve(&scn).expect("plans");
    for (k, p) in plans.victims.iter().chain(plans.exits.iter()).enumerate() {
        let (s, cells) = arrow_cells(p, k);
        let n = cells.len();
        assert!(
            n <= MAX_ARROWS && n > 100,
            "{}: {n} arrows at stride {s}",
            p.name
        );
        assert!(
            cells.iter().all(|&i| !p.mdp.is_blocked(i)),
            "arrows only on admissible cells"
        );
    }
    let (rec, storage) = rerun::RecordingStreamBuilder::new("rescue-sim")
        .memory()
        .expect("memory stream");
    log_plans(&rec, &scn, &plans).expect("log plans");
    blueprint(&scn).send(&rec).expect("blueprint");
    rec.flush_blocking().expect("flush");
    assert!(storage.take().len() > 3);
}

/// Planned coordination in the viewer: every robot's route in the joint plan is logged (at t = 0),
/// and a line to the robot it holds for each time a robot starts holding.
#[test]
fn planned_mission_rrd_has_routes_and_hold_lines() {
    let rerun = rerun_cli();
    let scn =
        Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/office.toml"))
            .expect("office");
    let plans = Plans::solve(&scn).expect("plans");
    let mut mem = MemoryRecorder::default();
    Mission::new(&scn, &plans, MissionOptions::default()).run(&mut mem);
    let dir = common::tempdir().expect("tempdir");
    let file = dir.path().join("office.rrd");
    record(&scn, &plans, &file);
    run(Command::new(rerun).args(["rrd", "verify"]).arg(&file));
    let mut held = 0;
    for (k, r) in scn.robots.iter().enumerate() {
        let route = rows_with(
            rerun,
            &file,
            &format!("world/routes/{}", r.name),
            "LineStrips3D:strips",
        );
        assert_eq!(route, 1, "one route of {} (no replan here)", r.name);
        let holds = mem
            .events
            .iter()
            .filter(
                |e| matches!(e.kind, rescue_sim::sim::EventKind::Hold { robot, .. } if robot == k),
            )
            .count() as u64;
        let lines = rows_with(
            rerun,
            &file,
            &format!("world/robots/{}/yields_to", r.name),
            "LineStrips3D:strips",
        );
        assert!(
            lines <= holds,
            "{}: {lines} hold lines for {holds} holds",
            r.name
        );
        if holds > 0 {
            assert!(
                lines > 0,
                "{} held {holds} times but no line was logged",
                r.name
            );
        }
        held += holds;
    }
    assert!(held > 0, "the office crossing makes some robot hold");
}

/// A mission whose building changes: the map is logged again on the timeline at each change
/// (a collapse, a failed robot's rubble), and a victim found late gets its entity.
#[test]
fn changing_building_rrd_relogs_the_map_and_adds_late_victims() {
    let rerun = rerun_cli();
    let mut scn =
        Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/rescue.toml"))
            .expect("rescue");
    // On the cell centres (pinned, in case the default changes), where seed 1 gets every
    // victim out: on lanes r3 breaks down on its way to v3 and v3 stays in (README, "rescue").
    scn.sim.coord_graph = rescue_sim::scenario::CoordGraphKind::Centres;
    let plans = Plans::solve(&scn).expect("plans");
    let dir = common::tempdir().expect("tempdir");
    let file = dir.path().join("rescue.rrd");
    let report = record(&scn, &plans, &file);
    assert!(report.success, "{:?}", report.failure);
    run(Command::new(rerun).args(["rrd", "verify"]).arg(&file));
    // The start, the collapse at 45 s and r3's rubble at 160 s.
    assert_eq!(rows_with(rerun, &file, "world/map", "GridMap:data"), 3);
    assert!(rows_with(rerun, &file, "world/victims/v9", "Points3D:positions") > 1);
}
