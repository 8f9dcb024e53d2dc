//! Line handling shared by the text formats.
use std::path::Path;

use super::{parse_err, MapError};

/// `bytes` (the content of `path`) as UTF-8 text; invalid UTF-8 is a parse error at its line
/// and column.
pub(super) fn utf8(path: &Path, bytes: Vec<u8>) -> Result<String, MapError> {
    match String::from_utf8(bytes) {
        Ok(s) => Ok(s),
        Err(e) => {
            let bytes = e.as_bytes();
            let good = e.utf8_error().valid_up_to();
            // The prefix is valid UTF-8, so this cannot fail.
            let prefix = std::str::from_utf8(&bytes[..good]).unwrap_or("");
            let (line, column) = position_after(prefix);
            Err(parse_err(
                path,
                line,
                column,
                format!("invalid UTF-8 byte 0x{:02x}", bytes[good]),
            ))
        }
    }
}

/// 1-based line and column of the character that follows `prefix`.
fn position_after(prefix: &str) -> (usize, usize) {
    let line = prefix.matches('\n').count() + 1;
    let last = prefix.rsplit('\n').next().unwrap_or("");
    (line, last.chars().count() + 1)
}

/// The lines of `text` as `(1-based line number, content)`, with LF or CR LF removed and
/// trailing empty lines dropped.
pub(super) fn lines(text: &str) -> Vec<(usize, &str)> {
    let mut out: Vec<(usize, &str)> = text
        .split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .collect();
    while out.last().is_some_and(|(_, l)| l.is_empty()) {
        out.pop();
    }
    out
}
