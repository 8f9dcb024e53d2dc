//! MovingAI benchmark maps (`.map`).
use std::path::Path;

use super::text::lines;
use super::{build_grid, check_budget, parse_err, quote_char, LoadOptions, MapError};
use crate::map::{Cell, OccupancyGrid};

/// Parses MovingAI map text; `path` names it in errors.
pub(super) fn parse(
    text: &str,
    path: &Path,
    opts: &LoadOptions,
) -> Result<OccupancyGrid, MapError> {
    let all = lines(text);
    if all.is_empty() {
        return Err(parse_err(
            path,
            1,
            1,
            "empty map file (expected the header 'type octile')",
        ));
    }
    let header_line = |i: usize| -> Result<(usize, &str), MapError> {
        all.get(i).copied().ok_or_else(|| {
            parse_err(
                path,
                i + 1,
                1,
                "file ends inside the header (expected 'type octile', 'height H', 'width W', 'map')",
            )
        })
    };

    // Line 1: type octile.
    let (l, t) = header_line(0)?;
    match t.trim_end().split_once(' ') {
        Some(("type", ty)) if ty.trim() == "octile" => {}
        Some(("type", ty)) => {
            return Err(parse_err(
                path,
                l,
                6,
                format!(
                    "unsupported map type '{}' (expected 'type octile')",
                    ty.trim()
                ),
            ))
        }
        _ => {
            return Err(parse_err(
                path,
                l,
                1,
                format!("expected 'type octile', got '{t}'"),
            ))
        }
    }

    // Lines 2 and 3: height and width, in either order.
    let mut height = None;
    let mut width = None;
    for i in 1..3 {
        let (l, t) = header_line(i)?;
        let mut parts = t.split_whitespace();
        let (key, val) = (parts.next(), parts.next());
        let slot = match key {
            Some("height") => &mut height,
            Some("width") => &mut width,
            _ => {
                return Err(parse_err(
                    path,
                    l,
                    1,
                    format!("expected 'height H' or 'width W', got '{t}'"),
                ))
            }
        };
        let key = key.unwrap_or_default();
        if slot.is_some() {
            return Err(parse_err(path, l, 1, format!("'{key}' given twice")));
        }
        let col = t.find(val.unwrap_or("")).map_or(1, |c| c + 1);
        let n = match (val, parts.next()) {
            (Some(v), None) => v.parse::<usize>().ok().filter(|&n| n > 0),
            _ => None,
        };
        match n {
            Some(n) => *slot = Some((n, l)),
            None => {
                return Err(parse_err(
                    path,
                    l,
                    col,
                    format!("expected '{key} N' with N a positive integer, got '{t}'"),
                ))
            }
        }
    }
    let (Some((height, hline)), Some((width, _))) = (height, width) else {
        // Both lines were read and neither was a duplicate, so both are set.
        return Err(parse_err(
            path,
            2,
            1,
            "header must give both 'height' and 'width'",
        ));
    };

    // Line 4: map.
    let (l, t) = header_line(3)?;
    if t.trim_end() != "map" {
        return Err(parse_err(path, l, 1, format!("expected 'map', got '{t}'")));
    }

    let rows = &all[4..];
    check_budget(path, hline, 1, width as u64, height as u64, opts.max_cells)?;
    let mut cells =
        Vec::with_capacity(width.saturating_mul(rows.len().min(height)).min(text.len()));
    for (r, &(line, row)) in rows.iter().enumerate() {
        if r >= height {
            return Err(parse_err(
                path,
                line,
                1,
                format!("more rows than the header's height {height} (line {hline})"),
            ));
        }
        let mut n = 0usize;
        for (i, ch) in row.chars().enumerate() {
            cells.push(match ch {
                '.' | 'G' | 'S' => Cell::Free,
                '@' | 'O' | 'T' | 'W' => Cell::Occupied,
                _ => {
                    return Err(parse_err(
                        path,
                        line,
                        i + 1,
                        format!(
                            "unexpected character {} (expected one of . G S @ O T W)",
                            quote_char(ch)
                        ),
                    ))
                }
            });
            n += 1;
        }
        if n != width {
            return Err(parse_err(
                path,
                line,
                n.min(width) + 1,
                format!("row has {n} cells, expected the header's width {width}"),
            ));
        }
    }
    if rows.len() < height {
        let next = rows.last().map_or(5, |(l, _)| l + 1);
        return Err(parse_err(
            path,
            next,
            1,
            format!(
                "map has {} rows, expected the header's height {height}",
                rows.len()
            ),
        ));
    }
    build_grid(path, width, height, opts.resolution, opts.origin, cells)
}
