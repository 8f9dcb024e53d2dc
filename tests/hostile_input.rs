//! Hostile input: mutations of valid files of every format (ASCII `.txt`, MovingAI `.map`, ROS
//! `.yaml`, PGM `P2`/`P5`, PNG, scenario TOML, records JSONL and CSV) give `Ok` or a typed error
//! naming the file, never a panic (and records, whatever runs their header claims, merge in time
//! that grows with the records held); sizes claimed by headers beyond the cell budget are refused before allocation; the
//! grid and MDP constructors refuse `width * height` overflows; every file in
//! `tests/data/crashes/` (inputs that once crashed a parser) is replayed.
//!
//! The mutations are property tests (proptest, a bounded number of cases per parser so that the
//! suite stays fast); `fuzz/` has cargo-fuzz targets for the same parsers.
mod common;

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::sample::Index;
use rescue_sim::map::formats::{decode_image, parse_map_bytes, DEFAULT_MAX_CELLS};
use rescue_sim::map::{load_map, Cell, LoadOptions, MapError, OccupancyGrid};
use rescue_sim::mdp::{ActionSet, GridMdp, Model, PlanError};
use rescue_sim::scenario::{Scenario, ScenarioError};

/// Cases per parser and property.
const CASES: u32 = 512;
/// The budget used while mutating: a mutated header may claim any size.
const BUDGET: u64 = 1 << 20;

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn read(rel: &str) -> Vec<u8> {
    let p = repo(rel);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

// ---------------------------------------------------------------------------------------------
// Mutations.

/// One edit of a byte string; positions are fractions of its length.
#[derive(Debug, Clone)]
enum Mutation {
    /// Replace a byte.
    Set(Index, u8),
    /// Insert a byte.
    Insert(Index, u8),
    /// Delete up to `n` bytes.
    Delete(Index, usize),
    /// Cut the file here.
    Truncate(Index),
    /// Repeat up to `n` bytes in place.
    Duplicate(Index, usize),
    /// Insert a token that parsers find interesting (huge numbers, signs, separators...).
    Token(Index, usize),
}

const TOKENS: &[&str] = &[
    "0",
    "-1",
    "4294967296",
    "18446744073709551616",
    "99999999999999999999999",
    "1e309",
    "nan",
    "inf",
    "-0.0",
    " ",
    "\t",
    "\n",
    "\r\n",
    "#",
    ":",
    ",",
    "[",
    "]",
    "{",
    "\"",
    "'",
    "=",
    "\u{0}",
    "\u{feff}",
    "é",
    "P5",
    "P2",
    "type octile\n",
    "height 100000\n",
    "width 100000\n",
    "map\n",
    "image: x.pgm\n",
    "[map]\n",
    "[[robots]]\n",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::Set(i, b)),
        (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        (any::<Index>(), 1..64usize).prop_map(|(i, n)| Mutation::Delete(i, n)),
        any::<Index>().prop_map(Mutation::Truncate),
        (any::<Index>(), 1..64usize).prop_map(|(i, n)| Mutation::Duplicate(i, n)),
        (any::<Index>(), 0..TOKENS.len()).prop_map(|(i, t)| Mutation::Token(i, t)),
    ]
}

fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    prop::collection::vec(mutation(), 1..6)
}

fn apply(seed: &[u8], ms: &[Mutation]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for m in ms {
        let at = |i: &Index, len: usize| if len == 0 { 0 } else { i.index(len + 1) };
        match m {
            Mutation::Set(i, b) => {
                if !v.is_empty() {
                    let k = i.index(v.len());
                    v[k] = *b;
                }
            }
            Mutation::Insert(i, b) => {
                let k = at(i, v.len());
                v.insert(k, *b);
            }
            Mutation::Delete(i, n) => {
                if !v.is_empty() {
                    let k = i.index(v.len());
                    let end = (k + n).min(v.len());
                    v.drain(k..end);
                }
            }
            Mutation::Truncate(i) => {
                let k = at(i, v.len());
                v.truncate(k);
            }
            Mutation::Duplicate(i, n) => {
                if !v.is_empty() {
                    let k = i.index(v.len());
                    let end = (k + n).min(v.len());
                    let piece: Vec<u8> = v[k..end].to_vec();
                    v.splice(k..k, piece);
                }
            }
            Mutation::Token(i, t) => {
                let k = at(i, v.len());
                v.splice(k..k, TOKENS[*t].bytes());
            }
        }
    }
    v
}

