//! End-to-end and fault-injection tests over real processes.
