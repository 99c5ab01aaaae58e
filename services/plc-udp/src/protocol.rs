//! PLC wire protocol v1 (placeholder, being written).
