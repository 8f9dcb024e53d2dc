use std::path::PathBuf;

use crate::map::MapError;
use crate::mdp::PlanError;

/// Why a scenario cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The scenario file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown key, wrong type); the message has line and column.
    #[error("{source_name}: {message}")]
    Toml {
        /// The scenario's name or path.
        source_name: String,
        /// toml's message, with line and column.
        message: String,
    },
    /// A value is not acceptable.
    #[error("{location}: {key}: {message}")]
    Invalid {
        /// `file:line:column` where the key's value is, or the file alone.
        location: String,
        /// The key, e.g. `robots[1].start`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The map could not be loaded.
    #[error(transparent)]
    Map(#[from] MapError),
    /// The map that the scenario's `map.file` names could not be loaded.
    #[error("{location}: map.file: {source}")]
    MapFile {
        /// `file:line:column` of the `map.file` value.
        location: String,
        /// Why (the error names the map file).
        source: MapError,
    },
    /// Planning failed.
    #[error("{source_name}: planning for goal '{goal}': {source}")]
    Plan {
        /// The scenario's path.
        source_name: String,
        /// The goal.
        goal: String,
        /// Why.
        source: PlanError,
    },
}
