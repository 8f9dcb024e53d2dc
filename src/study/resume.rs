//! `--resume`: a records file read back to be continued. Its trailing partial line (a run cut
//! off while being written) is cut from the file; its header must be the one this invocation
//! would write.

use std::collections::HashSet;
use std::path::Path;

use super::records::{self, Format, Meta, RecordsFile};
use super::StudyError;

/// A records file to continue.
#[derive(Debug, Clone)]
pub struct Resumed {
    /// Its complete lines, read back.
    pub file: RecordsFile,
    /// Bytes of a partial last line cut from the file (0: none).
    pub dropped: usize,
}

impl Resumed {
    /// The (point, seed) pairs the file holds.
    pub fn held(&self) -> HashSet<(usize, u64)> {
        self.file
            .records
            .iter()
            .map(|(_, _, r)| (r.point, r.report.seed))
            .collect()
    }
}

/// Reads `path` to continue it with runs of `meta` in `format`: `None` when there is nothing
/// to continue (no file, or not one complete line: the file is then emptied). Refuses a file
/// whose header differs from `meta` in any field (shard and fingerprint included), another
/// format, and a run held twice. The file is changed (its partial last line cut) only when it
/// is accepted.
pub fn resume(path: &Path, format: Format, meta: &Meta) -> Result<Option<Resumed>, StudyError> {
    let name = path.display().to_string();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(path, "cannot read", e)),
    };
    let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    if complete == 0 {
        truncate(path, 0)?;
        return Ok(None);
    }
    let text = std::str::from_utf8(&bytes[..complete]).map_err(|e| StudyError::Records {
        file: name.clone(),
        line: 0,
        message: format!("not UTF-8 text: {e}"),
    })?;
    let file = records::parse(&name, text)?;
    check_header(&file, format, meta)?;
    check_unique(&file)?;
    truncate(path, complete as u64)?;
    Ok(Some(Resumed {
        file,
        dropped: bytes.len() - complete,
    }))
}

fn check_header(file: &RecordsFile, format: Format, meta: &Meta) -> Result<(), StudyError> {
    let bad = |message: String| StudyError::Records {
        file: file.name.clone(),
        line: 1,
        message,
    };
    if file.format != format {
        return Err(bad(format!(
            "cannot resume: the file is {}, this invocation writes {} (--format)",
            file.format.name(),
            format.name()
        )));
    }
    match meta.mismatch(&file.meta, true) {
        None => Ok(()),
        Some((field, here, there)) => Err(bad(format!(
            "cannot resume: the header's {field} is {there}, this invocation's is {here}; resume with the arguments that wrote the file, or write another file"
        ))),
    }
}

fn check_unique(file: &RecordsFile) -> Result<(), StudyError> {
    let mut seen = HashSet::new();
    for (_, _, r) in &file.records {
        if !seen.insert((r.point, r.report.seed)) {
            return Err(StudyError::Duplicate {
                point: r.point,
                seed: r.report.seed,
                first: file.name.clone(),
                second: file.name.clone(),
            });
        }
    }
    Ok(())
}

fn truncate(path: &Path, len: u64) -> Result<(), StudyError> {
    std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .and_then(|f| f.set_len(len))
        .map_err(|e| io(path, "cannot cut the partial last line", e))
}

fn io(path: &Path, what: &'static str, source: std::io::Error) -> StudyError {
    StudyError::Io {
        path: path.to_path_buf(),
        what,
        source,
    }
}
