//! Where a study's (or a command's) scenario comes from, and its variants under overrides.

use std::path::{Path, PathBuf};

use super::overrides::{apply_all, Override};
use super::StudyError;
use crate::generate::family::{self, Family, Generated};
use crate::scenario::{Scenario, Source, PAPER_TOML};

/// A scenario before validation: its TOML text and how to read its map.
#[derive(Debug, Clone)]
pub enum ScenarioInput {
    /// The embedded paper scenario.
    Paper,
    /// A scenario file and its text.
    File {
        /// The file.
        path: PathBuf,
        /// Its text.
        text: String,
    },
    /// A generated family floor (`rescue-sim generate`).
    Family(Box<Generated>),
}

impl ScenarioInput {
    /// The paper scenario when `path` is `None`, else the file (read now).
    pub fn load(path: Option<&Path>) -> Result<Self, StudyError> {
        match path {
            None => Ok(ScenarioInput::Paper),
            Some(p) => {
                let text =
                    std::fs::read_to_string(p).map_err(|e| crate::scenario::ScenarioError::Io {
                        path: p.to_path_buf(),
                        source: e,
                    })?;
                Ok(ScenarioInput::File {
                    path: p.to_path_buf(),
                    text,
                })
            }
        }
    }

    /// A generated floor of a family.
    pub fn family(kind: Family, seed: u64, robots: usize) -> Result<Self, StudyError> {
        Ok(ScenarioInput::Family(Box::new(family::generate(
            kind, seed, robots,
        )?)))
    }

    fn text(&self) -> &str {
        match self {
            ScenarioInput::Paper => PAPER_TOML,
            ScenarioInput::File { text, .. } => text,
            ScenarioInput::Family(g) => &g.toml,
        }
    }

    fn source(&self) -> Source {
        match self {
            ScenarioInput::Paper => Source::Embedded,
            ScenarioInput::File { path, .. } => Source::File(path.clone()),
            ScenarioInput::Family(g) => Source::File(PathBuf::from(format!("{}.toml", g.name))),
        }
    }

    /// The scenario's TOML with the overrides applied (checked against the schema).
    pub fn variant_text(&self, sets: &[Override]) -> Result<String, StudyError> {
        apply_all(self.text(), &self.source(), sets)
    }

    /// The validated scenario with the overrides applied; `max_cells` overrides `map.max_cells`.
    pub fn scenario(
        &self,
        sets: &[Override],
        max_cells: Option<u64>,
    ) -> Result<Scenario, StudyError> {
        let text = self.variant_text(sets)?;
        let r = match self {
            ScenarioInput::Paper => Scenario::paper_from_toml(&text),
            ScenarioInput::File { path, .. } => Scenario::from_toml_with(&text, path, max_cells),
            ScenarioInput::Family(g) => {
                Scenario::from_texts(&g.name, &text, &g.map_file, &g.map_text)
            }
        };
        r.map_err(|e| match e {
            // The line and column would be those of the edited document, not of the file:
            // name the file and the overrides instead (the key names the culprit).
            crate::scenario::ScenarioError::Invalid { key, message, .. } if !sets.is_empty() => {
                crate::scenario::ScenarioError::Invalid {
                    location: format!(
                        "{} with --set {}",
                        self.source(),
                        sets.iter()
                            .map(|o| o.text())
                            .collect::<Vec<_>>()
                            .join(" --set ")
                    ),
                    key,
                    message,
                }
                .into()
            }
            e => e.into(),
        })
    }

    /// The text that planning depends on: the variant without its `[sim]` table (two variants
    /// with the same key share their plans).
    pub fn planning_key(&self, sets: &[Override]) -> Result<String, StudyError> {
        let text = self.variant_text(sets)?;
        let mut doc: toml::Table = toml::from_str(&text).map_err(|e| StudyError::Override {
            text: String::new(),
            message: e.to_string(),
        })?;
        doc.remove("sim");
        Ok(doc.to_string())
    }
}
