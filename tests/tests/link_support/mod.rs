//! Helpers of the link and last-door fault suites (fault_link.rs, fault_door.rs,
//! fault_load.rs): the park-time bound computed from the config's limits, the checks every
//! case makes of the supervisor's report, signals, a CPU hog that always stops, and status
//! datagrams built by hand.

#![allow(dead_code)]

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use efds_config::Config;
use serde_json::Value;

/// Margin on a park-time bound for the 1 ms discretisation of the simulator and of the
/// host's loops (a few steps), s.
pub const STEP_MARGIN_S: f64 = 0.005;
/// Margin on a reaction time (plc-udp's 1 ms loop, its scheduling on a loaded machine), s.
pub const REACTION_MARGIN_S: f64 = 0.010;

/// The upper bound on how long the simulated PLC needs to park from `offset_m` away from
/// the middle moving at `speed_m_s`, from its limits (`[plc_sim]`): in the worst case it
/// first moves away at `speed_m_s` and brakes at the acceleration limit, then reaches the
/// parking speed toward the middle, travels the distance at the parking speed, and ends
/// on its first-order lag (time constant τ) from the distance where the speed clamp lets
/// go (parking speed × τ) down to the parked tolerance.
pub fn park_bound_s(config: &Config, offset_m: f64, speed_m_s: f64) -> f64 {
    let p = &config.plc_sim;
    let a = p.max_acceleration_m_s2;
    let v_park = p.parking_speed_m_s;
    let tau = p.actuator_time_constant_s;
    let turn_s = (speed_m_s + v_park) / a;
    let overshoot_m = speed_m_s * speed_m_s / (2.0 * a);
    let cruise_s = (offset_m + overshoot_m) / v_park;
    let lag_s = tau * (v_park * tau / p.parked_tolerance_m).max(1.0).ln();
    turn_s + cruise_s + lag_s + STEP_MARGIN_S
}

/// What a case found about the PLC's last parking (from plc-sim's report).
#[derive(Debug, Clone, Copy)]
pub struct Parking {
    /// From the last accepted datagram to the start of parking, s.
    pub reaction_s: f64,
    /// From the start of parking to parked, s.
    pub park_s: f64,
    /// The bound on `park_s`, s.
    pub bound_s: f64,
    /// Offset from the middle when parking began, m.
    pub offset_m: f64,
}

/// The supervisor's JSON report's plc-sim part: zero violations, parked at the middle
/// (within the parked tolerance), and the last parking within its bound. Returns it.
pub fn assert_plc_parked_safely(config: &Config, report: &Value, cause: &str) -> Parking {
    let plc = &report["plc"];
    assert_eq!(
        plc["violations"].as_u64(),
        Some(0),
        "violations at plc-sim: {plc}"
    );
    assert_eq!(plc["final_state"], "parked", "{plc}");
    let middle_m = config.platform.stroke_middle_m();
    let strokes = plc["final_strokes_m"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert_eq!(strokes.len(), config.platform.actuator_count(), "{plc}");
    for stroke in strokes {
        let stroke = stroke.as_f64().unwrap_or(f64::NAN);
        assert!(
            (stroke - middle_m).abs() <= config.plc_sim.parked_tolerance_m + 1e-9,
            "final stroke {stroke} m, middle {middle_m} m"
        );
    }
    let last = &plc["last_parking"];
    assert_eq!(last["cause"], cause, "{last}");
    let number = |key: &str| {
        last[key]
            .as_f64()
            .unwrap_or_else(|| panic!("last_parking.{key} missing: {last}"))
    };
    let offset_m = number("start_offset_m");
    let bound_s = park_bound_s(config, offset_m, number("start_speed_m_s"));
    let park_s = number("parked_s") - number("started_s");
    assert!(
        park_s <= bound_s,
        "parked in {park_s:.3} s, bound {bound_s:.3} s: {last}"
    );
    Parking {
        reaction_s: number("started_s") - number("last_accepted_before_s"),
        park_s,
        bound_s,
        offset_m,
    }
}

/// The config a [`efds_system_tests::TestRig`] wrote.
pub fn load_config(path: &std::path::Path) -> Config {
    Config::load(path).unwrap_or_else(|err| panic!("config {}: {err}", path.display()))
}

/// Send `signal` (e.g. "KILL") to `pid`.
pub fn signal(pid: u32, signal: &str) {
    let status = std::process::Command::new("kill")
        .args([format!("-{signal}"), pid.to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill -{signal} {pid}");
}

/// Two busy threads (one per core of this machine) under the normal time-sharing policy,
/// never SCHED_FIFO; they stop when this is dropped, also when the test panics.
pub struct CpuHog {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<u64>>,
}

impl CpuHog {
    /// Start `threads` busy threads.
    pub fn start(threads: usize) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..threads)
            .map(|_| {
                let stop = Arc::clone(&stop);
                std::thread::spawn(move || {
                    assert_eq!(
                        own_policy(),
                        Some(0),
                        "the hog must run under SCHED_OTHER (policy 0)"
                    );
                    let mut spins = 0_u64;
                    while !stop.load(Ordering::Relaxed) {
                        spins = std::hint::black_box(spins.wrapping_add(1));
                    }
                    spins
                })
            })
            .collect();
        Self { stop, threads }
    }

    /// Stop and join; the spins of each thread.
    pub fn stop(mut self) -> Vec<u64> {
        self.halt()
    }

    fn halt(&mut self) -> Vec<u64> {
        self.stop.store(true, Ordering::Relaxed);
        self.threads
            .drain(..)
            .map(|t| t.join().unwrap_or(0))
            .collect()
    }
}

impl Drop for CpuHog {
    fn drop(&mut self) {
        self.halt();
    }
}

/// The scheduling policy of the calling thread (field 41 of /proc/thread-self/stat).
fn own_policy() -> Option<u32> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // The command name (field 2) is in parentheses and may contain spaces.
    let after_name = stat.rsplit_once(')')?.1;
    // Fields from 3 on; the policy is field 41.
    after_name.split_whitespace().nth(41 - 3)?.parse().ok()
}

