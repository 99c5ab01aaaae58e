//! `[plc_sim]`: the PLC simulator `plc-sim`, the independent judge of what plc-udp sends.
//!
//! The simulator takes its addresses and datagram format from `[plc]`, the stroke range
//! from `[platform]`, the nominal datagram period from `pipeline.tick_period_us`; this
//! section holds its actuator model and the limits it judges the datagram stream by.
//! The defaults mirror the rig (docs/models.md §1): SEW SL2 linear motors at 1 m/s, the
//! watchdog's 19.6 m/s² per actuator, a 20 ms position-loop lag, parking at 0.05 m/s.

use serde::Deserialize;

use crate::section::config_section;
use crate::ConfigError;

/// Which time the simulator divides stroke differences by to get speed and acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JudgeTimeBase {
    /// The difference of the datagrams' `t_origin_ns` (the vehicle ticks they derive
    /// from); falls back to `nominal` where that difference is not positive and in the
    /// bare format, which carries no time.
    Origin,
    /// The nominal tick period `pipeline.tick_period_us` × the sequence difference.
    Nominal,
}

config_section! {
/// `[plc_sim]`.
pub struct PlcSimParams in "plc_sim" |s| {
    /// Time constant of each simulated actuator's first-order lag behind its setpoint, s.
    actuator_time_constant_s: f64 = 0.02, above(0.0, 10.0);
    /// Speed limit of the simulated actuators and of the setpoint stream, m/s.
    max_speed_m_s: f64 = 1.0, above(0.0, 10.0);
    /// Acceleration limit of the simulated actuators and of the setpoint stream, m/s².
    max_acceleration_m_s2: f64 = 19.6, above(0.0, 10_000.0);
    /// Speed at which the PLC drives to the middle by itself (mode park, comm timeout), m/s.
    parking_speed_m_s: f64 = 0.05, above(0.0, s.max_speed_m_s);
    /// Every actuator within this distance of the middle: the state becomes parked, m.
    parked_tolerance_m: f64 = 0.0001, above(0.0, 0.01);
    /// Without a valid datagram for this long while active, the PLC parks by itself, ms.
    comm_timeout_ms: u32 = 100, int(2, 60_000);
    /// Period of the status datagrams, ms (sent only after the first datagram arrived).
    status_period_ms: u32 = 10, int(1, 10_000);
    /// Relative margin on the speed and acceleration limits before a violation is
    /// counted (on top of the exact 0.01 mm quantisation allowance), e.g. 0.01 = 1 %.
    limit_tolerance_ratio: f64 = 0.01, in_range(0.0, 1.0);
    /// Allowance of the receive-time speed check for the host's and the network's
    /// scheduling, ms: a setpoint must be within reach of each of the last ones received
    /// over the time between their arrivals plus one 1 ms step plus this.
    receive_jitter_ms: f64 = 1.0, in_range(0.0, 100.0);
    /// A switch to mode active with a setpoint farther than this from the actual stroke
    /// is a jump (a violation), m.
    mode_change_tolerance_m: f64 = 0.001, in_range(0.0, 0.35);
    /// Datagram intervals per half-window of the acceleration estimate (the second
    /// difference over 2 × this many intervals), so that the 0.01 mm quantisation does
    /// not swamp it: at 1 ms and 5 intervals its error is at most 0.8 m/s².
    acceleration_window_datagrams: u32 = 5, int(1, 100);
    /// The time base of the speed and acceleration checks.
    time_base: JudgeTimeBase = JudgeTimeBase::Origin;
    /// The judge's tilt limit on the strokes of active setpoints, degrees (rps3 and post4
    /// rigs).
    max_tilt_deg: f64 = 7.0, above(0.0, 45.0);
    /// The judge's roll- and pitch-rate limit on active setpoints, °/s (rps3 and post4
    /// rigs).
    max_tilt_rate_deg_s: f64 = 30.0, above(0.0, 360.0);
    /// post4 rigs: the posts' velocity feed-forward gain (0: the dissertation's PI loop;
    /// 1: the valve opening that gives the setpoint's velocity with no load, added to the
    /// PI command before the ±1 V limit; docs/four-post-rig.md).
    post4_velocity_feedforward: f64 = 0.0, in_range(0.0, 2.0);
    /// Test event: the PLC's own e-stop button is pressed this long after plc-sim
    /// started, s (negative: never). Only the host's reset datagram releases it.
    estop_at_s: f64 = -1.0, in_range(-1.0, 86_400.0);
    /// Test event: a drive fault (state fault, fault bit 16) this long after plc-sim
    /// started, s (negative: never). Only the host's reset datagram clears it.
    drive_fault_at_s: f64 = -1.0, in_range(-1.0, 86_400.0);
    /// Test event: from this long after plc-sim started (s, negative: never) and for
    /// `event_duration_s`, the status datagram is frozen: the last one before is sent
    /// again, byte for byte (same status sequence).
    status_freeze_at_s: f64 = -1.0, in_range(-1.0, 86_400.0);
    /// Test event: from this time (s, negative: never) and for `event_duration_s`, an old
    /// status datagram (32 periods old) is replayed after each real one.
    status_replay_at_s: f64 = -1.0, in_range(-1.0, 86_400.0);
    /// Test event: from this time (s, negative: never) and for `event_duration_s`, a
    /// well-formed status claiming parked at the middle, with the next status sequence,
    /// is sent from the PLC's own address after each real one (a spoofer).
    status_spoof_at_s: f64 = -1.0, in_range(-1.0, 86_400.0);
    /// Test event: from this time (s, negative: never) and for `event_duration_s`, park
    /// datagrams are taken as hold: the PLC keeps its position instead of parking.
    ignore_park_at_s: f64 = -1.0, in_range(-1.0, 86_400.0);
    /// Test event: a power cycle this long after plc-sim started, s (negative: never):
    /// state off, the status sequence starts again at 1, the setpoint sequence is
    /// forgotten, the actuators stay where they are, and active setpoints are refused
    /// until a park (fault bit 3, latched like the comm timeout).
    power_cycle_at_s: f64 = -1.0, in_range(-1.0, 86_400.0);
    /// How long the status freeze, replay, spoof and ignore-park events last, s.
    event_duration_s: f64 = 1.0, above(0.0, 86_400.0);
    /// Link impairments for fault-injection tests (`[plc_sim.impairments]`); off by default.
    impairments: ImpairmentParams = ImpairmentParams::default();
}
}

