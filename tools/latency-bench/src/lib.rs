//! # latency-bench: where every microsecond of the EFDS pipeline goes
//!
//! Runs the real multi-process pipeline (the stage binaries and plc-sim on loopback) and,
//! in the same invocation, three baselines on the same machine, and measures per tick the
//! timer's lateness, each hop, end-to-end latency to `send` returned and to arrival at the
//! PLC, the period jitter the PLC sees and deadline misses:
//!
//! - [`pipeline`]: `iceoryx2`, the pipeline itself, watched by a passive observer;
//! - [`threads`]: `timer_floor` (a loop that only sleeps to absolute deadlines) and
//!   `threads_crossbeam` (the same cores as threads connected by crossbeam channels);
//! - [`udp_chain`]: `udp_loopback` (the same cores as processes chained by UDP);
//! - [`chain`]: the cores and the per-tick trace the baselines carry;
//! - [`record`], [`mode`]: histograms (allocated before, never while recording) and results;
//! - [`output`]: table, JSON, HdrHistogram V2 logs, PNG percentile plot;
//! - [`setup`]: conditions, the private config, the competing CPU load.

pub mod chain;
pub mod mode;
pub mod output;
pub mod pingpong;
pub mod pipeline;
pub mod record;
pub mod setup;
pub mod threads;
pub mod udp_chain;
