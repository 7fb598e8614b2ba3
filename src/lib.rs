//! The `fleet` command line over the fleet's parts: launching
//! (`launch`), experiments (`lab`), viewers (`view`) and the three roles
//! (`world`, `planner`, `monitor`); and the reference docs it writes of
//! itself.

pub mod commands;
pub mod reference;
