//! The `fleet` command line over the fleet's parts: launching
//! (`launch`), experiments (`lab`), viewers (`view`) and the three roles
//! (`world`, `planner`, `monitor`).

pub mod commands;
