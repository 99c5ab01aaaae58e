//! # EFDS shared types
//!
//! The single source of truth for what crosses a process boundary. Every sample is
//! `#[repr(C)]`, [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend), carries an explicit
//! type name that includes its layout version (so a process built against another layout
//! cannot even open the service), has a compile-time size check, and starts with the same
//! [`SampleHeader`].
//!
//! Conventions (docs/models.md §0): ISO 8855 frames (x forward, y left, z up), roll positive
//! right side down, pitch positive nose down, yaw positive left. SI units everywhere; the
//! unit is in every field name.
//!
//! A change of meaning or unit of a field is a rename **and** a bump of the sample's
//! `LAYOUT_VERSION` and type name.

#![deny(unsafe_code)]

pub mod codes;
pub mod samples;
pub mod services;

pub use codes::*;
pub use samples::*;
pub use services::*;

/// Standard gravity used everywhere in EFDS (docs/models.md §0), m/s².
pub const GRAVITY_M_S2: f64 = 9.81;

/// The maximum number of actuators any sample can carry (a 6-DOF Stewart platform).
pub const MAX_ACTUATORS: usize = 6;
