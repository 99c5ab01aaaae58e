//! The pipeline's own settings: rates, names, placement, the PLC link, the supervisor.

use std::net::SocketAddr;

use serde::Deserialize;

use crate::section::config_section;
use crate::{check, ConfigError};

config_section! {
/// `[pipeline]`: rates, service names, memory locking.
pub struct PipelineParams in "pipeline" |s| {
    /// Prefix of every iceoryx2 service name, so that pipelines never collide.
    /// Letters, digits, `_`, `-` and `/`; 1 to 64 characters.
    service_prefix: String = "efds".into();
    /// The vehicle's tick period, µs (1000 = 1 kHz; 250 to 10000).
    tick_period_us: u32 = 1000, int(250, 10_000);
    /// The driver input's period, ms (1 to 100; the dissertation's 20).
    input_period_ms: u32 = 20, int(1, 100);
    /// Lock all memory of each process (`mlockall`) so that no page fault stalls a tick.
    lock_memory: bool = true;
    /// The CPU wake-up latency held on `/dev/cpu_dma_latency` for the run, µs (0: idle
    /// CPUs poll instead of sleeping deeply); −1 leaves the machine's setting alone.
    cpu_dma_latency_us: i32 = 0, int(-1, 1_000_000);
    /// Admit one more publisher on the model services (driver_input, vehicle_motion,
    /// platform_pose, actuator_command) for the fault-injection tests' buggy upstreams.
    /// Never on the approved setpoints; refused with `plc.simulated = false`.
    fault_injection_publishers: bool = false;
}
}

impl PipelineParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        let prefix_ok = !self.service_prefix.is_empty()
            && self.service_prefix.len() <= 64
            && self
                .service_prefix
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '/'))
            && !self.service_prefix.starts_with('/');
        if !prefix_ok {
            return Err(ConfigError::invalid(
                "pipeline.service_prefix",
                format!("{:?}", self.service_prefix),
                "1 to 64 characters of letters, digits, '_', '-', '/', not starting with '/'",
            ));
        }
        Ok(())
    }
}

/// A scheduling policy as written in the config.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PolicyName {
    /// SCHED_FIFO real-time; falls back to `other` with a warning when refused.
    Fifo,
    /// SCHED_OTHER time-sharing.
    Other,
}

/// Where and how one process runs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessPlacement {
    /// The CPU to pin to; −1 leaves the process unpinned.
    pub cpu: i32,
    /// The scheduling policy.
    pub policy: PolicyName,
    /// SCHED_FIFO priority 1..=99 (ignored for `other`).
    pub priority: i32,
}

impl ProcessPlacement {
    fn new(cpu: i32, policy: PolicyName, priority: i32) -> Self {
        Self {
            cpu,
            policy,
            priority,
        }
    }

    fn validate(&self, key: &str) -> Result<(), ConfigError> {
        check::int_in_range(&format!("{key}.cpu"), i64::from(self.cpu), -1, 1023)?;
        if self.policy == PolicyName::Fifo {
            check::int_in_range(&format!("{key}.priority"), i64::from(self.priority), 1, 99)?;
        }
        Ok(())
    }
}

/// `[placement.<process>]`: CPU, policy and priority of each process.
///
/// The default spreads the 1 ms chain over the machine's two cores: the vehicle and the
/// MCA on CPU 1, the IK, watchdog and plc-udp on CPU 1 too (one tick flows through them
/// in sequence, so they never compete), the 20 ms input and the supervisor on CPU 0.
/// Priorities fall along the chain so that a stage that woke the next is not preempted
/// before it publishes; the watchdog and plc-udp rank highest.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlacementParams {
    /// The supervisor.
    pub supervisor: ProcessPlacement,
    /// The driver input.
    pub input: ProcessPlacement,
    /// The vehicle model and 1 ms clock.
    pub vehicle: ProcessPlacement,
    /// The MCA.
    pub mca: ProcessPlacement,
    /// The IK.
    pub ik: ProcessPlacement,
    /// The watchdog.
    pub watchdog: ProcessPlacement,
    /// The UDP link to the PLC.
    pub plc_udp: ProcessPlacement,
    /// The PLC simulator.
    pub plc_sim: ProcessPlacement,
}

