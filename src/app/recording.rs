//! Is a file a Rerun recording? (`rescue-sim view`, before a viewer is started on it.)

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The first bytes of an `.rrd` file (`re_log_encoding::rrd::RRD_FOURCC` and its older
/// versions, which the viewer still reads).
const RRD_MAGIC: [&[u8; 4]; 3] = [b"RRF2", b"RRF1", b"RRF0"];

/// A path that is not a readable Rerun recording.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct NotARecording {
    /// The path the user gave.
    pub path: PathBuf,
    /// What is wrong with it.
    pub problem: String,
}

/// Checks that `path` is a readable Rerun recording: named `.rrd` and starting with its magic
/// bytes (not its name only).
pub fn check_recording(path: &Path) -> Result<(), NotARecording> {
    let fail = |problem: String| NotARecording {
        path: path.to_path_buf(),
        problem,
    };
    if path.is_dir() {
        return Err(fail("a folder, not a recording".into()));
    }
    if path.extension().and_then(|e| e.to_str()) != Some("rrd") {
        return Err(fail("not a Rerun recording (.rrd)".into()));
    }
    let mut f = File::open(path).map_err(|e| fail(format!("cannot open: {e}")))?;
    let mut head = [0u8; 4];
    f.read_exact(&mut head)
        .map_err(|_| fail("too short to be a Rerun recording".into()))?;
    if !RRD_MAGIC.iter().any(|m| **m == head) {
        return Err(fail(
            "not a Rerun recording (it does not start with RRF2)".into(),
        ));
    }
    Ok(())
}
