#![allow(clippy::expect_used)] // a test asserts by panicking
//! Both MCAs through the full offline pipeline (input → vehicle → MCA → IK → watchdog) in
//! the manoeuvres: the platform stays within ±7° and ±0.175 m, every stroke within
//! 0–350 mm, the watchdog never refuses a command; MCA 2 cues braking sooner than MCA 1
//! (the dissertation's finding, ch. 4.2.3) by the delay metric.

mod common;

use efds_config::mca::McaAlgorithm;
use efds_replay::{cue_quality, CueQuality, ReplaySummary};

const MAX_TILT_RAD: f64 = 7.0 * std::f64::consts::PI / 180.0;

fn replay(scenario: &str, algorithm: McaAlgorithm, duration_s: f64) -> (ReplaySummary, CueQuality) {
    let config = common::scripted_config(scenario, |config| {
        config.input.lane_change_speed_km_h = 80.0;
        // The run-up must leave the speed controller time to settle at 80 km/h.
        config.input.run_up_m = 250.0;
        config.input.braking_speed_km_h = 100.0;
        config.mca.algorithm = algorithm;
    });
    let (run, _) = common::run_pipeline(&config, duration_s);
    let quality = cue_quality(run.recording.as_ref().expect("recorded"));
    (run.summary, quality)
}

fn assert_within_limits(what: &str, summary: &ReplaySummary) {
    assert!(
        summary.max_platform_roll_rad <= MAX_TILT_RAD + 1e-12,
        "{what}: {summary:?}"
    );
    assert!(
        summary.max_platform_pitch_rad <= MAX_TILT_RAD + 1e-12,
        "{what}: {summary:?}"
    );
    assert!(summary.max_platform_heave_m <= 0.175, "{what}: {summary:?}");
    let (low, high) = summary.stroke_range_m;
    assert!(low >= 0.0 && high <= 0.35, "{what}: strokes {low}..{high}");
    assert_eq!(summary.watchdog_limit_hits, 0, "{what}: {summary:?}");
    assert_eq!(
        summary.final_watchdog_state,
        Some(shared_types::WatchdogState::Active),
        "{what}"
    );
}

#[test]
fn double_lane_change_at_80_km_h_stays_within_the_workspace_for_both_mcas() {
    for algorithm in [McaAlgorithm::Mca1, McaAlgorithm::Mca2] {
        let (summary, quality) = replay("double-lane-change", algorithm, 40.0);
        let what = format!("double lane change, {}", algorithm.as_str());
        assert_within_limits(&what, &summary);
        // It is a real manoeuvre: the platform rolls, and the roll cue correlates.
        assert!(
            summary.max_platform_roll_rad > 0.2_f64.to_radians(),
            "{what}: {summary:?}"
        );
        assert!(
            quality.roll.correlation.expect("roll moves") > 0.3,
            "{what}: {quality:?}"
        );
    }
}

#[test]
fn braking_from_100_km_h_stays_within_the_workspace_and_mca2_cues_pitch_sooner() {
    let (summary1, quality1) = replay("braking", McaAlgorithm::Mca1, 25.0);
    let (summary2, quality2) = replay("braking", McaAlgorithm::Mca2, 25.0);
    assert_within_limits("braking, mca1", &summary1);
    assert_within_limits("braking, mca2", &summary2);
    for summary in [&summary1, &summary2] {
        assert!(
            summary.max_platform_pitch_rad > 3.0_f64.to_radians(),
            "{summary:?}"
        );
    }
    let delay1 = quality1.pitch.delay_s.expect("mca1 pitch delay");
    let delay2 = quality2.pitch.delay_s.expect("mca2 pitch delay");
    println!("pitch-onset delay in braking: mca1 {delay1} s, mca2 {delay2} s");
    println!(
        "f_x delay in braking: mca1 {:?} s, mca2 {:?} s",
        quality1.f_x.delay_s, quality2.f_x.delay_s
    );
    assert!(
        delay2 < delay1,
        "mca2 {delay2} s is not shorter than mca1 {delay1} s"
    );
    assert!(delay1 - delay2 > 0.5, "mca1 {delay1} s, mca2 {delay2} s");
}

/// The model-predictive tilt through the same pipeline: braking from 100 km/h stays inside
/// the workspace and the tilt-rate threshold with the watchdog never refusing a command,
/// every plan is solved (no fallback), and the perceived longitudinal specific force is
/// closer to the car's than MCA 1's (RMSE, correlation, time of false cues).
#[test]
fn the_predictive_tilt_brakes_within_its_limits_and_cues_f_x_better_than_mca1() {
    let (summary1, quality1) = replay("braking", McaAlgorithm::Mca1, 25.0);
    let config = common::scripted_config("braking", |config| {
        config.input.braking_speed_km_h = 100.0;
        config.mca.algorithm = McaAlgorithm::Mpc;
    });
    let (run, _) = common::run_pipeline(&config, 25.0);
    let quality = cue_quality(run.recording.as_ref().expect("recorded"));
    assert_within_limits("braking, mpc", &run.summary);
    assert_within_limits("braking, mca1", &summary1);
    let recording = run.recording.as_ref().expect("recorded");
    let pitch_limit_rad_s = config.mca.tilt_pitch_rate_limit_deg_s.to_radians();
    let roll_limit_rad_s = config.mca.tilt_roll_rate_limit_deg_s.to_radians();
    let step_s = recording.step_s;
    for pair in recording.platform_roll_pitch_heave.windows(2) {
        let roll_rate = (pair[1][0] - pair[0][0]) / step_s;
        let pitch_rate = (pair[1][1] - pair[0][1]) / step_s;
        assert!(roll_rate.abs() <= roll_limit_rad_s * 1.001, "{roll_rate}");
        assert!(
            pitch_rate.abs() <= pitch_limit_rad_s * 1.001,
            "{pitch_rate}"
        );
    }
    let (solves, fallbacks) = run.summary.mca_plans.expect("the predictive tilt ran");
    assert!(solves >= 2 * 1249, "{solves} plans in 25 s");
    assert_eq!(fallbacks, 0);
    println!("f_x: mca1 {:?}\nf_x: mpc {:?}", quality1.f_x, quality.f_x);
    assert!(
        quality.f_x.rmse < quality1.f_x.rmse,
        "{:?} {:?}",
        quality.f_x,
        quality1.f_x
    );
    assert!(
        quality.f_x.correlation.expect("moves") > quality1.f_x.correlation.expect("moves"),
        "{:?} {:?}",
        quality.f_x,
        quality1.f_x
    );
    assert!(quality.f_x.false_cues.duration_s < quality1.f_x.false_cues.duration_s);
}
