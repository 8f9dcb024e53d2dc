//! `--web`: the Rerun web viewer served by `rescue-sim view`, and a study's page, checked over
//! HTTP and in a real browser.
//!
//! The browser is Debian's headless Chromium driven by Selenium (`scripts/web_screenshot.py`),
//! every host but the loopback blocked. `scripts/test.sh` installs it first
//! (`scripts/ensure-browser.sh`); without it these tests fail, they do not skip. The
//! screenshots are checked here again, by their pixels: the 2D view must show the building's
//! inflated band and walls in the colours rescue-sim logs them.
#![cfg(feature = "web")]

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use common::{run, text};

/// A `rescue-sim ... --web` process, killed when dropped.
struct Served {
    child: Child,
    /// `127.0.0.1:PORT`.
    host: String,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `rescue-sim ARGS` in `dir` and waits for the URL it prints on stdout.
fn serve(args: &[&str], dir: &Path) -> Served {
    serve_from(args, dir, false)
}

/// As [`serve`], the URL read from stderr (`run --web` keeps stdout for the report).
fn serve_from(args: &[&str], dir: &Path, stderr: bool) -> Served {
    let mut cmd = common::bin();
    cmd.args(args).current_dir(dir);
    if stderr {
        cmd.stdout(Stdio::null()).stderr(Stdio::piped());
    } else {
        cmd.stdout(Stdio::piped()).stderr(Stdio::inherit());
    }
    let mut child = cmd.spawn().expect("the binary starts");
    let out: Box<dyn Read + Send> = if stderr {
        Box::new(child.stderr.take().expect("stderr"))
    } else {
        Box::new(child.stdout.take().expect("stdout"))
    };
    let mut reader = BufReader::new(out);
    let mut line = String::new();
    while !line.contains("http://") {
        line.clear();
        assert!(
            reader.read_line(&mut line).expect("a line") > 0,
            "no URL printed"
        );
    }
    // Keep reading what it prints (a closed pipe would end it with SIGPIPE, as Unix tools end).
    std::thread::spawn(move || std::io::copy(&mut reader, &mut std::io::sink()));
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"));
    let host = url
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_string();
    assert!(host.starts_with("127.0.0.1:"), "{host}");
    Served { child, host }
}

/// An HTTP/1.0 GET: status, headers (lower-case names), body.
fn get(host: &str, path: &str) -> (u16, Vec<(String, String)>, Vec<u8>) {
    get_as(host, host, path)
}

/// [`get`] with the Host header `as_host`.
fn get_as(host: &str, as_host: &str, path: &str) -> (u16, Vec<(String, String)>, Vec<u8>) {
    let mut s = TcpStream::connect(host).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: {as_host}\r\n\r\n").unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).expect("read");
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a header");
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let mut lines = head.lines();
    let status: u16 = lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|c| c.parse().ok())
        .expect("a status");
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    (status, headers, raw[split + 4..].to_vec())
}

fn header<'a>(h: &'a [(String, String)], name: &str) -> Option<&'a str> {
    h.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
}

/// A paper recording in `dir`.
fn paper_recording(dir: &Path) -> PathBuf {
    let out = run(&["run", "--save", "paper.rrd"], dir);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    dir.join("paper.rrd")
}

/// The Python of the browser test's venv (`scripts/ensure-browser.sh`).
fn browser_python() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let py = std::env::var_os("RESCUE_SIM_WEB_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target/web-venv"))
        .join("bin/python");
    assert!(
        py.is_file() && Path::new("/usr/bin/chromium").is_file(),
        "the browser test needs Chromium and Selenium: run scripts/ensure-browser.sh (scripts/test.sh does)"
    );
    py
}

/// Runs `scripts/web_screenshot.py MODE URL OUT`; its JSON lines and whether it succeeded.
fn screenshot(mode: &str, url: &str, out: &Path) -> (bool, String) {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/web_screenshot.py");
    let o = Command::new(browser_python())
        .arg(script)
        .args([mode, url])
        .arg(out)
        .args(["--timeout", "150"])
        .output()
        .expect("python runs");
    (
        o.status.success(),
        format!("{}{}", text(&o.stdout), text(&o.stderr)),
    )
}

