//! # EFDS runtime: the common shell of every process
//!
//! What every process needs around its pure core, and nothing else:
//! - [`clock`]: the monotonic clock and the absolute-deadline [`clock::PeriodicTimer`];
//! - [`placement`]: pinning (core_affinity), SCHED_FIFO priority (thread-priority) and
//!   memory locking, each with a one-line warning and a fallback when the OS refuses;
//! - [`signals`]: SIGINT/SIGTERM as a flag the loop checks;
//! - [`futex_event`]: the iceoryx2 service type of every port, whose event wakes a stage
//!   through a futex in shared memory;
//! - [`ports`]: iceoryx2 node and port creation with the QoS of
//!   [`shared_types::ServiceSpec`], publishers that stamp the header and wake the next stage;
//! - [`stats`]: loop-time and lateness histograms and deadline-miss counters that never
//!   allocate while recording;
//! - [`heartbeat`]: the liveness sample every stage sends to the supervisor;
//! - [`cli`]: the arguments every stage process takes;
//! - [`pm_qos`]: the CPU wake-up latency request (`/dev/cpu_dma_latency`) held for a run.

pub mod cli;
pub mod clock;
pub mod futex_event;
pub mod heartbeat;
pub mod net;
pub mod placement;
pub mod pm_qos;
pub mod ports;
pub mod relay;
pub mod signals;
pub mod stats;

pub use placement::{apply_placement, lock_memory, PlacementOutcome};
pub use pm_qos::CpuLatencyRequest;