/// CRC-32 (IEEE), bit by bit from its definition.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFF_u32;
    for byte in bytes {
        crc ^= u32::from(*byte);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A well-formed v1 status datagram (docs/plc-protocol.md) claiming a PLC fault with
/// every fault bit set and every stroke at 0: believed, it would fault the watchdog.
pub fn fault_status_datagram() -> [u8; 48] {
    let mut bytes = [0_u8; 48];
    bytes[..4].copy_from_slice(b"EFDT");
    bytes[4..6].copy_from_slice(&1_u16.to_le_bytes());
    bytes[6..8].copy_from_slice(&4_u16.to_le_bytes()); // state fault
    bytes[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    let crc = crc32(&bytes[..44]);
    bytes[44..].copy_from_slice(&crc.to_le_bytes());
    bytes
}

/// Send `count` copies of `datagram` from `from` to `to`, one every `period`.
pub fn send_from(from: &UdpSocket, to: SocketAddr, datagram: &[u8], count: u32, period: Duration) {
    for _ in 0..count {
        from.send_to(datagram, to).expect("send to plc-udp");
        std::thread::sleep(period);
    }
}

/// The number at `path` (e.g. `["plc", "impairments", "lost"]`) in the report.
pub fn count(report: &Value, path: &[&str]) -> u64 {
    let mut value = report;
    for key in path {
        value = &value[*key];
    }
    value
        .as_u64()
        .unwrap_or_else(|| panic!("{} missing from the report", path.join(".")))
}

/// One row of docs/safety.md's fault-injection matrix, printed for the record (run the
/// suite with `--nocapture` and grep `MATRIX`).
pub fn print_matrix_row(case: &str, report: &Value, parking: Option<Parking>) {
    let plc = &report["plc"];
    let watchdog = &report["watchdog"];
    let park = parking.map_or("-".to_string(), |p| {
        format!(
            "reaction {:.3} s, park {:.3} s (bound {:.3} s, offset {:.1} mm)",
            p.reaction_s,
            p.park_s,
            p.bound_s,
            p.offset_m * 1e3
        )
    });
    eprintln!(
        "MATRIX | {case} | received {} accepted {} malformed {} seq {} | violations {} | watchdog {} / {} / fault {} | plc {} | link {} foreign {} malformed {} | {park} | parked {} | stop {}",
        plc["datagrams_received"],
        plc["datagrams_accepted"],
        plc["datagrams_malformed"],
        plc["sequence_errors_by_kind"],
        plc["violations"],
        watchdog["final_state"],
        watchdog["last_transition_reason"],
        watchdog["fault_limit"],
        plc["final_state"],
        report["plc_link"]["link_state"],
        report["plc_link"]["status_foreign"],
        report["plc_link"]["status_malformed"],
        report["parked"],
        report["stop_reason"],
    );
}
