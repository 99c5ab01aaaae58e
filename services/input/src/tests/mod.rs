//! The crate's unit tests that span its modules, one file per theme: the scripted driver
//! closed around an independent kinematic vehicle, and around the project's own vehicle
//! model.

mod closed_loop;
mod vehicle_loop;
