//! Criterion benches of each core's step and of the transport.
