//! Visualisation: the Rerun implementation ([`rerun_recorder`]) of the simulation's
//! [`Recorder`] trait (re-exported here with the in-memory and no-op recorders), and PNG figures.

pub mod figures;
pub mod plots;
pub mod rerun_recorder;

pub use crate::sim::recorder::{MemoryRecorder, NoopRecorder, Recorder, Scene};
