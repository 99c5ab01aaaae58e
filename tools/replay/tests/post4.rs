#![allow(clippy::expect_used, clippy::unwrap_used)] // a test asserts by panicking
//! `replay` of a post4 platform: the simulated four-post rig on the watchdog's setpoints,
//! and the wanted (MCA) against the achieved (car body) motion, without and with the posts'
//! velocity feed-forward; `rig.json`, `rig.csv` and `rig.png` from the CLI.

mod common;

use std::path::Path;

use efds_config::input::{InputSourceKind, Scenario};
use efds_config::Config;
use efds_replay::rig::{RigReport, RIG_CSV_HEADER};
use efds_replay::{run, MotionSource, ReplayOptions, TraceFormat};

fn post4_config(feedforward: f64) -> Config {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/rigs/post4.toml"
    ));
    let mut config = Config::load(path).unwrap();
    config.input.source = InputSourceKind::Scripted;
    config.input.scenario = Scenario::DoubleLaneChange;
    config.plc_sim.post4_velocity_feedforward = feedforward;
    config
}

fn rig_of(feedforward: f64) -> (RigReport, u64) {
    let options = ReplayOptions {
        trace: TraceFormat::None,
        record: false,
        ..ReplayOptions::default()
    };
    let run = run(
        &post4_config(feedforward),
        MotionSource::Pipeline { csv_text: None },
        &options,
        30.0,
        &mut std::io::sink(),
    )
    .unwrap();
    (
        run.rig.expect("a post4 replay reports its rig"),
        run.summary.watchdog_limit_hits,
    )
}

#[test]
fn the_car_on_the_rig_follows_the_mca_late_and_feed_forward_shortens_the_lag() {
    let (pi, pi_hits) = rig_of(0.0);
    let (ff, ff_hits) = rig_of(1.0);
    assert_eq!(
        (pi_hits, ff_hits),
        (0, 0),
        "the watchdog passed every command"
    );
    for rig in [&pi, &ff] {
        // The MCA's slow pitch (braking into the manoeuvre, about 2°) comes through whole:
        // the PI loop's ≈ 1 Hz is far above it.
        let pitch = &rig.pitch;
        assert!(pitch.wanted_peak > 1.0_f64.to_radians(), "{pitch:?}");
        assert!(pitch.correlation.unwrap() > 0.98, "{pitch:?}");
        let ratio = pitch.amplitude_ratio.unwrap();
        assert!((0.9..1.1).contains(&ratio), "{pitch:?}");
        assert_eq!(rig.lift_off_ticks, 0);
        assert_eq!(rig.samples, 3000);
        // The inverse model's check on the MCA's output: the car standing on the IK's
        // commanded posts (ideal posts) moves as the IK's target within 1 % of its RMS on
        // roll and pitch; heave, a millimetre of high-passed motion, within 5 %.
        for (axis, tolerance) in [(&rig.roll, 0.01), (&rig.pitch, 0.01), (&rig.heave, 0.05)] {
            let error = axis.inverse_relative_rmse.unwrap();
            assert!(error < tolerance, "{axis:?}");
        }
    }
    // The roll of the lane changes (about 0.5° at some 0.3 Hz) lags behind: the IK's
    // low-pass, the posts' loop and the car's suspension. Feed-forward takes the loop's part
    // out: a shorter delay and a smaller error.
    let (pi_delay, ff_delay) = (pi.roll.delay_s.unwrap(), ff.roll.delay_s.unwrap());
    assert!(pi_delay > 0.1, "{:?}", pi.roll);
    assert!(
        ff_delay < pi_delay,
        "{ff_delay} s with, {pi_delay} s without"
    );
    assert!(
        ff.roll.rmse < pi.roll.rmse,
        "{:?} vs {:?}",
        ff.roll,
        pi.roll
    );
    // Against the IK's own filtered target the lag is the loop's and the car's alone.
    assert!(pi.roll.delay_vs_target_s.unwrap() <= pi_delay);
}

#[test]
fn the_cli_writes_the_rig_files_and_refuses_feed_forward_elsewhere() {
    let dir = common::temp_dir("post4", "cli");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/rigs/post4.toml");
    let args = [
        "--config",
        config,
        "--scenario",
        "double-lane-change",
        "--duration",
        "12",
        "--trace",
        "none",
        "--post4-feedforward",
        "1",
    ];
    let output = common::replay(&args, &dir);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("four-post rig (feed-forward 1)"),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("rig.json")).unwrap()).unwrap();
    assert_eq!(json["feedforward_gain"], 1.0);
    for axis in ["heave", "roll", "pitch"] {
        assert!(json[axis]["rmse"].is_number(), "{axis}: {json}");
    }
    let csv = std::fs::read_to_string(dir.join("rig.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(RIG_CSV_HEADER));
    assert_eq!(lines.count(), 1200);
    assert!(dir.join("rig.png").exists() || !efds_replay::plots::register_font());

    // The default rig has no posts: the option is refused by name.
    let output = common::replay(
        &["--duration", "1", "--post4-feedforward", "1"],
        &dir.join("default"),
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("--post4-feedforward") && stderr.contains("rps3"),
        "{stderr}"
    );
}
