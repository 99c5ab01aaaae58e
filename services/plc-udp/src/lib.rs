//! plc-udp: the last door before the PLC.

pub mod protocol;
