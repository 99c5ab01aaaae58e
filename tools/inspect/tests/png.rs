#![allow(clippy::expect_used, clippy::unwrap_used)] // a test asserts by panicking
//! `efds-inspect FILE.mcap --png DIR` on a recording written here: the four figures come
//! out, the summary is still printed, and a recording without platform poses is refused
//! naming the file and the topic.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use efds_recording::channels::RECORDED;
use efds_recording::write::{Recording, RunInfo};
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, PlatformPose, Pose6, PoseRate6, SampleHeader, VehicleMotion,
};

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("efds-inspect-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn inspect(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_efds-inspect"))
        .args(args)
        .output()
        .expect("efds-inspect runs")
}

fn channel(topic: &str) -> usize {
    RECORDED
        .iter()
        .position(|c| c.service.name == topic)
        .unwrap()
}

fn header(tick: u64, after_origin_ns: u64, input_ns: u64) -> SampleHeader {
    let origin = 2_000_000_000 + tick * 1_000_000;
    SampleHeader {
        tick,
        t_origin_ns: origin,
        t_publish_ns: origin + after_origin_ns,
        t_input_publish_ns: if input_ns == 0 { 0 } else { origin + input_ns },
        t_input_receive_ns: origin + input_ns + 5_000,
        sequence: tick as u32,
        layout_version: 2,
    }
}

/// 2 s of a braking vehicle and a platform pitching in a sine; `with_poses` false leaves
/// the platform_pose channel empty.
fn write(path: &Path, with_poses: bool) {
    let info = RunInfo {
        prefix: "efds/test".into(),
        git_version: "v-test".into(),
        config_path: "rig.toml".into(),
        config_toml: "[pipeline]\ntick_period_us = 1000\n".into(),
        realtime_minus_monotonic_ns: 0,
        t_start_monotonic_ns: 2_000_000_000,
    };
    let file = std::fs::File::create(path).unwrap();
    let mut recording = Recording::create(std::io::BufWriter::new(file), &info).unwrap();
    for tick in 1..=2000_u64 {
        let t = tick as f64 * 1e-3;
        let pitch = 0.03 * (std::f64::consts::PI * t).sin();
        let vehicle = VehicleMotion {
            header: header(tick, 20_000, 0),
            t_s: t,
            specific_force_head_m_s2: [-3.0, 0.0, 9.81],
            pitch_rad: -0.01,
            ..VehicleMotion::default()
        };
        recording
            .write(channel("vehicle_motion"), 1, &vehicle)
            .unwrap();
        if with_poses {
            let pose = PlatformPose {
                header: header(tick, 60_000, 20_000),
                pose: Pose6 {
                    pitch_rad: pitch,
                    ..Pose6::default()
                },
                rate: PoseRate6 {
                    pitch_rad_s: 0.03 * std::f64::consts::PI * (std::f64::consts::PI * t).cos(),
                    ..PoseRate6::default()
                },
                ..PlatformPose::default()
            };
            recording.write(channel("platform_pose"), 2, &pose).unwrap();
        }
        let mut stroke_m = [0.0; shared_types::MAX_ACTUATORS];
        stroke_m[..3].copy_from_slice(&[0.175 + pitch, 0.175 - pitch, 0.175 - pitch]);
        let command = ActuatorCommand {
            header: header(tick, 100_000, 60_000),
            stroke_m,
            ..ActuatorCommand::default()
        };
        recording
            .write(channel("actuator_command"), 3, &command)
            .unwrap();
        let setpoint = ApprovedSetpoint {
            header: header(tick, 150_000 + (tick % 40) * 1000, 100_000),
            stroke_m,
            ..ApprovedSetpoint::default()
        };
        recording
            .write(channel("approved_setpoint"), 4, &setpoint)
            .unwrap();
    }
    recording.finish(None, None).unwrap();
}

#[test]
fn png_draws_the_four_figures_and_keeps_the_summary() {
    let dir = temp_dir("png");
    let mcap = dir.join("run.mcap");
    write(&mcap, true);
    let out = dir.join("figures");
    let output = inspect(&[mcap.to_str().unwrap(), "--png", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("vehicle_motion") && stdout.contains("2000"),
        "{stdout}"
    );
    assert!(stderr.contains("2000 ticks aligned"), "{stderr}");
    for png in [
        "roll_pitch.png",
        "perceived.png",
        "strokes.png",
        "latency.png",
    ] {
        let bytes = std::fs::read(out.join(png)).expect(png);
        assert!(bytes.len() > 1000, "{png}: {} bytes", bytes.len());
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png}");
    }
    // --json still prints the summary as JSON.
    let output = inspect(&[mcap.to_str().unwrap(), "--json"]);
    assert!(output.status.success());
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["messages"], 8000);
}

#[test]
fn without_platform_poses_png_names_the_file_and_topic() {
    let dir = temp_dir("nopose");
    let mcap = dir.join("nopose.mcap");
    write(&mcap, false);
    let out = dir.join("figures");
    let output = inspect(&[mcap.to_str().unwrap(), "--png", out.to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("nopose.mcap") && stderr.contains("platform_pose"),
        "{stderr}"
    );
    let not_mcap = dir.join("not.mcap");
    std::fs::write(&not_mcap, "hello").unwrap();
    let output = inspect(&[not_mcap.to_str().unwrap(), "--png", out.to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("not.mcap") && stderr.contains("not a readable MCAP"),
        "{stderr}"
    );
}
