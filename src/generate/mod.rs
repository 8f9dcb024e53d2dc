//! Generated floors and scenarios: random floors of a family with a scenario laid out on them
//! ([`family`]: corridor, rooms, warehouse, crowd, dead-end), automatic layouts of robots,
//! victims and exits on any map ([`auto`]), and rooms-and-doors floors of any size for the
//! planner's benchmarks and tests ([`floors`]).

pub mod auto;
pub mod family;
pub mod floors;
