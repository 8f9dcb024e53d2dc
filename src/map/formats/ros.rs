//! ROS map_server maps: a flat `.yaml` file plus a PGM or PNG image.
use std::path::{Path, PathBuf};

use super::raster::{decode, Gray};
use super::{build_grid, invalid, parse_err, MapError};
use crate::map::{Cell, OccupancyGrid};

/// A scalar from the yaml file, with its 1-based line and column.
#[derive(Debug, Clone)]
struct Scalar {
    text: String,
    quoted: bool,
    line: usize,
    column: usize,
}

/// A value: one scalar or an inline list.
#[derive(Debug, Clone)]
enum Value {
    One(Scalar),
    List(Vec<Scalar>),
}

/// One `key: value` entry with its position.
#[derive(Debug, Clone)]
struct Entry {
    value: Value,
    line: usize,
    column: usize,
}

const KEYS: [&str; 7] = [
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
];

/// Classification mode, as map_server's `mode` key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Trinary,
    Scale,
    Raw,
}

/// The validated content of a map_server yaml file.
#[derive(Debug, Clone)]
struct MapYaml {
    image: PathBuf,
    /// Line and column of the `image` value.
    image_at: (usize, usize),
    resolution: f64,
    origin: [f64; 2],
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: Mode,
}

/// Parses yaml text that lives at `path` (the image is read relative to it).
pub(super) fn parse(text: &str, path: &Path, max_cells: u64) -> Result<OccupancyGrid, MapError> {
    let y = parse_yaml(path, text)?;
    let in_image = |e: MapError| MapError::Image {
        yaml: path.to_path_buf(),
        line: y.image_at.0,
        column: y.image_at.1,
        source: Box::new(e),
    };
    let bytes = super::read_bytes(&y.image, max_cells).map_err(in_image)?;
    let img = decode(&y.image, &bytes, max_cells).map_err(in_image)?;
    let cells = classify(&img, &y);
    build_grid(path, img.width, img.height, y.resolution, y.origin, cells)
}

/// map_server's classification of each pixel (see the module documentation).
fn classify(img: &Gray, y: &MapYaml) -> Vec<Cell> {
    let maxval = img.maxval as f64;
    img.pixels
        .iter()
        .map(|&v| {
            let v = v as f64;
            match y.mode {
                Mode::Raw => {
                    let v = if y.negate { maxval - v } else { v };
                    // v / 100 (not thresh * 100) so that 65 meets 0.65 exactly.
                    let occ = v / 100.0;
                    if v > 100.0 {
                        Cell::Unknown
                    } else if occ >= y.occupied_thresh {
                        Cell::Occupied
                    } else if occ <= y.free_thresh {
                        Cell::Free
                    } else {
                        Cell::Unknown
                    }
                }
                Mode::Trinary | Mode::Scale => {
                    let p = if y.negate {
                        v / maxval
                    } else {
                        (maxval - v) / maxval
                    };
                    if p > y.occupied_thresh {
                        Cell::Occupied
                    } else if p < y.free_thresh {
                        Cell::Free
                    } else {
                        Cell::Unknown
                    }
                }
            }
        })
        .collect()
}

/// 1-based line and column of a node's start (0, 0 when the parser gave none).
fn at(span: &marked_yaml::Span) -> (usize, usize) {
    span.start().map_or((0, 0), |m| (m.line(), m.column()))
}

/// A scalar node as a [`Scalar`] (`quoted` when YAML would not coerce it: a quoted string).
fn scalar_of(n: &marked_yaml::types::MarkedScalarNode) -> Scalar {
    let (line, column) = at(n.span());
    Scalar {
        text: n.as_str().to_string(),
        quoted: !n.may_coerce(),
        line,
        column,
    }
}

/// The yaml parser's error at its line and column.
fn load_error(path: &Path, e: marked_yaml::LoadError) -> MapError {
    use marked_yaml::LoadError as L;
    let m = |m: &marked_yaml::Marker| (m.line(), m.column());
    let ((line, column), message) = match &e {
        L::DuplicateKey(d) => {
            let first = at(d.prev_key.span()).0;
            (
                at(d.key.span()),
                format!(
                    "duplicate key '{}' (first given on line {first})",
                    d.key.as_str()
                ),
            )
        }
        L::ScanError(mark, se) => (m(mark), format!("YAML syntax: {}", se.info())),
        L::TopLevelMustBeMapping(mark) => (
            m(mark),
            "expected 'key: value' lines (a YAML mapping) at the top level".to_string(),
        ),
        L::MappingKeyMustBeScalar(mark) => (m(mark), "keys must be plain names".to_string()),
        L::UnexpectedAnchor(mark) => (m(mark), "YAML anchors are not supported".to_string()),
        L::UnexpectedTag(mark) => (m(mark), "YAML tags are not supported".to_string()),
        other => ((0, 0), other.to_string()),
    };
    parse_err(path, line, column, message)
}