/// A map load's result is acceptable: a grid within the budget whose cells match its size, or
/// an error whose message names `path`.
fn check_map(path: &Path, r: Result<OccupancyGrid, MapError>) -> Result<(), TestCaseError> {
    match r {
        Ok(g) => {
            prop_assert_eq!(g.cells().len(), g.width() * g.height());
            prop_assert!(g.len() as u64 <= BUDGET);
        }
        Err(e) => {
            let msg = e.to_string();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            prop_assert!(msg.contains(&name), "error does not name {}: {}", name, msg);
        }
    }
    Ok(())
}

fn opts() -> LoadOptions {
    LoadOptions {
        max_cells: BUDGET,
        ..Default::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Valid seed files of each format.

fn ascii_seeds() -> Vec<Vec<u8>> {
    ["maps/corridor.txt", "maps/door.txt", "maps/office.txt"]
        .iter()
        .map(|p| read(p))
        .collect()
}

fn movingai_seeds() -> Vec<Vec<u8>> {
    [
        "tests/data/maps/movingai/maze-32-32-4.map",
        "tests/data/maps/movingai/random-64-64-20.map",
        "tests/data/maps/movingai/den312d.map",
    ]
    .iter()
    .map(|p| read(p))
    .collect()
}

fn yaml_seeds() -> Vec<Vec<u8>> {
    let mut v: Vec<Vec<u8>> = [
        "tests/data/maps/ros/turtlebot3_world/map.yaml",
        "tests/data/maps/ros/fetch_4_26_15/4_26_15.yaml",
        "tests/data/maps/ros/willow_full_navigation_stage/willow-full.yaml",
    ]
    .iter()
    .map(|p| {
        // Point every seed at the small image written beside it.
        let text = String::from_utf8(read(p)).unwrap();
        text.lines()
            .map(|l| {
                if l.starts_with("image:") {
                    "image: small.pgm".to_string()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            .into_bytes()
    })
    .collect();
    v.push(
        b"image: small.pgm\nresolution: 0.05\norigin: [-1.0, 2.5, 0.0]\nnegate: 1\n\
          occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: raw\n"
            .to_vec(),
    );
    v
}

/// A 5 x 3 binary PGM with a comment.
fn small_p5() -> Vec<u8> {
    let mut v = b"P5\n# CREATOR: test\n5 3\n255\n".to_vec();
    v.extend([
        0, 254, 205, 254, 0, 254, 254, 254, 254, 254, 10, 20, 30, 40, 50,
    ]);
    v
}

fn small_p2() -> Vec<u8> {
    b"P2\n# plain\n4 2\n15\n0 15 7 15\n# row two\n15 15 0 3\n".to_vec()
}

fn small_png(color: image::ColorType) -> Vec<u8> {
    let (w, h) = (6u32, 4u32);
    let mut out = std::io::Cursor::new(Vec::new());
    let img = image::DynamicImage::ImageLuma8(image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([((x * 40 + y * 13) % 256) as u8])
    }));
    let img = match color {
        image::ColorType::Rgba8 => image::DynamicImage::ImageRgba8(img.to_rgba8()),
        image::ColorType::L16 => image::DynamicImage::ImageLuma16(img.to_luma16()),
        _ => img,
    };
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn image_seeds() -> Vec<Vec<u8>> {
    vec![
        read("tests/data/maps/ros/turtlebot3_world/map.pgm"),
        small_p5(),
        small_p2(),
        small_png(image::ColorType::L8),
        small_png(image::ColorType::Rgba8),
        small_png(image::ColorType::L16),
    ]
}

fn toml_seeds() -> Vec<(&'static str, Vec<u8>)> {
    [
        "door.toml",
        "corridor.toml",
        "paper.toml",
        "office.toml",
        "rescue.toml",
    ]
    .iter()
    .map(|n| (*n, read(&format!("maps/{n}"))))
    .collect()
}

// ---------------------------------------------------------------------------------------------
// The properties.

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: CASES,
        // Failures are reported with their input; nothing is written beside the sources.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mutated_ascii_maps_never_panic(seed in 0..3usize, ms in mutations()) {
        let bytes = apply(&ascii_seeds()[seed], &ms);
        let path = Path::new("mutated.txt");
        check_map(path, parse_map_bytes(path, &bytes, &opts()))?;
    }

    #[test]
    fn mutated_movingai_maps_never_panic(seed in 0..3usize, ms in mutations()) {
        let bytes = apply(&movingai_seeds()[seed], &ms);
        let path = Path::new("mutated.map");
        check_map(path, parse_map_bytes(path, &bytes, &opts()))?;
    }

    #[test]
    fn mutated_ros_yaml_never_panics(seed in 0..4usize, ms in mutations()) {
        let dir = common::tempdir().unwrap();
        std::fs::write(dir.path().join("small.pgm"), small_p5()).unwrap();
        let bytes = apply(&yaml_seeds()[seed], &ms);
        let path = dir.path().join("mutated.yaml");
        check_map(&path, parse_map_bytes(&path, &bytes, &opts()))?;
    }

    #[test]
    fn mutated_images_never_panic(seed in 0..6usize, ms in mutations()) {
        let bytes = apply(&image_seeds()[seed], &ms);
        let path = Path::new("mutated.img");
        match decode_image(path, &bytes, BUDGET) {
            Ok((w, h)) => prop_assert!(w > 0 && h > 0 && (w * h) as u64 <= BUDGET),
            Err(e) => prop_assert!(e.to_string().contains("mutated.img"), "{}", e),
        }
    }

    /// A mutated image behind a valid yaml: the error names the yaml and the image.
    #[test]
    fn mutated_images_behind_a_yaml_never_panic(seed in 0..6usize, ms in mutations()) {
        let dir = common::tempdir().unwrap();
        std::fs::write(dir.path().join("small.pgm"), apply(&image_seeds()[seed], &ms)).unwrap();
        let path = dir.path().join("m.yaml");
        std::fs::write(&path, &yaml_seeds()[3]).unwrap();
        match load_map(&path, &opts()) {
            Ok(g) => prop_assert_eq!(g.cells().len(), g.width() * g.height()),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("m.yaml") && msg.contains("small.pgm"), "{}", msg);
            }
        }
    }

    #[test]
    fn mutated_scenarios_never_panic(seed in 0..5usize, ms in mutations()) {
        let (name, text) = &toml_seeds()[seed];
        let bytes = apply(text, &ms);
        let Ok(text) = String::from_utf8(bytes) else {
            return Ok(());
        };
        // The scenario lives in maps/, so its map paths resolve to the project's maps.
        let path = repo("maps").join(format!("mutated-{name}"));
        match Scenario::from_toml_with(&text, &path, Some(BUDGET)) {
            Ok(s) => prop_assert!(!s.robots.is_empty()),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("mutated-"), "error does not name the file: {}", msg);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Records files (of `batch --records`): hostile header counts, then byte mutations.

/// A real records file of two runs in JSONL and in CSV, written once by the binary.
fn records_seeds() -> &'static [(&'static str, String); 2] {
    static SEEDS: std::sync::OnceLock<[(&'static str, String); 2]> = std::sync::OnceLock::new();
    SEEDS.get_or_init(|| {
        let dir = common::tempdir().unwrap();
        let one = |fmt: &'static str| {
            let file = dir.path().join(format!("r.{fmt}"));
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_rescue-sim"))
                .args(["batch", "--seeds", "2", "--no-wall-time", "--format", fmt])
                .arg("--records")
                .arg(&file)
                .output()
                .unwrap();
            assert_eq!(out.status.code(), Some(0));
            (fmt, std::fs::read_to_string(&file).unwrap())
        };
        [one("jsonl"), one("csv")]
    })
}

/// Header counts no study has, or the largest one may have.
const HOSTILE_COUNTS: [u64; 7] = [0, 1, 3, u32::MAX as u64, 1 << 32, (1 << 32) + 1, u64::MAX];

/// The records text with `field` of its header set to a hostile count.
fn hostile_header(text: &str, field: usize, value: u64) -> String {
    let (prefix, rest) = match text.strip_prefix("# ") {
        Some(r) => ("# ", r),
        None => ("", text),
    };
    let (head, body) = rest.split_once('\n').unwrap();
    let mut v: serde_json::Value = serde_json::from_str(head).unwrap();
    match field {
        0 => v["seeds"] = value.into(),
        1 => v["first_seed"] = value.into(),
        2 => v["shard"] = serde_json::json!({"index": value / 2, "count": value}),
        _ => v["points"] = vec![serde_json::json!([]); (value % 5) as usize].into(),
    }
    format!("{prefix}{v}\n{body}")
}

/// Parses, merges and summarises; errors must name the file.
fn check_records(name: &str, text: &str) -> Result<(), TestCaseError> {
    use rescue_sim::study::{records, summary};
    let file = match records::parse(name, text) {
        Ok(f) => f,
        Err(e) => {
            prop_assert!(e.to_string().contains(name), "{}", e);
            return Ok(());
        }
    };
    let shards = file.meta.shard.count;
    match summary::merge(vec![file]) {
        Ok(m) => {
            prop_assert!(m.missing <= m.meta.total());
            let _ = m.missing_error(Some(shards)).map(|e| e.to_string());
            let sums = summary::summarize(&m.meta, &m.records);
            let _ = (
                summary::markdown(&m.meta, &sums),
                summary::csv_table(&m.meta, &sums),
            );
        }
        Err(e) => prop_assert!(e.to_string().contains(name), "{}", e),
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn hostile_record_headers_are_refused_or_merged_without_walking_their_runs(
        seed in 0..2usize,
        field in 0..4usize,
        value in 0..HOSTILE_COUNTS.len(),
        ms in prop::collection::vec(mutation(), 0..3),
    ) {
        let (fmt, text) = &records_seeds()[seed];
        let text = hostile_header(text, field, HOSTILE_COUNTS[value]);
        let Ok(text) = String::from_utf8(apply(text.as_bytes(), &ms)) else {
            return Ok(());
        };
        check_records(&format!("mutated.{fmt}"), &text)?;
    }
}

// ---------------------------------------------------------------------------------------------
// Crash corpus: inputs that once made a parser panic.

/// Replays every file in `tests/data/crashes/<target>/` through the parser of that fuzz target.
#[test]
fn crash_corpus_replays_without_panics() {
    let root = repo("tests/data/crashes");
    let mut n = 0;
    for target in [
        "ascii_map",
        "movingai_map",
        "ros_yaml",
        "image",
        "scenario_toml",
    ] {
        let dir = root.join(target);
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "md") {
                continue;
            }
            let bytes = std::fs::read(&p).unwrap();
            let o = opts();
            match target {
                "ascii_map" => drop(parse_map_bytes(Path::new("crash.txt"), &bytes, &o)),
                "movingai_map" => drop(parse_map_bytes(Path::new("crash.map"), &bytes, &o)),
                "ros_yaml" => drop(parse_map_bytes(
                    Path::new("/nonexistent/crash.yaml"),
                    &bytes,
                    &o,
                )),
                "image" => drop(decode_image(Path::new("crash.img"), &bytes, BUDGET)),
                _ => {
                    if let Ok(text) = std::str::from_utf8(&bytes) {
                        drop(Scenario::from_toml_with(
                            text,
                            &repo("maps/crash.toml"),
                            Some(BUDGET),
                        ));
                    }
                }
            }
            n += 1;
        }
    }
    println!("replayed {n} crash inputs");
}

