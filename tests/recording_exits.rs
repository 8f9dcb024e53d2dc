//! The .rrd is complete however the program ends: success, a failed mission, Ctrl-C.
//! Needs `rerun` 0.36.3 on PATH (`scripts/ensure-rerun-cli.sh`, which CI runs).
mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn verify(path: &std::path::Path) -> String {
    let out = Command::new("rerun").args(["rrd", "verify"]).arg(path).output().unwrap_or_else(|e| {
        panic!("the `rerun` command is missing ({e}): run scripts/ensure-rerun-cli.sh to install rerun-sdk==0.36.3")
    });
    assert!(
        out.status.success(),
        "rerun rrd verify {} failed:\n{}\n{}",
        path.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let print = Command::new("rerun")
        .args(["rrd", "print", "-vvv"])
        .arg(path)
        .output()
        .unwrap();
    assert!(print.status.success(), "rerun rrd print failed");
    String::from_utf8_lossy(&print.stdout).into_owned()
}

#[test]
fn failed_mission_still_writes_a_complete_recording() {
    let dir = common::tempdir().unwrap();
    let rrd = dir.path().join("short.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_rescue-sim"))
        .args(["run", "--time-limit", "20", "--save"])
        .arg(&rrd)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "a failed mission exits 1: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("FAILED"));
    let text = verify(&rrd);
    assert!(
        text.contains("world/robots/r1"),
        "no robot in the recording"
    );
    assert!(
        text.contains("time limit"),
        "the failure is not in the event log"
    );
}

#[test]
fn ctrl_c_ends_the_run_and_finishes_the_recording() {
    let dir = common::tempdir().unwrap();
    let rrd = dir.path().join("interrupted.rrd");
    // Paced at 20x, the paper mission takes about 6 s of wall time: interrupt it after 1.5 s.
    let child = Command::new(env!("CARGO_BIN_EXE_rescue-sim"))
        .args(["run", "--speed", "20", "--save"])
        .arg(&rrd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let start = Instant::now();
    let out = child.wait_with_output().unwrap();
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "the run did not stop on Ctrl-C"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(130),
        "an interrupted run exits 130: {stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("interrupted"), "{stdout}");
    let text = verify(&rrd);
    assert!(
        text.contains("world/robots/r2"),
        "no robot in the recording"
    );
    assert!(
        text.contains("interrupted"),
        "the interruption is not in the event log"
    );
}

/// With `[sensing]` the recording also carries each robot's lidar returns and the team's
/// belief map, and stays valid.
#[test]
fn a_recording_with_lidars_has_scans_and_the_belief() {
    let dir = common::tempdir().unwrap();
    let rrd = dir.path().join("lidar.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_rescue-sim"))
        .args(["run", "--set", "sensing.beams=180", "--save"])
        .arg(&rrd)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let print = verify(&rrd);
    for entity in [
        "/world/belief",
        "/world/robots/r1/scan",
        "/world/robots/r2/scan",
    ] {
        assert!(
            print.contains(entity),
            "{entity} missing from the recording"
        );
    }
}
