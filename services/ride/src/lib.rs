//! # Road and ride comfort
//!
//! The road under the vehicle and the models that say what its unevenness does to the
//! body, the seat and the driver's head (MODELS.md §3, §4.1, §4.2, §4.5).
//!
//! [`surface::RoadSurface`] is the one interface between a road and a vehicle model: the
//! height of the left or right track at a travelled distance. The vehicle samples it at
//! each wheel's own distance, so the rear axle sees the front profile delayed by the
//! wheelbase by construction.

pub mod surface;