config_section! {
/// `[plc_sim.impairments]`: what the simulated link does to datagrams, for tests. Every
/// impairment acts only inside the window that opens `from_s` after the first datagram
/// arrived and lasts `duration_s`; with `duration_s = 0` (the default) the link is perfect.
/// The random choices come from a generator seeded with `seed`, so a run is repeatable
/// for the same arrival order.
pub struct ImpairmentParams in "plc_sim.impairments" |s| {
    /// Start of the window after the first datagram, s.
    from_s: f64 = 0.0, in_range(0.0, 86_400.0);
    /// Length of the window, s (0 = no impairment at all).
    duration_s: f64 = 0.0, in_range(0.0, 86_400.0);
    /// Share of incoming datagrams lost, 0..=1 (1 = the PLC is unreachable).
    loss_ratio: f64 = 0.0, in_range(0.0, 1.0);
    /// Share of incoming datagrams with one bit flipped, 0..=1.
    corrupt_ratio: f64 = 0.0, in_range(0.0, 1.0);
    /// Share of incoming datagrams delivered twice, 0..=1.
    duplicate_ratio: f64 = 0.0, in_range(0.0, 1.0);
    /// Share of incoming datagrams held back and delivered after the next one, 0..=1.
    reorder_ratio: f64 = 0.0, in_range(0.0, 1.0);
    /// Every incoming datagram is delivered this much later, ms.
    delay_ms: u32 = 0, int(0, 200);
    /// Share of the outgoing status datagrams lost, 0..=1.
    status_loss_ratio: f64 = 0.0, in_range(0.0, 1.0);
    /// A malformed status datagram (wrong length, magic, version or CRC, in turn) is sent
    /// to the host this often, ms (0 = never).
    garbage_status_period_ms: u32 = 0, int(0, 10_000);
    /// Seed of the random choices.
    seed: u64 = 1;
}
}

