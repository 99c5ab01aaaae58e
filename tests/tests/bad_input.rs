//! Bad configs and an unfit machine: a clear error naming the thing, and a non-zero exit
//! before anything moves.

use std::net::UdpSocket;

use efds_system_tests::{binaries_dir, TestRig};

fn stderr_of(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn unknown_config_key_is_named() {
    let rig = TestRig::new("badkey", "[watchdog]\nmax_sped_m_s = 1.0\n");
    let output = rig.supervisor(&["--duration", "1"]);
    assert!(!output.status.success());
    let stderr = stderr_of(&output);
    assert!(stderr.contains("max_sped_m_s"), "{stderr}");
}

#[test]
fn out_of_range_value_names_key_value_and_range() {
    let rig = TestRig::new("badrange", "[watchdog]\nmax_stroke_speed_m_s = 25.0\n");
    let output = rig.supervisor(&["--duration", "1"]);
    assert!(!output.status.success());
    let stderr = stderr_of(&output);
    assert!(stderr.contains("watchdog.max_stroke_speed_m_s"), "{stderr}");
    assert!(stderr.contains("25"), "{stderr}");
    assert!(stderr.contains("at most 10"), "{stderr}");
}

#[test]
fn a_cpu_that_does_not_exist_is_refused() {
    let rig = TestRig::new(
        "badcpu",
        "[placement.vehicle]\ncpu = 999\npolicy = \"fifo\"\npriority = 80\n",
    );
    let output = rig.supervisor(&["--duration", "1"]);
    assert!(!output.status.success());
    let stderr = stderr_of(&output);
    assert!(
        stderr.contains("placement.vehicle.cpu") && stderr.contains("999"),
        "{stderr}"
    );
}

#[test]
fn an_occupied_udp_port_is_named() {
    let rig = TestRig::new("busyport", "");
    let _occupant = UdpSocket::bind(("127.0.0.1", rig.host_port)).expect("bind");
    let output = rig.supervisor(&["--duration", "1"]);
    assert!(!output.status.success());
    let stderr = stderr_of(&output);
    assert!(stderr.contains("plc.host_address"), "{stderr}");
    assert!(stderr.contains(&rig.host_port.to_string()), "{stderr}");
}

#[test]
fn a_missing_binary_is_named() {
    let rig = TestRig::new("nobin", "");
    let empty = rig.path("empty-bin");
    std::fs::create_dir_all(&empty).expect("mkdir");
    let output = rig.supervisor(&[
        "--duration",
        "1",
        "--bin-dir",
        empty.to_str().unwrap_or_default(),
    ]);
    assert!(!output.status.success());
    let stderr = stderr_of(&output);
    assert!(stderr.contains("missing binary"), "{stderr}");
    let _ = binaries_dir();
}