/// The shares of the 2D view's pixels in the inflated band's cyan and the walls' black, read
/// from the PNG here (independently of the script's own check).
fn building_shares(png: &Path) -> (f64, f64) {
    let img = image::open(png).expect("a PNG").to_rgb8();
    let (w, h) = img.dimensions();
    let (mut cyan, mut black, mut n) = (0u32, 0u32, 0u32);
    for y in ((h as f64 * 0.07) as u32..(h as f64 * 0.70) as u32).step_by(3) {
        for x in (0..(w as f64 * 0.66) as u32).step_by(3) {
            let [r, g, b] = img.get_pixel(x, y).0;
            n += 1;
            if (180..=215).contains(&r) && g >= 240 && b >= 240 {
                cyan += 1;
            } else if r < 30 && g < 30 && b < 30 {
                black += 1;
            }
        }
    }
    (cyan as f64 / n as f64, black as f64 / n as f64)
}

fn assert_building_drawn(png: &Path, log: &str) {
    let (cyan, black) = building_shares(png);
    assert!(
        cyan >= 0.02 && black >= 0.02,
        "{}: the building is not drawn (cyan {cyan:.3}, black {black:.3} of the 2D view)\n{log}",
        png.display()
    );
}

#[test]
fn view_web_serves_the_viewer_the_recording_and_nothing_else() {
    let d = common::tempdir().unwrap();
    paper_recording(d.path());
    let s = serve(&["view", "paper.rrd", "--web", "--web-port", "0"], d.path());

    let (code, h, _) = get(&s.host, "/");
    assert_eq!(code, 302);
    let to = header(&h, "location").expect("a redirect");
    assert!(
        to.starts_with("/viewer/?url=http://127.0.0.1:") && to.ends_with("/recordings/paper.rrd"),
        "{to}"
    );

    let (code, h, body) = get(&s.host, "/viewer/");
    assert_eq!(code, 200);
    assert!(header(&h, "content-type").unwrap().starts_with("text/html"));
    assert!(text(&body).contains("re_viewer.js"));

    let (code, h, body) = get(&s.host, "/viewer/re_viewer_bg.wasm");
    assert_eq!(code, 200);
    assert_eq!(header(&h, "content-type"), Some("application/wasm"));
    assert_eq!(&body[..4], b"\0asm", "a WebAssembly module");
    assert!(body.len() > 10_000_000, "{} bytes", body.len());

    let (code, h, body) = get(&s.host, "/recordings/paper.rrd");
    assert_eq!(code, 200);
    assert_eq!(header(&h, "access-control-allow-origin"), Some("*"));
    assert_eq!(body, std::fs::read(d.path().join("paper.rrd")).unwrap());

    // Bound to the loopback, a page of another name (DNS rebinding) is refused.
    let port = s.host.rsplit(':').next().unwrap();
    assert_eq!(
        get_as(
            &s.host,
            &format!("evil.example:{port}"),
            "/recordings/paper.rrd"
        )
        .0,
        403
    );
    assert_eq!(
        get_as(
            &s.host,
            &format!("localhost:{port}"),
            "/recordings/paper.rrd"
        )
        .0,
        200
    );
    for bad in [
        "/recordings/../paper.rrd",
        "/recordings/%2e%2e/paper.rrd",
        "/paper.rrd",
        "/recordings/other.rrd",
        "/viewer/../../Cargo.toml",
    ] {
        assert_eq!(get(&s.host, bad).0, 404, "{bad}");
    }
}

#[test]
fn a_recording_served_by_view_web_is_drawn_in_chromium() {
    let d = common::tempdir().unwrap();
    paper_recording(d.path());
    let s = serve(&["view", "paper.rrd", "--web", "--web-port", "0"], d.path());
    let png = d.path().join("viewer.png");
    let (ok, log) = screenshot("viewer", &format!("http://{}/", s.host), &png);
    assert!(ok, "{log}");
    assert_building_drawn(&png, &log);
    if let Some(keep) = std::env::var_os("RESCUE_SIM_KEEP_SCREENSHOTS") {
        std::fs::copy(&png, Path::new(&keep).join("web_viewer.png")).unwrap();
    }
}

/// A study whose first point fails (a 100 s time limit: the mission ends at 99.99999999999561 s,
/// which JSON does not read back exactly), the second succeeds.
const STUDY: &str = r#"
name = "web"
seeds = 2
[scenario]
paper = true
[grid]
sim.time_limit = [100, 300]
[[plot]]
x = "sim.time_limit"
"#;