// ---------------------------------------------------------------------------------------------
// The cell budget: huge sizes in headers are refused before allocation.

fn too_large(r: Result<impl std::fmt::Debug, MapError>, w: u64, h: u64, name: &str) {
    match r {
        Err(e @ MapError::TooLarge { .. }) => {
            let MapError::TooLarge {
                width,
                height,
                limit,
                ..
            } = &e
            else {
                unreachable!()
            };
            assert_eq!((*width, *height), (w, h), "{e}");
            let msg = e.to_string();
            assert!(msg.contains(name) && msg.contains("--max-cells"), "{msg}");
            assert!(msg.contains(&limit.to_string()), "{msg}");
        }
        other => panic!("{name}: expected TooLarge, got {other:?}"),
    }
}

#[test]
fn movingai_header_beyond_the_budget_is_refused() {
    let text = b"type octile\nheight 1000000\nwidth 1000000\nmap\n....\n";
    too_large(
        parse_map_bytes(Path::new("huge.map"), text, &LoadOptions::default()),
        1_000_000,
        1_000_000,
        "huge.map:2:1",
    );
    // Overflowing usize is the same error, not a panic.
    let text = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        u64::MAX,
        u64::MAX
    );
    too_large(
        parse_map_bytes(
            Path::new("huge.map"),
            text.as_bytes(),
            &LoadOptions::default(),
        ),
        u64::MAX,
        u64::MAX,
        "huge.map",
    );
}

