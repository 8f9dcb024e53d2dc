//! Golden missions: the reports (every field but wall time), the trajectories and the event
//! streams of a fixed set of missions, recorded before the mission was redesigned (issue 18),
//! must stay the same bit for bit. The set: the paper scenario (reactive rule), the project's
//! maps (office, corridor, door, rescue with events), the generated floors with events of
//! `tests/data/regressions`, and generated floors of every family with 2 to 32 robots and
//! random events (`tests/data/golden/`, made by `scripts/gen_golden_cases.py`).
//!
//! `RESCUE_SIM_BLESS=1 cargo test --release --test golden_missions` writes
//! `tests/data/golden/expected.json` anew; do that only for a change that is meant to move a
//! mission, say so in the commit, and list what moved in `tests/data/golden/CHANGES.md`.

use std::path::{Path, PathBuf};

use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{Event, EventKind, Frame, Mission, MissionOptions, MissionReport, Recorder};
use serde_json::{json, Value};

/// The cases: a scenario (`None`: the embedded paper scenario) and the seeds it runs.
fn cases() -> Vec<(String, Option<PathBuf>, Vec<u64>)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut out = vec![("paper".to_string(), None, vec![1, 2, 3])];
    for (name, seeds) in [
        ("maps/office.toml", vec![1, 2]),
        ("maps/corridor.toml", vec![1, 2]),
        ("maps/door.toml", vec![1]),
        ("maps/rescue.toml", vec![1, 2]),
    ] {
        out.push((name.to_string(), Some(root.join(name)), seeds));
    }
    for dir in ["tests/data/regressions", "tests/data/golden"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .unwrap_or_else(|e| panic!("{dir}: {e}"))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        for f in files {
            let name = format!("{dir}/{}", f.file_name().unwrap().to_string_lossy());
            out.push((name, Some(f), vec![1, 7]));
        }
    }
    out
}

/// FNV-1a over what a mission shows: every frame's robots (index, position, velocity bits) and
/// every event (its JSON, the wall-clock milliseconds of a re-solve left out).
struct Digest {
    frames: u64,
    events: u64,
    frame_count: u64,
    event_count: u64,
}

impl Default for Digest {
    fn default() -> Self {
        Self {
            frames: 0xcbf2_9ce4_8422_2325,
            events: 0xcbf2_9ce4_8422_2325,
            frame_count: 0,
            event_count: 0,
        }
    }
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0100_0000_01b3);
    }
}

impl Recorder for Digest {
    fn frame(&mut self, f: &Frame) {
        self.frame_count += 1;
        fnv(&mut self.frames, &f.step.to_le_bytes());
        fnv(&mut self.frames, &f.time.to_bits().to_le_bytes());
        for r in &f.robots {
            fnv(&mut self.frames, &(r.index as u64).to_le_bytes());
            for x in r.position.iter().chain(&r.velocity) {
                fnv(&mut self.frames, &x.to_bits().to_le_bytes());
            }
        }
        for v in f.victims.iter().flatten() {
            for x in v {
                fnv(&mut self.frames, &x.to_bits().to_le_bytes());
            }
        }
    }
    fn event(&mut self, e: &Event) {
        self.event_count += 1;
        let mut e = e.clone();
        match &mut e.kind {
            EventKind::Resolved { millis, .. } => *millis = 0.0,
            // Its wording may change (issue 18); that it is infeasible may not.
            EventKind::Failure { reason } if reason.starts_with("infeasible:") => {
                *reason = "infeasible:".to_string()
            }
            _ => {}
        }
        fnv(
            &mut self.events,
            serde_json::to_string(&e).unwrap().as_bytes(),
        );
    }
}

fn run(scn: &Scenario, plans: &Plans, seed: u64) -> Value {
    let mut d = Digest::default();
    let report: MissionReport = Mission::new(
        scn,
        plans,
        MissionOptions {
            seed: Some(seed),
            ..Default::default()
        },
    )
    .run(&mut d);
    let mut r = serde_json::to_value(&report).unwrap();
    r.as_object_mut().unwrap().remove("wall_time_s");
    let r = exact(r);
    json!({
        "report": r,
        "frames": format!("{:016x}", d.frames),
        "events": format!("{:016x}", d.events),
        "frame_count": d.frame_count,
        "event_count": d.event_count,
    })
}

/// `v` with every floating-point number as the text of its exact value (Rust prints the
/// shortest text that reads back to the same bits; serde_json's own reading may be off by an
/// ulp, which would hide or invent a difference).
fn exact(v: Value) -> Value {
    match v {
        Value::Number(n) if n.is_f64() => Value::String(format!("{:?}", n.as_f64().unwrap())),
        Value::Array(a) => Value::Array(a.into_iter().map(exact).collect()),
        Value::Object(o) => Value::Object(o.into_iter().map(|(k, v)| (k, exact(v))).collect()),
        v => v,
    }
}

/// Whether `got` holds every key of `want` with the same value (new keys may be added to a
/// report); an `infeasible:` failure may be worded anew (issue 18).
fn same(want: &Value, got: &Value, path: &str, diffs: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(w), Value::Object(g)) => {
            for (k, wv) in w {
                match g.get(k) {
                    Some(gv) => same(wv, gv, &format!("{path}.{k}"), diffs),
                    None => diffs.push(format!("{path}.{k}: missing")),
                }
            }
        }
        (Value::Array(w), Value::Array(g)) if w.len() == g.len() => {
            for (i, (wv, gv)) in w.iter().zip(g).enumerate() {
                same(wv, gv, &format!("{path}[{i}]"), diffs);
            }
        }
        (Value::String(w), Value::String(g))
            if w.starts_with("infeasible:") && g.starts_with("infeasible:") => {}
        _ if want == got => {}
        _ => diffs.push(format!("{path}: want {want}, got {got}")),
    }
}

fn expected_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/golden/expected.json")
}

#[test]
fn golden_missions_are_unchanged() {
    use rayon::prelude::*;
    let cases = cases();
    assert!(cases.len() >= 24, "{} cases", cases.len());
    let results: Vec<(String, Value)> = cases
        .par_iter()
        .flat_map_iter(|(name, path, seeds)| {
            let scn = match path {
                None => Scenario::paper(),
                Some(p) => Scenario::load(p),
            }
            .unwrap_or_else(|e| panic!("{name}: {e}"));
            let plans = Plans::solve(&scn).unwrap_or_else(|e| panic!("{name}: {e}"));
            seeds
                .iter()
                .map(|&s| (format!("{name}#{s}"), run(&scn, &plans, s)))
                .collect::<Vec<_>>()
        })
        .collect();
    let got: serde_json::Map<String, Value> = results.into_iter().collect();
    if std::env::var_os("RESCUE_SIM_BLESS").is_some() {
        let text = serde_json::to_string_pretty(&Value::Object(got)).unwrap();
        std::fs::write(expected_path(), text + "\n").unwrap();
        return;
    }
    let text = std::fs::read_to_string(expected_path()).expect("tests/data/golden/expected.json");
    let want: serde_json::Map<String, Value> = serde_json::from_str(&text).unwrap();
    let mut diffs = Vec::new();
    for (k, w) in &want {
        match got.get(k) {
            Some(g) => same(w, g, k, &mut diffs),
            None => diffs.push(format!("{k}: case missing")),
        }
    }
    for k in got.keys().filter(|k| !want.contains_key(*k)) {
        diffs.push(format!("{k}: not in expected.json (bless it)"));
    }
    assert!(
        diffs.is_empty(),
        "{} differences:\n{}",
        diffs.len(),
        diffs.join("\n")
    );
}