#[test]
fn a_sweeps_page_lists_its_points_plots_and_recordings_and_opens_them_in_chromium() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("study.toml"), STUDY).unwrap();
    let out = run(
        &[
            "sweep",
            "study.toml",
            "--out",
            "o",
            "--record-failures",
            "1",
        ],
        p,
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let html = std::fs::read_to_string(p.join("o/index.html")).unwrap();
    // Point 0 failed twice; one recording of it (K = 1), none of point 1.
    assert!(p.join("o/recordings/p0-s1.rrd").is_file());
    assert!(!p.join("o/recordings/p0-s2.rrd").exists());
    assert!(html.contains("href=\"recordings/p0-s1.rrd\""), "{html}");
    assert!(html.contains("rescue-sim view DIR --web"), "{html}");
    assert!(html.contains("failed: "), "{html}");
    // The re-run is the recorded run (a regression: a time read back from JSON was taken for
    // a different run).
    assert!(!html.contains("differs"), "{html}");
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "offline: {html}"
    );

    let s = serve(&["view", "o", "--web", "--web-port", "0"], p);
    let (code, h, _) = get(&s.host, "/");
    assert_eq!(code, 200);
    assert!(header(&h, "content-type").unwrap().starts_with("text/html"));
    assert_eq!(get(&s.host, "/recordings/p0-s1.rrd").0, 200);
    let (code, h, _) = get(&s.host, "/records.jsonl");
    assert_eq!(code, 200);
    assert_eq!(
        header(&h, "access-control-allow-origin"),
        None,
        "only recordings are shared"
    );
    assert_eq!(get(&s.host, "/../study.toml").0, 404);

    let png = p.join("page.png");
    let (ok, log) = screenshot("page", &format!("http://{}/", s.host), &png);
    assert!(ok, "{log}");
    let found: serde_json::Value = serde_json::from_str(log.lines().next().unwrap()).unwrap();
    assert_eq!(found["summary_rows"], 2, "{log}");
    assert!(found["plots"].as_u64().unwrap() >= 1, "{log}");
    assert_eq!(found["plots_loaded"], found["plots"], "{log}");
    let link = found["recording_links"][0].as_str().unwrap();
    assert!(
        link.contains("/viewer/?url=") && link.contains("p0-s1.rrd"),
        "{link}"
    );
    assert_building_drawn(&p.join("page-viewer.png"), &log);
    if let Some(keep) = std::env::var_os("RESCUE_SIM_KEEP_SCREENSHOTS") {
        std::fs::copy(&png, Path::new(&keep).join("web_study.png")).unwrap();
        std::fs::copy(
            p.join("page-viewer.png"),
            Path::new(&keep).join("web_study_recording.png"),
        )
        .unwrap();
    }
}

#[test]
fn merge_writes_the_page_and_records_failures_only_from_its_own_study() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("study.toml"), STUDY).unwrap();
    for i in 0..2 {
        let shard = format!("{i}/2");
        let out = run(
            &[
                "sweep",
                "study.toml",
                "--out",
                "s",
                "--shard",
                &shard,
                "--no-wall-time",
            ],
            p,
        );
        assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    }
    let shards = ["s/records-0-of-2.jsonl", "s/records-1-of-2.jsonl"];
    // Without --study: the page, no recordings.
    let mut args = vec!["merge", "--out", "m"];
    args.extend(shards);
    let out = run(&args, p);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let html = std::fs::read_to_string(p.join("m/index.html")).unwrap();
    assert!(html.contains("<table id=\"summary\">") && !p.join("m/recordings").exists());

    // With the study: recordings of point 0.
    let mut args = vec!["merge", "--out", "m2", "--study", "study.toml"];
    args.extend(shards);
    let out = run(&args, p);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(p.join("m2/recordings/p0-s1.rrd").is_file());
    assert!(p.join("m2/recordings/p0-s2.rrd").is_file());

    // A study folder without a page (an older rescue-sim's): `view --web` makes it from the
    // records, the plots and the recordings there.
    std::fs::remove_file(p.join("m2/index.html")).unwrap();
    let s = serve(&["view", "m2", "--web", "--web-port", "0"], p);
    let (code, _, body) = get(&s.host, "/");
    assert_eq!(code, 200);
    let page = text(&body);
    assert!(page.contains("<table id=\"summary\">"), "{page}");
    assert!(page.contains("href=\"recordings/p0-s2.rrd\""), "{page}");
    assert!(page.contains("sim_time_limit_success.png"), "{page}");
    drop(s);

    // Another study: refused, nothing recorded.
    std::fs::write(p.join("other.toml"), STUDY.replace("300", "301")).unwrap();
    let mut args = vec!["merge", "--out", "m3", "--study", "other.toml"];
    args.extend(shards);
    let out = run(&args, p);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("other.toml") && err.contains("not run from this study"),
        "{err}"
    );
    assert!(!p.join("m3/recordings").exists());
}

