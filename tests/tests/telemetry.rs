//! The platform follows a game: the whole pipeline over real processes with
//! `[vehicle] source = "telemetry"`, fed by `telemetry-send` in the games' own packet
//! formats. A probe subscribes to the vehicle's motion and the MCA's platform pose (as any
//! monitor may) and checks the signs a driver feels: braking pitches the platform nose
//! down, a left turn rolls it right side down; plc-sim, the independent judge, must see
//! zero violations. A stream that falls silent must make the watchdog park.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, SampleService};
use efds_system_tests::{binaries_dir, child_pid, free_udp_port, monotonic_ns, read_json, TestRig};
use serde_json::Value;
use shared_types::{PlatformPose, VehicleMotion};

/// Soft start: the platform is active about 5 s after the input process started.
const ACTIVE_AFTER_S: u64 = 5;

/// The extremes the probe saw.
#[derive(Debug, Default)]
struct Seen {
    min_fx_m_s2: f64,
    max_fy_m_s2: f64,
    max_pitch_rad: f64,
    max_roll_rad: f64,
    /// (seconds from the sender's start to the sample's tick deadline, f_y) of every
    /// vehicle motion sample.
    fy_trace: Vec<(f64, f64)>,
    motion_samples: u64,
}

fn send(format: &str, port: u16, manoeuvre: &str, duration_s: f64) -> Child {
    Command::new(binaries_dir().join("telemetry-send"))
        .args(["--format", format, "--to", &format!("127.0.0.1:{port}")])
        .args([
            "--manoeuvre",
            manoeuvre,
            "--duration",
            &duration_s.to_string(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|err| panic!("cannot run telemetry-send: {err}"))
}

/// Drive the pipeline from `format` playing `manoeuvre` for `send_s` seconds (starting
/// 3 s before the platform is active); the supervisor runs `run_s` seconds.
fn drive(format: &str, manoeuvre: &str, send_s: f64, run_s: u64) -> (Value, Seen, bool) {
    let port = free_udp_port();
    let rig = TestRig::new(
        &format!("telemetry-{format}-{manoeuvre}"),
        &format!(
            "[vehicle]\nsource = \"telemetry\"\n\n[telemetry]\nformat = \"{format}\"\nbind_address = \"127.0.0.1:{port}\"\n"
        ),
    );
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--duration",
        &run_s.to_string(),
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    child_pid(supervisor.id(), "input", Duration::from_secs(20)).expect("input started");
    quiet_iceoryx2_logging();
    let node = create_node(&format!("telemetry-probe-{}", std::process::id())).expect("node");
    let motion =
        SampleService::<VehicleMotion>::open_waiting(&node, &rig.prefix, Duration::from_secs(20))
            .expect("vehicle motion service")
            .subscriber()
            .expect("a monitor may subscribe");
    let pose =
        SampleService::<PlatformPose>::open_waiting(&node, &rig.prefix, Duration::from_secs(20))
            .expect("platform pose service")
            .subscriber()
            .expect("a monitor may subscribe");
    // The manoeuvres begin 2 s into the stream: start it 3 s before the platform is active.
    std::thread::sleep(Duration::from_secs(ACTIVE_AFTER_S - 3));
    // Samples are placed in time by their own tick deadline, not by when this probe got
    // to read them: a stall of the probe (this VM stalls 100-150 ms at times) must not
    // shift them into the wrong window.
    let sender_start_ns = monotonic_ns();
    let mut sender = send(format, port, manoeuvre, send_s);
    let mut seen = Seen::default();
    let deadline = Instant::now() + Duration::from_secs(run_s + 10);
    let mut sender_done = false;
    while Instant::now() < deadline {
        let _ = motion.wait(Duration::from_millis(5));
        while let Ok(Some(m)) = motion.receive() {
            let t_s = m.header.t_origin_ns.saturating_sub(sender_start_ns) as f64 * 1e-9;
            seen.motion_samples += 1;
            seen.min_fx_m_s2 = seen.min_fx_m_s2.min(m.specific_force_head_m_s2[0]);
            seen.max_fy_m_s2 = seen.max_fy_m_s2.max(m.specific_force_head_m_s2[1]);
            seen.fy_trace.push((t_s, m.specific_force_head_m_s2[1]));
        }
        while let Ok(Some(p)) = pose.receive() {
            seen.max_pitch_rad = seen.max_pitch_rad.max(p.pose.pitch_rad);
            seen.max_roll_rad = seen.max_roll_rad.max(p.pose.roll_rad);
        }
        if !sender_done {
            if let Ok(Some(status)) = sender.try_wait() {
                assert!(status.success(), "telemetry-send failed: {status}");
                sender_done = true;
            }
        }
        if supervisor_finished(&report_path) {
            break;
        }
    }
    let _ = sender.kill();
    let _ = sender.wait();
    drop(motion);
    drop(pose);
    drop(node);
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(&report_path);
    eprintln!(
        "{format} {manoeuvre}: exit {:?}, {} motion samples, min f_x {:.2}, max f_y {:.2} m/s², max pitch {:.2}°, max roll {:.2}°, watchdog {} / {}, plc violations {}",
        output.status.code(),
        seen.motion_samples,
        seen.min_fx_m_s2,
        seen.max_fy_m_s2,
        seen.max_pitch_rad.to_degrees(),
        seen.max_roll_rad.to_degrees(),
        report["watchdog"]["final_state"],
        report["watchdog"]["last_transition_reason"],
        report["plc"]["violations"],
    );
    (report, seen, output.status.success())
}

fn supervisor_finished(report_path: &std::path::Path) -> bool {
    report_path.exists()
}

fn assert_safe(report: &Value) {
    assert_eq!(
        report["plc"]["violations"].as_u64(),
        Some(0),
        "{}",
        report["plc"]
    );
    assert_eq!(report["parked"], true, "{report}");
}

#[test]
fn braking_in_forza_pitches_the_platform_nose_down() {
    let (report, seen, _) = drive("forza", "braking", 30.0, 10);
    assert_safe(&report);
    // 6 m/s² braking reaches the vehicle stage through the Forza decoder.
    assert!(seen.min_fx_m_s2 < -4.0, "{seen:?}");
    // Tilt coordination and the pitch channel pitch the platform nose down (positive).
    assert!(
        seen.max_pitch_rad > 0.5_f64.to_radians(),
        "max pitch {}",
        seen.max_pitch_rad
    );
}

#[test]
fn a_left_turn_in_beamng_rolls_the_platform_right_side_down() {
    let (report, seen, _) = drive("beamng", "left-turn", 30.0, 10);
    assert_safe(&report);
    assert!(seen.max_fy_m_s2 > 3.0, "{seen:?}");
    assert!(
        seen.max_roll_rad > 0.5_f64.to_radians(),
        "max roll {}",
        seen.max_roll_rad
    );
}

#[test]
fn every_other_format_reaches_the_platform() {
    for format in ["lfs", "f1", "efds"] {
        let (report, seen, _) = drive(format, "left-turn", 30.0, 10);
        assert_safe(&report);
        assert!(seen.max_fy_m_s2 > 3.0, "{format}: {seen:?}");
        assert!(
            seen.max_roll_rad > 0.3_f64.to_radians(),
            "{format}: {seen:?}"
        );
    }
}

#[test]
fn a_paused_game_fades_the_cue_to_neutral_and_back() {
    // The pause manoeuvre: the left turn (2–8 s), paused from 4 s to 6 s.
    let (report, seen, _) = drive("efds", "pause", 30.0, 12);
    assert_safe(&report);
    let fy_between = |from: f64, to: f64| {
        let values: Vec<f64> = seen
            .fy_trace
            .iter()
            .filter(|(t, _)| (from..to).contains(t))
            .map(|(_, fy)| *fy)
            .collect();
        assert!(!values.is_empty(), "no samples in {from}–{to} s");
        values
    };
    // Turning before the pause; neutral once the 1 s fade is over (with 0.3 s of slack
    // for the start of the sender); turning again after the fade back in.
    assert!(fy_between(3.3, 3.9).iter().all(|fy| *fy > 3.0), "{seen:?}");
    assert!(fy_between(5.4, 5.9).iter().all(|fy| fy.abs() < 0.05));
    assert!(fy_between(7.4, 7.9).iter().all(|fy| *fy > 3.0));
}

#[test]
fn a_stream_that_falls_silent_makes_the_watchdog_park() {
    // The stream stops at 5 s, the platform having been active for about 2 s; the
    // supervisor runs on to 10 s.
    let (report, seen, ok) = drive("forza", "standstill", 5.0, 10);
    assert_safe(&report);
    assert!(seen.motion_samples > 1000, "{seen:?}");
    // The chain went stale: the watchdog faulted on it and parked (a machine stall can
    // make the PLC time out first: accepted as plc-fault, never anything else).
    let reason = report["watchdog"]["last_transition_reason"]
        .as_str()
        .unwrap_or("");
    assert!(
        matches!(reason, "stale-input" | "plc-fault"),
        "watchdog: {}",
        report["watchdog"]
    );
    assert!(!ok, "a run that ended in a watchdog fault exits non-zero");
}
