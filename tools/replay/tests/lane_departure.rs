#![allow(clippy::expect_used)] // a test asserts by panicking
//! The lane departure warning over whole scripted drives (input → vehicle → LDW): the
//! double lane change crosses the line between its two lanes on the way out and on the way
//! back, each a warning; braking on a straight road and the steady-state circle on its own
//! track stay in their lanes and warn nothing. The trace's `ldw_active` column is on exactly
//! while a warning lasts.

mod common;

use efds_config::Config;
use efds_replay::ReplaySummary;

fn replay(scenario: &str, duration_s: f64) -> (ReplaySummary, String) {
    let config = common::scripted_config(scenario, |_| {});
    let (run, trace) = common::run_pipeline(&config, duration_s);
    (run.summary, trace)
}

/// The ticks with `ldw_active` = 1 in a trace.
fn active_ticks(trace: &str) -> u64 {
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let column = header
        .iter()
        .position(|name| *name == "ldw_active")
        .expect("an ldw_active column");
    lines
        .map(|line| line.split(',').nth(column).expect("a full row"))
        .filter(|value| *value == "1")
        .count() as u64
}

#[test]
fn the_double_lane_change_warns_on_leaving_each_lane() {
    let config = Config::default();
    let (summary, trace) = replay("double-lane-change", 40.0);
    // 40 s at the lane-change speed covers at least one whole course after the run-up.
    assert!(summary.lane_departure_warnings >= 2, "{summary:?}");
    // Each warning vibrates for its duration (a new departure during one extends it).
    let per_warning =
        (config.input.lane_departure.vibration_duration_s / config.tick_period_s()).round() as u64;
    assert_eq!(active_ticks(&trace), summary.lane_departure_ticks);
    assert!(
        summary.lane_departure_ticks <= summary.lane_departure_warnings * per_warning,
        "{summary:?}"
    );
    assert!(summary.lane_departure_ticks >= per_warning, "{summary:?}");
}

#[test]
fn straight_braking_and_the_steady_state_circle_warn_nothing() {
    for (scenario, duration_s) in [("braking", 30.0), ("steady-state-circle", 40.0)] {
        let (summary, trace) = replay(scenario, duration_s);
        assert_eq!(
            summary.lane_departure_warnings, 0,
            "{scenario}: {summary:?}"
        );
        assert_eq!(active_ticks(&trace), 0, "{scenario}");
    }
}

/// The city loop's driver stays in the lane (no warning) until it looks away: with
/// `city_distraction_s` its hands hold the wheel 2° off on the two straights without a stop
/// line, the car drifts over a line, and each such drift is one warning, at a speed above
/// the warning's threshold.
#[test]
fn the_city_loop_warns_only_when_the_driver_looks_away() {
    let duration_s = 150.0;
    let attentive = common::scripted_config("city", |_| {});
    let (run, trace) = common::run_pipeline(&attentive, duration_s);
    assert_eq!(run.summary.lane_departure_warnings, 0, "{:?}", run.summary);
    assert_eq!(active_ticks(&trace), 0);

    let distracted = common::scripted_config("city", |c| c.input.city_distraction_s = 4.0);
    let (run, trace) = common::run_pipeline(&distracted, duration_s);
    let summary = run.summary;
    // A lap takes about 68 s at these speeds, with two looks away: four in 150 s, the
    // first on the first straight once the car is up to speed.
    assert!(
        (3..=5).contains(&summary.lane_departure_warnings),
        "{summary:?}"
    );
    assert_eq!(active_ticks(&trace), summary.lane_departure_ticks);
    // Each warning's first tick is at a speed above the threshold (30 km/h).
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (ldw, speed) = (at("ldw_active"), at("speed_m_s"));
    let mut previous = "0".to_string();
    let mut starts = 0;
    for line in lines {
        let row: Vec<&str> = line.split(',').collect();
        if row[ldw] == "1" && previous == "0" {
            starts += 1;
            let speed_km_h = row[speed].parse::<f64>().expect("a speed") * 3.6;
            assert!(
                speed_km_h >= distracted.input.lane_departure.min_speed_km_h,
                "{speed_km_h} km/h"
            );
        }
        previous = row[ldw].to_string();
    }
    // (A departure during a warning extends it: fewer starts than warnings then.)
    assert!(
        starts >= 3 && starts <= summary.lane_departure_warnings,
        "{starts} starts"
    );
}
