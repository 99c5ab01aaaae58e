//! # plc-udp: the last door before the PLC
//!
//! plc-udp never trusts what reaches it: [`guard::LinkGuard`] checks every approved
//! setpoint again (actuator count, finiteness, stroke range, the speed the step implies,
//! sequence, freshness) before [`protocol`] encodes a datagram; a setpoint that fails is
//! counted and never sent. If approved setpoints stop, the shell tells the PLC to park.

pub mod guard;
pub mod link;
pub mod protocol;
