//! ASCII art maps (`.txt`): `#`/`@` walls, `.` free, first line at the top.
use std::path::Path;

use super::text::lines;
use super::{build_grid, check_budget, parse_err, quote_char, LoadOptions, MapError};
use crate::map::{Cell, OccupancyGrid};

/// `grid` as ASCII map text, as [`load_map`](super::load_map) reads a `.txt`: `#` occupied,
/// `.` free, the top row first. The format has no unknown cells: they are written as `#`.
pub fn to_text(grid: &OccupancyGrid) -> String {
    let (w, h) = (grid.width(), grid.height());
    let mut text = String::with_capacity((w + 1) * h);
    for r in (0..h).rev() {
        for c in 0..w {
            text.push(match grid.cells()[r * w + c] {
                Cell::Free => '.',
                _ => '#',
            });
        }
        text.push('\n');
    }
    text
}

/// Parses ASCII map text; `path` names it in errors.
pub(super) fn parse(
    text: &str,
    path: &Path,
    opts: &LoadOptions,
) -> Result<OccupancyGrid, MapError> {
    let rows = lines(text);
    if rows.is_empty() {
        return Err(parse_err(path, 1, 1, "empty map file (no rows)"));
    }
    // The size is known before any cell is stored: the first row's width by the row count.
    let (first_line, first) = rows[0];
    check_budget(
        path,
        first_line,
        1,
        first.chars().count() as u64,
        rows.len() as u64,
        opts.max_cells,
    )?;
    let mut width = None;
    let mut cells = Vec::new();
    for &(line, row) in &rows {
        let mut n = 0usize;
        for (i, ch) in row.chars().enumerate() {
            cells.push(match ch {
                '#' | '@' => Cell::Occupied,
                '.' => Cell::Free,
                _ => {
                    let mut msg = format!(
                        "unexpected character {} (expected '.', '#' or '@')",
                        quote_char(ch)
                    );
                    if line == 1 && row.starts_with("type ") {
                        msg.push_str(
                            "; this looks like a MovingAI map, which needs the .map extension",
                        );
                    }
                    return Err(parse_err(path, line, i + 1, msg));
                }
            });
            n += 1;
        }
        match width {
            None if n == 0 => return Err(parse_err(path, line, 1, "empty first row")),
            None => width = Some(n),
            Some(w) if w != n => {
                return Err(parse_err(
                    path,
                    line,
                    n.min(w) + 1,
                    format!(
                        "row has {n} cells, expected {w} (the length of line {})",
                        rows[0].0
                    ),
                ))
            }
            Some(_) => {}
        }
    }
    let width = width.unwrap_or(0);
    build_grid(path, width, rows.len(), opts.resolution, opts.origin, cells)
}
