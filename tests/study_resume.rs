//! Records files that a study continues or refuses: forged headers given to `merge` (overflow,
//! absurd counts), `--resume` of a batch or a sweep cut short (a partial last line, a subset of
//! the runs; JSONL and CSV) against the uninterrupted run, headers that do not match, and the
//! real Ctrl-C path (SIGINT to the binary, exit 130, then `--resume`; a second Ctrl-C; `run`'s
//! exit 130 is checked in recording_exits.rs).

mod common;

use std::path::Path;
use std::process::Stdio;

use rescue_sim::study::records;

use common::{bin, run, text};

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
        // Killed before its header was whole: started afresh.
        let head_only = format!("head.{fmt}");
        std::fs::write(p.join(&head_only), &head[0][..10]).unwrap();
        let a = batch(&[
            "--records",
            head_only.as_str(),
            "--format",
            fmt,
            "--json",
            "--resume",
        ]);
        let out = run(&strs(&a), p);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        assert!(text(&out.stderr).contains("nothing to resume"));
        assert_eq!(
            serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap(),
            x
        );
        let (h, r) = split(&p.join(&head_only));
        assert_eq!((h, r.len()), (head.clone(), 6), "{fmt}");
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
    // The same text on a changed map file (a cell of its top wall opened): the fingerprint too.
    std::fs::write(p.join("paper.toml"), &toml).unwrap();
    expect(&with("2", &[], true), p, 0);
    let map = std::fs::read_to_string(p.join("paper.txt")).unwrap();
    assert_eq!(&map[50..51], "#");
    std::fs::write(
        p.join("paper.txt"),
        format!("{}.{}", &map[..50], &map[51..]),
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

/// The header of a real one-point batch file with `edit` applied to its JSON, then the record
/// lines of its first `keep` seeds (JSONL; CSV: any `keep`); in CSV when `csv`.
fn forge(p: &Path, name: &str, csv: bool, keep: usize, edit: &dyn Fn(&mut serde_json::Value)) {
    let src = if csv { "real.csv" } else { "real.jsonl" };
    let (head, mut recs) = split(&p.join(src));
    // Runs finish in any order; keep the first seeds.
    let seed = |l: &String| {
        let v: serde_json::Value = serde_json::from_str(l).unwrap_or_default();
        v["seed"].as_u64().unwrap_or(u64::MAX)
    };
    recs.sort_by_key(seed);
    let json = head[0].strip_prefix("# ").unwrap_or(&head[0]);
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    edit(&mut v);
    let mut t = if csv {
        format!("# {v}\n{}\n", head[1])
    } else {
        format!("{v}\n")
    };
    for l in &recs[..keep] {
        t.push_str(l);
        t.push('\n');
    }
    std::fs::write(p.join(name), t).unwrap();
}

#[test]
fn merge_refuses_forged_header_counts_and_never_walks_the_runs_they_claim() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    for f in ["real.jsonl", "real.csv"] {
        let fmt = f.rsplit('.').next().unwrap();
        expect(
            &[
                "batch",
                "--seeds",
                "2",
                "--no-wall-time",
                "--records",
                f,
                "--format",
                fmt,
            ],
            p,
            0,
        );
    }
    let big = serde_json::json!(u64::MAX / 2);
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "last_seed",
            Box::new(|v: &mut serde_json::Value| v["first_seed"] = serde_json::json!(u64::MAX)),
            "the last seed would pass 2^64 - 1",
        ),
        (
            "points_x_seeds",
            Box::new(move |v: &mut serde_json::Value| {
                v["seeds"] = big.clone();
                v["points"] = serde_json::json!([[], [], []]);
            }),
            "3 points x 9223372036854775807 seeds: more than 4294967296 runs",
        ),
        (
            "absurd_seeds",
            Box::new(|v: &mut serde_json::Value| v["seeds"] = serde_json::json!(1u64 << 40)),
            "more than 4294967296 runs",
        ),
        (
            "no_seeds",
            Box::new(|v: &mut serde_json::Value| v["seeds"] = serde_json::json!(0)),
            "needs at least one",
        ),
        (
            "no_points",
            Box::new(|v: &mut serde_json::Value| v["points"] = serde_json::json!([])),
            "needs at least one",
        ),
        (
            "shard",
            Box::new(|v: &mut serde_json::Value| {
                v["shard"] = serde_json::json!({"index": 3, "count": 3})
            }),
            "shard 3/3",
        ),
    ];
    for csv in [false, true] {
        for (name, edit, needle) in &cases {
            let file = format!("{name}.{}", if csv { "csv" } else { "jsonl" });
            forge(p, &file, csv, 0, edit.as_ref());
            let out = run(&["merge", &file], p);
            let err = text(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{file}: {err}");
            assert!(!err.contains("panicked"), "{file}: {err}");
            assert!(
                err.contains(&format!("{file}:1: header: ")) && err.contains(needle),
                "{file}: {err}"
            );
        }
    }
    // The largest study a header may claim, one run held: counted, not walked or listed.
    forge(p, "huge.jsonl", false, 1, &|v: &mut serde_json::Value| {
        v["seeds"] = serde_json::json!(1u64 << 32);
        v["shard"] = serde_json::json!({"index": 0, "count": 1u64 << 31});
    });
    let out = run(&["merge", "huge.jsonl"], p);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("4294967295 of 4294967296 runs are missing")
            && err.contains("point 0 seed 2")
            && err.contains("0/2147483648 (1 runs), 1/2147483648 (2 runs)")
            && err.contains("and 2147483638 more shards"),
        "{err}"
    );
    let out = run(&["merge", "--allow-missing", "--json", "huge.jsonl"], p);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["runs"], 1);
}