/// Parses and validates the yaml text of `path`.
///
/// The YAML itself is read by `marked-yaml` (YAML 1.2 via yaml-rust2, with the line and
/// column of every node); this function checks the keys and values of map_server's schema.
fn parse_yaml(path: &Path, text: &str) -> Result<MapYaml, MapError> {
    let opts = marked_yaml::LoaderOptions::default()
        .error_on_duplicate_keys(true)
        // Marks quoted scalars as not coercible, so that a quoted number is told apart.
        .prevent_coercion(true)
        .toplevel_mapping();
    // An empty file (or one of comments only) has no keys: the missing keys say so below.
    let root = if text.lines().all(|l| {
        let t = l.trim();
        t.is_empty() || t.starts_with('#')
    }) {
        None
    } else {
        Some(marked_yaml::parse_yaml_with_options(0, text, opts).map_err(|e| load_error(path, e))?)
    };
    let mut entries: Vec<Option<Entry>> = vec![None; KEYS.len()];
    if let Some(root) = &root {
        let Some(map) = root.as_mapping() else {
            let (l, c) = at(root.span());
            return Err(parse_err(
                path,
                l,
                c,
                "expected 'key: value' lines (a YAML mapping)",
            ));
        };
        for (key, node) in map.iter() {
            let (line, key_col) = at(key.span());
            let name = key.as_str();
            let Some(k) = KEYS.iter().position(|&k| k == name) else {
                return Err(parse_err(
                    path,
                    line,
                    key_col,
                    format!(
                        "unknown key '{name}' (expected one of: {})",
                        KEYS.join(", ")
                    ),
                ));
            };
            let (vl, vc) = at(node.span());
            let value = if let Some(sc) = node.as_scalar() {
                if sc.as_str().is_empty() && sc.may_coerce() {
                    return Err(parse_err(
                        path,
                        line,
                        key_col,
                        format!("key '{name}' has no value"),
                    ));
                }
                Value::One(scalar_of(sc))
            } else if let Some(seq) = node.as_sequence() {
                let mut items = Vec::new();
                for item in seq.iter() {
                    let Some(sc) = item.as_scalar() else {
                        let (l, c) = at(item.span());
                        return Err(parse_err(
                            path,
                            l,
                            c,
                            format!("'{name}' must be a list of numbers, not of lists or maps"),
                        ));
                    };
                    items.push(scalar_of(sc));
                }
                Value::List(items)
            } else {
                return Err(parse_err(
                    path,
                    vl,
                    vc,
                    format!("'{name}' must be a value or a list, not a nested map"),
                ));
            };
            entries[k] = Some(Entry {
                value,
                line: if vl == 0 { line } else { vl },
                column: if vc == 0 { key_col } else { vc },
            });
        }
    }
    let get = |key: &str| {
        KEYS.iter()
            .position(|&k| k == key)
            .and_then(|i| entries[i].clone())
    };
    let require =
        |key: &str| get(key).ok_or_else(|| invalid(path, format!("missing required key '{key}'")));

    // image
    let e = require("image")?;
    let s = one(path, "image", &e)?;
    if s.text.is_empty() {
        return Err(parse_err(path, e.line, s.column, "'image' is empty"));
    }
    let dir = path.parent().unwrap_or(Path::new(""));
    let image = dir.join(&s.text);
    let (e_image_line, e_image_col) = (e.line, s.column);

    // resolution
    let e = require("resolution")?;
    let s = one(path, "resolution", &e)?;
    let resolution = number(path, "resolution", e.line, &s)?;
    if resolution <= 0.0 {
        return Err(parse_err(
            path,
            e.line,
            s.column,
            format!("resolution must be > 0 metres per pixel, got {resolution}"),
        ));
    }

    // origin
    let e = require("origin")?;
    let Value::List(items) = &e.value else {
        return Err(parse_err(
            path,
            e.line,
            e.column,
            "'origin' must be a list [x, y, yaw]",
        ));
    };
    if items.len() != 3 {
        return Err(parse_err(
            path,
            e.line,
            e.column,
            format!(
                "'origin' must have 3 numbers [x, y, yaw], got {}",
                items.len()
            ),
        ));
    }
    let x = number(path, "origin x", e.line, &items[0])?;
    let y = number(path, "origin y", e.line, &items[1])?;
    let yaw = number(path, "origin yaw", e.line, &items[2])?;
    if yaw != 0.0 {
        return Err(parse_err(
            path,
            items[2].line,
            items[2].column,
            format!("origin yaw is {yaw} rad: rotated maps are not supported (yaw must be 0)"),
        ));
    }

    // negate
    let negate = match get("negate") {
        None => false,
        Some(e) => {
            let s = one(path, "negate", &e)?;
            match (s.quoted, s.text.as_str()) {
                (false, "0") => false,
                (false, "1") => true,
                _ => {
                    return Err(parse_err(
                        path,
                        e.line,
                        s.column,
                        format!("'negate' must be 0 or 1, got '{}'", s.text),
                    ))
                }
            }
        }
    };

    // thresholds
    let thresh = |key: &str, default: f64| -> Result<(f64, usize, usize), MapError> {
        let Some(e) = get(key) else {
            return Ok((default, 0, 0));
        };
        let s = one(path, key, &e)?;
        let v = number(path, key, e.line, &s)?;
        if !(0.0..=1.0).contains(&v) {
            return Err(parse_err(
                path,
                e.line,
                s.column,
                format!("'{key}' must be in [0, 1], got {v}"),
            ));
        }
        Ok((v, e.line, s.column))
    };
    let (occupied_thresh, ol, oc) = thresh("occupied_thresh", 0.65)?;
    let (free_thresh, fl, fc) = thresh("free_thresh", 0.196)?;
    if free_thresh >= occupied_thresh {
        let msg = format!(
            "free_thresh ({free_thresh}) must be below occupied_thresh ({occupied_thresh})"
        );
        return Err(match (fl, ol) {
            (0, 0) => invalid(path, msg),
            (0, _) => parse_err(path, ol, oc, msg),
            _ => parse_err(path, fl, fc, msg),
        });
    }

    // mode
    let mode = match get("mode") {
        None => Mode::Trinary,
        Some(e) => {
            let s = one(path, "mode", &e)?;
            match s.text.as_str() {
                "trinary" => Mode::Trinary,
                "scale" => Mode::Scale,
                "raw" => Mode::Raw,
                other => {
                    return Err(parse_err(
                        path,
                        e.line,
                        s.column,
                        format!("unknown mode '{other}' (expected trinary, scale or raw)"),
                    ))
                }
            }
        }
    };

    Ok(MapYaml {
        image,
        image_at: (e_image_line, e_image_col),
        resolution,
        origin: [x, y],
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

/// The single scalar of an entry, or an error if it is a list.
fn one(path: &Path, key: &str, e: &Entry) -> Result<Scalar, MapError> {
    match &e.value {
        Value::One(s) => Ok(s.clone()),
        Value::List(_) => Err(parse_err(
            path,
            e.line,
            e.column,
            format!("'{key}' must be a single value, not a list"),
        )),
    }
}

/// A finite number from an unquoted scalar.
fn number(path: &Path, what: &str, line: usize, s: &Scalar) -> Result<f64, MapError> {
    // A list item's own line (a block list spans lines); the entry's line otherwise.
    let line = if s.line > 0 { s.line } else { line };
    if s.quoted {
        return Err(parse_err(
            path,
            line,
            s.column,
            format!(
                "{what} must be a number, got the quoted string \"{}\"",
                s.text
            ),
        ));
    }
    // Rust also parses "inf" and "NaN"; both are rejected as non-finite below.
    let v: f64 = s.text.parse().map_err(|_| {
        parse_err(
            path,
            line,
            s.column,
            format!("{what} must be a number, got '{}'", s.text),
        )
    })?;
    if !v.is_finite() {
        return Err(parse_err(
            path,
            line,
            s.column,
            format!("{what} must be finite, got '{}'", s.text),
        ));
    }
    Ok(v)
}