impl Default for PlacementParams {
    fn default() -> Self {
        use PolicyName::{Fifo, Other};
        Self {
            supervisor: ProcessPlacement::new(0, Other, 0),
            input: ProcessPlacement::new(0, Fifo, 60),
            vehicle: ProcessPlacement::new(1, Fifo, 80),
            mca: ProcessPlacement::new(1, Fifo, 81),
            ik: ProcessPlacement::new(1, Fifo, 82),
            watchdog: ProcessPlacement::new(1, Fifo, 84),
            plc_udp: ProcessPlacement::new(1, Fifo, 85),
            plc_sim: ProcessPlacement::new(0, Fifo, 70),
        }
    }
}

impl PlacementParams {
    /// Check every process's placement.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, placement) in self.all() {
            placement.validate(&format!("placement.{name}"))?;
        }
        Ok(())
    }

    /// Every process with its config name.
    pub fn all(&self) -> [(&'static str, &ProcessPlacement); 8] {
        [
            ("supervisor", &self.supervisor),
            ("input", &self.input),
            ("vehicle", &self.vehicle),
            ("mca", &self.mca),
            ("ik", &self.ik),
            ("watchdog", &self.watchdog),
            ("plc_udp", &self.plc_udp),
            ("plc_sim", &self.plc_sim),
        ]
    }

    /// The placement of a process by its binary name (`plc-udp` and `plc_udp` both work).
    pub fn for_process(&self, name: &str) -> Option<&ProcessPlacement> {
        let key = name.replace('-', "_");
        self.all()
            .into_iter()
            .find(|(candidate, _)| *candidate == key)
            .map(|(_, placement)| placement)
    }
}

/// The datagram format sent to the PLC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlcFormat {
    /// EFDS protocol v1 (docs/plc-protocol.md): 52-byte setpoints with mode, sequence, CRC.
    V1,
    /// The dissertation's bare format: the n strokes as i32 in 0.01 mm, nothing else.
    Bare,
}

config_section! {
/// `[plc]`: the UDP link between plc-udp and the PLC.
pub struct PlcLinkParams in "plc" |s| {
    /// Start the PLC simulator on `plc_address` in place of the real PLC.
    simulated: bool = true;
    /// The PLC's address and port, where setpoints are sent.
    plc_address: String = "127.0.0.1:50600".into();
    /// The host's address and port, where plc-udp listens for status datagrams.
    host_address: String = "127.0.0.1:50601".into();
    /// The datagram format.
    format: PlcFormat = PlcFormat::V1;
    /// If approved setpoints stop for longer than this, plc-udp sends mode park, ms.
    park_after_silence_ms: u32 = 50, int(2, 10_000);
    /// Status datagrams older than this make the link state `timeout`, ms.
    status_timeout_ms: u32 = 200, int(10, 60_000);
    /// plc-udp's re-check on its own send times: how much later than the time between
    /// two sends a setpoint may have been due (scheduling jitter), ms; a step must be
    /// within the speed and tilt-rate limits over the send-time difference plus this.
    send_jitter_ms: f64 = 1.0, in_range(0.0, 20.0);
    /// plc-udp's re-check of acceleration and tilt rate: datagram intervals per
    /// half-window of the second difference (on the origin stamps), as plc-sim's.
    acceleration_window_datagrams: u32 = 5, int(1, 7);
}
}

impl PlcLinkParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        self.plc_socket_addr()?;
        self.host_socket_addr()?;
        Ok(())
    }

    /// The PLC's address.
    pub fn plc_socket_addr(&self) -> Result<SocketAddr, ConfigError> {
        parse_addr("plc.plc_address", &self.plc_address)
    }

    /// The host's address.
    pub fn host_socket_addr(&self) -> Result<SocketAddr, ConfigError> {
        parse_addr("plc.host_address", &self.host_address)
    }
}