#[test]
fn a_study_file_or_batch_of_absurd_size_is_refused_before_it_is_expanded() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    // 100^6 points (10^12), refused before the grid is built.
    let axis: Vec<String> = (0..100).map(|i| i.to_string()).collect();
    let axis = axis.join(", ");
    let mut study = "seeds = 1\n[scenario]\npaper = true\n[grid]\n".to_string();
    for k in [
        "heading_sigma_deg",
        "speed_sigma",
        "yield_distance",
        "coord_margin",
        "watchdog",
        "time_limit",
    ] {
        study.push_str(&format!("sim.{k} = [{axis}]\n"));
    }
    std::fs::write(p.join("huge.toml"), study).unwrap();
    let out = run(&["sweep", "huge.toml", "--out", "o"], p);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("huge.toml: grid: 1000000000000 points"),
        "{err}"
    );
    std::fs::write(
        p.join("long.toml"),
        "seeds = 4294967296\n[scenario]\npaper = true\n[grid]\nsim.safety = [true, false]\n",
    )
    .unwrap();
    let out = run(&["sweep", "long.toml", "--out", "o"], p);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("long.toml: seeds: 2 points x 4294967296 seeds: more than 4294967296 runs"),
        "{err}"
    );
    let out = run(&["batch", "--seeds", "4294967297"], p);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("more than 4294967296 runs"), "{err}");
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
fn a_second_ctrl_c_ends_the_process_at_once() {
    let d = common::tempdir().unwrap();
    // Paced at 1/1000 of real time, a physics step takes 17 s of wall time: the first Ctrl-C
    // ends the mission only after the step it waits for, the second ends the process now,
    // before any report is printed.
    let child = bin()
        .args(["run", "--speed", "0.001"])
        .current_dir(d.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1000));
    interrupt(&child);
    std::thread::sleep(std::time::Duration::from_millis(200));
    interrupt(&child);
    let out = child.wait_with_output().unwrap();
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(130), "{so}{se}");
    assert!(se.contains("Ctrl-C again quits at once"), "{se}");
    assert!(!so.contains("rescue-sim:"), "the report was printed: {so}");
}
