//! Records files that a study continues or refuses: `--resume` of a batch or a sweep cut short
//! (a partial last line, a subset of the runs; JSONL and CSV) against the uninterrupted run,
//! headers that do not match, and the real Ctrl-C path (SIGINT to the binary, exit 130, then
//! `--resume`).

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use rescue_sim::study::records;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rescue-sim"));
    c.env("RESCUE_SIM_LOG_EVERY", "0");
    c
}

fn run(args: &[&str], dir: &Path) -> Output {
    bin()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs and expects `code`; returns stdout.
fn expect(args: &[&str], dir: &Path, code: i32) -> String {
    let out = run(args, dir);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    text(&out.stdout)
}

/// Header line(s) and record lines of a records file.
fn split(path: &Path) -> (Vec<String>, Vec<String>) {
    let t = std::fs::read_to_string(path).unwrap();
    let n = if t.starts_with("# ") { 2 } else { 1 };
    let lines: Vec<String> = t.lines().map(str::to_string).collect();
    (lines[..n].to_vec(), lines[n..].to_vec())
}

fn sorted(mut v: Vec<String>) -> Vec<String> {
    v.sort();
    v
}

/// Writes `head`, the record lines `keep` picks, and the first half of `cut` with no newline.
fn write_cut(path: &Path, head: &[String], recs: &[String], keep: &[usize], cut: usize) {
    let mut t = String::new();
    for l in head.iter().chain(keep.iter().map(|&i| &recs[i])) {
        t.push_str(l);
        t.push('\n');
    }
    let c = &recs[cut];
    t.push_str(&c[..c.len() / 2]);
    std::fs::write(path, t).unwrap();
}

const BATCH: [&str; 6] = [
    "batch",
    "--seeds",
    "6",
    "--no-wall-time",
    "--set",
    "sim.heading_sigma_deg=20",
];

fn batch(extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = BATCH.iter().map(|s| s.to_string()).collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn a_resumed_batch_equals_the_uninterrupted_one_in_jsonl_and_csv() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    for fmt in ["jsonl", "csv"] {
        let full = format!("full.{fmt}");
        let part = format!("part.{fmt}");
        let a = batch(&["--records", full.as_str(), "--format", fmt, "--json"]);
        let whole = expect(&strs(&a), p, 0);
        let (head, recs) = split(&p.join(&full));
        assert_eq!(recs.len(), 6, "{fmt}");
        // Cut short: a subset of the runs (not a prefix) and half a line.
        write_cut(&p.join(&part), &head, &recs, &[1, 4], 2);
        let a = batch(&[
            "--records",
            part.as_str(),
            "--format",
            fmt,
            "--json",
            "--resume",
        ]);
        let out = run(&strs(&a), p);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{fmt}: {err}");
        assert!(err.contains("cut a partial last line"), "{fmt}: {err}");
        assert!(err.contains("resuming after the 2 runs"), "{fmt}: {err}");
        // The summary covers every run and equals the uninterrupted run's.
        let x: serde_json::Value = serde_json::from_str(&whole).unwrap();
        let y: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(x, y, "{fmt}");
        assert_eq!(y["runs"], 6, "{fmt}");
        let (head2, recs2) = split(&p.join(&part));
        assert_eq!(head2, head, "{fmt}");
        assert_eq!(sorted(recs2), sorted(recs.clone()), "{fmt}");
        assert!(std::fs::read_to_string(p.join(&part))
            .unwrap()
            .ends_with('\n'));
        // Resuming a complete file runs nothing and gives the same summary.
        let again = expect(&strs(&a), p, 0);
        assert_eq!(
            serde_json::from_str::<serde_json::Value>(&again).unwrap(),
            x
        );
        assert_eq!(split(&p.join(&part)).1.len(), 6, "{fmt}");
    }
}

#[test]
fn a_resumed_sweep_writes_the_tables_of_the_uninterrupted_one() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    std::fs::write(
        p.join("study.toml"),
        "name = \"tiny\"\nseeds = 2\n[scenario]\npaper = true\n[grid]\nsim.heading_sigma_deg = [0, 30]\n",
    )
    .unwrap();
    expect(
        &["sweep", "study.toml", "--out", "a", "--no-wall-time"],
        p,
        0,
    );
    let (head, recs) = split(&p.join("a/records.jsonl"));
    assert_eq!(recs.len(), 4);
    std::fs::create_dir(p.join("b")).unwrap();
    write_cut(&p.join("b/records.jsonl"), &head, &recs, &[3], 0);
    let args = [
        "sweep",
        "study.toml",
        "--out",
        "b",
        "--no-wall-time",
        "--resume",
    ];
    expect(&args, p, 0);
    for f in ["summary.md", "summary.csv"] {
        let a = std::fs::read_to_string(p.join("a").join(f)).unwrap();
        let b = std::fs::read_to_string(p.join("b").join(f)).unwrap();
        assert_eq!(a, b, "{f}");
    }
    assert_eq!(
        sorted(split(&p.join("b/records.jsonl")).1),
        sorted(recs.clone())
    );
    // Another grid is another header: refused, the file untouched.
    let before = std::fs::read(p.join("b/records.jsonl")).unwrap();
    std::fs::write(
        p.join("study.toml"),
        "name = \"tiny\"\nseeds = 2\n[scenario]\npaper = true\n[grid]\nsim.heading_sigma_deg = [0, 40]\n",
    )
    .unwrap();
    let out = run(&args, p);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("records.jsonl:1:") && err.contains("cannot resume: the header's points"),
        "{err}"
    );
    assert_eq!(std::fs::read(p.join("b/records.jsonl")).unwrap(), before);
}

