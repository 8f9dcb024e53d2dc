//! The application layer: programs built on the library, beside the command-line binary.
//! Nothing in the core modules (`map`, `mdp`, `plans`, `scenario`, `generate`, `coord`,
//! `tasks`, `sim`, `study`, `viz`) imports it.
//!
//! - [`demo`]: the paper demo and the showcase (recordings, figures, studies, markdown
//!   reports), used by `rescue-sim demo` and `examples/{paper_demo,showcase}.rs`.
//! - [`recording`]: is a file a Rerun recording.
//! - [`web`] (feature `web`): the Rerun web viewer and a folder's files served over HTTP, for
//!   `--web`.

pub mod demo;
pub mod recording;
#[cfg(feature = "web")]
pub mod web;