#[test]
fn bad_input_to_web_exits_2_naming_the_problem() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    paper_recording(p);
    std::fs::write(p.join("notes.rrd"), "hello").unwrap();
    std::fs::create_dir(p.join("empty")).unwrap();
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let cases: Vec<(Vec<&str>, String)> = vec![
        (
            vec!["view", "missing.rrd", "--web"],
            "missing.rrd: cannot open".into(),
        ),
        (
            vec!["view", "Cargo.toml", "--web"],
            "not a Rerun recording (.rrd)".into(),
        ),
        (
            vec!["view", "notes.rrd", "--web"],
            "notes.rrd: not a Rerun recording".into(),
        ),
        (
            vec!["view", "empty", "--web"],
            "empty: no study here".into(),
        ),
        (vec!["view", "empty"], "empty: no study here".into()),
        (
            vec!["view", "paper.rrd", "--web", "--web-port", &port],
            format!("port {port} is in use"),
        ),
        (
            vec!["run", "--web", "--web-port", &port, "--time-limit", "1"],
            format!("port {port} is in use"),
        ),
        (
            vec!["run", "--web", "--grpc-port", &port, "--time-limit", "1"],
            format!("port {port} is in use"),
        ),
        (
            vec!["run", "--web", "--spawn"],
            "give --web or one of --spawn".into(),
        ),
        (
            vec![
                "run",
                "--web",
                "--web-port",
                "47011",
                "--grpc-port",
                "47011",
            ],
            "must differ".into(),
        ),
        (
            vec!["run", "--web", "--server-memory-limit", "lots"],
            "--server-memory-limit".into(),
        ),
        (
            vec![
                "view",
                "paper.rrd",
                "--web",
                "--bind",
                "10.254.254.254",
                "--web-port",
                "0",
            ],
            "not an address of this machine".into(),
        ),
    ];
    std::fs::write(p.join("Cargo.toml"), "[package]").unwrap();
    for (args, want) in cases {
        let out = run(&args, p);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&want), "{args:?}: {err:?} should say {want:?}");
    }
    drop(taken);
}

/// `run --web`: the page opens the viewer on Rerun's gRPC stream; a viewer that connects after
/// the mission still gets all of it (the server keeps it); Ctrl-C then ends the process with
/// the mission's exit code, and `--save` beside it wrote a whole recording.
#[test]
fn run_web_streams_live_keeps_serving_and_exits_with_the_missions_code() {
    let d = common::tempdir().unwrap();
    let p = d.path();
    let mut s = serve_from(
        &[
            "run",
            "--web",
            "--web-port",
            "0",
            "--speed",
            "100",
            "--save",
            "live.rrd",
        ],
        p,
        true,
    );
    let (code, h, _) = get(&s.host, "/");
    assert_eq!(code, 302);
    let to = header(&h, "location").unwrap().to_string();
    assert!(
        to.starts_with("/viewer/?url=rerun%2Bhttp://127.0.0.1:") && to.ends_with("/proxy"),
        "{to}"
    );
    // The paper mission takes 117 s simulated, about 1.2 s at speed 100: the viewer below
    // connects after it.
    std::thread::sleep(Duration::from_secs(3));
    let png = p.join("live.png");
    let (ok, log) = screenshot("viewer", &format!("http://{}/", s.host), &png);
    assert!(ok, "{log}");
    assert_building_drawn(&png, &log);
    assert_eq!(
        s.child.try_wait().unwrap(),
        None,
        "still serving after the mission"
    );
    // SAFETY: a signal to our own child process.
    unsafe {
        libc::kill(s.child.id() as i32, libc::SIGINT);
    }
    let status = s.child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "the mission's code, not 130");
    let rrd = p.join("live.rrd");
    assert!(std::fs::metadata(&rrd).unwrap().len() > 100_000);
    rescue_sim::app::recording::check_recording(&rrd).unwrap();
}