pub(crate) fn parse_addr(key: &str, text: &str) -> Result<SocketAddr, ConfigError> {
    text.parse().map_err(|_| {
        ConfigError::invalid(
            key,
            format!("{text:?}"),
            "an IP address and port such as \"127.0.0.1:50600\"",
        )
    })
}

config_section! {
/// `[supervisor]`: start-up, status and shut-down timing.
pub struct SupervisorParams in "supervisor" |s| {
    /// How long every stage has to report ready after start, s.
    startup_timeout_s: f64 = 10.0, in_range(0.5, 600.0);
    /// How long parking may take before the supervisor stops anyway, s.
    park_timeout_s: f64 = 10.0, in_range(0.5, 600.0);
    /// A stage whose heartbeat is older than this is reported dead, s.
    heartbeat_timeout_s: f64 = 1.0, in_range(0.2, 60.0);
    /// Start the watchdog's soft start as soon as every stage is ready.
    auto_start: bool = true;
    /// What to do when a model process (input, vehicle, mca, ik) dies: always park first
    /// and report; then stop everything, or restart the dead process and stay parked
    /// until an operator start. A dead watchdog, plc-udp or plc-sim always stops.
    on_model_exit: ModelExitPolicy = ModelExitPolicy::ParkAndStop;
    /// With `park-and-restart`: restarts allowed per model process before the
    /// supervisor stops instead (a process that keeps dying is not restarted forever).
    max_model_restarts: u32 = 3, int(0, 1000);
}
}

/// `[supervisor] on_model_exit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelExitPolicy {
    /// Park, report, stop every process (the run fails).
    ParkAndStop,
    /// Park, report, restart the dead process; motion resumes through a soft start only
    /// on an operator start command, never by itself.
    ParkAndRestart,
}

impl SupervisorParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_prefix_is_rejected_with_its_value() {
        let params = PipelineParams {
            service_prefix: "bad prefix!".into(),
            ..PipelineParams::default()
        };
        let err = params.validate().unwrap_err().to_string();
        assert!(
            err.contains("pipeline.service_prefix") && err.contains("bad prefix!"),
            "{err}"
        );
    }

    #[test]
    fn fifo_priority_out_of_range_is_rejected() {
        let mut placement = PlacementParams::default();
        placement.vehicle.priority = 120;
        let err = placement.validate().unwrap_err().to_string();
        assert!(
            err.contains("placement.vehicle.priority") && err.contains("120"),
            "{err}"
        );
    }

    #[test]
    fn the_model_exit_policy_parses_its_two_names_and_rejects_others() {
        let parse = |text: &str| toml::from_str::<SupervisorParams>(text);
        assert_eq!(
            parse("on_model_exit = \"park-and-restart\"")
                .unwrap()
                .on_model_exit,
            ModelExitPolicy::ParkAndRestart
        );
        assert_eq!(
            parse("on_model_exit = \"park-and-stop\"")
                .unwrap()
                .on_model_exit,
            ModelExitPolicy::ParkAndStop
        );
        let err = parse("on_model_exit = \"restart\"")
            .unwrap_err()
            .to_string();
        assert!(err.contains("park-and-restart"), "{err}");
        let params = SupervisorParams {
            max_model_restarts: 5000,
            ..SupervisorParams::default()
        };
        let err = params.validate().unwrap_err().to_string();
        assert!(
            err.contains("supervisor.max_model_restarts") && err.contains("5000"),
            "{err}"
        );
    }

    #[test]
    fn bad_address_is_rejected() {
        let params = PlcLinkParams {
            plc_address: "localhost".into(),
            ..PlcLinkParams::default()
        };
        let err = params.validate().unwrap_err().to_string();
        assert!(err.contains("plc.plc_address"), "{err}");
    }

    #[test]
    fn placement_by_binary_name() {
        let placement = PlacementParams::default();
        assert_eq!(placement.for_process("plc-udp"), Some(&placement.plc_udp));
        assert_eq!(placement.for_process("nope"), None);
    }
}
