//! Criterion benches of each core's step (`benches/core_steps.rs`) and of the iceoryx2
//! transport (`benches/transport.rs`). Run: `cargo bench -p efds-benches`.
//! Results are reported with the machine they ran on (docs/performance.md), never
//! asserted in tests.
