use std::path::PathBuf;

use crate::generate::family::FamilyError;
use crate::scenario::ScenarioError;

/// Why a study, an override or a records file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A scenario (with its overrides applied) is not valid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A generated family could not be laid out.
    #[error(transparent)]
    Family(#[from] FamilyError),
    /// A `--set KEY=VALUE` is malformed or names a key the schema does not have.
    #[error("--set {text}: {message}")]
    Override {
        /// The override as given.
        text: String,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {what}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// "cannot read", "cannot write", ...
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The study file is malformed.
    #[error("{file}: {key}: {message}")]
    Study {
        /// The study file.
        file: String,
        /// The key, e.g. `grid.sim.safety`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A records file is malformed or does not fit with the others.
    #[error("{file}:{line}: {message}")]
    Records {
        /// The records file.
        file: String,
        /// 1-based line (0: the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Records to merge hold the same run twice.
    #[error("duplicate run: point {point} seed {seed} is in {first} and in {second}")]
    Duplicate {
        /// Point index.
        point: usize,
        /// Seed.
        seed: u64,
        /// The first file holding it.
        first: String,
        /// The other.
        second: String,
    },
    /// Records to merge miss runs of the study.
    #[error("{missing} of {total} runs are missing (first: {first}); run the missing shards or pass --allow-missing")]
    Missing {
        /// How many.
        missing: usize,
        /// Runs of the whole study.
        total: usize,
        /// The first few, "point P seed S", and the shards they belong to.
        first: String,
    },
    /// A plans file is unreadable or was solved for another scenario.
    #[error("{path}: {message}")]
    Plans {
        /// The plans file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A plans file cannot be used.
    #[error(transparent)]
    PlansFile(#[from] crate::plans::PlansFileError),
    /// A figure could not be written.
    #[error(transparent)]
    Figure(#[from] crate::viz::figures::FigureError),
}