#[test]
fn pgm_headers_beyond_the_budget_are_refused() {
    for magic in ["P5", "P2"] {
        let bytes = format!("{magic}\n# big\n200000 300000\n255\n").into_bytes();
        too_large(
            decode_image(Path::new("huge.pgm"), &bytes, DEFAULT_MAX_CELLS),
            200_000,
            300_000,
            "huge.pgm:3:1",
        );
    }
    // Within the default budget but above a small one.
    too_large(
        decode_image(Path::new("s.pgm"), &small_p5(), 14),
        5,
        3,
        "s.pgm",
    );
    assert_eq!(
        decode_image(Path::new("s.pgm"), &small_p5(), 15).unwrap(),
        (5, 3)
    );
}

/// CRC-32 (IEEE) of PNG chunks, so that a test can forge a header.
fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG whose IHDR claims `w x h` grey pixels, followed by a tiny IDAT and IEND.
fn forged_png(w: u32, h: u32) -> Vec<u8> {
    let mut v = vec![0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
    let mut chunk = |kind: &[u8], data: &[u8]| {
        v.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend(data);
        v.extend(&body);
        v.extend(crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]); // 8-bit grey, deflate, adaptive filter, no interlace
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    chunk(b"IEND", &[]);
    v
}

#[test]
fn png_header_beyond_the_budget_is_refused() {
    assert_eq!(crc32(b"IEND"), 0xAE42_6082);
    too_large(
        decode_image(
            Path::new("huge.png"),
            &forged_png(100_000, 100_000),
            DEFAULT_MAX_CELLS,
        ),
        100_000,
        100_000,
        "huge.png",
    );
    // A real small PNG passes a budget that fits it and fails one that does not.
    let png = small_png(image::ColorType::L8);
    assert_eq!(decode_image(Path::new("s.png"), &png, 24).unwrap(), (6, 4));
    too_large(decode_image(Path::new("s.png"), &png, 23), 6, 4, "s.png");
}

#[test]
fn ascii_rows_beyond_the_budget_are_refused() {
    let text = b"....\n....\n....\n";
    too_large(
        parse_map_bytes(
            Path::new("rows.txt"),
            text,
            &LoadOptions {
                max_cells: 8,
                ..Default::default()
            },
        ),
        4,
        3,
        "rows.txt:1:1",
    );
    assert!(parse_map_bytes(
        Path::new("rows.txt"),
        text,
        &LoadOptions {
            max_cells: 12,
            ..Default::default()
        }
    )
    .is_ok());
}

#[test]
fn ros_image_beyond_the_budget_names_the_yaml_and_the_image() {
    let dir = common::tempdir().unwrap();
    std::fs::write(dir.path().join("small.pgm"), b"P5\n70000 70000\n255\n").unwrap();
    let yaml = dir.path().join("big.yaml");
    std::fs::write(&yaml, &yaml_seeds()[3]).unwrap();
    let e = load_map(&yaml, &LoadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("big.yaml:1:8") && msg.contains("small.pgm"),
        "{msg}"
    );
    let MapError::Image { source, .. } = e else {
        panic!("expected an Image error, got {e:?}")
    };
    assert!(matches!(
        *source,
        MapError::TooLarge {
            width: 70000,
            height: 70000,
            ..
        }
    ));
}

#[test]
fn scenario_max_cells_key_and_override() {
    let path = repo("maps/door.toml");
    let text = String::from_utf8(read("maps/door.toml")).unwrap();
    let small = text.replace("file = \"door.txt\"", "file = \"door.txt\"\nmax_cells = 10");
    let e = Scenario::from_toml(&small, &path).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(
            &e,
            ScenarioError::MapFile {
                source: MapError::TooLarge { .. },
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("door.toml:6:8: map.file:") && msg.contains("door.txt"),
        "{msg}"
    );
    // The command line's value overrides the key, both ways.
    assert!(Scenario::from_toml_with(&small, &path, Some(DEFAULT_MAX_CELLS)).is_ok());
    assert!(Scenario::from_toml_with(&text, &path, Some(10)).is_err());
    let zero = text.replace("file = \"door.txt\"", "file = \"door.txt\"\nmax_cells = 0");
    let msg = Scenario::from_toml(&zero, &path).unwrap_err().to_string();
    assert!(
        msg.contains("map.max_cells") && msg.contains("at least 1"),
        "{msg}"
    );
}

// ---------------------------------------------------------------------------------------------
// Constructors refuse sizes whose product overflows.

#[test]
fn grid_and_mdp_constructors_refuse_overflowing_sizes() {
    let e = OccupancyGrid::new(usize::MAX, 3, 1.0, [0.0, 0.0], vec![Cell::Free; 3]).unwrap_err();
    assert!(
        matches!(
            e,
            MapError::SizeOverflow {
                width: usize::MAX,
                height: 3
            }
        ),
        "{e:?}"
    );
    let e = OccupancyGrid::from_top_rows(3, usize::MAX / 2, 1.0, [0.0, 0.0], vec![Cell::Free; 3])
        .unwrap_err();
    assert!(matches!(e, MapError::SizeOverflow { .. }), "{e:?}");
    let e = GridMdp::new(
        usize::MAX,
        2,
        1.0,
        vec![false; 4],
        (0, 0),
        ActionSet::Four,
        0.1,
        Model::Shortest {
            crash_cost: 1000.0,
            slip_crash: false,
        },
        1.0,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::SizeOverflow {
                width: usize::MAX,
                height: 2
            }
        ),
        "{e:?}"
    );
}

/// Deeply nested YAML is refused by the parser's recursion limit, not a stack overflow.
#[test]
fn deeply_nested_yaml_is_a_syntax_error() {
    let text = format!("image: {}\n", "[".repeat(200_000));
    let e = parse_map_bytes(Path::new("deep.yaml"), text.as_bytes(), &opts()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("deep.yaml:1:") && msg.contains("YAML syntax"),
        "{msg}"
    );
}

/// A map file larger than any map within the cell budget can need is refused before it is
/// read (the budget protects memory for the text formats too, not only the cells).
#[test]
fn a_file_beyond_the_budget_is_refused_unread() {
    let dir = common::tempdir().unwrap();
    let path = dir.path().join("big.txt");
    // 100 cells of budget allow 4 * 100 + 1 MiB bytes; write a sparse file of 8 MiB.
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(8 << 20).unwrap();
    let opts = LoadOptions {
        max_cells: 100,
        ..LoadOptions::default()
    };
    match rescue_sim::map::load_map(&path, &opts) {
        Err(e @ MapError::FileTooLarge { .. }) => {
            let m = e.to_string();
            assert!(m.contains("big.txt") && m.contains("max-cells"), "{m}");
        }
        other => panic!("expected FileTooLarge, got {other:?}"),
    }
}
