//! Recordings of EFDS runs.
//!
//! - [`channels`]: what is recorded: every service of a pipeline, one MCAP channel each,
//!   its sample type, JSON schema and JSON encoding (field names and units as in
//!   shared-types);
//! - [`gaps`]: samples a subscriber missed, from the per-publisher sequence numbers;
//! - [`write`]: the MCAP file (zstd chunks, the run's metadata and attachments);
//! - [`taps`]: the side processes' subscribers on every service, drained into a sink;
//! - [`read`]: a recording read back: summary, messages, CSV export, vehicle motion for
//!   `replay --from-mcap`;
//!
//! The `recorder` binary is the process shell (passive subscribers polled on its own
//! clock, never a listener on the 1 ms path); `efds-inspect` (tools/inspect) reads
//! recordings.

pub mod channels;
pub mod gaps;
pub mod read;
pub mod taps;
pub mod write;

#[cfg(test)]
mod tests;
