//! The figures of a synthetic recording against hand-set numbers: a platform roll that
//! is a known sine, latencies set sample by sample.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use efds_mca::vestibular::{
    platform_angular_velocity, platform_specific_force, Vestibular, VestibularModel,
};
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, PlatformPose, Pose6, PoseRate6, SampleHeader, VehicleMotion,
};

use super::*;

const PERIOD_NS: u64 = 1_000_000;
const T0_NS: u64 = 5_000_000_000;
const TICKS: u64 = 2000;
/// The tick without a platform pose (a missed sample).
const MISSING_POSE_TICK: u64 = 700;
const AMPLITUDE_RAD: f64 = 0.05;
const FREQUENCY_HZ: f64 = 0.5;

fn origin(tick: u64) -> u64 {
    T0_NS + tick * PERIOD_NS
}

fn roll(tick: u64) -> f64 {
    AMPLITUDE_RAD * (2.0 * std::f64::consts::PI * FREQUENCY_HZ * tick as f64 * 1e-3).sin()
}

fn roll_rate(tick: u64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * FREQUENCY_HZ;
    AMPLITUDE_RAD * w * (w * tick as f64 * 1e-3).cos()
}

/// The hand-set end-to-end latency of a tick, ns: 150 µs + 1 µs per (tick mod 50).
fn e2e_ns(tick: u64) -> u64 {
    150_000 + (tick % 50) * 1000
}

fn header(tick: u64, publish_ns: u64, input_publish_ns: u64, receive_ns: u64) -> SampleHeader {
    SampleHeader {
        tick,
        t_origin_ns: origin(tick),
        t_publish_ns: publish_ns,
        t_input_publish_ns: input_publish_ns,
        t_input_receive_ns: receive_ns,
        sequence: tick as u32,
        layout_version: 2,
    }
}

/// Vehicle motion with a lateral force and roll rate, a platform rolling in a sine (with
/// one pose missing), strokes, and approved setpoints whose latency is [`e2e_ns`]; plus a
/// setpoint on the watchdog's own clock and a repeated tick, which do not count.
pub(crate) fn synthetic() -> ChainSamples {
    let mut samples = ChainSamples::default();
    for tick in 1..=TICKS {
        let o = origin(tick);
        samples.vehicle.push(VehicleMotion {
            header: header(tick, o + 20_000, 0, o + 5_000),
            t_s: tick as f64 * 1e-3,
            specific_force_head_m_s2: [-3.0, 2.0 * roll(tick), 9.81],
            angular_velocity_rad_s: [roll_rate(tick), 0.0, 0.1],
            roll_rad: 0.5 * roll(tick),
            pitch_rad: 0.01,
            ..VehicleMotion::default()
        });
        if tick != MISSING_POSE_TICK {
            samples.poses.push(PlatformPose {
                header: header(tick, o + 60_000, o + 20_000, o + 30_000),
                pose: Pose6 {
                    roll_rad: roll(tick),
                    pitch_rad: -0.02,
                    heave_m: 0.01,
                    ..Pose6::default()
                },
                rate: PoseRate6 {
                    roll_rad_s: roll_rate(tick),
                    ..PoseRate6::default()
                },
                ..PlatformPose::default()
            });
        }
        let mut stroke_m = [0.0; shared_types::MAX_ACTUATORS];
        stroke_m[..3].copy_from_slice(&[0.175 + roll(tick), 0.17, 0.18]);
        samples.commands.push(ActuatorCommand {
            header: header(tick, o + 100_000, o + 60_000, o + 70_000),
            stroke_m,
            ..ActuatorCommand::default()
        });
        samples.setpoints.push(ApprovedSetpoint {
            header: header(tick, o + e2e_ns(tick), o + 100_000, o + 120_000),
            stroke_m,
            ..ApprovedSetpoint::default()
        });
    }
    // The watchdog stepping on its own clock: no input, its own origin.
    samples.setpoints.push(ApprovedSetpoint {
        header: SampleHeader {
            t_origin_ns: origin(TICKS) + 3 * PERIOD_NS,
            ..header(TICKS, origin(TICKS) + 3 * PERIOD_NS, 0, 0)
        },
        ..ApprovedSetpoint::default()
    });
    // A tick answered twice counts once.
    samples.setpoints.push(ApprovedSetpoint {
        header: header(
            10,
            origin(10) + 900_000,
            origin(10) + 100_000,
            origin(10) + 1,
        ),
        ..ApprovedSetpoint::default()
    });
    samples
}

#[test]
fn the_series_align_on_the_vehicle_tick_and_the_platform_roll_is_the_recorded_sine() {
    let samples = synthetic();
    let config = Config::default();
    let figures = figures("synthetic.mcap", &config, &samples, VestibularModel::Meiry).unwrap();
    let aligned = &figures.aligned;
    let r = &aligned.recording;
    let expected_ticks: Vec<u64> = (1..=TICKS).filter(|t| *t != MISSING_POSE_TICK).collect();
    assert_eq!(aligned.ticks, expected_ticks);
    assert_eq!(
        (aligned.unmatched_ticks, aligned.out_of_order_ticks),
        (1, 0)
    );
    assert_eq!(figures.strokes_topic, COMMAND_TOPIC);
    assert_eq!(r.t_s.len(), expected_ticks.len());
    for (i, &tick) in expected_ticks.iter().enumerate() {
        assert_eq!(r.t_s[i], tick as f64 * 1e-3);
        assert_eq!(r.platform_roll_pitch_heave[i], [roll(tick), -0.02, 0.01]);
        assert_eq!(r.vehicle_roll_pitch_rad[i], [0.5 * roll(tick), 0.01]);
        assert_eq!(r.strokes_m[i], [0.175 + roll(tick), 0.17, 0.18]);
    }
    // The perceived signals: the vestibular model stepped once per aligned tick on the
    // vehicle's motion and on the platform's (roll rate = the sine's derivative).
    let mut vehicle = Vestibular::new(VestibularModel::Meiry, 1e-3).unwrap();
    let mut platform = Vestibular::new(VestibularModel::Meiry, 1e-3).unwrap();
    for (i, &tick) in expected_ticks.iter().enumerate() {
        let v = vehicle.step([roll_rate(tick), 0.0, 0.1], [-3.0, 2.0 * roll(tick), 9.81]);
        let p = platform.step(
            platform_angular_velocity(roll(tick), roll_rate(tick), 0.0),
            platform_specific_force(roll(tick), -0.02, 0.0),
        );
        assert_eq!(r.vehicle[i], v, "tick {tick}");
        assert_eq!(r.platform[i], p, "tick {tick}");
    }
    // Stroke limits from the config: 0..350 mm, the watchdog's 5 mm inside.
    let limits = r.stroke_limits_m.unwrap();
    assert_eq!(limits.mechanical_m, [0.0, 0.35]);
    assert!((limits.watchdog_m[0] - 0.005).abs() < 1e-12);
    assert!((limits.watchdog_m[1] - 0.345).abs() < 1e-12);
}

