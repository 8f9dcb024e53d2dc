//! ROS map_server maps: a flat `.yaml` file plus a PGM or PNG image.
use std::path::{Path, PathBuf};

use super::raster::{decode, Gray};
use super::text::lines;
use super::{build_grid, invalid, parse_err, MapError};
use crate::map::{Cell, OccupancyGrid};

/// A scalar from the yaml file, with its 1-based column.
#[derive(Debug, Clone)]
struct Scalar {
    text: String,
    quoted: bool,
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
    let bytes = super::read_bytes(&y.image).map_err(in_image)?;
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

/// Splits off a trailing comment: `#` at the start or after whitespace, outside quotes.
fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    let mut prev_space = true;
    for (i, ch) in line.char_indices() {
        match quote {
            Some(q) if ch == q => quote = None,
            Some(_) => {}
            None if ch == '#' && prev_space => return &line[..i],
            None if ch == '"' || ch == '\'' => quote = Some(ch),
            None => {}
        }
        prev_space = ch == ' ' || ch == '\t';
    }
    line
}

/// Column (1-based, in characters) of byte offset `at` in `line`.
fn col_of(line: &str, at: usize) -> usize {
    line[..at].chars().count() + 1
}

/// Parses one scalar occupying `s` (already trimmed), which starts at byte `at` of `line`.
fn scalar(path: &Path, ln: usize, line: &str, at: usize, s: &str) -> Result<Scalar, MapError> {
    let column = col_of(line, at);
    let first = s.chars().next();
    match first {
        None => Err(parse_err(path, ln, column, "missing value")),
        Some(q @ ('"' | '\'')) => {
            let body = &s[1..];
            let Some(end) = body.find(q) else {
                return Err(parse_err(
                    path,
                    ln,
                    column,
                    format!("unterminated {q}quoted{q} string"),
                ));
            };
            if end + 2 != s.len() {
                return Err(parse_err(
                    path,
                    ln,
                    col_of(line, at + end + 2),
                    "unexpected text after the closing quote",
                ));
            }
            let text = &body[..end];
            if q == '"' && text.contains('\\') {
                return Err(parse_err(
                    path,
                    ln,
                    column,
                    "escape sequences are not supported",
                ));
            }
            Ok(Scalar {
                text: text.to_string(),
                quoted: true,
                column,
            })
        }
        Some(c @ ('[' | ']' | '{' | '}' | '&' | '*' | '!' | '|' | '>' | '%' | '@' | '`')) => {
            Err(parse_err(
                path,
                ln,
                column,
                format!("unsupported YAML syntax starting with '{c}'"),
            ))
        }
        Some(_) => {
            if let Some(i) = s.find(['"', '\'', '[', ']', '{', '}']) {
                let c = s[i..].chars().next().unwrap_or('?');
                return Err(parse_err(
                    path,
                    ln,
                    col_of(line, at + i),
                    format!("unexpected '{c}' in a bare value"),
                ));
            }
            Ok(Scalar {
                text: s.to_string(),
                quoted: false,
                column,
            })
        }
    }
}

/// Parses the value part `v` (trimmed) starting at byte `at` of `line`.
fn value(path: &Path, ln: usize, line: &str, at: usize, v: &str) -> Result<Value, MapError> {
    if let Some(inner) = v.strip_prefix('[') {
        let Some(inner) = inner.strip_suffix(']') else {
            return Err(parse_err(
                path,
                ln,
                col_of(line, at),
                "list is not closed by ']'",
            ));
        };
        if inner.trim().is_empty() {
            return Ok(Value::List(Vec::new()));
        }
        let mut items = Vec::new();
        let mut off = at + 1;
        for part in inner.split(',') {
            let lead = part.len() - part.trim_start().len();
            let item = scalar(path, ln, line, off + lead, part.trim())?;
            items.push(item);
            off += part.len() + 1;
        }
        Ok(Value::List(items))
    } else {
        Ok(Value::One(scalar(path, ln, line, at, v)?))
    }
}

/// Parses and validates the yaml text of `path`.
fn parse_yaml(path: &Path, text: &str) -> Result<MapYaml, MapError> {
    let mut entries: Vec<Option<Entry>> = vec![None; KEYS.len()];
    for (ln, raw) in lines(text) {
        let line = strip_comment(raw);
        if line.trim().is_empty() {
            continue;
        }
        if line.starts_with([' ', '\t']) {
            return Err(parse_err(
                path,
                ln,
                1,
                "indented line: only flat 'key: value' lines are supported",
            ));
        }
        let Some(colon) = line.find(':') else {
            return Err(parse_err(
                path,
                ln,
                1,
                format!("expected 'key: value', got '{}'", line.trim()),
            ));
        };
        let key = &line[..colon];
        if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(parse_err(
                path,
                ln,
                1,
                format!("invalid key '{}'", key.trim()),
            ));
        }
        let rest = &line[colon + 1..];
        if !rest.is_empty() && !rest.starts_with([' ', '\t']) {
            return Err(parse_err(
                path,
                ln,
                col_of(line, colon + 1),
                format!("expected a space after '{key}:'"),
            ));
        }
        let Some(k) = KEYS.iter().position(|&k| k == key) else {
            return Err(parse_err(
                path,
                ln,
                1,
                format!("unknown key '{key}' (expected one of: {})", KEYS.join(", ")),
            ));
        };
        if let Some(prev) = &entries[k] {
            return Err(parse_err(
                path,
                ln,
                1,
                format!("duplicate key '{key}' (first given on line {})", prev.line),
            ));
        }
        let v = rest.trim();
        let at = colon + 1 + (rest.len() - rest.trim_start().len());
        if v.is_empty() {
            return Err(parse_err(
                path,
                ln,
                col_of(line, colon + 1),
                format!("key '{key}' has no value"),
            ));
        }
        let value = value(path, ln, line, at, v)?;
        entries[k] = Some(Entry {
            value,
            line: ln,
            column: col_of(line, at),
        });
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
            e.line,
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
