//! The application layer: programs built on the library, beside the command-line binary.
//! Nothing in the core modules (`map`, `mdp`, `plans`, `scenario`, `generate`, `coord`,
//! `tasks`, `sim`, `study`, `viz`) imports it.
//!
//! - [`demo`]: the paper demo and the showcase (recordings, figures, studies, markdown
//!   reports), used by `rescue-sim demo` and `examples/{paper_demo,showcase}.rs`.

pub mod demo;
