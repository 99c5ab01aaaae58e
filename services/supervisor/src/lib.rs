//! # supervisor: the decisions and the report
//!
//! The binary (`main.rs`, `children.rs`) starts, pins and watches the processes and
//! parks the platform before it stops. What it decides lives here, pure and tested:
//! [`policy`] (why a run stops, whether a dead process is restarted, which stage is
//! missing or silent) and [`report`] (the run's report and why it is not clean).

pub mod policy;
pub mod report;
