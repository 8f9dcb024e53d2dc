//! What the robots sense: a 2D lidar on the true building ([`lidar`]) and the team's belief
//! built from its scans ([`belief`], a log-odds occupancy grid as in OctoMap).
//!
//! Below the simulation (which takes scans on control ticks, `sim::mission::sense`) and above
//! the map: it reads occupancy grids and knows nothing of missions.

pub mod belief;
pub mod lidar;

pub use belief::{BeliefMap, LogOdds, Update};
pub use lidar::{cast_disc, cast_walls, Disc, Lidar, Ray, Return, Scan};