#[test]
fn resume_refuses_a_header_that_does_not_match_naming_the_field() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    let maps = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps");
    for f in ["paper.toml", "paper.txt"] {
        std::fs::copy(maps.join(f), p.join(f)).unwrap();
    }
    let with = |seeds: &'static str, extra: &[&'static str], resume: bool| {
        let mut a = vec!["batch", "paper.toml", "--seeds", seeds, "--no-wall-time"];
        a.extend(["--records", "r.jsonl"]);
        a.extend(extra);
        if resume {
            a.push("--resume");
        }
        a
    };
    expect(&with("2", &[], false), p, 0);
    let (head, recs) = split(&p.join("r.jsonl"));
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            with("3", &[], true),
            "the header's seeds is 2, this invocation's is 3",
        ),
        (
            with("2", &["--first-seed", "5"], true),
            "the header's first_seed is 1",
        ),
        (
            with("2", &["--shard", "0/2"], true),
            "the header's shard is 0/1",
        ),
        (
            with("2", &["--set", "sim.safety=false"], true),
            "the header's points",
        ),
        (
            with("2", &["--format", "csv"], true),
            "the file is jsonl, this invocation writes csv",
        ),
    ];
    for (args, needle) in &cases {
        let out = run(args, p);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("r.jsonl:1:") && err.contains(needle),
            "{args:?}: {err}"
        );
    }
    // The same arguments on a changed scenario file: the fingerprint.
    let toml = std::fs::read_to_string(p.join("paper.toml")).unwrap();
    std::fs::write(
        p.join("paper.toml"),
        toml.replace("time_limit = 900.0", "time_limit = 800.0"),
    )
    .unwrap();
    let out = run(&with("2", &[], true), p);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("scenario and plans fingerprint"), "{err}");
    // Refused files are left as they were.
    assert_eq!(split(&p.join("r.jsonl")), (head, recs));
    // --resume needs a records file.
    let out = run(&["batch", "--seeds", "1", "--resume"], p);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("--records"),
        "{}",
        text(&out.stderr)
    );
}

/// Waits until `path` holds at least `n` complete lines (at most a minute).
fn wait_for_lines(path: &Path, n: usize) {
    for _ in 0..12_000 {
        let k = std::fs::read_to_string(path).map_or(0, |t| t.matches('\n').count());
        if k >= n {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    panic!("{} never reached {n} lines", path.display());
}

fn interrupt(child: &std::process::Child) {
    // SAFETY: kill(2) with a valid signal on our own child process.
    let r = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    assert_eq!(r, 0, "kill failed");
}

#[test]
fn ctrl_c_in_a_batch_prints_the_summary_keeps_complete_runs_and_resume_finishes_it() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    let args = [
        "batch",
        "--seeds",
        "60",
        "--jobs",
        "1",
        "--no-wall-time",
        "--records",
        "r.jsonl",
    ];
    let child = bin()
        .args(args)
        .current_dir(p)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The header and two runs, then Ctrl-C.
    wait_for_lines(&p.join("r.jsonl"), 3);
    interrupt(&child);
    let out = child.wait_with_output().unwrap();
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(130), "{so}{se}");
    assert!(
        so.contains("rescue-sim batch:") && so.contains("  runs "),
        "{so}"
    );
    assert!(
        se.contains("interrupted: ")
            && se.contains("holds complete runs only")
            && se.contains("--resume"),
        "{se}"
    );
    let t = std::fs::read_to_string(p.join("r.jsonl")).unwrap();
    assert!(t.ends_with('\n'), "a partial last line: {t}");
    let held = records::read(&p.join("r.jsonl")).unwrap().records.len();
    assert!((2..60).contains(&held), "{held} runs held");
    assert!(so.contains(&format!("  runs {held},")), "{so}");
    // No interrupted run is recorded as a failure.
    assert!(!t.contains("interrupted at"), "{t}");
    let mut resume = args.to_vec();
    resume.extend(["--resume", "--json"]);
    let resumed = expect(&resume, p, 0);
    let whole = expect(
        &["batch", "--seeds", "60", "--no-wall-time", "--json"],
        p,
        0,
    );
    let x: serde_json::Value = serde_json::from_str(&whole).unwrap();
    let y: serde_json::Value = serde_json::from_str(&resumed).unwrap();
    assert_eq!(x, y);
    assert_eq!(y["runs"], 60);
}

#[test]
fn ctrl_c_in_a_run_ends_the_mission_with_exit_130() {
    let d = common::tempdir().unwrap();
    // Paced at real time, the paper mission takes minutes; Ctrl-C after a second.
    let child = bin()
        .args(["run", "--speed", "1"])
        .current_dir(d.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1000));
    interrupt(&child);
    let out = child.wait_with_output().unwrap();
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(130), "{so}{se}");
    assert!(
        so.contains("FAILED") && so.contains("interrupted at"),
        "{so}"
    );
}