#[test]
fn the_latency_is_publish_minus_origin_of_each_ticks_approved_setpoint() {
    let samples = synthetic();
    let figures = figures(
        "synthetic.mcap",
        &Config::default(),
        &samples,
        VestibularModel::Meiry,
    )
    .unwrap();
    let latency = &figures.latency;
    assert_eq!(latency.topic, SETPOINT_TOPIC);
    assert_eq!(latency.ticks, (1..=TICKS).collect::<Vec<_>>());
    for (tick, us) in latency.ticks.iter().zip(&latency.end_to_end_us) {
        assert!(
            (us - e2e_ns(*tick) as f64 * 1e-3).abs() < 1e-9,
            "tick {tick}"
        );
    }
    // The setpoint on the watchdog's own clock and the repeated tick.
    assert_eq!(latency.excluded, 2);
    let hop = |name: &str| {
        latency
            .hops
            .iter()
            .find(|h| h.name == name)
            .unwrap()
            .latency_us
            .clone()
    };
    // vehicle → mca: received 10 µs after the vehicle's publish, one pose missing.
    let mca = hop("vehicle -> mca");
    assert_eq!(mca.len() as u64, TICKS - 1);
    assert!(mca.iter().all(|us| (us - 10.0).abs() < 1e-9));
    assert!(hop("mca -> ik").iter().all(|us| (us - 10.0).abs() < 1e-9));
    // ik → watchdog: 20 µs; the setpoint without input has no hop, and the repeated
    // one says it took its input before it was published: left out.
    let watchdog = hop("ik -> watchdog");
    assert_eq!(watchdog.len() as u64, TICKS);
    assert!(watchdog.iter().all(|us| (us - 20.0).abs() < 1e-9));
}

#[test]
fn without_a_pose_or_strokes_the_error_names_the_file_and_topic() {
    let mut samples = synthetic();
    samples.poses.clear();
    samples.undecodable.push((POSE_TOPIC, 4));
    let err = figures(
        "run.mcap",
        &Config::default(),
        &samples,
        VestibularModel::Meiry,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("run.mcap")
            && err.contains("platform_pose")
            && err.contains("4 samples did not decode"),
        "{err}"
    );
    let mut samples = synthetic();
    samples.commands.clear();
    samples.setpoints.clear();
    let err = figures(
        "run.mcap",
        &Config::default(),
        &samples,
        VestibularModel::Meiry,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("/actuator_command or /approved_setpoint") && err.contains("strokes"),
        "{err}"
    );
    // Poses of other ticks only: nothing aligns.
    let mut samples = synthetic();
    for pose in &mut samples.poses {
        pose.header.tick += 1_000_000;
    }
    let err = figures(
        "run.mcap",
        &Config::default(),
        &samples,
        VestibularModel::Meiry,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("run.mcap") && err.contains("header.tick"),
        "{err}"
    );
}

#[test]
fn strokes_come_from_the_approved_setpoints_without_commands() {
    let mut samples = synthetic();
    samples.commands.clear();
    let figures = figures("s", &Config::default(), &samples, VestibularModel::Meiry).unwrap();
    assert_eq!(figures.strokes_topic, SETPOINT_TOPIC);
    // The setpoint without input carries no tick's strokes; tick 10's first one counts.
    assert_eq!(figures.aligned.ticks.len() as u64, TICKS - 1);
    assert_eq!(
        figures.aligned.recording.strokes_m[9],
        [0.175 + roll(10), 0.17, 0.18]
    );
}

#[test]
fn histogram_counts_in_bins_and_apart_above() {
    let (counts, above) = histogram(&[0.0, 0.5, 1.0, 9.99, 10.0, 12.0], 10.0, 10);
    assert_eq!(counts, vec![2, 1, 0, 0, 0, 0, 0, 0, 0, 1]);
    assert_eq!(above, 2);
}

#[test]
fn the_png_files_are_written_and_not_empty() {
    let samples = synthetic();
    let figures = figures("s", &Config::default(), &samples, VestibularModel::Meiry).unwrap();
    let dir = std::env::temp_dir().join(format!("efds-inspect-png-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let paths = write_png(&figures, &dir).unwrap();
    let names: Vec<String> = paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "roll_pitch.png",
            "perceived.png",
            "strokes.png",
            "latency.png"
        ]
    );
    for path in &paths {
        let bytes = std::fs::read(path).unwrap();
        assert!(bytes.len() > 1000, "{}", path.display());
        assert_eq!(&bytes[1..4], b"PNG", "{}", path.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
