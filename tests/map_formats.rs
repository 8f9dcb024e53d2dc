//! Map file formats: the vendored real maps load with the published figures, and every kind of
//! malformed file gives an error naming the file and the place.
mod common;

use std::path::{Path, PathBuf};

use common::{maps_dir, XorShift};
use rescue_sim::map::{
    load_map, Cell, CellCounts, CellIndex, LoadOptions, MapError, OccupancyGrid,
};

fn write(dir: &Path, name: &str, content: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

fn load(p: &Path) -> Result<OccupancyGrid, MapError> {
    load_map(p, &LoadOptions::default())
}

/// Loads `p`, expects an error, and checks its message contains the file name and `needles`.
fn err_msg(p: &Path, needles: &[&str]) -> MapError {
    let e = match load(p) {
        Ok(g) => panic!(
            "{} loaded ({} x {}) but should fail",
            p.display(),
            g.width(),
            g.height()
        ),
        Err(e) => e,
    };
    let msg = e.to_string();
    let name = p.file_name().unwrap().to_str().unwrap();
    assert!(msg.contains(name), "message {msg:?} does not name {name}");
    for n in needles {
        assert!(msg.contains(n), "message {msg:?} does not contain {n:?}");
    }
    e
}

fn parse_pos(e: &MapError) -> (usize, usize) {
    match e {
        MapError::Parse { line, column, .. } => (*line, *column),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

fn counts(free: usize, occupied: usize, unknown: usize) -> CellCounts {
    CellCounts {
        free,
        occupied,
        unknown,
    }
}

// ---------------------------------------------------------------------------------------------
// The vendored real maps (figures from PROVENANCE.md).

#[test]
fn movingai_vendored_maps_match_provenance() {
    let root = maps_dir();
    // (file, W, H, passable `.` count); the rest is blocked, nothing unknown.
    let table: [(&str, usize, usize, usize); 8] = [
        ("room-64-64-8.map", 64, 64, 3232),
        ("maze-32-32-4.map", 32, 32, 790),
        ("maze-128-128-2.map", 128, 128, 10858),
        ("den312d.map", 65, 81, 2445),
        ("random-64-64-20.map", 64, 64, 3270),
        ("warehouse-10-20-10-2-1.map", 161, 63, 5699),
        ("den520d.map", 256, 257, 28178),
        ("brc202d.map", 530, 481, 43151),
    ];
    let mut on_disk: Vec<String> = std::fs::read_dir(root.join("movingai"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".map"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = table.iter().map(|t| t.0.to_string()).collect();
    listed.sort();
    assert_eq!(
        on_disk, listed,
        "the folder holds exactly the 8 maps of PROVENANCE.md"
    );

    let opts = LoadOptions {
        resolution: 0.25,
        origin: [-3.0, 7.5],
        ..Default::default()
    };
    for (name, w, h, free) in table {
        let p = root.join("movingai").join(name);
        let g = load_map(&p, &opts).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((g.width(), g.height()), (w, h), "{name}");
        assert_eq!(g.counts(), counts(free, w * h - free, 0), "{name}");
        assert_eq!(g.resolution(), 0.25);
        assert_eq!(g.origin(), [-3.0, 7.5]);

        // Orientation: the first map row of the file is the grid's top row.
        let text = std::fs::read_to_string(&p).unwrap();
        let first_row = text.lines().nth(4).unwrap();
        for (col, ch) in first_row.chars().enumerate() {
            let want = if ch == '.' {
                Cell::Free
            } else {
                Cell::Occupied
            };
            assert_eq!(
                g.get(CellIndex { col, row: h - 1 }),
                want,
                "{name} col {col}"
            );
        }
    }
}

/// (yaml, W, H, free, occupied, unknown, resolution, origin) of a ROS map.
type RosRow = (
    &'static str,
    usize,
    usize,
    usize,
    usize,
    usize,
    f64,
    [f64; 2],
);

#[test]
fn ros_vendored_maps_match_provenance() {
    let root = maps_dir();
    let table: [RosRow; 5] = [
        (
            "turtlebot3_world/map.yaml",
            384,
            384,
            7903,
            870,
            138683,
            0.05,
            [-10.0, -10.0],
        ),
        (
            "willow_garage_2010/willow-2010-02-18-0.10.yaml",
            566,
            608,
            109207,
            544,
            234377,
            0.1,
            [0.0, 0.0],
        ),
        (
            "willow_full_navigation_stage/willow-full.yaml",
            584,
            526,
            134715,
            6961,
            165508,
            0.1,
            [0.0, 0.0],
        ),
        (
            "fetch_4_26_15/4_26_15.yaml",
            1029,
            1146,
            389199,
            32973,
            757062,
            0.05,
            [-25.367399, -15.544381],
        ),
        (
            "ipa_office_2014/map.yaml",
            864,
            1280,
            114418,
            7535,
            983967,
            0.05,
            [-35.2, -32.0],
        ),
    ];
    let mut yamls = Vec::new();
    for d in std::fs::read_dir(root.join("ros")).unwrap() {
        let d = d.unwrap().path();
        for f in std::fs::read_dir(&d).unwrap() {
            let f = f.unwrap().path();
            if f.extension().is_some_and(|e| e == "yaml") {
                yamls.push(
                    f.strip_prefix(root.join("ros"))
                        .unwrap()
                        .to_str()
                        .unwrap()
                        .to_string(),
                );
            }
        }
    }
    yamls.sort();
    let mut listed: Vec<String> = table.iter().map(|t| t.0.to_string()).collect();
    listed.sort();
    assert_eq!(
        yamls, listed,
        "the folder holds exactly the 5 yaml maps of PROVENANCE.md"
    );

    // LoadOptions must be ignored for yaml maps.
    let opts = LoadOptions {
        resolution: 9.0,
        origin: [100.0, 100.0],
        ..Default::default()
    };
    for (name, w, h, free, occ, unk, res, origin) in table {
        let g = load_map(&root.join("ros").join(name), &opts).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((g.width(), g.height()), (w, h), "{name}");
        assert_eq!(g.counts(), counts(free, occ, unk), "{name}");
        assert_eq!(g.resolution(), res, "{name}");
        assert_eq!(g.origin(), origin, "{name}");
    }
}

// ---------------------------------------------------------------------------------------------
// ASCII .txt

#[test]
fn ascii_orientation_geometry_crlf_and_trailing_lines() {
    let dir = common::tempdir().unwrap();
    let opts = LoadOptions {
        resolution: 0.5,
        origin: [1.0, -2.0],
        ..Default::default()
    };
    for (name, text) in [
        ("lf.txt", "#..\n.@.\n...\n.#.\n"),
        ("crlf.txt", "#..\r\n.@.\r\n...\r\n.#.\r\n"),
        ("no_final_newline.txt", "#..\n.@.\n...\n.#."),
        ("trailing_empty.txt", "#..\n.@.\n...\n.#.\n\n\r\n\n"),
    ] {
        let p = write(dir.path(), name, text);
        let g = load_map(&p, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((g.width(), g.height()), (3, 4), "{name}");
        assert_eq!(g.counts(), counts(9, 3, 0), "{name}");
        // First line is the top: '#' at the top-left, '#' of the last line at (1, 0).
        assert_eq!(
            g.get(CellIndex { col: 0, row: 3 }),
            Cell::Occupied,
            "{name}"
        );
        assert_eq!(
            g.get(CellIndex { col: 1, row: 2 }),
            Cell::Occupied,
            "{name}"
        );
        assert_eq!(
            g.get(CellIndex { col: 1, row: 0 }),
            Cell::Occupied,
            "{name}"
        );
        assert_eq!(g.get(CellIndex { col: 0, row: 0 }), Cell::Free, "{name}");
        assert_eq!(g.resolution(), 0.5);
        assert_eq!(g.origin(), [1.0, -2.0]);
        assert_eq!(g.extent(), [1.0, -2.0, 2.5, 0.0]);
    }
}

#[test]
fn ascii_bad_character_names_line_and_column() {
    let dir = common::tempdir().unwrap();
    let p = write(
        dir.path(),
        "paper.txt",
        "....................\n....................\n................x...\n",
    );
    let e = err_msg(&p, &[]);
    let msg = e.to_string();
    assert!(
        msg.ends_with("paper.txt:3:17: unexpected character 'x' (expected '.', '#' or '@')"),
        "{msg}"
    );
    // Spaces and tabs are characters too; a stray CR inside a line is reported escaped.
    let p = write(dir.path(), "tab.txt", "..\n.\t\n");
    assert_eq!(parse_pos(&err_msg(&p, &["'\\t'"])), (2, 2));
    let p = write(dir.path(), "cr.txt", "..\n\r..\n");
    assert_eq!(parse_pos(&err_msg(&p, &["'\\r'"])), (2, 1));
    // Non-ASCII is reported as a character, with a column counted in characters.
    let p = write(dir.path(), "utf8.txt", "...\n.é.\n");
    assert_eq!(parse_pos(&err_msg(&p, &["'é'"])), (2, 2));
    // Invalid UTF-8.
    let p = write(dir.path(), "bytes.txt", b"...\n..\xff\n".as_slice());
    assert_eq!(parse_pos(&err_msg(&p, &["UTF-8"])), (2, 3));
    // A MovingAI file with the wrong extension gets a hint.
    let p = write(
        dir.path(),
        "octile.txt",
        "type octile\nheight 1\nwidth 1\nmap\n.\n",
    );
    err_msg(&p, &[":1:1:", ".map extension"]);
}

#[test]
fn ascii_ragged_rows_and_empty_files() {
    let dir = common::tempdir().unwrap();
    let p = write(dir.path(), "short.txt", "....\n....\n..\n....\n");
    let e = err_msg(&p, &["short.txt:3:3:", "row has 2 cells, expected 4"]);
    assert_eq!(parse_pos(&e), (3, 3));
    let p = write(dir.path(), "long.txt", "....\n.....\n");
    err_msg(&p, &["long.txt:2:5:", "row has 5 cells, expected 4"]);
    let p = write(dir.path(), "hole.txt", "....\n\n....\n");
    err_msg(&p, &["hole.txt:2:1:", "row has 0 cells, expected 4"]);
    for (name, text) in [("empty.txt", ""), ("blank.txt", "\n\n\r\n")] {
        let p = write(dir.path(), name, text);
        err_msg(&p, &["empty"]);
    }
}

// ---------------------------------------------------------------------------------------------
// Format selection, I/O errors, geometry options.

#[test]
fn unknown_extension_missing_file_and_bad_options() {
    let dir = common::tempdir().unwrap();
    for name in ["map.pgm", "map.png", "map", "map.json"] {
        let p = write(dir.path(), name, "...\n");
        assert!(
            matches!(load(&p), Err(MapError::UnknownFormat { .. })),
            "{name}"
        );
    }
    // The extension is matched case-insensitively.
    let p = write(dir.path(), "UPPER.TXT", "..\n");
    assert_eq!(load(&p).unwrap().width(), 2);

    for name in ["missing.txt", "missing.map", "missing.yaml"] {
        let p = dir.path().join(name);
        match load(&p) {
            Err(MapError::Io { path, source }) => {
                assert_eq!(path, p);
                assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("{name}: expected an Io error, got {other:?}"),
        }
    }

    let p = write(dir.path(), "ok.txt", "..\n");
    for opts in [
        LoadOptions {
            resolution: 0.0,
            origin: [0.0, 0.0],
            ..Default::default()
        },
        LoadOptions {
            resolution: f64::NAN,
            origin: [0.0, 0.0],
            ..Default::default()
        },
        LoadOptions {
            resolution: 1.0,
            origin: [f64::INFINITY, 0.0],
            ..Default::default()
        },
    ] {
        let e = load_map(&p, &opts).unwrap_err();
        assert!(e.to_string().contains("ok.txt"), "{e}");
    }
}

// ---------------------------------------------------------------------------------------------
// MovingAI .map

fn octile(h: usize, w: usize, rows: &str) -> String {
    format!("type octile\nheight {h}\nwidth {w}\nmap\n{rows}")
}

#[test]
fn movingai_characters_orientation_and_header_order() {
    let dir = common::tempdir().unwrap();
    let p = write(dir.path(), "all.map", octile(2, 7, ".GS@OTW\n@......\n"));
    let g = load(&p).unwrap();
    assert_eq!((g.width(), g.height()), (7, 2));
    assert_eq!(g.counts(), counts(9, 5, 0));
    let top: Vec<Cell> = (0..7).map(|col| g.get(CellIndex { col, row: 1 })).collect();
    use Cell::{Free as F, Occupied as O};
    assert_eq!(top, [F, F, F, O, O, O, O]);
    assert_eq!(g.get(CellIndex { col: 0, row: 0 }), O);

    let p = write(
        dir.path(),
        "swapped.map",
        "type octile\r\nwidth 3\r\nheight 1\r\nmap\r\n.@.\r\n\r\n",
    );
    let g = load(&p).unwrap();
    assert_eq!((g.width(), g.height()), (3, 1));
}

#[test]
fn movingai_header_errors_name_the_line() {
    let dir = common::tempdir().unwrap();
    let cases: [(&str, String, (usize, usize), &str); 11] = [
        ("empty.map", String::new(), (1, 1), "empty"),
        (
            "type.map",
            "typ octile\nheight 1\nwidth 1\nmap\n.\n".into(),
            (1, 1),
            "type octile",
        ),
        (
            "tiled.map",
            "type tiled\nheight 1\nwidth 1\nmap\n.\n".into(),
            (1, 6),
            "'tiled'",
        ),
        (
            "noheight.map",
            "type octile\nheigth 1\nwidth 1\nmap\n.\n".into(),
            (2, 1),
            "height",
        ),
        (
            "badnum.map",
            "type octile\nheight x\nwidth 1\nmap\n.\n".into(),
            (2, 8),
            "positive",
        ),
        (
            "zero.map",
            "type octile\nheight 1\nwidth 0\nmap\n.\n".into(),
            (3, 7),
            "positive",
        ),
        (
            "extra.map",
            "type octile\nheight 1 2\nwidth 1\nmap\n.\n".into(),
            (2, 8),
            "height",
        ),
        (
            "twice.map",
            "type octile\nheight 1\nheight 1\nmap\n.\n".into(),
            (3, 1),
            "twice",
        ),
        (
            "nomap.map",
            "type octile\nheight 1\nwidth 1\nmaps\n.\n".into(),
            (4, 1),
            "'map'",
        ),
        (
            "cut.map",
            "type octile\nheight 1\n".into(),
            (3, 1),
            "header",
        ),
        (
            "neg.map",
            "type octile\nheight -4\nwidth 1\nmap\n.\n".into(),
            (2, 8),
            "positive",
        ),
    ];
    for (name, text, pos, needle) in cases {
        let p = write(dir.path(), name, text);
        let e = err_msg(&p, &[needle]);
        assert_eq!(parse_pos(&e), pos, "{name}: {e}");
    }
}

#[test]
fn movingai_row_count_width_and_character_errors() {
    let dir = common::tempdir().unwrap();
    let p = write(dir.path(), "few.map", octile(3, 2, "..\n..\n"));
    let e = err_msg(&p, &["few.map:7:1:", "2 rows", "height 3"]);
    assert_eq!(parse_pos(&e), (7, 1));
    let p = write(dir.path(), "many.map", octile(1, 2, "..\n..\n"));
    err_msg(&p, &["many.map:6:1:", "more rows", "height 1"]);
    let p = write(dir.path(), "narrow.map", octile(2, 3, "...\n..\n"));
    err_msg(&p, &["narrow.map:6:3:", "row has 2 cells", "width 3"]);
    let p = write(dir.path(), "wide.map", octile(2, 3, "....\n...\n"));
    err_msg(&p, &["wide.map:5:4:", "row has 4 cells", "width 3"]);
    let p = write(dir.path(), "char.map", octile(2, 3, "...\n.#.\n"));
    err_msg(&p, &["char.map:6:2:", "'#'"]);
    let p = write(dir.path(), "header_only.map", octile(2, 3, ""));
    err_msg(&p, &["header_only.map:5:1:", "0 rows"]);
    // Absurd header sizes are errors, not allocations.
    let p = write(
        dir.path(),
        "huge_w.map",
        octile(1, 999_999_999_999_999, ".\n"),
    );
    err_msg(
        &p,
        &[
            "huge_w.map:2:1:",
            "exceeds the cell budget",
            "999999999999999 x 1",
        ],
    );
    let p = write(dir.path(), "overflow.map", octile(1 << 40, 1 << 40, ".\n"));
    err_msg(&p, &["overflow.map:2:1:", "exceeds the cell budget"]);
    // Within the budget, a header that the rows contradict names the row.
    let p = write(dir.path(), "wide.map", octile(1, 1000, ".\n"));
    err_msg(&p, &["wide.map:5:2:", "row has 1 cells"]);
}

// ---------------------------------------------------------------------------------------------
// ROS yaml + images

/// P5 bytes for `w x h` pixels.
fn p5(w: usize, h: usize, maxval: u32, px: &[u8]) -> Vec<u8> {
    let mut v = format!("P5\n# CREATOR: test\n{w} {h}\n{maxval}\n").into_bytes();
    v.extend_from_slice(px);
    v
}

fn yaml(image: &str, extra: &str) -> String {
    format!(
        "image: {image}\nresolution: 0.1\norigin: [-1.5, 2.0, 0.0]\nnegate: 0\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}"
    )
}

/// Row 0 of the image (top) is 0 (black, occupied), 254 (free), 205 (unknown); row 1 all free.
const PX: [u8; 6] = [0, 254, 205, 254, 254, 254];

#[test]
fn ros_yaml_pgm_trinary_geometry_and_orientation() {
    let dir = common::tempdir().unwrap();
    write(dir.path(), "a.pgm", p5(3, 2, 255, &PX));
    let p = write(dir.path(), "a.yaml", yaml("./a.pgm", ""));
    let g = load_map(
        &p,
        &LoadOptions {
            resolution: 7.0,
            origin: [3.0, 3.0],
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!((g.width(), g.height()), (3, 2));
    assert_eq!(g.resolution(), 0.1);
    assert_eq!(g.origin(), [-1.5, 2.0]);
    assert_eq!(g.counts(), counts(4, 1, 1));
    assert_eq!(g.get(CellIndex { col: 0, row: 1 }), Cell::Occupied);
    assert_eq!(g.get(CellIndex { col: 2, row: 1 }), Cell::Unknown);
    assert_eq!(g.get(CellIndex { col: 0, row: 0 }), Cell::Free);

    // Comments, quotes, key order, defaults, and a subfolder image all work.
    std::fs::create_dir(dir.path().join("img")).unwrap();
    write(dir.path(), "img/b.pgm", p5(3, 2, 255, &PX));
    let p = write(
        dir.path(),
        "b.yaml",
        "# a comment\n\norigin: [ -1.5 , 2.0, -0.0 ]  # trailing comment\n\
         image: \"img/b.pgm\"\r\nresolution: 1e-1\nmode: 'trinary'\n",
    );
    let g = load(&p).unwrap();
    assert_eq!(g.counts(), counts(4, 1, 1));
    assert_eq!(g.origin(), [-1.5, 2.0]);
}

#[test]
fn ros_negate_scale_and_raw_modes() {
    let dir = common::tempdir().unwrap();
    write(dir.path(), "a.pgm", p5(3, 2, 255, &PX));
    // negate: p = v / 255: 0 is free, 254 occupied, 205 (p = 0.804) occupied.
    let p = write(
        dir.path(),
        "neg.yaml",
        "image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n",
    );
    let g = load(&p).unwrap();
    assert_eq!(g.counts(), counts(1, 5, 0));
    assert_eq!(g.get(CellIndex { col: 0, row: 1 }), Cell::Free);
    // scale classifies like trinary.
    let p = write(dir.path(), "scale.yaml", yaml("a.pgm", "mode: scale\n"));
    assert_eq!(load(&p).unwrap().counts(), counts(4, 1, 1));
    // raw: the value is the occupancy in percent.
    write(
        dir.path(),
        "raw.pgm",
        p5(6, 1, 255, &[0, 19, 20, 64, 65, 100]),
    );
    write(dir.path(), "raw2.pgm", p5(3, 1, 255, &[101, 254, 255]));
    let p = write(dir.path(), "raw.yaml", yaml("raw.pgm", "mode: raw\n"));
    let g = load(&p).unwrap();
    let row: Vec<Cell> = (0..6).map(|col| g.get(CellIndex { col, row: 0 })).collect();
    use Cell::{Free as F, Occupied as O, Unknown as U};
    assert_eq!(row, [F, F, U, U, O, O]);
    let p = write(dir.path(), "raw2.yaml", yaml("raw2.pgm", "mode: raw\n"));
    assert_eq!(load(&p).unwrap().counts(), counts(0, 0, 3));
}

#[test]
fn ros_yaml_errors_name_key_and_line() {
    let dir = common::tempdir().unwrap();
    write(dir.path(), "a.pgm", p5(3, 2, 255, &PX));
    let base = "image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n";
    let cases: Vec<(&str, String, &[&str])> = vec![
        (
            "unknown.yaml",
            format!("{base}colour: red\n"),
            &[":4:1:", "unknown key 'colour'"],
        ),
        (
            "yaw.yaml",
            "image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\n".into(),
            &[":3:16:", "yaw", "0.5"],
        ),
        (
            "dup.yaml",
            format!("{base}resolution: 0.2\n"),
            &[":4:1:", "duplicate key 'resolution'", "line 2"],
        ),
        (
            "noimage.yaml",
            "resolution: 0.1\norigin: [0, 0, 0]\n".into(),
            &["missing required key 'image'"],
        ),
        (
            "nores.yaml",
            "image: a.pgm\norigin: [0, 0, 0]\n".into(),
            &["missing required key 'resolution'"],
        ),
        (
            "noorigin.yaml",
            "image: a.pgm\nresolution: 0.1\n".into(),
            &["missing required key 'origin'"],
        ),
        (
            "res0.yaml",
            "image: a.pgm\nresolution: 0\norigin: [0, 0, 0]\n".into(),
            &[":2:13:", "resolution", "> 0"],
        ),
        (
            "resneg.yaml",
            "image: a.pgm\nresolution: -0.1\norigin: [0, 0, 0]\n".into(),
            &[":2:13:", "> 0"],
        ),
        (
            "resnan.yaml",
            "image: a.pgm\nresolution: .nan\norigin: [0, 0, 0]\n".into(),
            &[":2:13:", "number"],
        ),
        (
            "resinf.yaml",
            "image: a.pgm\nresolution: inf\norigin: [0, 0, 0]\n".into(),
            &[":2:13:", "finite"],
        ),
        (
            "resstr.yaml",
            "image: a.pgm\nresolution: \"0.1\"\norigin: [0, 0, 0]\n".into(),
            &[":2:13:", "quoted"],
        ),
        (
            "resword.yaml",
            "image: a.pgm\nresolution: fine\norigin: [0, 0, 0]\n".into(),
            &[":2:13:", "'fine'"],
        ),
        (
            "origin2.yaml",
            "image: a.pgm\nresolution: 0.1\norigin: [0, 0]\n".into(),
            &[":3:9:", "3 numbers"],
        ),
        (
            "originnum.yaml",
            "image: a.pgm\nresolution: 0.1\norigin: 0\n".into(),
            &[":3:9:", "list"],
        ),
        (
            "originbad.yaml",
            "image: a.pgm\nresolution: 0.1\norigin: [0, x, 0]\n".into(),
            &[":3:13:", "origin y"],
        ),
        (
            "originopen.yaml",
            "image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0\n".into(),
            &[":4:1:", "YAML syntax", "']'"],
        ),
        (
            "originnan.yaml",
            "image: a.pgm\nresolution: 0.1\norigin: [NaN, 0, 0]\n".into(),
            &[":3:10:", "finite"],
        ),
        (
            "negate.yaml",
            format!("{base}negate: 2\n"),
            &[":4:9:", "negate", "0 or 1"],
        ),
        (
            "occ.yaml",
            format!("{base}occupied_thresh: 1.5\n"),
            &[":4:18:", "occupied_thresh", "[0, 1]"],
        ),
        (
            "free.yaml",
            format!("{base}free_thresh: -0.1\n"),
            &[":4:14:", "free_thresh", "[0, 1]"],
        ),
        (
            "order.yaml",
            format!("{base}occupied_thresh: 0.3\nfree_thresh: 0.3\n"),
            &[":5:14:", "below"],
        ),
        (
            "orderdefault.yaml",
            format!("{base}free_thresh: 0.7\n"),
            &[":4:14:", "below"],
        ),
        (
            "mode.yaml",
            format!("{base}mode: fancy\n"),
            &[":4:7:", "mode 'fancy'"],
        ),
        (
            "indent.yaml",
            format!("{base}  negate: 0\n"),
            &[":4:9:", "YAML syntax"],
        ),
        (
            "nocolon.yaml",
            format!("{base}negate 0\n"),
            &[":5:1:", "YAML syntax", "':'"],
        ),
        (
            "nospace.yaml",
            format!("{base}negate:0\n"),
            &[":5:1:", "YAML syntax", "':'"],
        ),
        (
            "novalue.yaml",
            format!("{base}negate:\n"),
            &[":4:1:", "no value"],
        ),
        (
            "quote.yaml",
            "image: \"a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n".into(),
            &[":1:8:", "YAML syntax", "quoted scalar"],
        ),
        (
            "emptyimage.yaml",
            "image: ''\nresolution: 0.1\norigin: [0, 0, 0]\n".into(),
            &[":1:8:", "empty"],
        ),
        (
            "nested.yaml",
            format!("{base}mode: {{a: b}}\n"),
            &[":4:7:", "not a nested map"],
        ),
        (
            "empty.yaml",
            String::new(),
            &["missing required key 'image'"],
        ),
        (
            "comments.yaml",
            "# nothing but a comment\n\n".into(),
            &["missing required key 'image'"],
        ),
        (
            "toplist.yaml",
            "- image\n- resolution\n".into(),
            &[":1:1:", "mapping"],
        ),
        (
            "anchor.yaml",
            format!("{base}negate: &x 0\n"),
            &[":4:12:", "anchors are not supported"],
        ),
        (
            "blockorigin.yaml",
            "image: a.pgm\nresolution: 0.1\norigin:\n  - 0\n  - zz\n  - 0\n".into(),
            &[":5:5:", "origin y", "'zz'"],
        ),
        (
            "blockyaw.yaml",
            "image: a.pgm\nresolution: 0.1\norigin:\n  - 0\n  - 1.5\n  - 0.25\n".into(),
            &[":6:5:", "yaw"],
        ),
        (
            "negquoted.yaml",
            format!("{base}negate: \"1\"\n"),
            &[":4:9:", "0 or 1"],
        ),
    ];
    for (name, text, needles) in cases {
        let p = write(dir.path(), name, text);
        err_msg(&p, needles);
    }
}

#[test]
fn ros_missing_image_is_io_error_naming_image_and_yaml() {
    let dir = common::tempdir().unwrap();
    let p = write(dir.path(), "lost.yaml", yaml("nowhere.pgm", ""));
    match load(&p) {
        Err(e @ MapError::Image { .. }) => {
            let MapError::Image {
                yaml, line, source, ..
            } = &e
            else {
                unreachable!()
            };
            assert_eq!(yaml, &p);
            assert_eq!(*line, 1);
            let MapError::Io { path, source } = source.as_ref() else {
                panic!("expected an Io error inside, got {source:?}")
            };
            assert_eq!(path, &dir.path().join("nowhere.pgm"));
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            let msg = e.to_string();
            assert!(
                msg.contains("nowhere.pgm") && msg.contains("lost.yaml:1:"),
                "{msg}"
            );
            // The OS error appears once, even through the whole source chain.
            assert_eq!(msg.matches("os error").count(), 1, "{msg}");
        }
        other => panic!("expected an Image error, got {other:?}"),
    }
}

#[test]
fn pgm_header_payload_and_maxval_errors() {
    let dir = common::tempdir().unwrap();
    let cases: Vec<(&str, Vec<u8>, &[&str])> = vec![
        (
            "short.pgm",
            p5(3, 2, 255, &PX[..5]),
            &["5 bytes", "3 x 2 = 6"],
        ),
        (
            "long.pgm",
            p5(3, 2, 255, &[0; 7]),
            &["7 bytes", "3 x 2 = 6"],
        ),
        (
            "wide16.pgm",
            p5(3, 2, 65535, &[0; 12]),
            &[":4:1:", "16-bit", "65535"],
        ),
        (
            "maxval0.pgm",
            p5(3, 2, 0, &[0; 6]),
            &[":4:1:", "maximum grey value is 0"],
        ),
        (
            "maxbig.pgm",
            p5(3, 2, 70000, &[0; 6]),
            &[":4:1:", "out of range"],
        ),
        (
            "above.pgm",
            p5(3, 2, 100, &[0, 0, 0, 0, 101, 0]),
            &["row 1, column 1", "101"],
        ),
        ("zero.pgm", p5(0, 2, 255, &[]), &[":3:1:", "width is 0"]),
        (
            "noheight.pgm",
            b"P5\n3\n".to_vec(),
            &[":3:1:", "height", "end of file"],
        ),
        (
            "garbled.pgm",
            b"P5\n3 x2\n255\n\0\0\0\0\0\0".to_vec(),
            &[":2:3:", "height", "'x'"],
        ),
        ("p6.pgm", b"P6\n1 1\n255\n\0\0\0".to_vec(), &[":1:1:", "P6"]),
        (
            "text.pgm",
            b"hello".to_vec(),
            &["unrecognised image format"],
        ),
        (
            "p5space.pgm",
            b"P5x 1 1 255 \0".to_vec(),
            &[":1:3:", "whitespace"],
        ),
        (
            "huge.pgm",
            b"P5 99999999999 99999999999 255\n".to_vec(),
            &["huge.pgm:1:4:", "exceeds the cell budget"],
        ),
        (
            "p2short.pgm",
            b"P2\n2 2\n255\n0 1\n2\n".to_vec(),
            &[":6:1:", "pixel 4 of 4"],
        ),
        (
            "p2bad.pgm",
            b"P2\n2 2\n255\n0 1\n2 z\n".to_vec(),
            &[":5:3:", "pixel 4 of 4", "'z'"],
        ),
        (
            "p2above.pgm",
            b"P2\n2 1\n15\n0 16\n".to_vec(),
            &[":4:3:", "16 exceeds", "15"],
        ),
        (
            "p2extra.pgm",
            b"P2\n1 1\n15\n0 3\n".to_vec(),
            &[":4:3:", "unexpected data"],
        ),
    ];
    for (name, bytes, needles) in cases {
        write(dir.path(), name, bytes);
        let y = write(dir.path(), &format!("{name}.yaml"), yaml(name, ""));
        let e = load(&y).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains(name),
            "{name}: message {msg:?} does not name the image"
        );
        for n in needles {
            assert!(
                msg.contains(n),
                "{name}: message {msg:?} does not contain {n:?}"
            );
        }
    }
}

#[test]
fn pgm_comments_and_plain_p2() {
    let dir = common::tempdir().unwrap();
    // Comments between every header field, including right after the magic number.
    let mut bytes = b"P5# magic\n# c1\n3 # width\n# c2\n 2\n#c3\n255\n".to_vec();
    bytes.extend_from_slice(&PX);
    write(dir.path(), "c.pgm", bytes);
    let p = write(dir.path(), "c.yaml", yaml("c.pgm", ""));
    assert_eq!(load(&p).unwrap().counts(), counts(4, 1, 1));

    // P2 with maxval 15: p = (15 - v) / 15. 0 -> occupied, 15 -> free, 8 (p = 0.47) unknown.
    write(
        dir.path(),
        "plain.pgm",
        "P2\n# plain\n3 2\n15\n0 15 8\n15\n15 15\n",
    );
    let p = write(dir.path(), "plain.yaml", yaml("plain.pgm", ""));
    let g = load(&p).unwrap();
    assert_eq!((g.width(), g.height()), (3, 2));
    assert_eq!(g.counts(), counts(4, 1, 1));
    assert_eq!(g.get(CellIndex { col: 0, row: 1 }), Cell::Occupied);
    assert_eq!(g.get(CellIndex { col: 2, row: 1 }), Cell::Unknown);
    // Same content in P5 gives the same grid.
    write(
        dir.path(),
        "same.pgm",
        p5(3, 2, 15, &[0, 15, 8, 15, 15, 15]),
    );
    let p = write(dir.path(), "same.yaml", yaml("same.pgm", ""));
    assert_eq!(load(&p).unwrap(), g);
}

#[test]
fn png_grey_rgb_and_rgba() {
    let dir = common::tempdir().unwrap();
    let grey = image::GrayImage::from_raw(3, 2, PX.to_vec()).unwrap();
    grey.save(dir.path().join("g.png")).unwrap();
    let p = write(dir.path(), "g.yaml", yaml("g.png", ""));
    let g = load(&p).unwrap();
    assert_eq!((g.width(), g.height()), (3, 2));
    assert_eq!(g.counts(), counts(4, 1, 1));
    assert_eq!(g.get(CellIndex { col: 0, row: 1 }), Cell::Occupied);
    assert_eq!(g.get(CellIndex { col: 2, row: 1 }), Cell::Unknown);

    // RGBA with grey colours and arbitrary alpha: alpha is ignored, same grid.
    let rgba = image::RgbaImage::from_fn(3, 2, |x, y| {
        let v = PX[(y * 3 + x) as usize];
        image::Rgba([v, v, v, (x * 90) as u8])
    });
    rgba.save(dir.path().join("c.png")).unwrap();
    let p = write(dir.path(), "c.yaml", yaml("c.png", ""));
    assert_eq!(load(&p).unwrap(), g);

    // RGB, with negate.
    let rgb = image::RgbImage::from_fn(3, 2, |x, y| {
        let v = PX[(y * 3 + x) as usize];
        image::Rgb([v, v, v])
    });
    rgb.save(dir.path().join("n.png")).unwrap();
    let p = write(
        dir.path(),
        "n.yaml",
        yaml("n.png", "").replace("negate: 0", "negate: 1"),
    );
    assert_eq!(load(&p).unwrap().counts(), counts(1, 5, 0));

    // A corrupt PNG is an error naming the image.
    let mut bytes = std::fs::read(dir.path().join("g.png")).unwrap();
    bytes.truncate(bytes.len() / 2);
    write(dir.path(), "bad.png", bytes);
    let p = write(dir.path(), "bad.yaml", yaml("bad.png", ""));
    let msg = load(&p).unwrap_err().to_string();
    assert!(msg.contains("bad.png") && msg.contains("PNG"), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// World <-> cell

#[test]
fn world_cell_round_trips_and_off_map() {
    let mut rng = XorShift::new(7);
    for _ in 0..200 {
        let w = 1 + rng.below(60);
        let h = 1 + rng.below(60);
        let res = rng.range(0.013, 3.7);
        let origin = [rng.range(-1000.0, 1000.0), rng.range(-1000.0, 1000.0)];
        let g = OccupancyGrid::new(w, h, res, origin, vec![Cell::Free; w * h]).unwrap();
        for _ in 0..50 {
            let c = CellIndex {
                col: rng.below(w),
                row: rng.below(h),
            };
            assert_eq!(g.world_to_cell(g.cell_center(c)).unwrap(), c);
            assert_eq!(g.cell_of(g.index(c)), c);
            // Any point strictly inside the cell maps back to it.
            let [cx, cy] = g.cell_center(c);
            let p = [
                cx + rng.range(-0.45, 0.45) * res,
                cy + rng.range(-0.45, 0.45) * res,
            ];
            assert_eq!(g.world_to_cell(p).unwrap(), c);
        }
        let [x0, y0, x1, y1] = g.extent();
        let (mx, my) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        for p in [
            [x0 - 0.01 * res, my],
            [mx, y0 - 0.01 * res],
            [x1 + 0.01 * res, my],
            [mx, y1 + 0.01 * res],
            [x1 + 5.0 * res, y1 + 5.0 * res],
            [f64::NAN, my],
            [mx, f64::INFINITY],
        ] {
            match g.world_to_cell(p) {
                Err(MapError::OffMap { .. }) => {}
                other => panic!("{p:?} on a {w}x{h} map at {origin:?} res {res}: {other:?}"),
            }
        }
    }
}
