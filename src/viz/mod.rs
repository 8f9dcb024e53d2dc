//! Visualisation.