impl ImpairmentParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()
    }
}

impl PlcSimParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        self.impairments.validate()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn key_of(err: ConfigError) -> String {
        err.key()
            .map(str::to_string)
            .unwrap_or_else(|| panic!("not an invalid value: {err}"))
    }

    #[test]
    fn defaults_are_valid() {
        PlcSimParams::default().validate().unwrap();
    }

    #[test]
    fn parking_faster_than_the_speed_limit_is_rejected() {
        let params = PlcSimParams {
            parking_speed_m_s: 1.5,
            ..PlcSimParams::default()
        };
        assert_eq!(
            key_of(params.validate().unwrap_err()),
            "plc_sim.parking_speed_m_s"
        );
    }

    #[test]
    fn out_of_range_values_are_named() {
        let cases: [(PlcSimParams, &str); 4] = [
            (
                PlcSimParams {
                    actuator_time_constant_s: 0.0,
                    ..PlcSimParams::default()
                },
                "plc_sim.actuator_time_constant_s",
            ),
            (
                PlcSimParams {
                    comm_timeout_ms: 1,
                    ..PlcSimParams::default()
                },
                "plc_sim.comm_timeout_ms",
            ),
            (
                PlcSimParams {
                    status_period_ms: 0,
                    ..PlcSimParams::default()
                },
                "plc_sim.status_period_ms",
            ),
            (
                PlcSimParams {
                    acceleration_window_datagrams: 0,
                    ..PlcSimParams::default()
                },
                "plc_sim.acceleration_window_datagrams",
            ),
        ];
        for (params, key) in cases {
            assert_eq!(key_of(params.validate().unwrap_err()), key);
        }
    }

    #[test]
    fn impairment_values_out_of_range_are_named() {
        let with = |impairments: ImpairmentParams| PlcSimParams {
            impairments,
            ..PlcSimParams::default()
        };
        let cases: [(ImpairmentParams, &str); 4] = [
            (
                ImpairmentParams {
                    loss_ratio: 1.5,
                    ..ImpairmentParams::default()
                },
                "plc_sim.impairments.loss_ratio",
            ),
            (
                ImpairmentParams {
                    reorder_ratio: f64::NAN,
                    ..ImpairmentParams::default()
                },
                "plc_sim.impairments.reorder_ratio",
            ),
            (
                ImpairmentParams {
                    delay_ms: 201,
                    ..ImpairmentParams::default()
                },
                "plc_sim.impairments.delay_ms",
            ),
            (
                ImpairmentParams {
                    duration_s: -1.0,
                    ..ImpairmentParams::default()
                },
                "plc_sim.impairments.duration_s",
            ),
        ];
        for (impairments, key) in cases {
            assert_eq!(key_of(with(impairments).validate().unwrap_err()), key);
        }
        #[derive(Debug, Deserialize)]
        #[allow(dead_code)]
        struct Wrap {
            plc_sim: PlcSimParams,
        }
        assert!(toml::from_str::<Wrap>("[plc_sim.impairments]\nloss = 0.1\n").is_err());
    }

    #[test]
    fn section_file_parses_to_the_defaults() {
        #[derive(Deserialize)]
        struct Wrap {
            plc_sim: PlcSimParams,
        }
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/default.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let parsed: Wrap = toml::from_str(&text).unwrap();
        assert_eq!(parsed.plc_sim, PlcSimParams::default());
        assert!(toml::from_str::<Wrap>("[plc_sim]\ntime_base = \"wall\"\n").is_err());
    }
}
