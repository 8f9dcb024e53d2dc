//! Visualisation.
pub mod figures;
