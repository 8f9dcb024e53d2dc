//! What the command line prints: the mission table keeps its columns aligned however long its
//! cells (a robot of capacity 5 that rescues 5 victims), and the event log speaks the one text
//! of each event ([`rescue_sim::sim::Event::display`]).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{MemoryRecorder, Mission, MissionOptions, Names};

const ROOM: &str = "\
########################
#......................#
#......................#
#......................#
#......................#
#......................#
#......................#
#......................#
#......................#
#......................#
#......................#
########################
";

/// A room with one robot of capacity 5, five victims and an exit, written into `dir`.
fn five_victims(dir: &Path) -> PathBuf {
    std::fs::write(dir.join("room.txt"), ROOM).unwrap();
    let mut toml = String::from(
        "name = \"five\"\n[map]\nfile = \"room.txt\"\nresolution = 1.0\n\
         [planner]\nmodel = \"shortest\"\n[tasks]\nassignment = \"optimal\"\n\
         [sim]\nseed = 1\ntime_limit = 600\n\
         [[robots]]\nname = \"r1\"\nstart = [4.5, 5.5]\ncapacity = 5\n\
         [[exits]]\nname = \"exit\"\nposition = [2.5, 2.5]\n",
    );
    for (k, p) in [
        [8.5, 8.5],
        [12.5, 3.5],
        [16.5, 8.5],
        [20.5, 3.5],
        [20.5, 8.5],
    ]
    .iter()
    .enumerate()
    {
        toml += &format!(
            "[[victims]]\nname = \"v{}\"\nposition = [{}, {}]\n",
            k + 1,
            p[0],
            p[1]
        );
    }
    let path = dir.join("five.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

/// Runs `rescue-sim ARGS`: exit code, stdout, stderr.
fn cli(args: &[&std::ffi::OsStr]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rescue-sim"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The cells of a table line, split at runs of two or more spaces: (first char, end) of each.
fn spans(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        while i < b.len() && b[i] == b' ' {
            i += 1;
        }
        let start = i;
        while i < b.len() && !(b[i] == b' ' && b.get(i + 1) == Some(&b' ')) {
            i += 1;
        }
        if i > start {
            out.push((start, i));
        }
    }
    out
}

#[test]
fn the_mission_table_stays_aligned_when_a_robot_rescues_five_victims() {
    let dir = common::tempdir().unwrap();
    let scn = five_victims(dir.path());
    let (code, out, err) = cli(&["run".as_ref(), scn.as_os_str()]);
    assert_eq!(code, 0, "{out}{err}");
    let lines: Vec<&str> = out.lines().collect();
    let h = lines
        .iter()
        .position(|l| l.trim_start().starts_with("robot ") && l.contains("first pick-up"))
        .unwrap_or_else(|| panic!("no table header in\n{out}"));
    let (header, row) = (lines[h], lines[h + 1]);
    let (hs, rs) = (spans(header), spans(row));
    let victims = rs.get(2).map_or("", |&(a, b)| &row[a..b]);
    assert_eq!(victims.split(", ").count(), 5, "{out}");
    assert_eq!(hs.len(), 11, "{header:?}");
    assert_eq!(rs.len(), 11, "{row:?}");
    assert_eq!(header.len(), row.len(), "\n{header}\n{row}");
    // Text columns (robot, rescued, victims) start together, numbers end together.
    for (k, (a, b)) in hs.iter().zip(&rs).enumerate() {
        if k < 3 {
            assert_eq!(a.0, b.0, "column {k} starts apart:\n{header}\n{row}");
        } else {
            assert_eq!(a.1, b.1, "column {k} ends apart:\n{header}\n{row}");
        }
    }
}

/// `run --events` prints each event's one text (`Event::log_line`), with the names of victims
/// found during the mission: on the rescue floor (a collapse, a late victim, a failure) its lines
/// are those of the same mission run here, the re-solve times (wall clock) aside.
#[test]
fn the_event_log_is_the_events_one_text() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/rescue.toml");
    let scn = Scenario::load(&path).unwrap();
    let plans = Plans::solve(&scn).unwrap();
    let mut mem = MemoryRecorder::default();
    let report = Mission::new(&scn, &plans, MissionOptions::default()).run(&mut mem);
    let mut names = Names::of(&scn);
    let wall_clock = |l: &String| l.contains("plans solved again in");
    let want: Vec<String> = mem
        .events
        .iter()
        .map(|e| {
            names.note(e);
            e.log_line(&names)
        })
        .filter(|l| !wall_clock(l))
        .collect();
    let (code, out, err) = cli(&["run".as_ref(), path.as_os_str(), "--events".as_ref()]);
    assert_eq!(code, i32::from(!report.success), "{out}{err}");
    let got: Vec<String> = err
        .lines()
        .map(str::to_string)
        .filter(|l| !wall_clock(l))
        .collect();
    assert_eq!(got, want);
    // The late victim is named in the events after it was found.
    assert!(
        got.iter().any(|l| l.contains("picked up victim v9")),
        "{got:#?}"
    );
}
